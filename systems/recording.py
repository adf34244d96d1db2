"""Meshcat recordings of simulations, exported as self-contained HTML.

Drake's built-in Meshcat server records the MeshcatVisualizer's frames (published every
1/64 s, so the screws' spin reads correctly at the animation's 64 frames/s) and
``Meshcat.StaticHtml()`` writes the scene and the animation into one HTML file. That file
embeds the meshcat JavaScript bundle inline (no ``<script src>``), so it opens offline; the
only network address in it is a WebXR controller-profile CDN used in VR sessions only.

What is drawn on top of the rover, all under ``/drake``:

* ``paths/planned`` (cyan) and ``paths/driven`` (magenta): flat ribbons of the body origin's
  path just above the soil, wide enough to tell apart at normal zoom (a WebGL line is one
  pixel wide whatever its width);
* ``ruts/left``, ``ruts/right`` (dark brown): the trench each unit leaves, a ribbon along its
  axis midpoint as wide as the sunken chord 2 sqrt(2 r h - h^2) of its deepest slice;
* ``goal`` (yellow): a disc at the goal and an arrow along its heading;
* ``terrain`` (sand): a heightmap's surface as a triangle mesh (:func:`draw_terrain`; flat
  ground and slopes are the plant's ground box, flat or tilted); on a terrain the paths and
  ruts lie on the surface;
* anything else through :func:`draw_shapes` (obstacles, terrain features).

:func:`write_recording` frames the camera on the rover and its paths, adds a title and a
legend over the scene, and a URL fragment ``#t=SECONDS`` (or ``#t=end``) that opens the
animation paused at that time (the browser test uses it).
"""

from __future__ import annotations

import html as html_text
import math
from collections.abc import Iterable
from pathlib import Path

import numpy as np
from pydrake.geometry import Box, Convex, Cylinder, Meshcat, Rgba, Shape
from pydrake.math import RigidTransform, RotationMatrix

from rover.files import write_atomic
from rover.obstacles import is_circle
from rover.terrain import Terrain, height, mesh, tangent_frame
from systems.simulation import SimulationResult, simulate

PLANNED_COLOUR = Rgba(0.05, 0.80, 0.95, 1.0)  # a planned path (cyan: the body is blue)
DRIVEN_COLOUR = Rgba(0.85, 0.10, 0.75, 1.0)  # the simulated path (magenta: the blades are
#                                              orange and green, the spin markers red)
EXTRA_COLOUR = PLANNED_COLOUR  # another path, e.g. a planned one (the earlier name)
GOAL_COLOUR = Rgba(0.95, 0.80, 0.10, 1.0)
RUT_COLOUR = Rgba(0.36, 0.25, 0.15, 1.0)
TERRAIN_COLOUR = Rgba(0.80, 0.72, 0.52, 1.0)  # the plant's ground colour
OBSTACLE_COLOUR = Rgba(0.55, 0.55, 0.55, 0.6)  # keep-out regions (grey, translucent)
OBSTACLE_HEIGHT = 0.05  # [m]
PATH_HEIGHT = 0.003  # the paths just above the soil surface [m]
RUT_HEIGHT = 0.0008  # the ruts on the surface, under the paths [m]
PATH_WIDTH = 0.016  # ribbon width of the driven path [m] for the prototype (scaled by its
#                     length), the planned one 1.5 times as wide and under it
LEGEND = ("planned path: cyan · driven path: magenta · ruts: brown · goal: yellow · "
          "blades: orange dextral, green sinistral")


def _points(points: np.ndarray, name: str) -> np.ndarray:
    """``(N, 2)`` or ``(N, 3)`` finite points in W, N >= 2, as ``(N, 2)`` x-y [m]."""
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or p.shape[0] < 2 or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be an (N, 2) or (N, 3) array of finite points in W "
                         f"with N >= 2 [m], got shape {p.shape}")
    return p[:, :2]


