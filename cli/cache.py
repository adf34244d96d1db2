"""``screw-rover cache info|clear``: the planner's disk cache (planning/compiled.py)."""

from __future__ import annotations

import argparse
import shutil

from cli.args import print_json

HELP = "show or clear the disk cache of fitted surrogates, steady maps and compiled planners"


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="action", required=True, parser_class=type(p))
    info = sub.add_parser("info", help="list the cached files with their size and state",
                          description="list the cached files with their size and state "
                                      "(ok, or why a file would be rebuilt)")
    info.add_argument("--json", action="store_true", help="print one JSON object")
    sub.add_parser("clear", help="remove every cached file",
                   description="remove every cached file (each is rebuilt when next needed)")


def _files(folder) -> list:
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file()
                  and p.suffix in (".so", ".json", ".npy") and not p.name.startswith("."))


def run(args: argparse.Namespace) -> int:

    from planning.compiled import cache_status
    from rover.files import cache_dir

    folder = cache_dir()
    if args.action == "clear":
        kernels = folder / "numba"  # the compiled numba kernels (rover.files.use_kernel_cache)
        removed = [p for p in (folder.iterdir() if folder.is_dir() else []) if p.is_file()]
        removed += [p for p in kernels.rglob("*") if p.is_file()]
        size = sum(p.stat().st_size for p in removed)
        for p in removed:
            p.unlink(missing_ok=True)
        shutil.rmtree(kernels, ignore_errors=True)
        print(f"removed {len(removed)} files ({size / 1e6:.1f} MB) from {folder}")
        return 0
    rows = [{"file": p.name, "bytes": p.stat().st_size, "state": cache_status(p)}
            for p in _files(folder)]
    if args.json:
        print_json(args, {"folder": str(folder), "files": rows})
        return 0
    print(f"# {folder}: {len(rows)} files, {sum(r['bytes'] for r in rows) / 1e6:.1f} MB")
    for r in rows:
        print(f"{r['file']:<44} {r['bytes'] / 1e3:10.1f} kB  {r['state']}")
    return 0
