"""``screw-rover plan``: plan screw speeds from rest at the origin to a goal pose at rest."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

HELP = "plan the screw speeds that take the rover from rest at the origin to a goal pose"


def parse_goal(text: str) -> tuple[float, float, float]:
    """``"X,Y,YAW_DEG"`` -> (x [m], y [m], yaw [rad]); ValueError naming the format."""
    parts = text.split(",")
    try:
        if len(parts) != 3:
            raise ValueError
        x, y, yaw_deg = (float(p) for p in parts)
    except ValueError:
        raise ValueError(f"--goal must be X,Y,YAW_DEG (metres, metres, degrees), got "
                         f"{text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw_deg)):
        raise ValueError(f"--goal must be three finite numbers, got {text!r}")
    return x, y, math.radians(yaw_deg)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--goal", required=True, metavar="X,Y,YAW_DEG",
                        help="goal pose of the body frame: x [m], y [m], yaw [deg]")
    parser.add_argument("--duration", type=float, default=None, metavar="T",
                        help="duration [s] (default: from the move, with margin)")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="plan file, .json or .npz")
    parser.add_argument("--json", action="store_true",
                        help="print status, final pose, peak sinkage and solve time as JSON")
    parser.add_argument("--nodes", type=int, default=80, help="collocation intervals")
    parser.add_argument("--transcription", default="trapezoidal",
                        choices=("trapezoidal", "hermite-simpson"))


def run(args: argparse.Namespace) -> int:
    goal = parse_goal(args.goal)
    out = Path(args.out)
    if out.suffix not in (".json", ".npz"):
        raise ValueError(f"--out must end in .json or .npz, got {args.out!r}")
    if args.duration is not None and not (math.isfinite(args.duration)
                                          and 0.0 < args.duration <= 3600.0):
        raise ValueError(f"--duration must be in (0, 3600] s, got {args.duration!r}")
    from planning.problem import plan  # heavy: CasADi, the surrogate, the NLP

    result = plan(goal, args.duration, nodes=args.nodes, transcription=args.transcription)
    out.parent.mkdir(parents=True, exist_ok=True)
    result.save(out)
    from planning.dynamics import default_model

    summary = result.summary(default_model())
    if args.json:
        print(json.dumps(summary, indent=2))
    else:
        p = summary["final_pose"]
        print(f"{summary['status']['message']} ({result.status}); final pose x = {p['x']:.4f} m,"
              f" y = {p['y']:.4f} m, yaw = {p['yaw_deg']:.2f} deg")
        sink = summary["peak_sinkage_m"]
        print(f"peak sinkage: left {1e3 * sink['left']:.2f} mm, right "
              f"{1e3 * sink['right']:.2f} mm; solved in {summary['solve_time_s']:.2f} s; "
              f"plan written to {out}")
    return 0