def ribbon(points: np.ndarray, width, height: float) -> tuple[np.ndarray, np.ndarray]:
    """A flat strip along ``(N, 2)`` points at ``height`` [m], ``width`` [m] (a number or one
    per point): Meshcat's ``(3, 2N)`` vertices and ``(3, 2(N - 1))`` faces."""
    p = np.asarray(points, dtype=float)
    keep = np.concatenate([[True], np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-6])
    p, w = p[keep], np.broadcast_to(np.asarray(width, dtype=float), keep.shape)[keep]
    if len(p) < 2:  # standing still: a dot
        p, w = np.vstack([p[0] - [1e-3, 0.0], p[0] + [1e-3, 0.0]]), np.repeat(w[:1], 2)
    tangent = np.gradient(p, axis=0)
    tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-12)
    normal = np.column_stack([-tangent[:, 1], tangent[:, 0]]) * (0.5 * w)[:, None]
    left, right = p + normal, p - normal
    n = len(p)
    vertices = np.empty((3, 2 * n))
    vertices[:2, 0::2], vertices[:2, 1::2] = left.T, right.T
    vertices[2] = height
    k = np.arange(n - 1)
    faces = np.hstack([np.vstack([2 * k, 2 * k + 1, 2 * k + 2]),
                       np.vstack([2 * k + 1, 2 * k + 3, 2 * k + 2])]).astype(np.int32)
    return vertices, faces


def _on_terrain(vertices: np.ndarray, terrain: Terrain | None) -> np.ndarray:
    """Ribbon vertices ``(3, V)`` raised onto the terrain's surface (unchanged when flat)."""
    if terrain is not None and terrain.kind != "flat":
        vertices = vertices.copy()
        vertices[2] += height(terrain, vertices[0], vertices[1])
    return vertices


def draw_path(meshcat: Meshcat, name: str, points: np.ndarray, rgba: Rgba,
              width: float = PATH_WIDTH, height: float = PATH_HEIGHT,
              terrain: Terrain | None = None) -> None:
    """Draw a path of the body origin as a ribbon at ``paths/<name>``, ``height`` [m]
    above the terrain's surface."""
    vertices, faces = ribbon(_points(points, name), width, height)
    meshcat.SetTriangleMesh(f"paths/{name}", _on_terrain(vertices, terrain), faces, rgba)


def draw_terrain(meshcat: Meshcat, terrain: Terrain, centre, half_size: float) -> None:
    """A heightmap's surface over the square of ``half_size`` [m] around ``centre`` (x, y)
    as a triangle mesh at ``terrain``; flat ground and slopes are drawn by the plant."""
    if terrain.kind != "heightmap":
        return
    vertices, faces = mesh(terrain, centre, half_size, cells=120)
    meshcat.SetTriangleMesh("terrain", vertices, faces, TERRAIN_COLOUR)


def draw_ruts(meshcat: Meshcat, pose: np.ndarray, sinkage: np.ndarray, vehicle,
              terrain: Terrain | None = None) -> None:
    """Draw the trench each unit leaves: ``pose`` ``(N, 3)`` x, y [m], yaw [rad] of the
    body, ``sinkage`` ``(2, N)`` the deepest slice of each unit (left, right) [m]."""
    from systems.plots import unit_tracks

    tracks = unit_tracks(np.asarray(pose, dtype=float), vehicle)
    for k, (side, unit) in enumerate((("left", vehicle.left), ("right", vehicle.right))):
        r = unit.screw.r
        h = np.clip(np.asarray(sinkage[k], dtype=float), 0.0, r)
        chord = 2.0 * np.sqrt(np.maximum(2.0 * r * h - h * h, 0.0))
        vertices, faces = ribbon(tracks[k], np.maximum(chord, 0.2 * r), RUT_HEIGHT)
        meshcat.SetTriangleMesh(f"ruts/{side}", _on_terrain(vertices, terrain), faces,
                                RUT_COLOUR)


