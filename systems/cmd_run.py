"""``screw-rover run``: plan to a goal pose, track the plan in the Drake rover, record it."""

from __future__ import annotations

import argparse

HELP = "plan to a goal pose, simulate the closed loop, record it as HTML"


def parse_goal(text: str) -> tuple[float, float, float]:
    """``X,Y,YAW_DEG`` -> (x [m], y [m], yaw [rad]); ValueError naming --goal otherwise."""
    import math

    try:
        x, y, yaw_deg = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--goal must be X,Y,YAW_DEG (m, m, deg), got {text!r}") from None
    if not all(math.isfinite(v) for v in (x, y, yaw_deg)) or max(abs(x), abs(y)) > 10.0 \
            or abs(yaw_deg) > 360.0:
        raise ValueError(f"--goal must have |X|, |Y| <= 10 m and |YAW_DEG| <= 360, got {text!r}")
    return x, y, math.radians(yaw_deg)


def add_arguments(p: argparse.ArgumentParser) -> None:
    from rover.params import SOILS

    p.add_argument("--goal", required=True, metavar="X,Y,YAW_DEG")
    p.add_argument("--duration", type=float, default=40.0, help="plan duration [s] (0, 600]")
    p.add_argument("--soil", default="paper", metavar="PRESET",
                   help=f"simulated soil (the planner assumes 'paper'): {', '.join(SOILS)}")
    p.add_argument("--html", required=True, metavar="FILE", help="Meshcat recording to write")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import json
    from pathlib import Path

    from pydrake.geometry import Meshcat

    from planning.library import planner
    from rover.params import soil
    from systems.closed_loop import run_closed_loop
    from systems.recording import DRIVEN_COLOUR, EXTRA_COLOUR, draw_path

    goal = parse_goal(args.goal)
    if not 0.0 < args.duration <= 600.0:
        raise ValueError(f"--duration must be in (0, 600] s, got {args.duration:g}")
    world = soil(args.soil)
    html = Path(args.html)
    if not html.parent.is_dir():
        raise ValueError(f"--html must be in an existing folder, got {str(html)!r}")
    plan = planner().solve(goal, args.duration)
    if not plan.success:
        raise ValueError(f"no plan to {args.goal}: {plan.status} ({plan.message})")
    meshcat = Meshcat()
    result = run_closed_loop(plan, soil=world, meshcat=meshcat)
    draw_path(meshcat, "planned", plan.x[:, :2], EXTRA_COLOUR)
    draw_path(meshcat, "driven", result.pose[:, :2], DRIVEN_COLOUR)
    html.write_text(meshcat.StaticHtml(), encoding="utf-8")
    metrics = result.metrics()
    if args.json:
        print(json.dumps(metrics))
    else:
        print(f"final position error {1e3 * metrics['final_position_error_m']:.1f} mm, "
              f"heading error {metrics['final_heading_error_deg']:.2f} deg, RMS path error "
              f"{1e3 * metrics['rms_path_error_m']:.1f} mm; wrote {html}")
    return 0
