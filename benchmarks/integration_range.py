"""Which integrator settings are accurate for this model: the accepted ranges of
:class:`systems.simulation.Integration` (docs/simulation.md, "Integration").

For each setting of a grid, the 20 s straight and turning runs of ``benchmarks/simulation.py``
are compared with the tight reference (Radau3 at accuracy 1e-8); a setting is accurate if
both final poses are within 1 % (position over the path length, yaw over the yaw change or
10 deg). Run ``python benchmarks/integration_range.py``; it prints a Markdown table.
"""

from __future__ import annotations

import math
import time
import warnings

from rover.scenario import resolve
from systems.simulation import InaccurateIntegration, Integration, mode_speeds, simulate

warnings.simplefilter("ignore", InaccurateIntegration)  # the grid tries them on purpose

REFERENCE = Integration(scheme="radau3", accuracy=1e-8, max_step=0.05)
GRID = [
    *(Integration(scheme="radau1", accuracy=a) for a in (0.1, 0.3, 1.0)),
    *(Integration(scheme="radau3", accuracy=a) for a in (0.3, 1.0)),
    *(Integration(scheme="velocity_implicit_euler", accuracy=a) for a in (0.3, 1.0)),
    *(Integration(scheme="radau1", error_control=False, max_step=h)
      for h in (0.25, 0.05, 0.01)),
    *(Integration(scheme="runge_kutta3", accuracy=a) for a in (0.1, 1e-2, 1e-3)),
    *(Integration(scheme=s, error_control=False, max_step=h)
      for s in ("semi_explicit_euler", "runge_kutta2") for h in (1e-2, 1e-3)),
    *(Integration(time_step=h) for h in (1e-2, 3e-3, 1e-3)),
]


def main() -> None:
    scenario = resolve("prototype")
    cases = [mode_speeds(m, scenario) for m in ("counter-rotate", "unequal")]
    refs = [simulate(s, 20.0, scenario=scenario, integration=REFERENCE) for s in cases]
    print("| setting | straight: dp/path, dyaw | turning: dp/path, dyaw/yaw | accurate | "
          "wall [s] |")
    print("| --- | --- | --- | --- | ---: |")
    for setting in GRID:
        t0, cells, ok = time.perf_counter(), [], True
        for speeds, ref in zip(cases, refs, strict=True):
            run = simulate(speeds, 20.0, scenario=scenario, integration=setting,
                           stop_on_sinking=False)
            x, y, yaw = run.final_pose()
            xr, yr, yawr = ref.final_pose()
            rel = math.hypot(x - xr, y - yr) / ref.path_length()
            rel_yaw = abs(yaw - yawr) / max(abs(yawr), 10.0)
            events = ",".join(sorted({e.kind for e in run.events}))
            ok &= rel <= 0.01 and rel_yaw <= 0.01 and not events
            cells.append(f"{rel:.2%}, {rel_yaw:.2%}" + (f" ({events})" if events else ""))
        name = (f"discrete {setting.time_step:g} s" if setting.time_step else
                f"{setting.scheme} " + (f"accuracy {setting.accuracy:g}" if
                                        setting.error_control else
                                        f"fixed {setting.max_step:g} s"))
        print(f"| {name} | {cells[0]} | {cells[1]} | {'yes' if ok else 'no'} | "
              f"{time.perf_counter() - t0:.1f} |", flush=True)


if __name__ == "__main__":
    main()
