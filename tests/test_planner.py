"""The pose-to-pose planner: every plan re-checked against its own dynamics and bounds.

The defects are recomputed here, in numpy, from the saved plan file (the transcription
formulas written out again, the quasi-steady dynamics through the numpy evaluation of the
map's spline), not with the NLP's own CasADi functions; and every plan is re-integrated
with the full planar dynamics.
"""

import json
import math
import resource
from dataclasses import replace

import numpy as np
import pytest

from cli import main
from planning.build import planar_model
from planning.compiled import keep_heap
from planning.dynamics import STATE_NAMES
from planning.library import MANOEUVRES, plan_manoeuvre
from planning.nlp import PLAN_STATE, Planner
from planning.nlp import planner as library_planner
from planning.problem import Limits, default_duration
from planning.result import PlanResult
from rover.scenario import resolve

PROTOTYPE = resolve("prototype")

NODES = 30
# The transcriptions are compared on a grid fine enough for one local optimum: at 60 nodes
# (0.33 s) the trapezoidal plan stopped at 5.65 rad/s, 2.4 % costlier than Hermite-Simpson's
# at the 6 rad/s limit; at 80 both reach the limit and agree within 0.2 %.
FINE = 80
STRAIGHT = ((0.4, 0.0, 0.0), 20.0)
SIDEWAYS = ((0.0, -0.3, 0.0), 15.0)
UNREACHABLE = ((3.0, 0.0, 0.0), 20.0)


@pytest.fixture(scope="module")
def model():
    return planar_model()


@pytest.fixture(scope="module")
def planners(model):
    out = {name: Planner(model, transcription=name, nodes=NODES)
           for name in ("trapezoidal", "hermite-simpson")}
    out.update({f"{name}-fine": Planner(model, transcription=name, nodes=FINE)
                for name in ("trapezoidal", "hermite-simpson")})
    return out


@pytest.fixture(scope="module")
def plans(planners, tmp_path_factory):
    """Plans written to disk and read back, as a user of the files would."""
    folder = tmp_path_factory.mktemp("plans")
    cases = {
        "straight-trapezoidal": (planners["trapezoidal-fine"], *STRAIGHT),
        "straight-hermite-simpson": (planners["hermite-simpson-fine"], *STRAIGHT),
        "sideways-hermite-simpson": (planners["hermite-simpson"], *SIDEWAYS),
        "unreachable-trapezoidal": (planners["trapezoidal"], *UNREACHABLE),
    }
    out = {}
    for k, (name, (planner, goal, duration)) in enumerate(cases.items()):
        path = folder / f"{name}.{'json' if k % 2 else 'npz'}"
        planner.solve(goal, duration).save(path)
        out[name] = PlanResult.load(path)
    return out


def numpy_defects(model, plan: PlanResult, state_scale: np.ndarray) -> np.ndarray:
    """Collocation defects of a plan's planner states (pose, screw speeds), scaled by the
    planner's state scales, recomputed in numpy with the quasi-steady map."""
    steady = model.steady_map()

    def f(X, U):
        v_x, v_y, r = steady.evaluate(X[6], X[7])[0:3]
        c, s = np.cos(X[2]), np.sin(X[2])
        return np.stack([c * v_x - s * v_y, s * v_x + c * v_y, r, U[0], U[1]])

    h = plan.t[1] - plan.t[0]
    X, U = plan.x.T, plan.u.T
    Z, F = X[list(PLAN_STATE)], f(X, U)
    if plan.transcription == "trapezoidal":
        d = [Z[:, 1:] - Z[:, :-1] - h / 2 * (F[:, 1:] + F[:, :-1])]
    else:
        Xm, Um = plan.x_mid.T, plan.u_mid.T
        Fm = f(Xm, Um)
        d = [Xm[list(PLAN_STATE)] - (Z[:, :-1] + Z[:, 1:]) / 2 - h / 8 * (F[:, :-1] - F[:, 1:]),
             Z[:, 1:] - Z[:, :-1] - h / 6 * (F[:, :-1] + 4 * Fm + F[:, 1:])]
    return np.concatenate([np.abs(b) / state_scale[:, None] for b in d], axis=1)


@pytest.mark.parametrize("name", ["straight-trapezoidal", "straight-hermite-simpson",
                                  "sideways-hermite-simpson", "unreachable-trapezoidal"])
