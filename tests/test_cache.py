"""A cache that heals: every kind of damage to a cached file is detected before the file is
read or mapped, reported in one line, and the file rebuilt (planning/compiled.py)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cli import main

ROOT = Path(__file__).resolve().parents[1]
PLAN = [sys.executable, "-m", "cli", "plan", "--goal", "0.3,0,0", "--out", "plan.json"]
DAMAGE = {
    "truncated": lambda p: p.write_bytes(p.read_bytes()[: p.stat().st_size // 2]),
    "emptied": lambda p: p.write_bytes(b""),
    "one byte changed": lambda p: p.write_bytes(p.read_bytes()[:-1]
                                                + bytes([p.read_bytes()[-1] ^ 1])),
    "checksum removed": lambda p: p.with_name(p.name + ".sha256").unlink(),
    "garbage": lambda p: p.write_bytes(os.urandom(4096)),
}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    """A cache with the prototype's planner, built once for the module."""
    folder = tmp_path_factory.mktemp("cache")
    run = subprocess.run(PLAN, cwd=tmp_path_factory.mktemp("work"), capture_output=True,
                         text=True, env=dict(os.environ, SCREW_ROVER_CACHE=str(folder)),
                         timeout=600)
    assert run.returncode == 0, run.stderr
    return folder


def _kinds(folder: Path) -> dict[str, Path]:
    files = {}
    for p in folder.iterdir():
        for prefix in ("surrogate-", "steady-", "planner-", "steady_map-"):
            if p.name.startswith(prefix) and not p.name.endswith(".sha256"):
                files[prefix.rstrip("-")] = p
    return files


def test_every_cached_file_has_a_valid_checksum(cache):
    from planning.compiled import cache_status

    kinds = _kinds(cache)
    assert {"surrogate", "steady", "planner"} <= set(kinds), sorted(kinds)
    assert all(cache_status(p) == "ok" for p in kinds.values())


FAST = {("one byte changed", "surrogate"), ("truncated", "steady"), ("emptied", "planner")}
CASES = [pytest.param(d, k, marks=() if (d, k) in FAST else pytest.mark.slow)
         for d in DAMAGE for k in ("surrogate", "steady", "planner")]


@pytest.mark.parametrize("damage, kind", CASES)
def test_damage_is_detected_reported_and_rebuilt(cache, tmp_path, damage, kind):
    import shutil

    folder = tmp_path / "cache"
    shutil.copytree(cache, folder)
    target = _kinds(folder)[kind]
    DAMAGE[damage](target)
    run = subprocess.run(PLAN, cwd=tmp_path, capture_output=True, text=True, timeout=600,
                         env=dict(os.environ, SCREW_ROVER_CACHE=str(folder)))
    assert run.returncode == 0, run.stderr  # no bus error, no traceback
    notices = [line for line in run.stderr.splitlines() if "is damaged" in line]
    assert len(notices) == 1 and target.name in notices[0], run.stderr
    from planning.compiled import cache_status

    assert cache_status(target) == "ok"  # rebuilt, whole
    assert json.loads((tmp_path / "plan.json").read_text())["goal_reached"]


def test_cache_info_and_clear(cache, tmp_path, capsys, monkeypatch):
    import shutil

    folder = tmp_path / "cache"
    shutil.copytree(cache, folder)
    monkeypatch.setenv("SCREW_ROVER_CACHE", str(folder))
    DAMAGE["truncated"](_kinds(folder)["steady"])
    assert main(["cache", "info", "--json"]) == 0
    rows = {r["file"]: r["state"] for r in json.loads(capsys.readouterr().out)["files"]}
    assert rows[_kinds(folder)["steady"].name].startswith("truncated")
    assert rows[_kinds(folder)["planner"].name] == "ok"
    kernels = folder / "numba" / "0123456789abcdef"  # compiled kernels are cleared too
    kernels.mkdir(parents=True)
    (kernels / "traction.wrench_kernel-1.py312.nbi").write_bytes(b"index")
    assert main(["cache", "clear"]) == 0
    assert not any(folder.iterdir())


def test_numba_kernels_are_cached_per_version_of_their_code(tmp_path):
    """Numba keys a cached kernel on its own file only: the force system's kernel, which
    calls rover.traction's, would load the old traction code after an edit of it. The
    kernels' folder is named after the code of every module with kernels, so an edit of
    any of them (rover/traction.py, systems/forces.py) moves it; the rest of the tree does
    not. Importing rover points numba there, under the project's cache, unless
    NUMBA_CACHE_DIR is set."""
    from rover.files import kernel_code

    for name in ("rover", "systems", "planning"):
        (tmp_path / name).mkdir()
    for name in ("rover/traction.py", "rover/params.py", "systems/forces.py"):
        (tmp_path / name).write_text((ROOT / name).read_text())
    before = kernel_code(tmp_path)
    for name in ("rover/traction.py", "systems/forces.py"):
        path = tmp_path / name
        text = path.read_text()
        path.write_text(text + "\n# edited\n")
        assert kernel_code(tmp_path) != before, name
        path.write_text(text)
    assert kernel_code(tmp_path) == before
    (tmp_path / "planning" / "nlp.py").write_text("# not a kernel module\n")
    assert kernel_code(tmp_path) == before

    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    code = "import os, rover; print(os.environ['NUMBA_CACHE_DIR'])"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(env, SCREW_ROVER_CACHE=str(tmp_path)), cwd=ROOT, check=True)
    assert out.stdout.strip() == str(tmp_path / "numba" / kernel_code(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=dict(env, NUMBA_CACHE_DIR=str(tmp_path / "mine")), cwd=ROOT,
                         check=True)
    assert out.stdout.strip() == str(tmp_path / "mine")
