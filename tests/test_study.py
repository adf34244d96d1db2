"""Studies on Dask (studies/, docs/studies.md): local cluster, resume, failures, seeds, bad
files, an external scheduler."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cli import main
from rover.scenario import resolve
from studies.report import wilson
from studies.run import read_results, run_study
from studies.spec import apply, load

STUDIES = Path(__file__).resolve().parents[1] / "studies"
TINY = """
name = "tiny"
scenario = "prototype"
[task]
kind = "open_loop"
modes = ["counter-rotate"]
duration = {duration}
[sampling]
method = "random"
samples = {samples}
seed = 1
[parameters]
"soil.k_phi" = {{ distribution = "uniform", relative = 0.25 }}
"interaction.c4" = {{ distribution = "normal", relative = 0.1 }}
"""
OUTPUTS = ["counter_rotate_speed_x_m_s", "counter_rotate_peak_sinkage_m",
           "counter_rotate_energy_J", "counter_rotate_cost_of_transport"]


def _file(tmp_path, text, name="study.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_studies_load():
    soil = load(STUDIES / "soil_uncertainty.toml")
    assert soil.task["kind"] == "closed_loop" and len(soil.tasks()) == 100
    k = resolve("prototype").soil.k_phi
    assert all(0.75 * k <= t["soil.k_phi"] <= 1.25 * k for t in soil.tasks())
    design = load(STUDIES / "screw_design.toml")
    assert len(design.tasks()) == 5 * 3 * 2 * 2 * 3


def test_apply_sets_both_units_and_the_outer_radius():
    sc = apply(resolve("prototype"), {"unit.outer_radius": 0.035, "unit.blade_height": 0.01,
                                      "unit.starts": 2, "soil.preset": "dry_sand"})
    for unit in sc.vehicle.units.values():
        assert unit.core_radius + unit.blade_height == pytest.approx(0.035)
        assert unit.starts == 2
    assert sc.vehicle.left.hand != sc.vehicle.right.hand  # still mirror images
    assert sc.soil.name == "dry_sand"


def test_wilson_interval():
    # Wilson 95 % interval of 0 successes in 10: [0, 0.2775] (Brown, Cai, DasGupta 2001)
    assert wilson(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson(50, 100) == pytest.approx((0.4038, 0.5962), abs=1e-4)


def test_eight_tasks_on_a_local_cluster_and_the_same_seed_gives_the_same_table(tmp_path):
    study = load(_file(tmp_path, TINY.format(duration=2.0, samples=8)))
    first = run_study(study, tmp_path / "a", workers=2, progress=False)
    assert list(first["task"]) == list(range(8)) and set(first["status"]) == {"ok"}
    assert len(set(first["worker"])) == 2  # both workers took tasks
    # physics: a stiffer soil (larger k_phi) sinks less and drives faster
    corr = first[["soil.k_phi", *OUTPUTS]].rank().corr()["soil.k_phi"]
    assert corr["counter_rotate_peak_sinkage_m"] < -0.9 and corr[OUTPUTS[0]] > 0.9
    again = run_study(study, tmp_path / "b", workers=1, progress=False)
    columns = ["task", "soil.k_phi", "interaction.c4", *OUTPUTS]
    assert first[columns].equals(again[columns])


def test_a_failing_task_is_recorded_and_does_not_stop_the_study(tmp_path, capsys):
    text = """