def test_plan_satisfies_its_own_dynamics(model, planners, plans, name):
    plan = plans[name]
    assert plan.success, plan.status
    assert numpy_defects(model, plan, planners["trapezoidal"]._state_scale).max() < 1e-6
    # the body velocities of the file are the map's at the plan's screw speeds
    np.testing.assert_allclose(plan.x[:, 3:6].T,
                               model.steady_map().evaluate(plan.x[:, 6], plan.x[:, 7])[0:3],
                               atol=1e-12)


@pytest.mark.parametrize("name", ["straight-trapezoidal", "straight-hermite-simpson",
                                  "sideways-hermite-simpson", "unreachable-trapezoidal"])
def test_plan_respects_bounds_and_boundary_conditions(model, planners, plans, name):
    plan = plans[name]
    goal_tolerance = planners["trapezoidal"].scales.goal_tolerance
    lim, tol = plan.limits, 1e-7
    x, u = plan.x, plan.u
    np.testing.assert_allclose(x[0], 0.0, atol=tol)  # from rest at the origin
    np.testing.assert_allclose(x[-1, 3:], 0.0, atol=tol)  # at rest at the end
    assert np.abs(x[:, 6:8]).max() <= lim.omega + tol
    assert np.abs(u).max() <= lim.omega_dot + tol
    assert np.abs(x[:, 3]).max() <= lim.v_x + tol
    assert np.abs(x[:, 4]).max() <= lim.v_y + tol
    assert np.abs(x[:, 5]).max() <= lim.yaw_rate + tol
    np.testing.assert_allclose(plan.final_pose, x[-1, :3])
    if plan.goal_reached:
        err = np.abs(np.subtract(plan.final_pose, plan.goal))
        assert math.hypot(err[0], err[1]) <= goal_tolerance[0]
        assert err[2] <= goal_tolerance[1]


@pytest.mark.parametrize("name", ["straight-hermite-simpson", "sideways-hermite-simpson"])
def test_plan_reproduced_by_integrating_its_screw_speeds(model, plans, name):
    plan = plans[name]
    x = model.simulate(plan.t, plan.x[:, 6:8])
    distance = np.hypot(*plan.goal[:2])
    assert np.hypot(*(x[-1, :2] - plan.x[-1, :2])) < 0.02 * distance
    assert abs(x[-1, 2] - plan.x[-1, 2]) < math.radians(1.0)


def test_goals_are_reached(plans):
    for name in ("straight-trapezoidal", "straight-hermite-simpson",
                 "sideways-hermite-simpson"):
        assert plans[name].goal_reached, (name, plans[name].message)
        assert plans[name].message.startswith("goal reached (re-integrated in the planar "
                                              "dynamics it ends ")


def simulated_sinkage_cost(model, t, speeds, substeps: int = 10) -> tuple[float, np.ndarray]:
    """int sum <s_i^2> dt along the integrated motion, speeds linear between samples."""
    fine = np.linspace(t[0], t[-1], (len(t) - 1) * substeps + 1)
    w = np.stack([np.interp(fine, t, speeds[:, k]) for k in range(2)], axis=1)
    x = model.simulate(fine, w)
    s2 = np.stack(model.units(x.T).slip_sinkage_sq)
    return float(np.trapezoid(np.sum(s2, axis=0), fine)), x[-1]


def naive_plan(model, goal, duration, pattern, limits: Limits):
    """Constant screw speeds (pattern * omega), ramped at the acceleration limit, with omega
    found by bisection so that the integrated motion ends at the goal's distance."""
    t = np.linspace(0.0, duration, 121)
    distance = np.hypot(*goal[:2])

    def speeds(omega):
        ramp = np.minimum(1.0, np.minimum(t, duration - t) * limits.omega_dot / omega)
        return np.outer(np.clip(ramp, 0.0, 1.0) * omega, pattern)

    lo, hi = 0.05, limits.omega
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        end = model.simulate(t, speeds(mid))[-1]
        lo, hi = (mid, hi) if np.hypot(*end[:2]) < distance else (lo, mid)
    return t, speeds(0.5 * (lo + hi))


@pytest.mark.parametrize("name, planner, pattern, rel",
                         [("straight", "hermite-simpson-fine", (1.0, -1.0), 0.25),
                          ("sideways", "hermite-simpson", (1.0, 1.0), 0.5)])
