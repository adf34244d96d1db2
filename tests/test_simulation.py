"""Open-loop behaviour of the simulated rover (docs/simulation.md, "Open-loop behaviour").

Tolerances: the plant is symmetric (mirror y -> -y swaps the units and their hands), so
symmetric commands must give symmetric paths up to the integrator's error, which the
benchmark puts at <= 0.3 % of the path length for the default integrator (error control at
1e-1); "straight" and "without spinning" are asked to within a few percent of the distance
travelled, well above that error and well below what a wrong sign or a missing force gives.
"""

import numpy as np
import pytest

from rover.params import PROTOTYPE_SCREW
from rover.scenario import resolve, with_soil
from systems.plant import build_rover_diagram
from systems.simulation import SPEED_MODES, SimulationResult, mode_speeds, rest_sinkage, simulate

PROTOTYPE = resolve("prototype")

T = 8.0  # [s] manoeuvre duration: steady after ~1 s
H0 = 0.01  # the paper's static sinkage h0 [m], Section 5.1


@pytest.fixture(scope="module")
def runs() -> dict[str, SimulationResult]:
    out = {name: simulate(mode_speeds(name, PROTOTYPE), T) for name in SPEED_MODES}
    out["stopped"] = simulate((0.0, 0.0), T)
    out["mirrored_turn"] = simulate((1.5, -3.0), T)
    out["mirrored_single"] = simulate((0.0, -3.0), T)
    for name, r in out.items():
        x, y, yaw = r.final_pose()
        print(f"{name:16s} x {x:+.4f} m  y {y:+.4f} m  yaw {yaw:+7.2f} deg  "
              f"path {r.path_length():.4f} m  slip {r.summary()['left']['mean_abs_slip']:.3f}/"
              f"{r.summary()['right']['mean_abs_slip']:.3f}  peak sinkage "
              f"{r.peak_sinkage[0] * 1e3:.1f}/{r.peak_sinkage[1] * 1e3:.1f} mm  "
              f"RTF {r.realtime_factor():.1f}")
    return out


def test_stopped_screws_settle_at_the_static_sinkage_and_stay(runs):
    r = runs["stopped"]
    h = r.logs["sinkage"]
    assert abs(h[:, -1] - H0).max() < 0.3 * H0  # near the paper's h0 (8.7 mm with c3 = 0.5)
    np.testing.assert_allclose(h[:, -1], rest_sinkage(build_rover_diagram()), rtol=1e-4)
    assert np.ptp(h[:, r.t > 1.0]) < 1e-6  # settled
    x, y, yaw = r.final_pose()
    assert abs(x) < 1e-6 and abs(y) < 1e-6 and abs(yaw) < 1e-4
    assert not r.events


def test_counter_rotation_drives_straight_and_reversing_drives_back(runs):
    x, y, yaw = runs["counter-rotate"].final_pose()
    assert x > 0.1  # 3 rad/s: ideal 29 mm/s, about 9 % slip
    assert abs(y) < 0.01 * x and abs(yaw) < 0.5
    # Reversing is not a mirror image of driving forward (that would swap the hands), but
    # the soil model is symmetric under reversing v and omega at v_y = 0: 1 %.
    xr, yr, yawr = runs["counter-rotate-back"].final_pose()
    assert xr == pytest.approx(-x, rel=0.01)
    assert abs(yr) < 0.01 * x and abs(yawr) < 0.5


def test_co_rotation_rolls_sideways_without_spinning(runs):
    x, y, yaw = runs["co-rotate"].final_pose()
    assert y < -0.3  # towards -y for +omega: the blade tips push the soil towards +y
    assert abs(x) < 0.05 * abs(y)
    # degrees over about a metre (the model yaws ~2 deg while the screws spin up; the
    # alternative solution of co-rotation, a turn in place, would be ~ -100 deg)
    assert abs(yaw) < 3.0


def test_unequal_speeds_turn(runs):
    x, y, yaw = runs["unequal"].final_pose()
    assert yaw < -10.0  # the faster left screw turns the rover right (clockwise)
    assert x > 0.05 and y < 0.0


