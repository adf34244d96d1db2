"""Slip measured from the body's speed against the logged slip, steady straight runs.

Runs the rover straight (counter-rotation, screws at +-omega) at 1, 3 and 6 rad/s and
compares, over the second half of each run, the true slip 1 - v / v_ideal (v the body's
forward speed, v_ideal = p |omega| / 2 pi with omega the measured joint speed) with the
logged slip (the ``slip`` port, Eq. 3 as the model evaluates it).
Run: ``.venv/bin/python benchmarks/slip_bias.py [--duration 8] [--json]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os

os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from rover.scenario import resolve  # noqa: E402
from systems.simulation import simulate  # noqa: E402

SPEEDS = (1.0, 3.0, 6.0)  # [rad/s]


def slip_table(scenario="prototype", duration: float = 8.0) -> list[dict]:
    """True and logged slip of steady straight runs at :data:`SPEEDS`."""
    sc = resolve(scenario)
    lead = sc.vehicle.left.screw.pitch / (2 * math.pi)
    rows = []
    for w in SPEEDS:
        run = simulate((w, -w), duration, scenario=sc, log_period=0.05)
        late = run.t >= 0.5 * duration
        v = np.gradient(run.pose[:, 0], run.t)[late].mean()  # forward speed along x [m/s]
        omega = np.abs(run.screw_speeds[late]).mean()
        rows.append({"omega": w, "true": 1.0 - abs(v) / (lead * omega),
                     "logged": float(np.abs(run.logs["slip"][:, late]).mean()),
                     "rtf": run.realtime_factor()})
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=8.0)
    parser.add_argument("--scenario", default="prototype")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = slip_table(args.scenario, args.duration)
    if args.json:
        print(json.dumps(rows))
        return
    print(f"{'omega [rad/s]':>14}{'true slip':>11}{'logged':>9}{'diff':>9}{'RTF':>7}")
    for r in rows:
        print(f"{r['omega']:14.1f}{r['true']:11.4f}{r['logged']:9.4f}"
              f"{r['logged'] - r['true']:9.4f}{r['rtf']:7.1f}")


if __name__ == "__main__":
    main()
