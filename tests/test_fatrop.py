"""FATROP on the planner's problem, and keep-out circles in the planner.

The stage-wise NLP (planning.stagewise) is the same discrete problem as IPOPT's trapezoidal
NLP: each solver, started at the other's optimum, stays there (the same KKT points), and a
FATROP plan satisfies the trapezoidal defects of its own states. Obstacles: a goal behind a
keep-out circle is planned around it, with the rover's clearance at every knot.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from planning.build import planar_model
from planning.library import manoeuvre
from planning.nlp import Planner, rover_radius

NODES = 40


@cache
def planners(obstacles: int = 0) -> dict[str, Planner]:
    model = planar_model("prototype")
    return {s: Planner(model, nodes=NODES, solver=s, obstacles=obstacles)
            for s in ("ipopt", "fatrop")}


def defects(planner: Planner, plan) -> float:
    """Largest trapezoidal defect of a plan's states [m, rad, rad/s], recomputed in numpy."""
    x, h = plan.x, plan.t[1] - plan.t[0]
    v = planner.steady.evaluate(x[:, 6], x[:, 7])
    yaw = x[:, 2]
    zdot = np.stack([np.cos(yaw) * v[0] - np.sin(yaw) * v[1],
                     np.sin(yaw) * v[0] + np.cos(yaw) * v[1], v[2], plan.u[:, 0], plan.u[:, 1]])
    z = x[:, [0, 1, 2, 6, 7]].T
    return float(np.abs(z[:, 1:] - z[:, :-1] - 0.5 * h * (zdot[:, 1:] + zdot[:, :-1])).max())


@pytest.mark.parametrize("name", ["straight", "sideways", "diagonal"])
def test_fatrop_solves_the_same_problem_as_ipopt(name):
    """Each solver warm-started from the other's plan ends at that plan's objective (within
    1e-4 relative: the same problem's KKT point); the cold-start optima may be other local
    optima (docs/planner.md, "FATROP")."""
    goal, duration = manoeuvre(name, planar_model("prototype").scenario.vehicle)
    p = planners()
    fatrop = p["fatrop"].solve(goal, duration)
    ipopt = p["ipopt"].solve(goal, duration)
    assert fatrop.goal_reached and ipopt.goal_reached
    assert defects(p["fatrop"], fatrop) < 1e-9
    assert np.allclose(fatrop.final_pose, goal, atol=1e-6)
    assert np.allclose(fatrop.x[-1, 6:8], 0.0, atol=1e-9)
    assert np.all(np.abs(fatrop.x[:, 6:8]) <= p["fatrop"].limits.omega + 1e-9)
    again = p["ipopt"].solve(goal, duration, initial_guess=fatrop)
    assert again.cost == pytest.approx(fatrop.cost, rel=1e-4)
    back = p["fatrop"].solve(goal, duration, initial_guess=ipopt)
    assert back.cost == pytest.approx(ipopt.cost, rel=1e-4)


@pytest.mark.parametrize("obstacles", [0, 1])
def test_fatrop_sees_one_stage_per_knot(obstacles):
    """CasADi's structure detection finds the intended stages: N + 1 of them, 12 states
    each, the 2 controls on every stage but the last, and on every stage only that stage's
    path rows (the velocity limits the map can exceed and one clearance row per obstacle
    slot). A row coupling two stages would merge them or move rows between them, and the
    Riccati recursion would run on other blocks (docs/planner.md, "FATROP")."""
    planner = planners(obstacles)["fatrop"]
    planner.solve((0.2, 0.0, 0.0), 20.0, check=False)
    stats = planner._stages.solver.stats()
    path_rows = len(planner._stages.rows) + obstacles
    assert stats["N"] == NODES
    assert stats["nx"] == [12] * (NODES + 1)
    assert stats["nu"] == [2] * NODES + [0]
    assert stats["ng"] == [path_rows] * (NODES + 1)


@pytest.mark.parametrize("solver", ["ipopt", "fatrop"])
def test_goal_behind_an_obstacle_is_planned_around_it(solver):
    """A circle of 0.15 m radius half-way along the straight metre: the plan reaches the
    goal and keeps the rover's circle (rover_radius) and the margin outside it at every
    knot."""
    circle = (0.5, 0.0, 0.15)
    planner = planners(1)[solver]
    plan = planner.solve((1.0, 0.0, 0.0), 60.0, obstacles=[circle])
    assert plan.goal_reached, plan.message
    clearance = (np.hypot(plan.x[:, 0] - circle[0], plan.x[:, 1] - circle[1]) - circle[2]
                 - planner.clearance)
    assert clearance.min() >= -1e-6
    assert defects(planner, plan) < 1e-8


def test_bad_solver_and_obstacles_are_clear_errors():
    model = planar_model("prototype")
    with pytest.raises(ValueError, match="solver must be one of"):
        Planner(model, nodes=NODES, solver="snopt")
    with pytest.raises(ValueError, match="fatrop"):
        Planner(model, nodes=NODES, solver="fatrop", free_time=True)
    with pytest.raises(ValueError, match="obstacles must be at most 1"):
        planners(1)["ipopt"].solve((1.0, 0.0, 0.0), 40.0,
                                   obstacles=[(0.5, 0.0, 0.1), (0.2, 0.0, 0.1)])
    with pytest.raises(ValueError, match="radius"):
        planners(1)["ipopt"].solve((1.0, 0.0, 0.0), 40.0, obstacles=[(0.5, 0.0, -0.1)])
    with pytest.raises(ValueError, match="start_speeds"):
        planners()["ipopt"].solve((1.0, 0.0, 0.0), 40.0, start_speeds=(9.0, 0.0))
    assert rover_radius(model.scenario.vehicle) == pytest.approx(
        math.hypot(0.15, 0.15), rel=0.5)
    assert planners(1)["ipopt"].clearance == pytest.approx(
        rover_radius(model.scenario.vehicle) + 0.02)