def test_optimised_sinkage_below_constant_speed_plan(model, planners, name, planner, pattern,
                                                     rel):
    """To the pose where the constant-speed plan ends (it holds no heading: rolling sideways
    it ends 2.5 deg off, which the cheapest correction, creeping back at low co-rotation,
    costs more sinkage than the whole move), both costs by integrating the screw speeds:
    the optimised plan's is lower (measured 30 % sideways) and the NLP's own estimate close
    to it (the sideways plan slips so little, 0.2 mm RMS, that the rounded onset of the dig
    dominates its discretisation error)."""
    goal, duration = STRAIGHT if name == "straight" else SIDEWAYS
    limits = planners[planner].limits
    t, w = naive_plan(model, goal, duration, np.array(pattern), limits)
    naive, end = simulated_sinkage_cost(model, t, w)
    distance = np.hypot(*goal[:2])
    assert np.hypot(*(end[:2] - np.asarray(goal[:2]))) < 0.05 * distance  # it gets there too
    plan = planners[planner].solve(tuple(end[:3]), duration)
    assert plan.goal_reached
    optimised, _ = simulated_sinkage_cost(model, plan.t, plan.x[:, 6:8])
    assert optimised < naive
    assert plan.sinkage_cost == pytest.approx(optimised, rel=rel)


def test_unreachable_goal_returns_the_closest_pose(plans):
    plan = plans["unreachable-trapezoidal"]
    assert not plan.goal_reached
    assert plan.success  # the soft-goal fallback converged
    assert "unreachable" in plan.message and "closest pose" in plan.message
    x_end = plan.final_pose[0]
    assert 0.3 < x_end < UNREACHABLE[0][0]  # got as far as it could, not to the goal
    assert abs(plan.final_pose[1]) < 0.01 and abs(plan.final_pose[2]) < 0.01


def test_unreachable_turn_ends_at_the_closest_pose_a_sweep_reaches(planners):
    """A turn to 180 deg in 20 s: the fallback's end is within 2 % (by the soft goal's
    measure) of the closest pose hard-goal plans reach, from the fallback's plan, in a
    sweep of the turn angle from 4 deg short of the fallback's end to 3 deg beyond it
    (before the soft solve was tried from several starts it stopped at 136 deg where 143
    was reachable)."""
    p = planners["trapezoidal-fine"]
    goal = np.array([0.0, 0.0, math.pi])
    fallback = p.solve(goal, 20.0)
    assert not fallback.goal_reached and fallback.goal == tuple(goal)
    end = round(math.degrees(fallback.final_pose[2]))
    reached = [q for q in (p.solve((0.0, 0.0, math.radians(a)), 20.0, check=False,
                                   initial_guess=fallback)
                           for a in np.arange(end - 4.0, end + 4.0, 1.0)) if q.goal_reached]
    assert reached, "the sweep must bracket the reach limit"
    best = min(p._miss(q, goal) for q in reached)
    assert p._miss(fallback, goal) <= 1.02 * best
    assert math.degrees(fallback.final_pose[2]) > max(math.degrees(q.final_pose[2])
                                                      for q in reached) - 1.0


def test_a_reachable_turn_the_first_hard_solve_misses_is_reached(planners):
    """A turn to 135 deg in 20 s: IPOPT calls the hard goal locally infeasible from the
    kinematic guess, the soft solve comes within 0.001 deg of it, and the hard goal solved
    again from the soft plan is reached (what the planner reports)."""
    plan = planners["trapezoidal-fine"].solve((0.0, 0.0, math.radians(135.0)), 20.0)
    statuses = [a["status"] for a in plan.stats["attempts"]]
    assert statuses[0] != "Solve_Succeeded" and statuses[-1] == "Solve_Succeeded"
    assert plan.goal_reached and plan.message.startswith("goal reached")


def test_goal_reached_means_reached_when_re_integrated(planners, plans):
    """"goal reached" needs the plan's screw speeds, integrated in the planar dynamics, to
    end within the reach tolerance too: the same plan claimed for a goal 10 cm further on
    (what a wrong steady table did: 148 mm off) is reported as a miss, with by how much."""
    p = planners["trapezoidal-fine"]
    plan = plans["straight-trapezoidal"]
    assert plan.reintegrated_pose is not None
    end = np.asarray(plan.reintegrated_pose)
    assert np.hypot(*(end[:2] - plan.goal[:2])) <= p.scales.reach_tolerance[0]
    wrong = replace(plan, goal_reached=True, message="goal reached")
    moved = np.add(plan.goal, (0.1, 0.0, 0.0))
    p._check(wrong, moved)
    assert not wrong.goal_reached
    assert wrong.message.startswith("goal missed: reached in the quasi-steady map, but ")
    miss = float(wrong.message.split("ends ")[1].split(" mm")[0])
    assert miss == pytest.approx(1e3 * np.hypot(*(end[:2] - moved[:2])), abs=0.1)


