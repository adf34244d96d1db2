"""``screw-rover simulate``: an open-loop Drake simulation, recorded to HTML and summarised."""

from __future__ import annotations

import argparse
import math

from cli.args import MAX_DURATION, add_scenario, output_file, parse_duration, print_json, progress

HELP = ("Simulate the rover in Drake with constant screw speeds; record it to a Meshcat "
        "HTML file and/or print a JSON summary.")
#: systems.simulation.SPEED_MODES, named here so that --help needs no Drake import
MODES = ("counter-rotate", "counter-rotate-back", "co-rotate", "unequal", "left-only")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    which = parser.add_mutually_exclusive_group(required=True)
    which.add_argument("--speeds", metavar="WL,WR",
                       help="screw speeds left,right [rad/s] about the body's +x, e.g. 3,-3")
    which.add_argument("--mode", choices=MODES,
                       help="constant speeds as fractions of the motors' largest speed: "
                            "counter-rotate (0.5,-0.5), counter-rotate-back (-0.5,0.5), "
                            "co-rotate (0.5,0.5), unequal (0.5,-0.25), left-only (0.5,0)")
    parser.add_argument("--duration", default="10", metavar="T",
                        help=f"simulated time [s], in (0, {MAX_DURATION:g}] (default 10)")
    add_scenario(parser)
    parser.add_argument("--html", metavar="FILE", help="write the Meshcat recording here")
    parser.add_argument("--series", metavar="FILE",
                        help="write the time series (t, pose, screw speeds, slip, sinkage) as "
                             ".npz or .csv")
    parser.add_argument("--json", action="store_true",
                        help="print one JSON object: final pose, path length, per-unit slip "
                             "and sinkage, events")


def parse_speeds(text: str) -> tuple[float, float]:
    """``"WL,WR"`` to two finite floats; ``ValueError`` naming ``--speeds`` otherwise."""
    parts = text.split(",")
    try:
        speeds = tuple(float(p) for p in parts)
    except ValueError:
        speeds = ()
    if len(speeds) != 2 or not all(math.isfinite(s) for s in speeds):
        raise ValueError(f"--speeds must be two numbers WL,WR [rad/s], got {text!r}")
    return speeds


def run(args: argparse.Namespace) -> int:
    from rover.scenario import resolve
    from systems.simulation import mode_speeds, simulate

    scenario = resolve(args.scenario)
    speeds = mode_speeds(args.mode, scenario) if args.mode else parse_speeds(args.speeds)
    limit = scenario.vehicle.motor.max_speed
    if max(abs(s) for s in speeds) > limit:
        raise ValueError(f"--speeds must be within +-{limit:g} rad/s (the scenario's "
                         f"vehicle.motor.max_speed), got {args.speeds}")
    duration = parse_duration(args.duration, MAX_DURATION)
    series = None if args.series is None else output_file("--series", args.series,
                                                          (".npz", ".csv"))
    if duration > 20.0:
        progress("simulate", f"{duration:g} s of simulated time")
    if args.html:
        from systems.recording import record_html

        html = output_file("--html", args.html, (".html",))
        from cli import quiet_drake

        quiet_drake()
        result = record_html(speeds, duration, html, scenario=scenario)
    else:
        result = simulate(speeds, duration, scenario=scenario)
    if series is not None:
        import numpy as np

        from rover.files import write_table

        write_table(series, {
            "t_s": result.t, "x_m": result.pose[:, 0], "y_m": result.pose[:, 1],
            "z_m": result.pose[:, 2], "roll_deg": np.degrees(result.pose[:, 3]),
            "pitch_deg": np.degrees(result.pose[:, 4]),
            "yaw_deg": np.degrees(np.unwrap(result.pose[:, 5])),
            "left_speed_rad_s": result.screw_speeds[:, 0],
            "right_speed_rad_s": result.screw_speeds[:, 1],
            "left_slip": result.logs["slip"][0], "right_slip": result.logs["slip"][1],
            "left_sinkage_m": result.logs["sinkage"][0],
            "right_sinkage_m": result.logs["sinkage"][1]})
    summary = result.summary()
    if args.json:
        print_json(args, summary)
    else:
        pose = summary["final_pose"]
        print(f"speeds {speeds[0]:g},{speeds[1]:g} rad/s for {result.end_time:g} s: x "
              f"{pose['x']:+.3f} m, y {pose['y']:+.3f} m, yaw {pose['yaw_deg']:+.1f} deg, path "
              f"{summary['path_length_m']:.3f} m, RTF {result.realtime_factor():.1f}"
              + (f"; recording in {args.html}" if args.html else ""))
        for event in result.events:
            print(f"event at {event.time:.3f} s: {event.kind} {event.side}".rstrip())
    return 0
