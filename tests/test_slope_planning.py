"""The planner on a uniform slope (docs/planner.md, "On a slope"): the slope-plane kinematics
and gravity of the planar model against the terrain's geometry, the heading-dependent steady
map against exact steady states, plans re-integrated in the planar dynamics, and plans up,
down, across and with a heading change tracked by the Drake rover within 2 cm and 2 deg.

The slope map is tabulated once (30 s) and kept in the disk cache of planning.compiled."""

import math
from dataclasses import replace

import numpy as np
import pytest

from planning.build import planar_model
from planning.dynamics import PlanarRover
from planning.nlp import Planner, plan
from planning.steady import HEADINGS, steady_states
from rover.scenario import Terrain, resolve
from rover.terrain import tangent_frame
from systems.closed_loop import run_closed_loop

PROTOTYPE = resolve("prototype")
SLOPE = replace(PROTOTYPE, terrain=Terrain(kind="slope", slope_deg=10.0, direction_deg=0.0))
#: Tracked runs (start, goal) on SLOPE: uphill is +x.
RUNS = {"up": ((0.0, 0.0, 0.0), (0.3, 0.0, 0.0)),
        "down": ((0.0, 0.0, math.pi), (-0.3, 0.0, math.pi)),
        "across": ((0.0, 0.0, math.pi / 2), (0.0, 0.3, math.pi / 2)),
        "turn": ((0.0, 0.0, 0.0), (0.2, 0.2, math.pi / 2)),
        "roll": ((0.0, 0.0, 0.0), (0.0, 0.3, 0.0))}  # across, rolling sideways
RNG = np.random.default_rng(615)


@pytest.fixture(scope="module")
def model():
    return planar_model(SLOPE, progress=None)


def test_a_skewed_slope_s_pose_rates_and_gravity_are_the_tangent_plane_s():
    """(S1)-(S3) against the 3-D geometry: the body velocity along the tangent frame's x and
    y axes projected on the horizontal, the yaw of the frame turned about the normal, and
    gravity projected on the frame's axes."""
    terrain = Terrain(kind="slope", slope_deg=25.0, direction_deg=-40.0)
    level = planar_model(PROTOTYPE, progress=None)  # its surrogate; no slope map needed
    rover = PlanarRover(replace(PROTOTYPE, terrain=terrain), level.surrogate,
                        level.steady_map())
    assert rover.gravity == pytest.approx(9.81)
    for yaw in RNG.uniform(-math.pi, math.pi, 12):
        R = tangent_frame(terrain, 0.0, 0.0, yaw)
        v_x, v_y, r = RNG.normal(0.0, 1.0, 3)
        rates = rover.pose_rates(yaw, v_x, v_y, r)
        np.testing.assert_allclose(rates[:2], (R[:, 0] * v_x + R[:, 1] * v_y)[:2], atol=1e-12)
        # yaw rate: turn the frame about its normal by r dt, read the projected heading
        dt = 1e-7
        c, s = math.cos(r * dt), math.sin(r * dt)
        x_new = c * R[:, 0] + s * R[:, 1]
        yaw_new = math.atan2(x_new[1], x_new[0])
        assert rates[2] == pytest.approx(math.remainder(yaw_new - yaw, 2 * math.pi) / dt,
                                         rel=1e-5)
        g = R.T @ np.array([0.0, 0.0, -9.81])
        np.testing.assert_allclose(rover.gravity_acceleration(yaw), g[:2], atol=1e-12)
        np.testing.assert_allclose(rover.body_velocity(yaw, *rates), (v_x, v_y, r),
                                   atol=1e-12)


def test_level_ground_has_no_slope_term():
    level = planar_model(PROTOTYPE, progress=None)
    assert level.slope is None and level.gravity_map() is None
    w = RNG.uniform(-5.0, 5.0, (2, 9))
    np.testing.assert_array_equal(level.quasi_steady(w[0], w[1], RNG.uniform(-3, 3, 9)),
                                  level.steady_map().evaluate(w[0], w[1])[0:3])


