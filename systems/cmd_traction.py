"""``screw-rover traction``: the F-s curve of one screw unit (paper Section 5 setting)."""

from __future__ import annotations

import argparse
import json

HELP = "print the tractive effort F_x(s_x) of one screw unit (Section 5 setting)"


def parse_range(text: str) -> tuple[float, float, int]:
    """``START:STOP:COUNT`` -> (start, stop, count); ValueError naming --slip otherwise."""
    parts = text.split(":")
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
        if len(parts) != 3:
            raise IndexError
    except (IndexError, ValueError):
        raise ValueError(f"--slip must be START:STOP:COUNT, got {text!r}") from None
    if not (-1.0 <= start <= 1.0 and -1.0 <= stop <= 1.0):
        raise ValueError(f"--slip START and STOP must be in [-1, 1], got {text!r}")
    if not 2 <= count <= 100_000:
        raise ValueError(f"--slip COUNT must be in [2, 100000], got {count}")
    return start, stop, count


def add_arguments(p: argparse.ArgumentParser) -> None:
    from rover.params import SOILS

    p.add_argument("--variant", choices=("paper", "consistent"), default="consistent")
    p.add_argument("--eta-deg", type=float, default=16.0, help="slope angle [deg] (0, 90)")
    p.add_argument("--c3", type=float, default=0.2, help="exit-angle coefficient [0, 1]")
    p.add_argument("--c4", type=float, default=0.03, help="slip-sinkage coefficient [m] [0, 1]")
    p.add_argument("--soil", default="paper", metavar="PRESET",
                   help=f"soil preset, one of: {', '.join(SOILS)}")
    p.add_argument("--slip", default="0:1:11", metavar="START:STOP:COUNT",
                   help="slip sweep (default 0:1:11)")
    p.add_argument("--omega", type=float, default=1.5707963267948966,
                   help="screw speed [rad/s] (default pi/2, Section 5.1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import math
    from dataclasses import replace

    import numpy as np

    from rover.params import PAPER_INTERACTION, PAPER_SCREW, soil
    from rover.traction import traction_curve

    start, stop, count = parse_range(args.slip)
    if not math.isfinite(args.omega) or args.omega == 0.0:
        raise ValueError(f"--omega must be a finite non-zero speed [rad/s], got {args.omega}")
    screw = replace(PAPER_SCREW, eta_deg=args.eta_deg)
    inter = replace(PAPER_INTERACTION, c3=args.c3, c4=args.c4)
    curve = traction_curve(args.variant, screw, soil(args.soil), inter,
                           np.linspace(start, stop, count), omega=args.omega)
    if args.json:
        print(json.dumps({"variant": args.variant, "slip": curve.slip.tolist(),
                          "Fx": curve.Fx.tolist(), "Fy": curve.Fy.tolist(),
                          "sinkage": curve.sinkage.tolist()}))
        return 0
    print(f"# {args.variant} variant, eta = {args.eta_deg:g} deg, c3 = {args.c3:g}, "
          f"c4 = {args.c4:g} m, soil = {args.soil}, omega = {args.omega:g} rad/s")
    print(f"{'slip':>8} {'Fx [N]':>10} {'Fy [N]':>10} {'h [m]':>8}")
    for row in zip(curve.slip, curve.Fx, curve.Fy, curve.sinkage, strict=True):
        print(f"{row[0]:8.3f} {row[1]:10.3f} {row[2]:10.3f} {row[3]:8.4f}")
    return 0
