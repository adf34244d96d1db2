"""Calibration benchmark: the soil fit of the shared data set and the traction fit of a bench.

* soil: ``screw-rover calibrate soil`` on data/soil-tests/rs-dense (4 plate, 7 shear tests)
  in a fresh process, imports, fits, soil file and the three PNGs included; and the library
  fit alone (reading the files and fitting);
* traction: :func:`rover.calibration.calibrate_traction` on synthetic bench data of 48 rows
  (8 slips x 2 speeds x 3 loads, 5 % noise) for each preset, all six coefficients free.

Targets (issue 16): soil calibration <= 5 s, traction calibration <= 60 s on the 2-core
machine. Run ``python benchmarks/calibration.py``; it prints a Markdown table.
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / "data" / "soil-tests" / "rs-dense"


def soil_command() -> float:
    with tempfile.TemporaryDirectory() as out:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "cli", "calibrate", "soil",
                        "--plate", *map(str, sorted(DATA.glob("plate_*.csv"))),
                        "--shear", *map(str, sorted(DATA.glob("shear_*.csv"))),
                        "--out", f"{out}/soil.toml"], check=True, capture_output=True)
        return time.perf_counter() - t


def soil_library() -> float:
    from rover import calibration as cal

    t = time.perf_counter()
    tests = cal.read_tests(DATA / "tests.csv")
    cal.calibrate_soil([cal.read_plate(f, tests) for f in sorted(DATA.glob("plate_*.csv"))],
                       [cal.read_shear(f, tests) for f in sorted(DATA.glob("shear_*.csv"))])
    return time.perf_counter() - t


def traction(name: str) -> tuple[float, int]:
    from rover import calibration as cal
    from rover.scenario import resolve

    sc = resolve(name)
    screw, load = sc.vehicle.left.screw, sc.weight_per_unit
    omega = sc.vehicle.motor.max_speed * np.array([1 / 3, 1.0])
    bench = cal.synthetic_bench(screw, sc.soil, sc.interaction, sc.gravity,
                                np.linspace(0.05, 0.8, 8), omega, load * np.array([0.7, 1, 1.3]),
                                noise=0.05)
    start = replace(sc.interaction, c1=0.3, c2=0.25, c3=0.3, c4=0.02, blade_shear_ratio=0.4,
                    bulldozing=1.5)
    cal.bench_response(screw, sc.soil, start, sc.gravity, [0.1], [1.0], [load])  # compile
    t = time.perf_counter()
    result = cal.calibrate_traction(bench, screw, sc.soil, start, sc.gravity)
    return time.perf_counter() - t, len(result.estimates)


def main() -> int:
    from rover.scenario import presets

    print("| calibration | time [s] | target [s] |")
    print("| --- | ---: | ---: |")
    print(f"| soil, command in a fresh process (imports, fit, file, 3 PNGs) | "
          f"{soil_command():.2f} | 5 |", flush=True)
    print(f"| soil, library fit (read and fit) | {soil_library():.3f} | 5 |", flush=True)
    for name in presets():
        seconds, determined = traction(name)
        print(f"| traction, {name}, 48 rows, {determined} of 6 determined | {seconds:.1f} | 60 |",
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
