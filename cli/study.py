"""``screw-rover study``: many runs of a scenario with parameters varied, on Dask."""

from __future__ import annotations

import argparse
import os
import sys

from cli.args import Terminated, interrupted_status, output_dir, sigterm_raises

HELP = "run a study (a Monte Carlo or a design sweep) on a Dask cluster and report it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("study", metavar="STUDY.toml",
                   help="a study file (docs/studies.md); shipped: studies/*.toml")
    p.add_argument("--out", required=True, metavar="DIR",
                   help="folder of the result table (results.parquet) and the report")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a running Dask scheduler (tcp://host:8786); default: a local cluster")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes of the local cluster, in [1, 256] (default: one "
                        "per core)")
    p.add_argument("--resume", action="store_true",
                   help="continue a study in DIR: run only the tasks not yet recorded")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    if args.workers is not None and not 1 <= args.workers <= 256:
        raise ValueError(f"--workers must be in [1, 256], got {args.workers}")
    if args.scheduler is not None and args.workers is not None:
        raise ValueError("--workers is for the local cluster; a --scheduler has its own")
    from studies.report import write_report
    from studies.run import read_results, run_study
    from studies.spec import load

    study = load(args.study)
    output_dir("--out", args.out)
    # multiprocessing's resource tracker (started for the local cluster) takes its warning
    # filters from these: its "leaked semaphore" note after an interruption is Dask's
    # bookkeeping, not a fault, and would be a second line
    sys.warnoptions.append("ignore::UserWarning:multiprocessing.resource_tracker")
    try:
        with sigterm_raises():
            table = run_study(study, args.out, scheduler=args.scheduler,
                              workers=args.workers, resume=args.resume,
                              progress=not args.quiet)
    except (KeyboardInterrupt, Terminated) as stop:
        done = len(read_results(args.out))
        print(f"screw-rover study: interrupted; {done} of {len(study.tasks())} tasks recorded "
              f"in {args.out} (rerun with --resume)", file=sys.stderr, flush=True)
        sys.stdout.flush()
        os._exit(interrupted_status(stop))  # the workers are gone: skip Dask's teardown
    paths = write_report(study, table, args.out)
    failed = int((table["status"] != "ok").sum())
    print(f"{study.name}: {len(table)} tasks, {failed} failed -> {args.out}/results.parquet; "
          f"report: " + ", ".join(str(p) for p in paths))
    return 0
