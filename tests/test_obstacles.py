"""Keep-out regions: circles and convex polygons (rover.obstacles), the planner's clearance
rows (planning.stagewise.obstacle_rows), and plans that stay out between their knots.

The planner's row for a polygon is a smooth maximum of half-plane distances: it must never
admit a point the exact signed distance would not (conservative), and must not keep the
rover much further away than needed. Between knots the planned path (the transcription's
quadratic interpolant) stays out because the knots keep half an interval's travel more.
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import cache

import casadi as cs
import numpy as np
import pytest

from planning.build import planar_model
from planning.nlp import Planner
from planning.stagewise import SHARPNESS, obstacle_rows, slot_parameters
from rover.obstacles import clearance, half_planes, obstacle, obstacles

SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def test_polygon_clearance_is_the_signed_distance():
    """Distances from a unit square: to an edge, to a vertex, from inside; the vertex order
    (clockwise or not) does not matter."""
    for square in (obstacle(SQUARE), obstacle(SQUARE[::-1])):
        d = clearance([2.0, 2.0, 0.5, 0.5, 0.9], [0.5, 2.0, 0.5, 1.25, 0.5], square)
        assert d == pytest.approx([1.0, math.sqrt(2.0), -0.5, 0.25, -0.1])
    assert clearance(3.0, 4.0, (0.0, 0.0, 1.0)) == pytest.approx(4.0)


def test_bad_regions_are_clear_errors():
    for bad, match in (([(0, 0), (1, 0)], "3 to 8 vertices"),
                       ([(math.cos(a), math.sin(a)) for a in np.arange(9) * 0.7], "3 to 8"),
                       ([(0, 0), (2, 0), (1, 0.2), (2, 2), (0, 2)], "convex"),
                       ([(0, 0), (1, 0), (2, 0)], "convex"),
                       ([(0, 0), (1, math.nan), (0, 1)], "circle .* or a convex polygon"),
                       ((0.0, 0.0, 0.0), "radius in \\(0, 100\\]"),
                       ("wall", "obstacles\\[1\\] must be")):
        with pytest.raises(ValueError, match=match):
            obstacles([(5.0, 5.0, 1.0), bad])


def _row(o, margin: float = 0.0):
    """The planner's clearance row of region ``o`` at length 1 m, as a numeric function."""
    xy = cs.MX.sym("xy", 2)
    f = cs.Function("row", [xy], [obstacle_rows(xy[0], xy[1], 0.0, 0.0, 0.0,
                                                cs.DM(slot_parameters(o, 1.0)), margin, 1.0)])
    return lambda x, y: np.array(f(np.vstack([x, y]))).ravel()


@pytest.mark.parametrize("polygon", [SQUARE, ((0.0, 0.0), (1.0, 0.1), (0.2, 0.8)),
                                     tuple((math.cos(a), math.sin(a))
                                           for a in np.arange(8) * math.pi / 4)])
def test_planner_row_is_conservative_and_close(polygon):
    """Over 4000 points around the polygon, the row never exceeds the signed distance (no
    point nearer than the margin is admitted), and outside it is at least cos(theta/4) of
    it less the smoothing offset (theta the largest exterior angle): close to the distance,
    where edges alone would give cos(theta/2). A circle's row is its distance."""
    o = obstacle(polygon)
    rng = np.random.default_rng(3)
    x, y = rng.uniform(-1.5, 2.5, (2, 4000))
    exact, row = clearance(x, y, o), _row(o)(x, y)
    assert np.all(row <= exact + 1e-9)
    normals = half_planes(o)[0][:len(o)]
    theta = np.arccos(np.clip(np.sum(normals * np.roll(normals, 1, axis=0), axis=1), -1, 1))
    offset = math.log(2 * len(o)) / SHARPNESS
    out = exact > 0.0
    assert np.all(row[out] >= exact[out] * math.cos(theta.max() / 4) - offset - 1e-9)
    assert np.all(row[~out] >= exact[~out] - offset - 1e-9)  # inside: the deepest edge
    circle = (0.3, -0.2, 0.4)
    assert _row(circle, 0.1)(x, y) == pytest.approx(clearance(x, y, circle) - 0.1, abs=1e-9)


@cache
def coarse(solver: str) -> Planner:
    """Sixteen intervals over the minute: 3.75 s, up to 10 cm of travel each."""
    return Planner(planar_model("prototype"), nodes=16, solver=solver, obstacles=1)