def draw_goal(meshcat: Meshcat, goal, size: float, terrain: Terrain | None = None) -> None:
    """A disc of diameter ``size`` [m] at the goal (x [m], y [m], yaw [rad]) and an arrow
    along its heading (on a ``terrain``, lying on its surface there)."""
    x, y, yaw = (float(v) for v in goal)
    R = RotationMatrix.MakeZRotation(yaw)
    X_WG = RigidTransform()  # the surface's frame at the goal, level at z = 0 when flat
    if terrain is not None and terrain.kind != "flat":
        X_WG = RigidTransform(RotationMatrix(tangent_frame(terrain, x, y, 0.0)),
                              [0.0, 0.0, float(height(terrain, x, y))])
        X_WG = RigidTransform([x, y, 0.0]) @ X_WG @ RigidTransform([-x, -y, 0.0])
    meshcat.SetObject("goal/disc", Cylinder(0.5 * size, 0.002), GOAL_COLOUR)
    meshcat.SetTransform("goal/disc", X_WG @ RigidTransform([x, y, 0.001]))
    meshcat.SetObject("goal/heading", Box(0.9 * size, 0.12 * size, 0.004), GOAL_COLOUR)
    meshcat.SetTransform("goal/heading", X_WG @ RigidTransform(
        R, R @ [0.45 * size, 0.0, 0.0] + [x, y, 0.002]))


def draw_shapes(meshcat: Meshcat, shapes: Iterable[tuple[str, Shape, RigidTransform, Rgba]]
                ) -> None:
    """Draw ``(name, shape, X_W, rgba)`` items at ``name`` (e.g. ``obstacles/rock_1``):
    the hook for obstacles and terrain features."""
    for name, shape, X_W, rgba in shapes:
        meshcat.SetObject(name, shape, rgba)
        meshcat.SetTransform(name, X_W)


def frame_camera(meshcat: Meshcat, points: np.ndarray, body_length: float,
                 terrain: Terrain | None = None) -> None:
    """Look at everything in ``points`` (x-y [m]: the paths, the goal) from behind, to the
    left and well above (so that the body hides little of the paths), at least a body
    length around, so that the rover and both ends of its path are in view at the start and
    the end; on a ``terrain``, at its surface. Meshcat's live view takes it at once;
    :func:`write_recording` puts it into the file (``StaticHtml`` does not keep it)."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    lo, hi = p.min(axis=0) - body_length, p.max(axis=0) + body_length
    target = np.array([*(0.5 * (lo + hi)), 0.0])
    if terrain is not None and terrain.kind != "flat":  # the surface there, not z = 0
        target[2] = float(height(terrain, target[0], target[1]))
    extent = float(np.linalg.norm(hi - lo))
    reach = max(3.0 * body_length, 0.9 * extent)
    camera = target + reach * np.array([-0.4, 0.45, 0.8])  # 58 deg above the ground
    meshcat.SetCameraPose(camera, target)  # the live view
    _CAMERAS[id(meshcat)] = (camera, target)  # the recording, see write_recording
    meshcat.SetProperty("/Axes", "visible", False)


_CAMERAS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


_OVERLAY = """
<div id="screw-rover-title" style="position:absolute;top:6px;left:50%;transform:translateX(-50%);
 z-index:20;pointer-events:none;font:15px sans-serif;background:rgba(255,255,255,0.85);
 padding:4px 10px;border-radius:4px;text-align:center">{title}<br>
 <span style="font-size:12px">{legend}</span></div>
