"""``screw-rover plan``: plan screw speeds from rest at the origin to a goal pose at rest."""

from __future__ import annotations

import argparse

from cli.args import MAX_DURATION, add_scenario, output_file, parse_duration, parse_goal, print_json

HELP = "plan the screw speeds that take the rover from rest at the origin to a goal pose"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--goal", required=True, metavar="X,Y,YAW_DEG",
                        help="goal pose of the body frame: x [m], y [m], yaw [deg]")
    parser.add_argument("--duration", default=None, metavar="T",
                        help=f"duration [s], (0, {MAX_DURATION:g}] (default: from the move, "
                             "with margin)")
    add_scenario(parser, "the vehicle and soil planned for")
    parser.add_argument("--out", required=True, metavar="FILE",
                        help="plan file, .json or .npz")
    parser.add_argument("--json", action="store_true",
                        help="print status, final pose, peak sinkage and solve time as JSON")
    parser.add_argument("--nodes", type=int, default=80, help="collocation intervals [4, 1000]")
    parser.add_argument("--transcription", default="trapezoidal",
                        choices=("trapezoidal", "hermite-simpson"),
                        help="collocation scheme (docs/planner.md, default trapezoidal)")


def run(args: argparse.Namespace) -> int:
    goal = parse_goal(args.goal)
    out = output_file("--out", args.out, (".json", ".npz"))
    duration = parse_duration(args.duration, MAX_DURATION)
    from planning.build import planar_model
    from planning.nlp import plan
    from rover.scenario import resolve

    scenario = resolve(args.scenario)
    result = plan(goal, duration, scenario=scenario, nodes=args.nodes,
                  transcription=args.transcription)
    result.save(out)
    summary = result.summary(planar_model(scenario))
    if args.json:
        print_json(args, summary)
    else:
        p = summary["final_pose"]
        print(f"{summary['status']['message']} ({result.status}); final pose x = {p['x']:.4f} m,"
              f" y = {p['y']:.4f} m, yaw = {p['yaw_deg']:.2f} deg")
        sink = summary["peak_sinkage_m"]
        print(f"peak sinkage: left {1e3 * sink['left']:.2f} mm, right "
              f"{1e3 * sink['right']:.2f} mm; solved in {summary['solve_time_s']:.2f} s; "
              f"plan written to {out}")
    return 0 if result.goal_reached else 3  # documented in --help and the README
