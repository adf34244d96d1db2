"""Running a study on Dask: the task functions, the result table, resume, progress.

:func:`run_study` submits every task not yet recorded in the output folder to a
``dask.distributed`` cluster (a ``LocalCluster`` of one single-threaded worker process per
core, or an existing scheduler by address) and writes each result as it arrives, one
Parquet file per task under ``DIR/parts/`` (written whole, then renamed), so that an
interrupted study loses nothing it finished and ``resume`` runs only what is missing. At the
end the rows are gathered into ``DIR/results.parquet``, one row per task: its parameter
values, its outputs, ``status`` (``ok`` or ``error``), ``error``, ``wall_s``, ``worker``.
"""

from __future__ import annotations

import io
import json
import math
import os
import time
from pathlib import Path

import numpy as np

from rover.files import write_atomic
from studies.spec import Study, apply

PARTS = "parts"
RESULTS = "results.parquet"
MANIFEST = "study.json"


# --- on the workers --------------------------------------------------------------------------


_CACHE: dict = {}  # per worker process: diagrams and plans by scenario key


def _cached(key: tuple, build):
    """``build()`` once per key in this process (the 8 most recent kept)."""
    if key not in _CACHE:
        if len(_CACHE) >= 8:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = build()
    return _CACHE[key]


def _diagram(scenario):
    """One diagram per scenario per worker process, reused for its tasks."""
    from systems.plant import build_rover_diagram

    return _cached(("diagram", scenario.physical_key()),
                   lambda: build_rover_diagram(scenario, log_period=0.25))


def _plan(scenario, manoeuvre: str):
    """The plan of a manoeuvre on the study's (nominal) scenario, once per worker; the
    planner's model comes from the shared disk cache."""
    from planning.library import plan_manoeuvre

    return _cached(("plan", scenario.physical_key(), manoeuvre),
                   lambda: plan_manoeuvre(manoeuvre, scenario=scenario))


def _open_loop(task: dict, nominal, world) -> dict:
    from systems.simulation import mode_speeds, simulate

    out = {}
    rd = _diagram(world)
    motor, weight = world.vehicle.motor, world.vehicle.mass * world.gravity
    for mode in task["modes"]:
        run = simulate(mode_speeds(mode, world), task["duration"], diagram=rd)
        half = run.t >= 0.5 * run.t[-1]
        t, pose = run.t[half], run.pose[half]
        steady = max(t[-1] - t[0], 1e-9)
        commands = np.broadcast_to(mode_speeds(mode, world), run.screw_speeds.shape)
        energy = motor.shaft_energy(run.t, commands, run.screw_speeds)
        distance = run.path_length()
        prefix = mode.replace("-", "_")
        out |= {f"{prefix}_speed_x_m_s": float(pose[-1, 0] - pose[0, 0]) / steady,
                f"{prefix}_speed_y_m_s": float(pose[-1, 1] - pose[0, 1]) / steady,
                f"{prefix}_yaw_rate_deg_s": math.degrees(float(np.unwrap(pose[:, 5])[-1]
                                                              - pose[0, 5])) / steady,
                f"{prefix}_mean_abs_slip": float(np.mean(np.abs(run.logs["slip"]))),
                f"{prefix}_peak_sinkage_m": float(np.max(run.peak_sinkage)),
                f"{prefix}_energy_J": energy,
                f"{prefix}_cost_of_transport": energy / (weight * distance)
                if distance > 1e-6 else math.inf,
                f"{prefix}_events": ",".join(sorted({e.kind for e in run.events}))}
    return out


def _closed_loop(task: dict, nominal, world) -> dict:
    from systems.closed_loop import run_closed_loop

    plan = _plan(nominal, task["manoeuvre"])
    result = run_closed_loop(plan, scenario=nominal, world=world)
    m = result.metrics()
    energy = world.vehicle.motor.shaft_energy(result.t, result.commands, result.screw_speeds)
    return {"final_position_error_m": m["final_position_error_m"],
            "final_heading_error_deg": m["final_heading_error_deg"],
            "rms_path_error_m": m["rms_path_error_m"],
            "success": bool(m["final_position_error_m"] <= task["tolerance_m"]
                            and m["final_heading_error_deg"] <= task["tolerance_deg"]),
            "peak_sinkage_m": max(m["left"]["peak_sinkage_m"], m["right"]["peak_sinkage_m"]),
            "energy_J": energy, "corrections": len(m["corrections"]),
            "events": ",".join(sorted({e["kind"] for e in m["events"]}))}


