"""Argument parsing shared by the commands: the scenario option, goals, durations."""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
from pathlib import Path

#: Longest plan, run or simulation a command accepts [s] (the planner's limit,
#: planning.problem.MAX_DURATION; stated here so that --help imports nothing heavy).
MAX_DURATION = 3600.0


def progress(command: str, line: str) -> None:
    """One line of progress on stderr (stdout stays for results and --json)."""
    import sys

    print(f"[{command}] {line}", file=sys.stderr, flush=True)


def in_chunks(command: str, evaluate, values, size: int, what: str) -> list:
    """``evaluate`` of ``values`` ``size`` at a time, the results in order, with a progress
    line (``done/total what``) after each chunk once 3 s have passed."""
    import time

    parts, began = [], time.monotonic()
    for k in range(0, len(values), size):
        parts.append(evaluate(values[k:k + size]))
        if time.monotonic() - began > 3.0 and k + size < len(values):
            progress(command, f"{k + size}/{len(values)} {what}")
    return parts


def add_scenario(parser: argparse.ArgumentParser, help_text: str = "") -> None:
    """The ``--scenario NAME|FILE`` option every command takes."""
    from rover.scenario import DEFAULT, presets

    parser.add_argument("--scenario", default=DEFAULT, metavar="NAME|FILE",
                        help=(help_text or "what is simulated and planned") + ": a preset ("
                        + ", ".join(presets()) + f") or a scenario TOML file (default {DEFAULT})")


def parse_goal(text: str) -> tuple[float, float, float]:
    """``X,Y,YAW_DEG`` -> (x [m], y [m], yaw [rad]); ValueError naming --goal otherwise."""
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, yaw_deg = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--goal must be X,Y,YAW_DEG (metres, metres, degrees), got "
                         f"{text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw_deg)) or abs(yaw_deg) > 720.0:
        raise ValueError(f"--goal must be three finite numbers with |YAW_DEG| <= 720, "
                         f"got {text!r}")
    return x, y, math.radians(yaw_deg)


def parse_duration(text: str | None, hi: float) -> float | None:
    """A duration in (0, hi] s, or None; ``ValueError`` naming ``--duration`` otherwise."""
    if text is None:
        return None
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0.0 < value <= hi:
        raise ValueError(f"--duration must be a number in (0, {hi:g}] s, got {text!r}")
    return value


def output_file(option: str, text: str, suffixes: tuple[str, ...] = ()) -> Path:
    """The one rule for an output file, checked before any work: the suffix (if given), not
    a folder, in an existing folder, writable. ``ValueError`` naming the option otherwise.

    The file itself is written later through :func:`rover.files.write_atomic` (whole or not
    at all); a failure then is an ``OSError``, reported by :func:`cli.main` with exit 1.
    """
    path = Path(text)
    if suffixes and path.suffix not in suffixes:
        raise ValueError(f"{option} must end in {' or '.join(suffixes)}, got {text!r}")
    if path.is_dir():
        raise ValueError(f"{option} {text!r} is a folder, not a file")
    if path.exists() and not path.is_file():
        raise ValueError(f"{option} {text!r} is not a regular file")
    parent = path.parent
    if not parent.is_dir():
        raise ValueError(f"{option} {text!r}: no such folder {str(parent)!r}")
    if not os.access(parent, os.W_OK | os.X_OK) or (path.exists()
                                                    and not os.access(path, os.W_OK)):
        raise ValueError(f"{option} {text!r}: not writable")
    return path


def output_dir(option: str, text: str) -> Path:
    """The one rule for an output folder, checked before any work: an existing writable
    folder, or a new one in an existing writable folder (then created)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{option} {text!r} exists and is not a folder")
    if not path.exists():
        if not path.parent.is_dir():
            raise ValueError(f"{option} {text!r}: no such folder {str(path.parent)!r}")
        if not os.access(path.parent, os.W_OK | os.X_OK):
            raise ValueError(f"{option} {text!r}: not writable")
        path.mkdir()
    elif not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"{option} {text!r}: not writable")
    return path


class Terminated(Exception):
    """SIGTERM (what ``timeout``, CI and ``kill`` send), raised in the main thread by
    :func:`sigterm_raises` so that a long command stops its workers on the way out."""


@contextlib.contextmanager
def sigterm_raises():
    """Within the block, SIGTERM raises :class:`Terminated` (as Ctrl-C raises
    KeyboardInterrupt); a command maps them to exit status 143 and 130."""
    def terminate(signum, frame):
        raise Terminated

    previous = signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def interrupted_status(stop: BaseException) -> int:
    """Exit status of a command stopped by SIGTERM (143) or Ctrl-C (130)."""
    return 143 if isinstance(stop, Terminated) else 130


def print_json(args: argparse.Namespace, result: dict) -> None:
    """Every ``--json`` output: one object, ``{"command", "parameters", ...result}``, the
    parameters as the command read them; SI units, angles in degrees (``yaw_deg``)."""
    import json

    parameters = {k: v for k, v in vars(args).items()
                  if not k.startswith("_") and k not in ("json", "command")}
    print(json.dumps({"command": args.command, "parameters": parameters, **result}, indent=1,
                     default=str))