def test_one_screw_alone_moves_in_both_axes(runs):
    r = runs["left-only"]
    x, y, yaw = r.final_pose()
    assert x > 0.02 and y < -0.02  # diagonal: forward and to the right, as in Fig. 3
    assert yaw < -10.0
    assert r.path_length() > np.hypot(x, y)  # a curve, not a line


@pytest.mark.parametrize("name, mirror, tol", [
    ("unequal", "mirrored_turn", 0.01),
    ("left-only", "mirrored_single", 0.01),
])
def test_mirrored_commands_give_the_mirrored_path(runs, name, mirror, tol):
    a, b = runs[name], runs[mirror]
    length = a.path_length()
    np.testing.assert_allclose(b.xy[-1], a.xy[-1] * [1.0, -1.0], atol=tol * length)
    xa, ya, yawa = a.final_pose()
    assert b.final_pose()[2] == pytest.approx(-yawa, rel=tol)


def mechanical_energy(r: SimulationResult) -> tuple[np.ndarray, np.ndarray]:
    """Kinetic and kinetic + gravitational potential energy at the samples [J]."""
    plant = build_rover_diagram().plant
    context = plant.CreateDefaultContext()
    kinetic, total = [], []
    for x in r.state:
        plant.SetPositionsAndVelocities(context, x)
        kinetic.append(plant.CalcKineticEnergy(context))
        total.append(kinetic[-1] + plant.CalcPotentialEnergy(context))
    return np.array(kinetic), np.array(total)


def test_straight_run_is_yaw_stable():
    """The prototype's straight run is stable in yaw: started with a yaw rate of 1e-6 rad/s,
    its heading settles (the disturbance does not grow between the 4th and the 8th second).
    (30 deg screws on LETE sand are not: docs/studies.md, "Screw design".)"""
    run = simulate((3.0, -3.0), T, scenario=PROTOTYPE, log_period=0.05,
                   initial_velocity=np.array([0.0, 0.0, 1e-6, 0.0, 0.0, 0.0]))
    t, yaw = run.t, run.pose[:, 5]
    later = t >= 4.0
    assert 0.0 < abs(yaw[-1]) < 1e-5  # seeded, and small
    assert np.ptp(yaw[later]) <= 0.01 * abs(yaw[-1])  # settled: no growth


def test_pushed_rover_with_unpowered_motors_loses_energy():
    """Free screws (zero motor torque), a push forward, sideways and in yaw: the soil never
    gives energy back. The total mechanical energy never rises above its initial value, and
    at rest the whole push is gone (the rover may settle a little lower into its ruts).
    (Before the trench became a state with memory, the free screws spun by the push dug a
    trench that sprang back as they stopped and lifted the rover by 1.6 J.)"""
    V0 = np.array([0.0, 0.0, 0.5, 0.1, 0.05, 0.0])  # [w_WB; v_WB]
    r = simulate((0.0, 0.0), 4.0, powered=False, initial_velocity=V0, log_period=0.01)
    kinetic, total = mechanical_energy(r)
    assert kinetic[-1] < 1e-6 * kinetic[0]
    assert np.max(total) <= total[0] + 1e-9
    assert total[0] - total[-1] >= 0.98 * kinetic[0]
    # No lift; the plastic soil takes the push's dynamic loads as compaction: the rover
    # settles 0.4 mm lower (the elastic soil returned them and it ended within 0.1 mm).
    assert r.pose[0, 2] - 1e-3 <= r.pose[-1, 2] <= r.pose[0, 2] + 1e-5
    assert r.final_pose()[0] > 0.0  # it moved with the push before stopping
    assert not r.events


def test_long_run_stays_finite():
    r = simulate(mode_speeds("unequal", PROTOTYPE), 120.0, log_period=0.5)
    assert np.all(np.isfinite(r.state))
    assert r.end_time == pytest.approx(120.0)
    assert not any(e.kind == "non_finite" for e in r.events)
    assert abs(r.final_pose()[2]) > 180.0  # kept turning: more than half a circle


