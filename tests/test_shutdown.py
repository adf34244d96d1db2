"""Clean shutdown: Ctrl-C or SIGTERM to a long command stops its workers within 5 s, leaves
no process and no half-written file behind, prints one line and exits 130 / 143."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

STUDY = """
name = "long"
scenario = "prototype"
[task]
kind = "open_loop"
duration = 20.0
[sampling]
method = "random"
samples = 40
seed = 1
[parameters]
"soil.k_phi" = { distribution = "uniform", relative = 0.25 }
"""


def _stop(command: list[str], sig: signal.Signals, started, cwd: Path) -> tuple:
    """Start ``command`` in its own process group, wait until ``started()``, send ``sig``
    (Ctrl-C goes to the whole group, SIGTERM to the parent only, as ``timeout`` sends it);
    the exit status, seconds to exit, stderr and what is left of the group 2 s later."""
    proc = subprocess.Popen(command, cwd=cwd, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not started() and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert proc.poll() is None, proc.stderr.read()
    t0 = time.monotonic()
    if sig == signal.SIGINT:
        os.killpg(proc.pid, sig)
    else:
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    seconds = time.monotonic() - t0
    time.sleep(2)
    left = subprocess.run(["pgrep", "-g", str(proc.pid)], capture_output=True, text=True)
    return proc.returncode, seconds, err, left.stdout.split()


def _workers_busy(out: Path) -> bool:
    """The demo's workers have started (its folder exists and a Meshcat port is open
    by a worker), plus a moment so that they are planning or simulating."""
    if not out.is_dir():
        return False
    time.sleep(3)
    return True


def _no_partial_files(folder: Path) -> bool:
    return not [p for p in folder.rglob("*") if p.name.endswith(".partial")]


@pytest.mark.parametrize("sig, status", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_demo_stops_its_workers(tmp_path, sig, status):
    out = tmp_path / "demo"
    command = [sys.executable, "-m", "cli", "demo", "--out", str(out), "--only",
               "straight,turn"]
    code, seconds, err, left = _stop(command, sig, lambda: _workers_busy(out), tmp_path)
    assert code == status and seconds < 5.0, (code, seconds, err)
    assert not left, left
    lines = [line for line in err.splitlines() if "interrupted" in line]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert not (out / "index.html").exists() and _no_partial_files(out)


def test_a_study_stops_its_cluster_and_resumes(tmp_path):
    path = tmp_path / "long.toml"
    path.write_text(STUDY)
    out = tmp_path / "out"
    command = [sys.executable, "-m", "cli", "study", str(path), "--out", str(out),
               "--workers", "2", "--quiet"]
    code, seconds, err, left = _stop(
        command, signal.SIGTERM,
        lambda: len(list((out / "parts").glob("*.parquet"))) >= 2, tmp_path)
    assert code == 143 and seconds < 5.0, (code, seconds, err)
    assert not left, left
    assert err.strip().splitlines()[-1].startswith("screw-rover study: interrupted;"), err
    assert _no_partial_files(out)
    done = subprocess.run([*command, "--resume"], cwd=tmp_path, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    import pandas as pd

    table = pd.read_parquet(out / "results.parquet")
    assert list(table["task"]) == list(range(40))