def test_long_manoeuvres_reach_or_say_by_how_much_they_miss():
    """A full turn in place (132 s): the quasi-steady plan reaches it, the planar dynamics
    end 53 mm off, and the status says so."""
    plan = library_planner().solve((0.0, 0.0, -2 * math.pi), 132.0)
    end = np.asarray(plan.reintegrated_pose)
    miss = np.hypot(*end[:2])
    if plan.goal_reached:
        assert miss <= library_planner().scales.reach_tolerance[0]
    else:
        assert f"ends {1e3 * miss:.1f} mm" in plan.message


def test_goal_outside_the_speed_limits_skips_the_hard_solve(planners):
    plan = planners["trapezoidal"].solve((0.0, 0.0, math.pi), 5.0, check=False)
    assert not plan.goal_reached
    assert "beyond the speed limits" in plan.message
    assert len(plan.stats["attempts"]) == 1  # one soft solve, without check's other starts


def test_transcriptions_agree(model, plans):
    """The same optimum from both transcriptions: the sinkage integral of the re-integrated
    plans within 2 % (measured 0.16 %) and the same path within 15 % of the distance. The
    objective is flat in how progress is spread over time (a few tenths of a percent of cost
    for 2-4 cm of lead, measured at N = 60 and 80), so the positions are the looser check."""
    trap, hs = plans["straight-trapezoidal"], plans["straight-hermite-simpson"]
    assert trap.final_pose == pytest.approx(hs.final_pose, abs=1e-6)
    assert np.abs(trap.x[:, 0] - hs.x[:, 0]).max() < 0.15 * STRAIGHT[0][0]
    cost_trap, _ = simulated_sinkage_cost(model, trap.t, trap.x[:, 6:8])
    cost_hs, _ = simulated_sinkage_cost(model, hs.t, hs.x[:, 6:8])
    assert cost_trap == pytest.approx(cost_hs, rel=0.02)


def test_plan_file_round_trip(plans, tmp_path):
    plan = plans["straight-hermite-simpson"]
    for suffix in ("json", "npz"):
        path = tmp_path / f"plan.{suffix}"
        plan.save(path)
        back = PlanResult.load(path)
        np.testing.assert_array_equal(back.x, plan.x)
        np.testing.assert_array_equal(back.u_mid, plan.u_mid)
        assert back.stats == plan.stats and back.limits == plan.limits
        assert back.goal == plan.goal and back.status == plan.status
        assert back.scenario_key == plan.scenario_key == PROTOTYPE.physical_key()
    with pytest.raises(ValueError, match="json or .npz"):
        plan.save(tmp_path / "plan.txt")


def test_warm_start_from_a_coarser_plan(planners, plans):
    coarse = planners["trapezoidal"].solve(*STRAIGHT)
    plan = planners["hermite-simpson-fine"].solve(*STRAIGHT, initial_guess=coarse)
    assert plan.goal_reached
    assert plan.sinkage_cost == pytest.approx(plans["straight-hermite-simpson"].sinkage_cost,
                                              rel=0.1)


def test_prototype_limits_scales_and_tolerances(planners):
    """The prototype's problem: the motors' limits, millimetre and 0.1 deg goal tolerance,
    state scales of 1 m and 6 rad/s, the objective in mm^2 s."""
    p = planners["trapezoidal"]
    assert p.limits == Limits.for_vehicle(PROTOTYPE.vehicle)
    assert (p.limits.omega, p.limits.omega_dot) == (6.0, 2.0)
    np.testing.assert_allclose(p._state_scale, [1.0, 1.0, 1.0, 6.0, 6.0])
    assert p.scales.goal_tolerance == pytest.approx((1e-3, math.radians(0.1)))
    assert p.scales.reach_tolerance == pytest.approx((0.05, math.radians(3.0)))
    assert p.scales.cost == pytest.approx(1e6)
    assert p.scales.yaw_length == pytest.approx(0.15)


