"""``screw-rover traction``: the F-s curve of one screw unit (paper Section 5 setting).

Without ``--scenario`` the unit is the paper's Section 5 setting, ``rover.params``'
PAPER_SCREW, PAPER_SOIL and PAPER_INTERACTION (eta = 16 deg, c3 = 0.2, c4 = 0.03 m, the
Fig. 11 captions' values), the same the library's examples and ``screw-rover figures`` use.
"""

from __future__ import annotations

import argparse

from cli.args import print_json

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
    from rover.scenario import presets

    p.add_argument("--variant", choices=("paper", "consistent"), default="consistent",
                   help="the paper's equations as printed, or the physically consistent "
                        "model (default consistent; docs/model.md)")
    p.add_argument("--scenario", default=None, metavar="NAME|FILE",
                   help="take the screw (the left unit), soil, interaction and gravity from a "
                        f"scenario: a preset ({', '.join(presets())}) or a TOML file (default: "
                        "the paper's Section 5.1 screw, soil and coefficients, on Earth)")
    p.add_argument("--blade-angle-deg", type=float, default=None,
                   help="blade slope angle eta of the screw's helix [deg], in (0, 90) (default: "
                        "the screw's, 16 for the paper's); not a terrain slope")
    p.add_argument("--c3", type=float, default=None,
                   help="exit-angle coefficient c3 of Eq. 12 [-], in [0, 1] (default: the "
                        "scenario's, 0.2 for the paper's setting)")
    p.add_argument("--c4", type=float, default=None,
                   help="slip-sinkage coefficient c4 of Eq. 27 [m], in [0, 1] (default: the "
                        "scenario's, 0.03 for the paper's setting)")
    p.add_argument("--soil", default=None, metavar="PRESET",
                   help=f"soil preset, one of: {', '.join(SOILS)} (default: the scenario's, "
                        "paper without one)")
    p.add_argument("--slip", default="0:1:11", metavar="START:STOP:COUNT",
                   help="slip sweep, START and STOP in [-1, 1] (default 0:1:11)")
    p.add_argument("--omega", type=float, default=1.5707963267948966,
                   help="screw speed [rad/s] (default pi/2, Section 5.1)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import math
    from dataclasses import replace

    import numpy as np

    from rover.params import G_EARTH, PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL, soil
    from rover.scenario import resolve
    from rover.traction import traction_curve

    start, stop, count = parse_range(args.slip)
    if not math.isfinite(args.omega) or args.omega == 0.0:
        raise ValueError(f"--omega must be a finite non-zero speed [rad/s], got {args.omega}")
    if args.scenario is None:
        screw, ground, inter, gravity = PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, G_EARTH
    else:
        sc = resolve(args.scenario)
        screw, ground, inter, gravity = (replace(sc.vehicle.left.screw, hand="dextral"),
                                         sc.soil, sc.interaction, sc.gravity)
    if args.blade_angle_deg is not None:
        screw = replace(screw, eta_deg=args.blade_angle_deg)
    ground = ground if args.soil is None else soil(args.soil)
    inter = replace(inter, **{k: getattr(args, k) for k in ("c3", "c4")
                              if getattr(args, k) is not None})
    curve = traction_curve(args.variant, screw, ground, inter,
                           np.linspace(start, stop, count), omega=args.omega, gravity=gravity)
    if args.json:
        print_json(args, {"variant": args.variant, "slip": curve.slip.tolist(),
                          "Fx": curve.Fx.tolist(), "Fy": curve.Fy.tolist(),
                          "sinkage": curve.sinkage.tolist()})
        return 0
    print(f"# {args.variant} variant, eta = {screw.eta_deg:g} deg, c3 = {inter.c3:g}, "
          f"c4 = {inter.c4:g} m, soil = {ground.name}, omega = {args.omega:g} rad/s")
    print(f"{'slip':>8} {'Fx [N]':>10} {'Fy [N]':>10} {'h [m]':>8}")
    for row in zip(curve.slip, curve.Fx, curve.Fy, curve.sinkage, strict=True):
        print(f"{row[0]:8.3f} {row[1]:10.3f} {row[2]:10.3f} {row[3]:8.4f}")
    return 0