def _calibration(task: dict, nominal, world, seed: int) -> dict:
    """Bench data made by the model of ``world`` (the sampled truth) with noise, calibrated
    from the nominal coefficients: what a bench programme recovers across the plausible
    range of the coefficients."""
    from rover import calibration as cal

    screw, load = world.vehicle.left.screw, world.weight_per_unit
    speeds = np.asarray(task["speeds"]) * world.vehicle.motor.max_speed
    bench = cal.synthetic_bench(screw, world.soil, world.interaction, world.gravity,
                                task["slips"], speeds, np.asarray(task["loads"]) * load,
                                noise=task["noise"], seed=seed)
    fit = cal.calibrate_traction(bench, screw, world.soil, nominal.interaction, world.gravity,
                                 tuple(task["fit"]))
    out = {"undetermined": ",".join(fit.undetermined),
           **{f"residual_rms_{k}": v for k, v in fit.residual_rms.items()}}
    for name in task["fit"]:
        true = getattr(world.interaction, name)
        e = fit.estimates.get(name)
        out |= {f"{name}_fitted": e.value if e else math.nan,
                f"{name}_error": e.value - true if e else math.nan,
                f"{name}_covered": bool(e and e.low <= true <= e.high)}
    return out


def run_task(number: int, values: dict, nominal, task: dict) -> dict:
    """One task, on a worker: a row of the result table. Whatever goes wrong (an invalid
    scenario, a failed plan, a non-finite output) is recorded in the row, not raised."""
    import socket

    row = {"task": number, **values, "status": "ok", "error": "",
           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    start = time.perf_counter()
    try:
        world = apply(nominal, values)
        if task["kind"] == "calibration":
            out = _calibration(task, nominal, world, seed=number)
        else:
            out = (_open_loop if task["kind"] == "open_loop" else _closed_loop)(task, nominal,
                                                                               world)
        bad = [k for k, v in out.items() if isinstance(v, float) and not math.isfinite(v)
               and not k.endswith(("_fitted", "_error"))]  # an undetermined coefficient
        if bad:
            raise ArithmeticError(f"non-finite output {', '.join(bad)}")
        row |= out
    except Exception as err:  # noqa: BLE001 - a task's failure is data, not a crash
        row |= {"status": "error", "error": f"{type(err).__name__}: {err}"[:500]}
    row["wall_s"] = time.perf_counter() - start
    return row


# --- on the client ---------------------------------------------------------------------------


def _write_row(folder: Path, row: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buffer = io.BytesIO()
    pq.write_table(pa.Table.from_pylist([row]), buffer)
    write_atomic(folder / PARTS / f"task-{row['task']:07d}.parquet", buffer.getvalue())


def read_results(folder: str | Path):
    """Every recorded row of a study folder as a pandas DataFrame, one row per task."""
    import pandas as pd

    folder = Path(folder)
    frames = []
    if (folder / RESULTS).is_file():
        frames.append(pd.read_parquet(folder / RESULTS))
    parts = sorted((folder / PARTS).glob("task-*.parquet")) if (folder / PARTS).is_dir() else []
    frames += [pd.read_parquet(p) for p in parts]
    if not frames:
        return pd.DataFrame({"task": pd.Series(dtype=int)})
    table = pd.concat(frames, ignore_index=True)
    return table.drop_duplicates("task", keep="last").sort_values("task", ignore_index=True)


def _gather(folder: Path):
    """All rows into results.parquet (whole, then renamed); the parts are then removed."""
    table = read_results(folder)
    buffer = io.BytesIO()
    table.to_parquet(buffer, index=False)
    write_atomic(folder / RESULTS, buffer.getvalue())
    for part in (folder / PARTS).glob("task-*.parquet"):
        part.unlink()
    return table


def prepare(study: Study, folder: str | Path, *, resume: bool) -> tuple[Path, list[int]]:
    """Check the output folder before any work and return it with the tasks still to run.

    A folder with another study's results, or with results and no ``resume``, is refused
    (``ValueError``); so is a path that exists as a file or sits in a missing folder.
    """
    folder = Path(folder)
    if folder.exists() and not folder.is_dir():
        raise ValueError(f"--out {str(folder)!r} exists and is not a folder")
    if not folder.parent.is_dir():
        raise ValueError(f"--out {str(folder)!r}: no such folder {str(folder.parent)!r}")
    manifest = folder / MANIFEST
    if manifest.is_file():
        recorded = json.loads(manifest.read_text()).get("digest")
        if recorded != study.digest():
            raise ValueError(f"--out {str(folder)!r} holds the results of another study "
                             f"(or of another version of it); choose another folder")
        if not resume:
            raise ValueError(f"--out {str(folder)!r} holds results of this study; add "
                             "--resume to run only what is missing, or choose another folder")
    (folder / PARTS).mkdir(parents=True, exist_ok=True)
    write_atomic(manifest, json.dumps({"name": study.name, "digest": study.digest(),
                                       "source": study.source, "tasks": len(study.tasks())},
                                      indent=1))
    done = set(read_results(folder)["task"].tolist())
    return folder, [i for i in range(len(study.tasks())) if i not in done]


def run_study(study: Study, folder: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, resume: bool = False, progress: bool = True):
    """Run the study's missing tasks on Dask and return the full result table (pandas).

    ``scheduler``: the address of a running scheduler (``tcp://host:8786``); without it a
    ``LocalCluster`` of ``workers`` (default: one per core) single-threaded worker processes
    is started and closed at the end. On Ctrl-C or SIGTERM (KeyboardInterrupt, or any
    exception raised in the loop) the local workers are killed at once and the exception
    re-raised; what finished is on disk.
    """
    from dask.distributed import Client, LocalCluster, as_completed

    folder, pending = prepare(study, folder, resume=resume)
    tasks = study.tasks()
    if pending:
        cluster = None
        if scheduler is None:
            n = workers or os.cpu_count() or 1
            cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                   dashboard_address=":0", silence_logs=40)
        client = Client(scheduler or cluster, timeout=30)
        bar = _progress(len(tasks), len(tasks) - len(pending), progress)
        futures, finished = [], False
        try:
            futures = client.map(run_task, pending, [tasks[i] for i in pending],
                                 nominal=study.scenario, task=study.task, pure=False)
            failed = 0
            for future in as_completed(futures):
                row = future.result()
                _write_row(folder, row)
                failed += row["status"] != "ok"
                bar.update(1)
                bar.set_postfix(failed=failed, refresh=False)
            finished = True
        finally:
            bar.close()
            if finished or cluster is None:
                if futures:
                    client.cancel(futures, force=True)  # an interrupted remote study
                client.close()
                if cluster is not None:
                    cluster.close()
            else:  # interrupted: the local workers go at once (a graceful close waits for
                _kill_workers(cluster)  # their running tasks, 5-20 s)
    return _gather(folder)


def _kill_workers(cluster) -> None:
    """SIGKILL the local cluster's worker processes (this process's children but
    multiprocessing's resource tracker, which leaves with this process), their nannies told
    not to restart them; their finished results are on disk already, whole. The cluster
    object is not closed: a process that stops here should leave with ``os._exit``."""
    import psutil

    for nanny in cluster.workers.values():
        nanny.auto_restart = False
    children = [c for c in psutil.Process().children(recursive=True)
                if "resource_tracker" not in " ".join(c.cmdline())]
    for child in children:
        child.kill()
    psutil.wait_procs(children, timeout=1)


def _progress(total: int, done: int, enabled: bool):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, disable=not enabled, unit="task", dynamic_ncols=True,
                desc="study")
