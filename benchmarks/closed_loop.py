"""Closed-loop comparison: time-varying LQR tracking against receding-horizon replanning.

Each library manoeuvre is planned once (N = 80) and tracked in the Drake rover by both
controllers of :func:`systems.closed_loop.run_closed_loop`: ``tvlqr`` (with its correction
plans) and ``mpc`` (replanning at 5 Hz, :mod:`systems.mpc`). Printed: final position and
heading error, RMS path error against the plan, peak sinkage at the units' middles, the
motors' shaft energy and, for the MPC, its compute time per replan against the period and
its fallbacks.

Run ``python benchmarks/closed_loop.py [--only NAME ...] [--solver ipopt|fatrop]``.
"""

from __future__ import annotations

import argparse
import json

from planning.library import MANOEUVRES, plan_manoeuvre
from systems.closed_loop import run_closed_loop
from systems.mpc import MpcOptions


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="*", default=list(MANOEUVRES), choices=MANOEUVRES)
    parser.add_argument("--solver", default="ipopt", choices=("ipopt", "fatrop"))
    parser.add_argument("--json", help="write the numbers to this file")
    args = parser.parse_args(argv)
    rows = []
    print("| manoeuvre | controller | final [mm] | heading [deg] | RMS path [mm] | "
          "peak sinkage [mm] | energy [J] | corrections | replans (fallbacks) | "
          "compute median / worst [ms] |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in args.only:
        plan = plan_manoeuvre(name)
        for controller in ("tvlqr", "mpc"):
            m = run_closed_loop(plan, controller=controller,
                                mpc=MpcOptions(solver=args.solver)).metrics()
            m["manoeuvre"] = name
            rows.append(m)
            peak = max(m["left"]["peak_mid_sinkage_m"], m["right"]["peak_mid_sinkage_m"])
            mpc = m.get("mpc")
            extra = (f"{mpc['replans']} ({mpc['fallbacks']}) | "
                     f"{1e3 * mpc['median_compute_s']:.0f} / {1e3 * mpc['worst_compute_s']:.0f}"
                     if mpc else "– | –")
            print(f"| {name} | {controller} | {1e3 * m['final_position_error_m']:.1f} | "
                  f"{m['final_heading_error_deg']:.2f} | {1e3 * m['rms_path_error_m']:.1f} | "
                  f"{1e3 * peak:.1f} | {m['energy_j']:.1f} | {len(m['corrections'])} | "
                  f"{extra} |", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