def test_soft_soil_sinks_a_unit_to_its_radius_as_an_event():
    mud = with_soil(PROTOTYPE, k_phi=PROTOTYPE.soil.k_phi / 20, name="mud")
    r = simulate((0.0, 0.0), 2.0, scenario=mud, initial_sinkage=0.01)
    assert [e.kind for e in r.events][:1] == ["sunk"]
    assert r.end_time < 2.0  # stopped at the event, not crashed
    assert r.peak_sinkage.max() >= PROTOTYPE_SCREW.r
    assert np.all(np.isfinite(r.state))


def test_dropped_rover_reports_lift_off_and_landing():
    r = simulate(mode_speeds("counter-rotate", PROTOTYPE), 1.5, initial_sinkage=-0.05,
                 log_period=0.01)
    kinds = [e.kind for e in r.events]
    assert kinds[:2] == ["lifted", "landed"]
    landed = r.events[1].time
    assert landed == pytest.approx(np.sqrt(2 * 0.05 / 9.81), rel=0.15)  # free fall
    assert np.all(np.isfinite(r.state)) and r.end_time == pytest.approx(1.5)


# --- screw-rover simulate ------------------------------------------------------------------

def test_cli_prints_one_json_object(capsys):
    import json

    from cli import main

    assert main(["simulate", "--mode", "co-rotate", "--duration", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["final_pose"]) == {"x", "y", "yaw_deg"}
    assert out["final_pose"]["y"] < -0.05 and out["path_length_m"] > 0.05
    for side in ("left", "right"):
        assert 0.0 <= out[side]["mean_abs_slip"] <= 1.0
        assert 0.005 < out[side]["peak_sinkage_m"] < PROTOTYPE_SCREW.r


def test_cli_mode_names_are_the_simulations():
    from cli.simulate import MODES

    assert set(MODES) == set(SPEED_MODES)


def test_speed_modes_are_fractions_of_the_motor_speed():
    """The prototype's modes are the old manoeuvres' speeds (max speed 6 rad/s)."""
    assert PROTOTYPE.vehicle.motor.max_speed == 6.0
    assert mode_speeds("counter-rotate", PROTOTYPE) == (3.0, -3.0)
    assert mode_speeds("counter-rotate-back", PROTOTYPE) == (-3.0, 3.0)
    assert mode_speeds("co-rotate", PROTOTYPE) == (3.0, 3.0)
    assert mode_speeds("unequal", PROTOTYPE) == (3.0, -1.5)
    assert mode_speeds("left-only", PROTOTYPE) == (3.0, 0.0)
    with pytest.raises(ValueError, match="mode must be one of"):
        mode_speeds("straight", PROTOTYPE)


@pytest.mark.parametrize("argv, message", [
    (["--speeds", "fast,slow"], "--speeds must be two numbers"),
    (["--speeds", "1"], "--speeds must be two numbers"),
    (["--speeds", "6.5,0"], "within +-6 rad/s"),
    (["--speeds=-3,3", "--duration", "0"], "--duration must be a number in (0, 3600]"),
    (["--speeds", "3,3", "--duration", "1e6"], "--duration must be a number in (0, 3600]"),
    (["--mode", "left-only", "--duration", "soon"], "--duration"),
])
def test_cli_rejects_bad_values_with_one_line(capsys, argv, message):
    from cli import main

    assert main(["simulate", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["counter-rotate", "unequal"])
def test_default_integrator_is_within_one_percent_of_a_tight_reference(name):
    """The benchmark's accuracy target, without its timing: 20 s, Radau3 at 1e-8."""
    from systems.simulation import Integration

    speeds = mode_speeds(name, PROTOTYPE)
    ref = simulate(speeds, 20.0, integration=Integration(
        scheme="radau3", accuracy=1e-8, max_step=0.05))
    run = simulate(speeds, 20.0)
    (x, y, yaw), (xr, yr, yawr) = run.final_pose(), ref.final_pose()
    assert np.hypot(x - xr, y - yr) <= 0.01 * ref.path_length()
    assert abs(yaw - yawr) <= 0.01 * max(abs(yawr), 10.0)