<script>
// Once the scene has loaded: the camera of frame_camera (StaticHtml does not keep it), and
// with #t=SECONDS or #t=end the animation paused at that time.
(function () {{
  var camera = {camera}, target = {target};  // Drake's z-up world
  var m = /[#&]t=([0-9.]+|end)/.exec(location.hash);
  var tries = 0;
  var timer = setInterval(function () {{
    var a = viewer.animator;
    if (a.actions.length === 0 && ++tries < 400) return;
    clearInterval(timer);
    if (camera) {{  // three.js is y-up: (x, y, z) -> (x, z, -y)
      viewer.camera.position.set(camera[0], camera[2], -camera[1]);
      viewer.set_camera_target([target[0], target[2], -target[1]]);
      viewer.controls.update();
      viewer.set_dirty();
    }}
    if (m) {{
      a.pause();
      a.seek(m[1] === "end" ? 1e9 : parseFloat(m[1]));
    }}
  }}, 25);
}})();
</script>
"""


def write_recording(meshcat: Meshcat, path: str | Path, title: str) -> Path:
    """Write ``meshcat.StaticHtml()`` to ``path`` (whole or not at all) with ``title`` over
    the scene (and as the page's title), the colour legend and the ``#t=`` fragment."""
    page = meshcat.StaticHtml()
    escaped = html_text.escape(title)
    page = page.replace("<title>Drake MeshCat</title>", f"<title>{escaped}</title>", 1)
    camera, target = _CAMERAS.pop(id(meshcat), (None, None))
    overlay = _OVERLAY.format(title=escaped, legend=html_text.escape(LEGEND),
                              camera="null" if camera is None else list(map(float, camera)),
                              target="null" if target is None else list(map(float, target)))
    at = page.rfind("</body>")
    if at < 0:
        raise RuntimeError("Meshcat.StaticHtml() has no </body>; cannot add the title")
    return write_atomic(Path(path), page[:at] + overlay + page[at:])


def decorate(meshcat: Meshcat, vehicle, pose: np.ndarray, sinkage: np.ndarray | None = None,
             *, planned: np.ndarray | None = None, goal=None,
             terrain: Terrain | None = None) -> None:
    """Draw the driven path (``pose`` ``(N, 3)``), the ruts, the planned path and the goal
    if given, and the terrain (a heightmap's mesh, the paths on its surface); frame the
    camera on all of them."""
    scale = vehicle.length_scale
    draw_path(meshcat, "driven", pose[:, :2], DRIVEN_COLOUR, width=PATH_WIDTH * scale,
              terrain=terrain)
    points = [np.asarray(pose)[:, :2]]
    if sinkage is not None:
        draw_ruts(meshcat, pose, sinkage, vehicle, terrain)
    if planned is not None:
        draw_path(meshcat, "planned", planned, PLANNED_COLOUR, width=1.5 * PATH_WIDTH * scale,
                  height=0.5 * PATH_HEIGHT, terrain=terrain)
        points.append(_points(planned, "planned"))
    if goal is not None:
        draw_goal(meshcat, goal, 0.5 * vehicle.body_size[0], terrain)
        points.append(np.asarray(goal[:2], dtype=float))
    frame_camera(meshcat, np.vstack(points), vehicle.body_size[0], terrain)
    if terrain is not None:
        p = np.vstack(points)
        centre = 0.5 * (p.min(axis=0) + p.max(axis=0))
        half = 0.5 * float(np.max(p.max(axis=0) - p.min(axis=0))) + 2.0 * vehicle.body_size[0]
        draw_terrain(meshcat, terrain, centre, half)


def obstacle_shape(i: int, o) -> tuple[str, Shape, RigidTransform, Rgba]:
    """The :func:`draw_shapes` item of keep-out region ``o`` (rover.obstacles): a cylinder or
    a prism ``OBSTACLE_HEIGHT`` tall on the plane z = 0."""
    if is_circle(o):
        x, y, r = o
        return (f"obstacles/circle_{i}", Cylinder(r, OBSTACLE_HEIGHT),
                RigidTransform([x, y, 0.5 * OBSTACLE_HEIGHT]), OBSTACLE_COLOUR)
    points = np.array([[x, y, z] for x, y in o for z in (0.0, OBSTACLE_HEIGHT)]).T
    return (f"obstacles/polygon_{i}", Convex(points, f"polygon_{i}"), RigidTransform(),
            OBSTACLE_COLOUR)


def write_closed_loop_recording(meshcat: Meshcat, path: str | Path, result, scenario,
                                title: str = "") -> Path:
    """The recording of a tracked run (``result``, a ClosedLoopResult, recorded into
    ``meshcat``): planned and driven paths, ruts, goal, camera and title; written to
    ``path``."""
    from rover.scenario import resolve

    plan = result.plan
    scenario = resolve(scenario)
    decorate(meshcat, scenario.vehicle, result.pose, result.sinkage,
             planned=plan.x[:, :2], goal=plan.goal if result.goal is None else result.goal,
             terrain=scenario.terrain)
    draw_shapes(meshcat, (obstacle_shape(i, o) for i, o in enumerate(result.obstacles)))
    if not title:
        title = (f"goal {plan.goal[0]:g} m, {plan.goal[1]:g} m, "
                 f"{math.degrees(plan.goal[2]):g} deg: planned and tracked")
    return write_recording(meshcat, path, title)


def record_html(speeds: tuple[float, float], duration: float, html: str | Path, *,
                extra_path: np.ndarray | None = None, extra_name: str = "planned",
                goal=None, title: str = "", meshcat: Meshcat | None = None,
                **simulate_kwargs) -> SimulationResult:
    """Simulate, record the run in Meshcat and write it as a self-contained HTML file.

    Parameters
    ----------
    speeds, duration
        Commanded joint speeds (left, right) [rad/s] and simulated time [s], see
        :func:`systems.simulation.simulate`.
    html : str or Path
        File to write to (its folder must exist), see :func:`write_recording`.
    extra_path : array_like, optional
        Another path to draw in cyan, ``(N, 2)`` x-y or ``(N, 3)`` points in W [m] (a planned
        path, for comparison with the driven one).
    extra_name : str
        Scene-tree name of the extra path (under ``paths/``).
    goal : (float, float, float), optional
        A goal pose (x [m], y [m], yaw [rad]) to draw.
    title : str
        Shown over the scene (default: the speeds and duration).
    meshcat : Meshcat, optional
        A Meshcat server to reuse; by default a new one (its own port).
    **simulate_kwargs
        Passed to :func:`systems.simulation.simulate`.

    Returns
    -------
    SimulationResult
        The recorded run.
    """
    from rover.scenario import resolve

    out = Path(html)
    if not out.parent.is_dir():
        raise ValueError(f"html must be in an existing folder, got {str(out)!r}")
    extra = None if extra_path is None else _points(extra_path, "extra_path")
    meshcat = Meshcat() if meshcat is None else meshcat
    result = simulate(speeds, duration, meshcat=meshcat, **simulate_kwargs)
    scenario = resolve(simulate_kwargs.get("scenario"))
    vehicle = scenario.vehicle
    pose = np.column_stack([result.xy, np.unwrap(result.pose[:, 5])])
    decorate(meshcat, vehicle, pose, result.logs["sinkage"], goal=goal,
             terrain=scenario.terrain)
    if extra is not None:
        draw_path(meshcat, extra_name, extra, PLANNED_COLOUR,
                  width=1.5 * PATH_WIDTH * vehicle.length_scale, height=0.5 * PATH_HEIGHT,
                  terrain=scenario.terrain)
        frame_camera(meshcat, np.vstack([pose[:, :2], extra]), vehicle.body_size[0],
                     scenario.terrain)
    write_recording(meshcat, out, title or f"open loop: screw speeds {speeds[0]:g}, "
                    f"{speeds[1]:g} rad/s for {result.end_time:g} s")
    return result


def notebook_view(path: str | Path, height: int = 520):
    """The recording at ``path`` inline in a notebook (an ``<iframe srcdoc>``, so that it
    shows wherever the notebook's outputs are rendered, without a server or the network)."""
    from IPython.display import HTML

    page = Path(path).read_text(encoding="utf-8")
    return HTML(f'<iframe srcdoc="{html_text.escape(page, quote=True)}" width="100%" '
                f'height="{int(height)}" style="border:0"></iframe>')
