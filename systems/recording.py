"""Meshcat recordings of simulations, exported as self-contained HTML.

Drake's built-in Meshcat server records the MeshcatVisualizer's frames (published every
1/64 s, so the screws' spin reads correctly at the animation's 64 frames/s) and
``Meshcat.StaticHtml()`` writes the scene and the animation into one HTML file. That file
embeds the meshcat JavaScript bundle inline (no ``<script src>``), so it opens offline; the
only network address in it is a WebXR controller-profile CDN used in VR sessions only.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, Rgba

from rover.files import write_atomic
from systems.simulation import SimulationResult, simulate

DRIVEN_COLOUR = Rgba(0.85, 0.10, 0.10, 1.0)  # the simulated path
EXTRA_COLOUR = Rgba(0.10, 0.30, 0.90, 1.0)  # another path, e.g. a planned one
PATH_HEIGHT = 0.003  # draw the paths just above the soil surface [m]


def _line(points: np.ndarray, name: str) -> np.ndarray:
    """``(N, 2)`` or ``(N, 3)`` points in W to Meshcat's ``(3, N)`` line vertices."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be an (N, 2) or (N, 3) array of finite points in W "
                         f"with N >= 2 [m], got shape {p.shape}")
    if p.shape[1] == 2:
        p = np.column_stack([p, np.full(len(p), PATH_HEIGHT)])
    return p.T.copy()


def draw_path(meshcat: Meshcat, name: str, points: np.ndarray, rgba: Rgba,
              line_width: float = 3.0) -> None:
    """Draw a path of the body origin as a line at ``paths/<name>``."""
    meshcat.SetLine(f"paths/{name}", _line(points, name), line_width, rgba)


def record_html(speeds: tuple[float, float], duration: float, html: str | Path, *,
                extra_path: np.ndarray | None = None, extra_name: str = "planned",
                meshcat: Meshcat | None = None, **simulate_kwargs) -> SimulationResult:
    """Simulate, record the run in Meshcat and write it as a self-contained HTML file.

    Parameters
    ----------
    speeds, duration
        Commanded joint speeds (left, right) [rad/s] and simulated time [s], see
        :func:`systems.simulation.simulate`.
    html : str or Path
        File to write ``meshcat.StaticHtml()`` to (its folder must exist).
    extra_path : array_like, optional
        Another path to draw in a second colour, ``(N, 2)`` x-y or ``(N, 3)`` points in W
        [m] (a planned path, for comparison with the driven one).
    extra_name : str
        Scene-tree name of the extra path.
    meshcat : Meshcat, optional
        A Meshcat server to reuse; by default a new one (its own port).
    **simulate_kwargs
        Passed to :func:`systems.simulation.simulate`.

    Returns
    -------
    SimulationResult
        The recorded run; the driven path is drawn in red, the extra one in blue.
    """
    out = Path(html)
    if not out.parent.is_dir():
        raise ValueError(f"html must be in an existing folder, got {str(out)!r}")
    extra = None if extra_path is None else _line(extra_path, "extra_path")
    meshcat = Meshcat() if meshcat is None else meshcat
    result = simulate(speeds, duration, meshcat=meshcat, **simulate_kwargs)
    draw_path(meshcat, "driven", result.xy, DRIVEN_COLOUR)
    if extra is not None:
        meshcat.SetLine(f"paths/{extra_name}", extra, 3.0, EXTRA_COLOUR)
    # Look at the middle of the driven path from behind and to the left, far enough to see
    # the whole path and close enough to see the blades.
    lo, hi = result.xy.min(axis=0), result.xy.max(axis=0)
    target = np.array([*(0.5 * (lo + hi)), 0.05])
    reach = max(0.6, 1.2 * float(np.linalg.norm(hi - lo)))
    meshcat.SetCameraPose(target + reach * np.array([-0.6, 0.8, 0.6]), target)
    write_atomic(out, meshcat.StaticHtml())
    return result