def _interpolant(plan, per_interval: int = 40) -> np.ndarray:
    """Positions (K, 2) [m] on the trapezoidal transcription's path: the world velocity
    linear between the knots, the position its integral (quadratic)."""
    yaw, v = plan.x[:, 2], plan.x[:, 3:5]
    world = np.stack([np.cos(yaw) * v[:, 0] - np.sin(yaw) * v[:, 1],
                      np.sin(yaw) * v[:, 0] + np.cos(yaw) * v[:, 1]], axis=1)
    h = np.diff(plan.t)[:, None, None]
    tau = np.linspace(0.0, 1.0, per_interval)[None, :, None] * h
    p = (plan.x[:-1, None, :2] + world[:-1, None] * tau
         + (world[1:] - world[:-1])[:, None] * tau**2 / (2.0 * h))
    return p.reshape(-1, 2)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
@pytest.mark.parametrize("region", [(0.5, 0.0, 0.15),
                                    ((0.35, -0.15), (0.65, -0.15), (0.65, 0.15),
                                     (0.35, 0.15))])
def test_coarse_plan_stays_out_between_knots(solver, region):
    """A goal a metre away behind a circle or a square, on sixteen knots: the path between the
    knots keeps the rover's clearance from the region (exact distance), not only the
    knots. (Sixteen knots are too few for the planar dynamics to end within the reach
    tolerance: the goal is the quasi-steady map's, without the re-integration check.)
    FATROP starts from IPOPT's plan: from the kinematic guess it stops, around the circle,
    after 607 iterations (return flag 1), and from IPOPT's plan it takes 15."""
    planner = coarse(solver)
    guess = None if solver == "ipopt" else coarse("ipopt").solve(
        (1.0, 0.0, 0.0), 60.0, obstacles=[region], check=False)
    plan = planner.solve((1.0, 0.0, 0.0), 60.0, obstacles=[region], check=False,
                         initial_guess=guess)
    assert plan.goal_reached, plan.message
    path = _interpolant(plan)
    assert np.hypot(*(path[-1] - plan.x[-1, :2])) < 1e-9
    assert clearance(path[:, 0], path[:, 1], obstacle(region)).min() >= planner.clearance - 1e-6


def test_recording_draws_circles_and_polygons():
    """A circle is a cylinder at its centre, a polygon a prism over its vertices, both on
    the plane z = 0 and OBSTACLE_HEIGHT tall."""
    from pydrake.geometry import Meshcat

    from systems.recording import OBSTACLE_HEIGHT, draw_shapes, obstacle_shape

    regions = obstacles([(1.0, 2.0, 0.3), SQUARE])
    (n0, circle, X0, _), (n1, prism, X1, _) = (obstacle_shape(i, o)
                                               for i, o in enumerate(regions))
    assert (n0, n1) == ("obstacles/circle_0", "obstacles/polygon_1")
    assert circle.radius() == 0.3 and X0.translation() == pytest.approx([1, 2, 0.025])
    hull = prism.GetConvexHull()
    corners = np.array([hull.vertex(i) for i in range(hull.num_vertices())])
    lo, hi = corners.min(axis=0), corners.max(axis=0)
    assert lo == pytest.approx([0, 0, 0]) and hi == pytest.approx([1, 1, OBSTACLE_HEIGHT])
    assert hull.num_vertices() == 8 and X1.translation() == pytest.approx([0, 0, 0])
    meshcat = Meshcat()
    draw_shapes(meshcat, [obstacle_shape(i, o) for i, o in enumerate(regions)])
    assert meshcat.HasPath(n0) and meshcat.HasPath(n1)


def test_tracked_around_a_square_the_rover_stays_out():
    """The straight metre behind a 0.3 m square, planned on 80 knots and tracked by the
    Drake rover (time-varying LQR): at the goal within 2 cm and 2 deg, and the rover's
    circle (rover_radius) outside the square all the way (the run's JSON figure)."""
    from planning.nlp import planner, rover_radius
    from rover.scenario import resolve
    from systems.closed_loop import run_closed_loop

    square = ((0.35, -0.15), (0.65, -0.15), (0.65, 0.15), (0.35, 0.15))
    plan = planner("prototype", obstacles=1).solve((1.0, 0.0, 0.0), 60.0, obstacles=[square])
    assert plan.goal_reached, plan.message
    run = run_closed_loop(plan, obstacles=[square])
    m = run.metrics()
    assert m["final_position_error_m"] <= 0.02 and m["final_heading_error_deg"] <= 2.0
    assert run.rover_radius == rover_radius(resolve("prototype").vehicle)
    assert m["obstacle_clearance_m"] == run.min_clearance(run.rover_radius) >= 0.0
    assert "obstacle_clearance_m" not in replace(run, obstacles=()).metrics()
