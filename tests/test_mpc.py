"""Receding-horizon tracking in the Drake closed loop (systems.mpc).

The issue's tolerances: the goal within 2 cm and 2 deg; a goal behind a keep-out circle
reached without the rover's circle (planning.nlp.rover_radius) entering it; a shove in the
middle of the straight metre recovered; a goal moved during the run reached. The default run
keeps the sideways roll; the other runs are slow (about a minute each on this machine).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
from conftest import MISMATCH, mismatched

from planning.library import MANOEUVRES, plan_manoeuvre
from planning.nlp import planner, rover_radius
from rover.scenario import resolve
from systems.closed_loop import Push, run_closed_loop
from systems.mpc import MpcOptions

PROTOTYPE = resolve("prototype")


@cache
def plan(name: str):
    return plan_manoeuvre(name)


def assert_at_goal(m: dict) -> None:
    assert m["final_position_error_m"] <= 0.02, m
    assert m["final_heading_error_deg"] <= 2.0, m


def test_replans_the_sideways_roll_to_the_goal_in_real_time():
    """Replanned at 5 Hz, the sideways roll ends within 2 cm and 2 deg without correction
    plans; the median solve fits in the 0.2 s period with room to spare."""
    m = run_closed_loop(plan("sideways"), controller="mpc").metrics()
    assert_at_goal(m)
    assert not m["corrections"]
    assert m["mpc"]["replans"] >= 5 * 20  # 5 Hz over the 20 s plan and its settling
    assert m["mpc"]["median_compute_s"] < 0.5 * m["mpc"]["period_s"], m["mpc"]


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n in MANOEUVRES if n != "sideways"])
def test_replans_each_library_manoeuvre_to_the_goal(name):
    assert_at_goal(run_closed_loop(plan(name), controller="mpc").metrics())


@pytest.mark.manual  # 40 closed-loop MPC runs: too long to fit CI beside the slow checks
def test_replans_to_the_goal_with_soil_25_percent_off():
    """Every library manoeuvre with each of k_phi, phi, K, c4 25 % up and down in the
    simulator (the planner keeps the nominal soil): 40 runs, each within 2 cm and 2 deg of
    the goal, with no correction plan (the replans are the corrections)."""
    misses = []
    for name in MANOEUVRES:
        for where, field in MISMATCH:
            for factor in (0.75, 1.25):
                m = run_closed_loop(plan(name), world=mismatched(where, field, factor),
                                    controller="mpc").metrics()
                assert not m["corrections"] and not m["events"]
                if not (m["final_position_error_m"] <= 0.02
                        and m["final_heading_error_deg"] <= 2.0):
                    misses.append((name, field, factor, round(m["final_position_error_m"], 4),
                                   round(m["final_heading_error_deg"], 2)))
    assert not misses


@pytest.mark.slow
@pytest.mark.parametrize("region", [(0.5, 0.0, 0.15),
                                    ((0.35, -0.15), (0.65, -0.15), (0.65, 0.15),
                                     (0.35, 0.15))], ids=["circle", "square"])
def test_goal_behind_an_obstacle_reached_without_entering_it(region):
    """A circle of 0.15 m radius, or a 0.3 m square, half-way along the straight metre, in
    the plan and in every replan: the goal is reached and the rover's circle never touches
    the obstacle (its exact distance)."""
    p = planner(obstacles=1).solve((1.0, 0.0, 0.0), 60.0, obstacles=[region])
    assert p.goal_reached
    r = run_closed_loop(p, controller="mpc", obstacles=[region])
    m = r.metrics()
    assert_at_goal(m)
    assert r.rover_radius == rover_radius(PROTOTYPE.vehicle)
    assert m["obstacle_clearance_m"] == r.min_clearance(r.rover_radius) >= 0.0


@pytest.mark.slow
def test_recovers_from_a_shove():
    """Shoved 3 cm sideways and turned 3 deg half-way along the straight metre."""
    p = plan("straight")
    r = run_closed_loop(p, controller="mpc", push=Push(time=0.5 * p.duration,
                                                       shift=(0.0, 0.03),
                                                       turn=math.radians(3.0)))
    assert_at_goal(r.metrics())
    after = r.t >= 0.5 * p.duration
    assert np.max(np.abs(r.pose[after, 1])) >= 0.02  # the shove moved it sideways


@pytest.mark.slow
def test_goal_moved_during_the_run_is_reached():
    """The straight metre's goal moved to (0.8 m, 0.3 m) after 15 s."""
    r = run_closed_loop(plan("straight"), controller="mpc",
                        goal_change=(15.0, (0.8, 0.3, 0.0)))
    m = r.metrics()
    assert m["goal"] == {"x": 0.8, "y": 0.3, "yaw_deg": 0.0}
    assert_at_goal(m)


def test_bad_controller_options_are_clear_errors():
    with pytest.raises(ValueError, match="controller must be one of"):
        run_closed_loop(plan("sideways"), controller="pid")
    with pytest.raises(ValueError, match="goal_change needs"):
        run_closed_loop(plan("sideways"), goal_change=(5.0, (0.0, 0.0, 0.0)))
    with pytest.raises(ValueError, match="period"):
        MpcOptions(period=0.2, command_period=0.03)
    with pytest.raises(ValueError, match="budget"):
        MpcOptions(budget=-1.0)
