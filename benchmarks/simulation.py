"""Real-time factor and accuracy of the rover simulation, one core.

Runs the 20 s ``straight`` and ``turn`` manoeuvres with each candidate integrator and
compares the final pose with a tight-tolerance reference (Radau3 at accuracy 1e-8).
Run: ``.venv/bin/python benchmarks/simulation.py [--quick]``.

Targets (issue 15): RTF >= 50 with the final pose within 1 % of the reference (position
error over the reference path length; yaw error over the reference yaw change, or 1 % of
10 deg for a straight run). RTF is the best of ``--repeat`` runs (the machine's load
varies), followed by the worst; the derivative evaluations are the integrator's
deterministic work.
"""

from __future__ import annotations

import argparse
import math
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core, before numpy is imported

from rover.scenario import resolve  # noqa: E402
from systems.simulation import (  # noqa: E402
    DEFAULT_INTEGRATION,
    Integration,
    SimulationResult,
    mode_speeds,
    simulate,
)

DURATION = 20.0  # [s]
CASES = ("counter-rotate", "unequal")  # straight and turning
LOG_PERIOD = 0.25  # [s]: the samples bound the step; 0.25 s = the default longest step
REFERENCE = Integration(scheme="radau3", accuracy=1e-8, max_step=0.05)
CANDIDATES = {
    "radau1 1e-1 *": DEFAULT_INTEGRATION,
    "velocity_implicit_euler 1e-1": Integration(scheme="velocity_implicit_euler"),
    "velocity_implicit_euler 1e-2": Integration(scheme="velocity_implicit_euler",
                                                accuracy=1e-2),
    "implicit_euler 1e-1": Integration(scheme="implicit_euler"),
    "radau3 1e-1": Integration(scheme="radau3"),
    "discrete plant 1 ms": Integration(time_step=1e-3),
    "runge_kutta3 1e-3 (explicit)": Integration(scheme="runge_kutta3", accuracy=1e-3),
}
QUICK = ("radau1 1e-1 *", "velocity_implicit_euler 1e-1")


def pose_error(run: SimulationResult, ref: SimulationResult) -> tuple[float, float, float]:
    """Position error [m], its share of the reference path length, yaw error [deg]."""
    x, y, yaw = run.final_pose()
    xr, yr, yawr = ref.final_pose()
    dp = math.hypot(x - xr, y - yr)
    return dp, dp / ref.path_length(), abs(yaw - yawr)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="only the implicit first-order "
                        "schemes (skips the slow discrete and explicit runs)")
    parser.add_argument("--repeat", type=int, default=3, help="runs per candidate for the RTF")
    parser.add_argument("--scenario", default="prototype", help="preset or scenario file")
    args = parser.parse_args()
    scenario = resolve(args.scenario)
    names = QUICK if args.quick else tuple(CANDIDATES)
    print(f"rover simulation benchmark: {DURATION:g} s runs, log every {LOG_PERIOD:g} s, "
          f"pid {os.getpid()}; * = the default integrator")
    for case in CASES:
        speeds = mode_speeds(case, scenario)
        t0 = time.perf_counter()
        ref = simulate(speeds, DURATION, scenario=scenario, integration=REFERENCE,
                       log_period=LOG_PERIOD)
        x, y, yaw = ref.final_pose()
        print(f"\n{case} {speeds}: reference (radau3 1e-8, {time.perf_counter() - t0:.1f} s "
              f"wall) final pose x = {x:.5f} m, y = {y:.5f} m, yaw = {yaw:.3f} deg, "
              f"path {ref.path_length():.4f} m")
        print(f"  {'integrator':<30}{'RTF':>7}{'worst':>7}{'evals':>7}{'|dp| [mm]':>11}"
              f"{'dp/path':>9}{'dyaw [deg]':>12}{'dyaw/yaw':>10}  within 1 %")
        for name in names:
            runs = [simulate(speeds, DURATION, scenario=scenario,
                             integration=CANDIDATES[name], log_period=LOG_PERIOD)
                    for _ in range(args.repeat if CANDIDATES[name].time_step == 0.0
                                   and "explicit" not in name else 1)]
            rtfs = [r.realtime_factor() for r in runs]
            dp, rel, dyaw = pose_error(runs[0], ref)
            rel_yaw = dyaw / max(abs(yaw), 10.0)
            ok = rel <= 0.01 and rel_yaw <= 0.01
            print(f"  {name:<30}{max(rtfs):7.1f}{min(rtfs):7.1f}"
                  f"{runs[0].derivative_evaluations:7d}{dp * 1e3:11.3f}{rel:9.2%}"
                  f"{dyaw:12.4f}{rel_yaw:10.2%}  {'yes' if ok else 'no'}")


if __name__ == "__main__":
    main()