def test_the_slope_map_is_the_exact_steady_state_at_its_headings_and_near_them(model):
    """At the tabulated headings the map is within 1.5 mm/s and 0.3 deg/s of the exact
    steady states anywhere in the speed square (the spline between the nodes; measured
    1.3 mm/s over 400 random states, at fast co-rotation near a corner of the table, 1.1 on
    the uniform grid of 0.25 rad/s); driving
    (counter-rotating screws, |omega_L + omega_R| <= 1 rad/s) at any heading, within
    2.5 mm/s (measured: 1.9 mm/s over 3000 states)."""
    top = SLOPE.vehicle.motor.max_speed
    theta, psi = model.slope
    wl, wr = RNG.uniform(-top, top, (2, 80))
    for j in (0, 3):
        beta = 2 * math.pi * j / HEADINGS
        yaw = psi + math.atan2(math.sin(beta), math.cos(theta) * math.cos(beta))
        exact = steady_states(model, wl, wr, yaw=yaw)
        err = np.abs(model.quasi_steady(wl, wr, np.full(wl.shape, yaw)) - exact)
        assert err[:2].max() < 1.5e-3 and math.degrees(err[2].max()) < 0.3
    d = RNG.uniform(0.5 - top, top - 0.5, 80)
    s = RNG.uniform(-0.5, 0.5, 80)
    wl, wr = d + s, -d + s
    for yaw in np.radians([20.0, 65.0, 160.0, 250.0]):
        exact = steady_states(model, wl, wr, yaw=yaw)
        err = np.abs(model.quasi_steady(wl, wr, np.full(wl.shape, yaw)) - exact)
        assert err[:2].max() < 2.5e-3, math.degrees(yaw)


def test_fatrop_is_refused_on_a_slope(model):
    with pytest.raises(ValueError, match="fatrop"):
        Planner(model, solver="fatrop")


def test_a_plan_up_the_slope_re_integrates_to_its_goal_and_is_slower_than_on_the_level():
    """The re-integrated plan (PlanarRover.simulate, gravity in the dynamics) ends within
    2 mm and 0.2 deg (the map and the dynamics agree); uphill the screws turn faster than
    on level ground for the same move and time."""
    start, goal = RUNS["up"]
    p = plan(goal, 14.6, scenario=SLOPE, start=start)
    assert p.goal_reached, p.message
    end = np.asarray(p.reintegrated_pose)
    assert math.hypot(*(end[:2] - goal[:2])) < 2e-3 and abs(end[2]) < math.radians(0.2)
    flat = plan(goal, 14.6, scenario=PROTOTYPE, start=start)

    def mean_speed(q):
        return np.trapezoid(np.abs(q.x[:, 6]), q.t) / q.duration

    assert mean_speed(p) > 1.1 * mean_speed(flat)  # measured 2.79 and 2.34 rad/s


def _tracked(name):
    start, goal = RUNS[name]
    p = plan(goal, scenario=SLOPE, start=start)
    assert p.goal_reached, p.message
    m = run_closed_loop(p, scenario=SLOPE).metrics()
    assert m["final_position_error_m"] <= 0.02, m
    assert m["final_heading_error_deg"] <= 2.0, m
    assert not m["events"]
    return m


def test_across_the_slope_is_tracked_within_2_cm_and_2_deg():
    """Measured: 5.8 mm, 0.46 deg, RMS path error 5.5 mm, no correction (with the level
    planner the corrections wandered downhill, 0.82 m and 76 deg off)."""
    _tracked("across")


@pytest.mark.slow
@pytest.mark.parametrize("name", ["up", "down", "turn", "roll"])
def test_up_down_a_turn_and_a_roll_on_the_slope_are_tracked_within_2_cm_and_2_deg(name):
    """Measured: up 7.8 mm, 0.00 deg (RMS 4.4 mm); down 6.0 mm, 0.00 deg (RMS 5.3 mm); the
    turn to (0.2 m, 0.2 m, 90 deg) 3.2 mm, 1.28 deg (RMS 10.2 mm); across heading uphill,
    rolling sideways, 3.8 mm, 0.00 deg (RMS 4.0 mm); no corrections."""
    _tracked(name)
