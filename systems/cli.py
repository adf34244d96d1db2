"""The ``screw-rover`` command line.

Each subcommand lives in a module with ``HELP``, ``add_arguments(parser)`` and
``run(args) -> int``; heavy imports stay inside ``run`` so that ``--help`` is quick.
Bad input: a one-line message on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys

COMMANDS = {
    "traction": "systems.cmd_traction",
    "figures": "systems.cmd_figures",
    "simulate": "systems.cmd_simulate",
    "plan": "planning.cmd_plan",
    "run": "systems.cmd_run",
    "demo": "systems.cmd_demo",
}


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="screw-rover", description="Screw drive rover: model, simulate, plan.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name, module in COMMANDS.items():
        try:
            mod = importlib.import_module(module)
        except ModuleNotFoundError:
            continue  # a subcommand still being built
        p = sub.add_parser(name, help=mod.HELP, description=mod.HELP)
        mod.add_arguments(p)
        p.set_defaults(_run=mod.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except ValueError as err:
        print(f"screw-rover {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
