"""The README's main job writes its recordings, figures and an index that links them."""

import json
import re
import subprocess
import sys

from systems.simulation import MANOEUVRES


def test_demo_writes_recordings_figures_and_index(tmp_path):
    out = subprocess.run([sys.executable, "-m", "systems.cli", "demo", "--out", str(tmp_path),
                          "--duration", "1"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    index = (tmp_path / "index.html").read_text()
    for name in MANOEUVRES:
        page = (tmp_path / f"{name}.html").read_text()
        assert "<script" in page and "src=\"http" not in page  # self-contained
        assert f"href='{name}.html'" in index
    for img in re.findall(r"src='(figures/[^']+)'", index):
        assert (tmp_path / img).stat().st_size > 10_000
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["straight"]["final_pose"]["x"] > 0.0  # counter-rotation drove forward
    assert summary["reverse"]["final_pose"]["x"] < 0.0


def test_demo_rejects_bad_duration(tmp_path):
    out = subprocess.run([sys.executable, "-m", "systems.cli", "demo", "--out", str(tmp_path),
                          "--duration", "0"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
