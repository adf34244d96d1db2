"""``screw-rover figures``: PNG equivalents of the paper's Figs. 6, 8(b), 9, 10, 11(a-c)."""

from __future__ import annotations

import argparse

HELP = "write the paper's Figs. 6, 8(b), 9, 10 and 11(a-c) as PNG, both variants"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")


def run(args: argparse.Namespace) -> int:
    from cli.args import output_dir
    from systems.plots import paper_figures

    for path in paper_figures(output_dir("--out", args.out)):
        print(path)
    return 0
