"""``screw-rover run``: plan to a goal pose, track the plan in the Drake rover, record it."""

from __future__ import annotations

import argparse

from cli.args import (
    MAX_DURATION,
    add_scenario,
    output_file,
    parse_duration,
    parse_goal,
    print_json,
    progress,
)

HELP = "plan to a goal pose, simulate the closed loop, record it as HTML"


def add_arguments(p: argparse.ArgumentParser) -> None:
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--goal", metavar="X,Y,YAW_DEG",
                       help="plan to this pose from rest at the origin: x [m], y [m], yaw "
                            "[deg]")
    which.add_argument("--plan", metavar="FILE",
                       help="track this plan file (from screw-rover plan, .json or .npz)")
    p.add_argument("--duration", default=None, metavar="T",
                   help=f"plan duration [s] (0, {MAX_DURATION:g}] (default: from the move)")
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
    p.add_argument("--polygon", action="append", default=[], metavar="X1,Y1,X2,Y2,X3,Y3",
                   help="keep-out convex polygon: 3 to 8 vertices [m] in order (repeatable; "
                        "added to the world scenario's obstacles)")
    p.add_argument("--extend", action="store_true",
                   help="if the plan does not reach the goal in its duration, let up to 3 "
                        "correction plans finish the move after it (default: track the plan "
                        "as it is and exit 3)")
    p.add_argument("--series", metavar="FILE",
                   help="write the time series (t, pose, screw speeds, slip, sinkage) as "
                        ".npz or .csv")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    import numpy as np
    from pydrake.geometry import Meshcat

    from rover.scenario import resolve
    from systems.closed_loop import run_closed_loop
    from systems.recording import write_closed_loop_recording

    duration = parse_duration(args.duration, MAX_DURATION)
    scenario = resolve(args.scenario)
    world = scenario if args.world is None else resolve(args.world)
    html = output_file("--html", args.html, (".html",))
    series = None if args.series is None else output_file("--series", args.series,
                                                          (".npz", ".csv"))
    obstacles = (list(world.obstacles) + [_region("--obstacle", t) for t in args.obstacle]
                 + [_region("--polygon", t) for t in args.polygon])
    if args.plan is not None:
        from planning.result import PlanResult

        plan = PlanResult.load(args.plan)
        if duration is not None:
            raise ValueError("--duration is the plan file's; give it with --goal only")
    else:
        from planning.nlp import plan as make_plan

        goal = parse_goal(args.goal)
        progress("run", f"planning to {args.goal} for {scenario.name}")
        plan = make_plan(goal, duration, scenario=scenario, obstacles=obstacles)
    if not plan.success:
        raise ValueError(f"no plan to {args.goal}: {plan.status} ({plan.message})")
    if not plan.goal_reached:
        progress("run", f"the plan does not reach the goal: {plan.message}"
                        + ("; correction plans may extend the run (--extend)" if args.extend
                           else "; tracking it as it is (--extend lets correction plans "
                                "finish the move)"))
    from cli import quiet_drake

    quiet_drake()
    progress("run", f"tracking the {plan.duration:g} s plan in Drake on {world.name} "
                    f"({args.controller})")
    meshcat = Meshcat()
    result = run_closed_loop(plan, scenario=scenario, world=world, meshcat=meshcat,
                             controller=args.controller, obstacles=obstacles,
                             corrections=3 if plan.goal_reached or args.extend else 0)
    write_closed_loop_recording(meshcat, html, result, world,
                                f"goal {args.goal} on {world.name}, planned for {scenario.name}")
    metrics = result.metrics()
    if series is not None:
        from rover.files import write_table

        write_table(series, {
            "t_s": result.t, "x_m": result.pose[:, 0], "y_m": result.pose[:, 1],
            "yaw_deg": np.degrees(result.pose[:, 2]),
            "planned_x_m": result.reference[:, 0], "planned_y_m": result.reference[:, 1],
            "planned_yaw_deg": np.degrees(result.reference[:, 2]),
            "left_speed_rad_s": result.screw_speeds[:, 0],
            "right_speed_rad_s": result.screw_speeds[:, 1],
            "left_command_rad_s": result.commands[:, 0],
            "right_command_rad_s": result.commands[:, 1],
            "left_slip": result.slip[0], "right_slip": result.slip[1],
            "left_sinkage_m": result.sinkage[0], "right_sinkage_m": result.sinkage[1]})
    if args.json:
        print_json(args, metrics)
    else:
        extra = sum(c["duration_s"] for c in metrics["corrections"])
        print(f"final position error {1e3 * metrics['final_position_error_m']:.1f} mm, "
              f"heading error {metrics['final_heading_error_deg']:.2f} deg, RMS path error "
              f"{1e3 * metrics['rms_path_error_m']:.1f} mm"
              + (f", after {len(metrics['corrections'])} correction plan(s) of {extra:.1f} s "
                 f"beyond the {plan.duration:g} s plan" if metrics["corrections"] else "")
              + f"; wrote {html}")
    return 0 if plan.goal_reached else 3  # documented in --help and the README


def _region(flag: str, text: str) -> tuple:
    """``X,Y,R`` (``--obstacle``) or ``X1,Y1,X2,Y2,X3,Y3,...`` (``--polygon``) -> a
    keep-out region of rover.obstacles."""
    from rover.obstacles import obstacle

    form = "X,Y,R" if flag == "--obstacle" else "X1,Y1,X2,Y2,X3,Y3[,...]"
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise ValueError(f"{flag} must be {form} in metres, got {text!r}") from None
    if flag == "--obstacle" and len(values) == 3:
        return obstacle(values, flag)
    if flag == "--polygon" and len(values) % 2 == 0:
        return obstacle(list(zip(values[::2], values[1::2], strict=True)), flag)
    raise ValueError(f"{flag} must be {form} in metres, got {text!r}")
