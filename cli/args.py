"""Argument parsing shared by the commands: the scenario option, goals, durations."""

from __future__ import annotations

import argparse
import math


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