name = "fails"
scenario = "prototype"
[task]
kind = "open_loop"
duration = 1.0
[sampling]
method = "grid"
[parameters]
"unit.outer_radius" = { values = [0.04, 0.01] }
"""
    out = tmp_path / "out"
    assert main(["study", str(_file(tmp_path, text)), "--out", str(out), "--workers", "1",
                 "--quiet"]) == 0
    table = read_results(out)
    assert list(table["status"]) == ["ok", "error"]
    assert "core_radius" in table["error"][1]  # 0.01 m - 0.0125 m blade: no core left
    assert (out / "summary.md").read_text().count("failed 1") == 1


@pytest.mark.parametrize("edit, message", [
    (("\"soil.k_phi\"", "\"soil.k_phy\""), "unknown parameter"),
    (("relative = 0.25", "low = 2.0, high = 1.0"), "empty range"),
    (("distribution = \"normal\"", "distribution = \"gamma\""), "distribution must be one of"),
    (("kind = \"open_loop\"", "kind = \"drive\""), "task.kind must be one of"),
    (("samples = 8", "samples = 0"), "sampling.samples"),
    (("duration = 2.0", "duration = -1"), "task.duration"),
    (("[sampling]", "[sampling"), "malformed TOML"),
])
def test_bad_study_files_fail_before_any_task(tmp_path, capsys, edit, message):
    text = TINY.format(duration=2.0, samples=8).replace(*edit)
    out = tmp_path / "out"
    assert main(["study", str(_file(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1, err
    assert not out.exists()


def test_resume_after_a_killed_run_loses_and_repeats_nothing(tmp_path):
    path = _file(tmp_path, TINY.format(duration=4.0, samples=10))
    out = tmp_path / "out"
    command = [sys.executable, "-m", "cli", "study", str(path), "--out", str(out),
               "--workers", "2", "--quiet"]
    proc = subprocess.Popen(command, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while len(list((out / "parts").glob("task-*.parquet"))) < 3 and time.monotonic() < deadline:
        time.sleep(0.1)
    os.killpg(proc.pid, signal.SIGKILL)  # the client and its workers, mid-study
    proc.wait()
    before = read_results(out)
    assert 3 <= len(before) < 10
    subprocess.run([*command, "--resume"], check=True, timeout=300)
    after = read_results(out)
    assert list(after["task"]) == list(range(10)) and set(after["status"]) == {"ok"}
    kept = after.set_index("task").loc[before["task"]]
    # the recorded tasks were not run again: same worker, same timing
    assert list(kept["worker"]) == list(before["worker"])
    assert list(kept["wall_s"]) == list(before["wall_s"])
    assert main(["study", str(path), "--out", str(out)]) == 2  # results there, no --resume


def test_a_study_on_a_running_scheduler(tmp_path):
    file = tmp_path / "scheduler.json"
    dask = Path(sys.executable).with_name("dask")
    scheduler = subprocess.Popen([dask, "scheduler", "--scheduler-file", str(file),
                                  "--no-dashboard", "--host", "127.0.0.1"],
                                 start_new_session=True, stdout=subprocess.DEVNULL,
                                 stderr=subprocess.DEVNULL)
    worker = None
    try:
        deadline = time.monotonic() + 60
        while not file.exists() and time.monotonic() < deadline:
            time.sleep(0.1)
        address = json.loads(file.read_text())["address"]
        worker = subprocess.Popen([dask, "worker", address, "--nworkers", "1", "--nthreads",
                                   "1", "--no-dashboard"], start_new_session=True,
                                  stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        path = _file(tmp_path, TINY.format(duration=1.0, samples=2))
        assert main(["study", str(path), "--out", str(tmp_path / "out"), "--scheduler",
                     address, "--quiet"]) == 0
        table = read_results(tmp_path / "out")
        assert len(table) == 2 and set(table["status"]) == {"ok"}
    finally:
        for p in (worker, scheduler):
            if p is not None:
                os.killpg(p.pid, signal.SIGTERM)
                p.wait(timeout=30)


def test_a_calibration_study_recovers_its_sampled_truth(tmp_path):
    text = """
name = "bench"
scenario = "prototype"
[task]
kind = "calibration"
fit = ["c1", "c4"]
[sampling]
method = "random"
samples = 2
seed = 3
[parameters]
"interaction.c4" = { distribution = "uniform", relative = 0.25 }
"""
    table = run_study(load(_file(tmp_path, text)), tmp_path / "out", workers=1, progress=False)
    assert set(table["status"]) == {"ok"} and all(table["c4_covered"])
    assert (table["c4_error"].abs() < 0.05 * table["interaction.c4"]).all()


def test_a_sweep_leaves_sunk_and_yawing_designs_out_of_the_best(tmp_path):
    """A design whose symmetric run yawed (it broke its symmetry: docs/studies.md) is not the
    best, however fast it went, nor is one that sank; both are counted in the summary."""
    import pandas as pd

    from studies.report import write_report

    study = load(STUDIES / "screw_design.toml")
    rows = []
    for i, (eta, speed, yaw, events) in enumerate([(16.0, 0.027, 0.0, ""),
                                                    (20.0, 0.036, 1e-7, ""),
                                                    (30.0, 0.045, 9.3, ""),
                                                    (10.0, 0.050, 0.0, "sunk")]):
        rows.append({"task": i, "status": "ok", "unit.blade_angle_deg": eta,
                     "unit.blade_height": 0.0125, "unit.starts": 1, "unit.outer_radius": 0.04,
                     "soil.preset": "lete_sand", "counter_rotate_speed_x_m_s": speed,
                     "counter_rotate_yaw_rate_deg_s": yaw, "co_rotate_yaw_rate_deg_s": 0.0,
                     "co_rotate_speed_y_m_s": 0.1, "counter_rotate_cost_of_transport": 0.5,
                     "counter_rotate_peak_sinkage_m": 0.01, "counter_rotate_events": events,
                     "co_rotate_events": ""})
    write_report(study, pd.DataFrame(rows), tmp_path)
    summary = (tmp_path / "summary.md").read_text()
    assert "1 designs sank" in summary and "1 designs yawed in a symmetric run" in summary
    best = next(line for line in summary.splitlines() if line.startswith("| lete_sand"))
    assert best.startswith("| lete_sand | 20 |") and best.endswith("| 0.036 |")
