"""``screw-rover run``: plan to a goal pose, track the plan in the Drake rover, record it."""

from __future__ import annotations

import argparse

from cli.args import add_scenario, output_file, parse_duration, parse_goal

HELP = "plan to a goal pose, simulate the closed loop, record it as HTML"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--goal", required=True, metavar="X,Y,YAW_DEG")
    p.add_argument("--duration", default="40", metavar="T", help="plan duration [s] (0, 600]")
    add_scenario(p, "the vehicle and soil planned for and tracked with")
    p.add_argument("--world", default=None, metavar="NAME|FILE",
                   help="the scenario simulated, for a model mismatch (default: --scenario)")
    p.add_argument("--html", required=True, metavar="FILE", help="Meshcat recording to write")
    p.add_argument("--controller", default="tvlqr", choices=("tvlqr", "mpc"),
                   help="track the plan with time-varying LQR (and corrections), or replan "
                        "at 5 Hz (receding horizon)")
    p.add_argument("--obstacle", action="append", default=[], metavar="X,Y,R",
                   help="keep-out circle: centre [m] and radius [m] (repeatable; added to "
                        "the world scenario's obstacles)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import json

    from pydrake.geometry import Meshcat

    from planning.nlp import planner
    from rover.scenario import resolve
    from systems.closed_loop import run_closed_loop
    from systems.recording import write_closed_loop_recording

    goal = parse_goal(args.goal)
    duration = parse_duration(args.duration, 600.0)
    scenario = resolve(args.scenario)
    world = scenario if args.world is None else resolve(args.world)
    html = output_file("--html", args.html, (".html",))
    obstacles = list(world.obstacles) + [_circle(text) for text in args.obstacle]
    plan = planner(scenario, obstacles=len(obstacles)).solve(goal, duration,
                                                             obstacles=obstacles)
    if not plan.success:
        raise ValueError(f"no plan to {args.goal}: {plan.status} ({plan.message})")
    meshcat = Meshcat()
    result = run_closed_loop(plan, scenario=scenario, world=world, meshcat=meshcat,
                             controller=args.controller, obstacles=obstacles)
    write_closed_loop_recording(meshcat, html, result, world,
                                f"goal {args.goal} on {world.name}, planned for {scenario.name}")
    metrics = result.metrics()
    if args.json:
        print(json.dumps(metrics))
    else:
        print(f"final position error {1e3 * metrics['final_position_error_m']:.1f} mm, "
              f"heading error {metrics['final_heading_error_deg']:.2f} deg, RMS path error "
              f"{1e3 * metrics['rms_path_error_m']:.1f} mm; wrote {html}")
    return 0


def _circle(text: str) -> tuple[float, float, float]:
    """``X,Y,R`` -> a keep-out circle (x [m], y [m], radius [m] > 0)."""
    import math

    try:
        x, y, r = (float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--obstacle must be X,Y,R in metres, got {text!r}") from None
    if not (all(math.isfinite(v) for v in (x, y, r)) and 0.0 < r <= 100.0):
        raise ValueError(f"--obstacle radius must be in (0, 100] m and the centre finite, "
                         f"got {text!r}")
    return x, y, r
