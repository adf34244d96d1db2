"""Planner build benchmark: a new scenario's planner ready, and a cached one, per preset.

For each preset (or the scenarios named) it builds the planner in a fresh process with an
empty disk cache (surrogate fit and check, steady map, compiled NLP: the time until the
first plan can be solved), then again in another fresh process that reads the cache.
Targets (issue 14): new <= 60 s, cached <= 1 s on the 2-core machine.

Run ``python benchmarks/planner_build.py [NAME|FILE ...]``; it prints a Markdown table.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile

CHILD = """
import json, sys, time
t0 = time.perf_counter()
from planning.nlp import planner
t1 = time.perf_counter()
p = planner(sys.argv[1])
t2 = time.perf_counter()
f = p.model.surrogate.coefficients.fidelity
print(json.dumps({"imports": t1 - t0, "build": t2 - t1,
                  "error": f["max_force_error_fraction"]}))
"""


def build(name: str, cache: str) -> dict:
    env = dict(os.environ, SCREW_ROVER_CACHE=cache)
    out = subprocess.run([sys.executable, "-c", CHILD, name], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv: list[str]) -> int:
    from rover.scenario import presets

    names = argv or presets()
    print("| scenario | new [s] | cached [s] | surrogate's largest force error |")
    print("| --- | ---: | ---: | ---: |")
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            try:
                new = build(name, cache)
                cached = build(name, cache)
            except subprocess.CalledProcessError as err:
                last = (err.stderr.strip().splitlines() or ["?"])[-1]
                print(f"| {name} | failed: {last} | | |", flush=True)
                continue
        print(f"| {name} | {new['build']:.1f} | {cached['build']:.2f} | "
              f"{100 * new['error']:.2f} % |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
