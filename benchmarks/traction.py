"""Throughput of the traction model: states per second for a batch of 10^4 states and the
time of one single-state call, both variants. Run: ``.venv/bin/python benchmarks/traction.py``.

Targets (consistent variant, one core): >= 1e5 states/s, <= 50 us per single call.
"""

from __future__ import annotations

import os
import time

import numpy as np

from rover.params import PAPER_INTERACTION, PAPER_SOIL, PROTOTYPE_SCREW
from rover.traction import paper_traction, screw_wrench

BATCH = 10_000


def best_time(fn, repeat: int, number: int) -> float:
    """Best mean time of ``number`` calls over ``repeat`` rounds [s]."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best


def main() -> None:
    rng = np.random.default_rng(0)
    st = dict(v_x=rng.normal(0, 0.03, BATCH), v_y=rng.normal(0, 0.03, BATCH),
              v_z=rng.normal(0, 0.005, BATCH), omega=rng.normal(0, 3.0, BATCH),
              sinkage=rng.uniform(0.0, 0.03, BATCH))
    slip = rng.uniform(0.0, 1.0, BATCH)
    args = (PROTOTYPE_SCREW, PAPER_SOIL, PAPER_INTERACTION)
    cases = {  # the single consistent state is in contact, f_z 68 N
        "consistent": (lambda: screw_wrench(*args, **st),
                       lambda: screw_wrench(*args, 0.01, 0.0, 0.0, 2.0, 0.03)),
        "paper": (lambda: paper_traction(*args, slip),
                  lambda: paper_traction(*args, 0.3)),
    }
    print(f"traction model benchmark (pid {os.getpid()}, numpy {np.__version__})")
    print(f"{'variant':<12}{'batch states/s':>16}{'single call [us]':>18}")
    for name, (batch, single) in cases.items():
        rate = BATCH / best_time(batch, repeat=5, number=3)
        one = best_time(single, repeat=5, number=2000) * 1e6
        print(f"{name:<12}{rate:16.3g}{one:18.1f}")


if __name__ == "__main__":
    main()
