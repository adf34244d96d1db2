"""Study benchmark: parallel efficiency, per-task overhead and throughput on Dask.

The same N open-loop 20 s runs (the prototype driving forward, its soil's k_phi drawn within
+-25 %) are run twice in one invocation:

* serially, in this process, by the task function itself (``studies.run.run_task``);
* by ``studies.run.run_study`` on a ``LocalCluster`` of 2 single-threaded worker processes,
  started and warmed up (imports, numba) by a 2-task study first; the time is the study's,
  from connecting the client to the last row written.

Parallel efficiency = serial time / (2 x parallel time); per-task overhead = (2 x parallel
time - the tasks' own compute time) / N, against the mean compute time of a run; throughput =
runs per hour on the cluster. Targets (issue 17): efficiency >= 85 %, overhead <= 10 % of a
20 s open-loop run, >= 3,000 runs per hour on the 2-core machine.

Run ``python benchmarks/study.py [N]`` (default 40); it prints a Markdown table.
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

STUDY = """
name = "benchmark"
scenario = "prototype"
[task]
kind = "open_loop"
modes = ["counter-rotate"]
duration = 20.0
[sampling]
method = "random"
samples = {n}
seed = {seed}
[parameters]
"soil.k_phi" = {{ distribution = "uniform", relative = 0.25 }}
"""


def main(argv: list[str]) -> int:
    from dask.distributed import LocalCluster

    from studies.run import run_study, run_task
    from studies.spec import load

    n = int(argv[0]) if argv else 40
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "study.toml"
        path.write_text(STUDY.format(n=n, seed=1))
        study = load(path)
        tasks = study.tasks()
        run_task(0, tasks[0], study.scenario, study.task)  # imports and compilation
        start = time.perf_counter()
        serial = [run_task(i, t, study.scenario, study.task) for i, t in enumerate(tasks)]
        t_serial = time.perf_counter() - start
        compute = sum(r["wall_s"] for r in serial)

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=":0", silence_logs=40) as cluster:
            warm = Path(tmp) / "warm.toml"
            warm.write_text(STUDY.format(n=2, seed=2))
            run_study(load(warm), Path(tmp) / "warm", scheduler=cluster.scheduler_address,
                      progress=False)
            start = time.perf_counter()
            table = run_study(study, Path(tmp) / "out", scheduler=cluster.scheduler_address,
                              progress=False)
            t_parallel = time.perf_counter() - start
    assert len(table) == n and set(table["status"]) == {"ok"}
    parallel_compute = float(table["wall_s"].sum())
    per_run = parallel_compute / n
    overhead = (2 * t_parallel - parallel_compute) / n
    print(f"| {n} open-loop 20 s runs | figure | target |")
    print("| --- | ---: | ---: |")
    print(f"| serial, one process | {t_serial:.1f} s ({compute / n:.2f} s a run) | |")
    print(f"| 2 workers | {t_parallel:.1f} s ({per_run:.2f} s a run on a worker) | |")
    print(f"| parallel efficiency | {100 * t_serial / (2 * t_parallel):.0f} % | >= 85 % |")
    print(f"| per-task overhead | {overhead:.3f} s = {100 * overhead / per_run:.1f} % of a run "
          f"| <= 10 % |")
    print(f"| throughput | {3600 * n / t_parallel:.0f} runs/h | >= 3000 |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