def test_bad_input(model, planners):
    limits = Limits.for_vehicle(PROTOTYPE.vehicle)
    with pytest.raises(ValueError, match="nodes"):
        Planner(model, nodes=2)
    with pytest.raises(ValueError, match="transcription"):
        Planner(model, transcription="euler")
    with pytest.raises(ValueError, match="envelope"):
        Planner(model, limits=replace(limits, v_y=0.5))
    with pytest.raises(ValueError, match="Limits.omega_dot"):
        replace(limits, omega_dot=0.0)
    with pytest.raises(ValueError, match="goal"):
        planners["trapezoidal"].solve((1.0, 0.0), 10.0)
    with pytest.raises(ValueError, match="duration"):
        planners["trapezoidal"].solve((1.0, 0.0, 0.0), -1.0)


def test_default_duration_leaves_margin():
    vehicle = PROTOTYPE.vehicle
    assert 30.0 < default_duration((1.0, 0.0, 0.0), vehicle) < 40.0  # 1 m at ~3 cm/s
    assert default_duration((0.0, 0.5, 0.0), vehicle) == pytest.approx(16.0)
    assert default_duration((1.0, 0.0, 0.0), vehicle, math.pi / 2) == pytest.approx(26.0)


def test_cli_plan_prints_status_pose_sinkage_and_time(tmp_path, capsys):
    out = tmp_path / "plan.json"
    assert main(["plan", "--goal", "0.2,0,0", "--duration", "12", "--out", str(out),
                 "--json", "--nodes", "20", "--transcription", "trapezoidal"]) == 0
    summary = json.loads(capsys.readouterr().out)
    status = summary["status"]
    assert (status["solver"], status["goal_reached"]) == ("Solve_Succeeded", True)
    assert status["message"].startswith("goal reached (re-integrated")
    assert summary["final_pose"]["x"] == pytest.approx(0.2)
    assert summary["reintegrated_pose"]["x"] == pytest.approx(0.2, abs=0.02)
    assert set(summary["peak_sinkage_m"]) == {"left", "right"}
    assert 0.005 < summary["peak_sinkage_m"]["left"] < 0.04
    assert summary["solve_time_s"] > 0.0
    plan = PlanResult.load(out)
    assert plan.x.shape == (21, len(STATE_NAMES))


@pytest.mark.parametrize("goal", ["1,2", "a,0,0", "1,0,nan", ""])
def test_cli_plan_rejects_a_malformed_goal(goal, tmp_path, capsys):
    assert main(["plan", "--goal", goal, "--out", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--goal" in err


@pytest.mark.parametrize("name", list(MANOEUVRES))
def test_library_manoeuvres_reach_their_goals(model, name):
    """The library (N = 80): goal reached, defects, and the quasi-steady plan against the full
    planar dynamics driven by its screw speeds. The map's spline is 0.2-0.8 % off the steady
    velocities at worst (tests/test_steady.py); measured: ends within 14 mm and 2.1 deg (the
    pose), sinkage integrals within 3.2 % (an earlier turn plan was 11 % off: a screw crossed
    zero speed between two knots, where the trapezoid rule does not see its slip jump)."""
    plan = plan_manoeuvre(name)
    assert plan.goal_reached, plan.message
    assert numpy_defects(model, plan, library_planner()._state_scale).max() < 1e-6
    cost, end = simulated_sinkage_cost(model, plan.t, plan.x[:, 6:8])
    assert np.hypot(*(end[:2] - plan.x[-1, :2])) < 0.025
    assert abs(end[2] - plan.x[-1, 2]) < math.radians(3.0)
    assert plan.sinkage_cost == pytest.approx(cost, rel=0.15, abs=1e-6)


def test_repeated_solves_fault_in_no_pages():
    """planning.compiled.keep_heap: MUMPS's workspace stays on the heap between
    factorizations. Measured at N = 80 without it: 1600 page faults per straight solve, 5000
    per turn (the freed top of the heap trimmed and faulted in again); with it, none."""
    if not keep_heap():
        pytest.skip("the C library has no mallopt (not glibc)")
    goal, duration = MANOEUVRES["straight"]
    library_planner().solve(goal, duration)  # the first solve may grow the heap
    before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
    library_planner().solve(goal, duration)
    assert resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before < 100
