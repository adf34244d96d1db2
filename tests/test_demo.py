"""The README's main job writes its recordings, plots, figures and an index that links them."""

import json
import re
import subprocess
import sys


def test_demo_writes_recordings_plots_figures_and_index(tmp_path):
    out = subprocess.run([sys.executable, "-m", "cli", "demo", "--out", str(tmp_path),
                          "--only", "sideways"], capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    assert "[1/1] sideways" in out.stdout  # progress is shown
    index = (tmp_path / "index.html").read_text()
    page = (tmp_path / "sideways.html").read_text()
    assert "<script" in page and "src=\"http" not in page  # self-contained recording
    assert "href='sideways.html'" in index
    for img in re.findall(r"src='([^']+\.png)'", index):
        assert (tmp_path / img).stat().st_size > 10_000
    assert "sideways.png" in index
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["sideways"]["final_position_error_m"] <= 0.02


def test_demo_rejects_unknown_manoeuvre(tmp_path):
    out = subprocess.run([sys.executable, "-m", "cli", "demo", "--out", str(tmp_path),
                          "--only", "loop"], capture_output=True, text=True, timeout=120)
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1
