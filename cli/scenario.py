"""``screw-rover scenario show``: the resolved scenario, each value with its source."""

from __future__ import annotations

import argparse

from cli.args import print_json

HELP = "show a scenario (a preset or a TOML file) resolved, each value with its source"


def add_arguments(p: argparse.ArgumentParser) -> None:
    from rover.scenario import presets

    sub = p.add_subparsers(dest="action", required=True, parser_class=type(p))
    show = sub.add_parser("show", help="print the resolved scenario",
                          description="print the resolved scenario, each value with its source")
    show.add_argument("name", metavar="NAME|FILE",
                      help=f"a preset ({', '.join(presets())}) or a scenario TOML file")
    show.add_argument("--json", action="store_true",
                      help="print one JSON object {key: {value, source}}")


def run(args: argparse.Namespace) -> int:

    from rover.scenario import described, resolve

    rows = described(resolve(args.name))
    if args.json:
        print_json(args, {"values": {k: {"value": v, "source": s} for k, v, s in rows}})
        return 0
    width = max(len(k) for k, _, _ in rows)
    for key, value, source in rows:
        shown = f"{value:.6g}" if isinstance(value, float) else repr(value)
        print(f"{key:<{width}} = {shown:<24} # {source}")
    return 0
