"""The notebooks teach and run: each states what it shows, why and what to look at; they
run top to bottom in short mode (SCREW_ROVER_SHORT=1), committed without outputs, and show
their figures inline (a PNG each) and, where they record, the Meshcat recording inline."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").glob("*.ipynb"))
#: least inline PNG figures and inline recordings each notebook shows
SHOWS = {"01": (2, 0), "02": (2, 1), "03": (2, 1)}


def test_there_are_three_notebooks():
    assert [p.name[:2] for p in NOTEBOOKS] == ["01", "02", "03"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path):
    book = nbformat.read(path, as_version=4)
    for cell in book.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None, path.name


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_each_states_what_it_shows_why_and_what_to_look_at(path):
    first = nbformat.read(path, as_version=4).cells[0]
    assert first.cell_type == "markdown"
    for heading in ("**What it shows.**", "**Why.**", "**What to look at.**"):
        assert heading in first.source, (path.name, heading)


@pytest.mark.notebook
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs_in_short_mode_and_shows_its_figures(path, monkeypatch, tmp_path):
    monkeypatch.setenv("SCREW_ROVER_SHORT", "1")
    book = nbformat.read(path, as_version=4)
    NotebookClient(book, timeout=600, kernel_name="python3",
                   resources={"metadata": {"path": str(tmp_path)}}).execute()
    outputs = [o for c in book.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    pngs = [o for o in outputs if "image/png" in o.get("data", {})]
    recordings = [o for o in outputs if "<iframe srcdoc=" in o.get("data", {}).get("text/html", "")
                  and "MeshCat.Viewer" in o["data"]["text/html"]]
    figures, views = SHOWS[path.name[:2]]
    assert len(pngs) >= figures, [o.get("data", {}).keys() for o in outputs]
    assert len(recordings) >= views
