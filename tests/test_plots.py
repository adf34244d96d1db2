"""Plots people can read: figures returned (not only written), no backend switched on
import, units on every axis, path panels neither squashed nor labelled at 1e-12, yaw and
the no-slip reference drawn, paper figures captioned."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.figure import Figure

from rover.scenario import resolve
from systems import plots

ROOT = Path(__file__).parents[1]
VEHICLE = resolve("prototype").vehicle


def test_import_selects_no_backend():
    code = ("import matplotlib; matplotlib.use('svg'); import systems.plots; "
            "print(matplotlib.get_backend())")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, check=True)
    assert out.stdout.strip() == "svg"
    assert "matplotlib.use(" not in (ROOT / "systems" / "plots.py").read_text()


def labelled(fig: Figure) -> list[str]:
    """Axis labels without a unit in brackets (colour bars included)."""
    bad = []
    for ax in fig.axes:
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label and "[" not in label:
                bad.append(label)
        if not (ax.get_xlabel() or ax.get_ylabel()):
            bad.append(f"no label on {ax.get_title()!r}")
    return bad


def test_paper_figures_return_captioned_figures_with_units(tmp_path):
    for key, make in (("fig06", plots.fig6), ("fig08b", plots.fig8b), ("fig09", plots.fig9),
                      ("fig10", plots.fig10)):
        fig = make()
        assert isinstance(fig, Figure) and fig.caption == plots.CAPTIONS[key]
        assert fig._repr_png_().startswith(b"\x89PNG")  # shown inline in a notebook
        assert fig.caption.startswith("Paper's Fig.") and "Ours:" in fig.caption
        texts = [t.get_text() for t in fig.texts]
        assert any(t.replace("\n", " ") == fig.caption for t in texts)
        # every axis with data has its quantity and unit (shared y axes label the first)
        assert not [b for b in labelled(fig) if "no label" not in b], key
    paths = plots.paper_figures(tmp_path)
    assert [p.name for p in paths] == list(plots.PAPER_FIGURES.values())
    assert all(p.stat().st_size > 20_000 for p in paths)


def test_fig11_runs_to_full_slip_with_the_section_5_setting():
    fig = plots.fig11("consistent")
    first = fig.axes[0]
    assert first.get_ylabel() == "tractive effort F_x [N]"
    assert first.get_xlim() == (0.0, 1.0)
    for line in first.get_lines()[:5]:  # eta = 5 ... 30 deg
        x, y = line.get_data()
        assert x[-1] == 1.0 and abs(y[-1] - y[-2]) < 2.0  # no jump at s = 1
    assert "c3 = 0.2, c4 = 0.03 m" in first.get_title()


def straight_run(n=200, sideways=False):
    t = np.linspace(0.0, 20.0, n)
    pose = np.zeros((n, 3))
    pose[:, 1 if sideways else 0] = (-1.0 if sideways else 1.0) * 0.05 * t
    pose[:, 1 - int(sideways)] = 1e-13 * np.sin(t)  # numerical noise, not a path
    pose[:, 2] = 1e-12 * np.cos(t)
    speeds = np.column_stack([np.full(n, 4.0), np.full(n, 4.0 if sideways else -4.0)])
    slip = np.vstack([np.full(n, 0.3), np.full(n, 0.3)])
    sinkage = np.vstack([np.linspace(0.008, 0.02, n)] * 2)
    return t, pose, speeds, slip, sinkage


@pytest.mark.parametrize("sideways", [False, True], ids=["straight", "sideways"])
def test_run_figure_is_readable_for_straight_and_sideways_paths(sideways, tmp_path):
    t, pose, speeds, slip, sinkage = straight_run(sideways=sideways)
    planned = SimpleNamespace(t=t, x=np.column_stack([pose, np.zeros((len(t), 3)), speeds]))
    fig = plots.run_figure(t, pose, speeds, slip, sinkage, VEHICLE, planned=planned,
                           goal=(pose[-1, 0], pose[-1, 1], 0.0), title="test",
                           path=tmp_path / "run.png")
    assert (tmp_path / "run.png").stat().st_size > 30_000
    assert not labelled(fig)
    a_path, a_yaw, a_speed, a_axial, a_slip, a_sink = fig.axes[:6]
    fig.canvas.draw()  # ticks and offsets as drawn
    for ax in (a_path, a_sink):  # square, at least a body length each way, no sliver
        (x0, x1), (y0, y1) = ax.get_xlim(), ax.get_ylim()
        assert min(x1 - x0, y1 - y0) >= VEHICLE.body_size[0]
        assert x1 - x0 == pytest.approx(y1 - y0)
        for axis in (ax.xaxis, ax.yaxis):
            assert axis.get_offset_text().get_text() == ""  # no "1e-12" above the axis
    assert a_yaw.get_ylabel() == "yaw [deg]" and np.ptp(a_yaw.get_ylim()) >= 10.0
    assert {"planned", "driven", "start", "goal"} <= set(a_path.get_legend_handles_labels()[1])
    # the no-slip reference, chi p omega / 2 pi, beside the speed over the ground
    labels = a_axial.get_legend_handles_labels()[1]
    assert "left without slip, p omega / 2 pi" in labels
    ideal = plots.ideal_axial_speeds(speeds, VEHICLE)
    forward = VEHICLE.left.screw.pitch * 4.0 / (2 * np.pi)
    # co-rotation threads the units in opposite directions, counter-rotation both forward
    np.testing.assert_allclose(ideal[0], forward)
    np.testing.assert_allclose(ideal[1], -forward if sideways else forward)
    # sinkage along each unit's track, in mm on a colour bar
    assert fig.axes[-1].get_ylabel() == "sinkage h [mm]"
    assert a_sink.collections[0].get_array().max() == pytest.approx(20.0)
    assert all(text.get_fontsize() >= 9 for text in a_path.get_legend().get_texts())


def test_unit_tracks_and_axial_speeds_follow_the_mounting():
    t = np.linspace(0.0, 1.0, 11)
    pose = np.column_stack([np.zeros(11), np.zeros(11), 0.5 * t])  # turning in place
    tracks = plots.unit_tracks(pose, VEHICLE)
    np.testing.assert_allclose(np.hypot(*tracks[0].T), VEHICLE.left.mounting[1])
    axial = plots.axial_speeds(t, pose, VEHICLE)
    np.testing.assert_allclose(axial[0], -0.5 * VEHICLE.left.mounting[1])  # left backwards
    np.testing.assert_allclose(axial[1], -0.5 * VEHICLE.right.mounting[1])


def test_closed_loop_figure_from_a_result(tmp_path):
    t, pose, speeds, slip, sinkage = straight_run()
    plan = SimpleNamespace(t=t, x=np.column_stack([pose, np.zeros((len(t), 3)), speeds]),
                           goal=(1.0, 0.0, 0.0))
    result = SimpleNamespace(t=t, pose=pose, screw_speeds=speeds, slip=slip, sinkage=sinkage,
                             plan=plan, planned_peak_sinkage={"left": 0.018, "right": 0.019})
    fig = plots.closed_loop_figure(result, tmp_path / "loop.png", "straight")
    assert (tmp_path / "loop.png").is_file() and fig._suptitle.get_text() == "straight"
    labels = fig.axes[5].get_legend_handles_labels()[1]
    assert labels == ["left: peak 20.0 mm, planned 18.0 mm",
                      "right: peak 20.0 mm, planned 19.0 mm"]
