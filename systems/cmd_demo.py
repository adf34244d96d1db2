"""``screw-rover demo``: the main job. Writes the paper figures and, once the simulation and
planner exist, the closed-loop manoeuvre library with recordings and an index page."""

from __future__ import annotations

import argparse

HELP = "run the demo: paper figures, planned and tracked manoeuvres, HTML recordings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from systems.plots import paper_figures

    out = Path(args.out)
    for path in paper_figures(out / "figures"):
        print(path)
    return 0
