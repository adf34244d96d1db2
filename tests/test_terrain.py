"""Terrain: the surface functions, the scenario's [terrain] table, the soil forces on a
slope or a heightmap, the rover set down on it, and its behaviour there (docs/simulation.md,
"Terrain"); the slope rig (docs/rigs.md, "slope")."""

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import fixed_inputs
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from cli import main
from rover.rigid import SIDES
from rover.scenario import Terrain, from_dict, load, resolve, to_dict
from rover.terrain import dunes, height, normal, sinkage, surface
from systems.forces import ScrewSoilForces
from systems.plant import add_rover_plant, build_rover_diagram
from systems.simulation import mode_speeds, rest_sinkage, resting_pose, simulate

PROTOTYPE = resolve("prototype")
RNG = np.random.default_rng(15)


def on(terrain: Terrain):
    return replace(PROTOTYPE, terrain=terrain)


def slope(deg: float, direction: float = 0.0) -> Terrain:
    return Terrain(kind="slope", slope_deg=deg, direction_deg=direction)


# --- surface functions ---------------------------------------------------------------------

@pytest.mark.parametrize("deg, direction", [(10.0, 0.0), (30.0, 135.0), (5.0, -60.0)])
def test_slope_height_and_normal_are_the_plane_s(deg, direction):
    t, psi = math.tan(math.radians(deg)), math.radians(direction)
    x, y = RNG.uniform(-5, 5, (2, 7, 3))
    z, n = surface(slope(deg, direction), x, y)
    np.testing.assert_allclose(z, t * (x * math.cos(psi) + y * math.sin(psi)), atol=1e-14)
    expected = np.array([-t * math.cos(psi), -t * math.sin(psi), 1.0]) * math.cos(
        math.radians(deg))
    np.testing.assert_allclose(n, np.broadcast_to(expected, n.shape), atol=1e-15)
    assert math.degrees(math.acos(n[0, 0, 2])) == pytest.approx(deg, abs=1e-9)
    # the uphill direction rises at the slope angle
    up = height(slope(deg, direction), 1.0 * math.cos(psi), 1.0 * math.sin(psi))
    assert float(up) == pytest.approx(t, rel=1e-12)


def test_flat_is_zero_with_an_upward_normal():
    z, n = surface(Terrain(), [0.3, -2.0], [1.0, 4.0])
    assert np.all(z == 0.0) and np.all(n == [0.0, 0.0, 1.0])


def test_heightmap_interpolates_its_nodes_and_its_normal_is_the_gradient_s(tmp_path):
    grid = RNG.normal(0.0, 0.05, (12, 9))
    np.save(tmp_path / "h.npy", grid)
    terrain = Terrain(kind="heightmap", spacing=0.25, file=str(tmp_path / "h.npy"))
    i, j = np.meshgrid(np.arange(12), np.arange(9), indexing="ij")
    x, y = (i - 5.5) * 0.25, (j - 4.0) * 0.25
    np.testing.assert_allclose(height(terrain, x, y), grid, atol=1e-14)
    # the normal is (-dz/dx, -dz/dy, 1) / norm of the interpolant, by central differences
    px, py = RNG.uniform(-1.3, 1.3, 200), RNG.uniform(-0.95, 0.95, 200)
    e = 1e-6
    gx = (height(terrain, px + e, py) - height(terrain, px - e, py)) / (2 * e)
    gy = (height(terrain, px, py + e) - height(terrain, px, py - e)) / (2 * e)
    n_fd = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    n_fd /= np.linalg.norm(n_fd, axis=-1, keepdims=True)
    np.testing.assert_allclose(normal(terrain, px, py), n_fd, atol=1e-7)
    # continuous across cell edges (the interpolant is C1): both sides of every node line
    xe = (np.arange(1, 11) - 5.5) * 0.25
    left, right = normal(terrain, xe - 1e-9, 0.1), normal(terrain, xe + 1e-9, 0.1)
    np.testing.assert_allclose(left, right, atol=1e-7)


def test_dunes_are_sines_of_the_given_wavelength_and_amplitude_along_their_direction():
    terrain = Terrain(kind="heightmap", spacing=0.05, wavelength=2.0, amplitude=0.03,
                      direction_deg=90.0, size=8.0)
    y = np.linspace(-3.0, 3.0, 61)
    np.testing.assert_allclose(height(terrain, 0.7, y), 0.03 * np.sin(math.pi * y),
                               atol=2e-5)  # the bicubic's error at 40 nodes a wavelength
    assert np.ptp(height(terrain, np.linspace(-3, 3, 50), 0.4)) < 1e-12  # crests along x
    assert dunes(5, 1.0, 4.0, 1.0, 0.0)[3, 0] == pytest.approx(1.0)  # x = +1 m: a crest


# --- the scenario's [terrain] --------------------------------------------------------------

def _with_terrain(table: dict, base=None):
    data = to_dict(PROTOTYPE)
    data["terrain"] = table
    return from_dict(data, **({} if base is None else {"base": base}))


@pytest.mark.parametrize("table, message", [
    ({"kind": "hill"}, "terrain.kind must be one of flat, slope, heightmap"),
    ({"kind": "slope", "slope_deg": 45.0}, r"terrain.slope_deg must be in \[0, 45\)"),
    ({"kind": "slope", "slope_deg": -1.0}, r"terrain.slope_deg must be in \[0, 45\)"),
    ({"kind": "slope", "slope_deg": 10.0, "direction_deg": 400.0},
     r"terrain.direction_deg must be in \[-360, 360\]"),
    ({"kind": "slope", "spacing": 1.0}, "unknown key 'terrain.spacing'"),
    ({"kind": "flat", "slope_deg": 3.0}, "unknown key 'terrain.slope_deg'"),
    ({"kind": "heightmap", "wavelength": 1.0, "amplitude": 0.1},
     r"terrain.spacing must be in \(0, 100\]"),
    ({"kind": "heightmap", "spacing": 0.1}, "a file or dunes"),
    ({"kind": "heightmap", "spacing": 0.1, "file": "h.npy", "wavelength": 1.0,
      "amplitude": 0.1}, "a file or dunes"),
    ({"kind": "heightmap", "spacing": 0.1, "wavelength": -1.0, "amplitude": 0.1},
     r"terrain.wavelength must be in \(0, 1000\]"),
    ({"kind": "heightmap", "spacing": 0.1, "wavelength": 1.0, "amplitude": 11.0},
     r"terrain.amplitude must be in \[0, 10\]"),
    ({"kind": "heightmap", "spacing": 0.1, "file": "missing.npy"}, "no such file"),
    ({"kind": "heightmap", "spacing": 0.1, "file": "h.txt"}, "must end in .npy or .csv"),
])
def test_bad_terrain_tables_name_the_key_and_its_range(table, message, tmp_path):
    with pytest.raises(ValueError, match=message):
        _with_terrain(table, base=tmp_path)


def test_a_heightmap_file_is_read_relative_to_the_scenario_and_keys_the_cache(tmp_path):
    grid = RNG.normal(0.0, 0.01, (6, 5))
    np.savetxt(tmp_path / "ground.csv", grid, delimiter=",")
    np.save(tmp_path / "ground.npy", grid)
    data = to_dict(PROTOTYPE)
    data["terrain"] = {"kind": "heightmap", "spacing": 0.5, "file": "ground.csv"}
    import tomli_w

    (tmp_path / "s.toml").write_text(tomli_w.dumps(data))
    sc = load(tmp_path / "s.toml")
    np.testing.assert_allclose(sc.terrain.heights, grid, rtol=1e-15)
    npy = _with_terrain({"kind": "heightmap", "spacing": 0.5, "file": "ground.npy"},
                        base=tmp_path)
    assert npy.physical_key() == sc.physical_key()  # the same heights, another file
    np.save(tmp_path / "ground.npy", grid + 0.001)
    changed = _with_terrain({"kind": "heightmap", "spacing": 0.5, "file": "ground.npy"},
                            base=tmp_path)
    assert changed.physical_key() != sc.physical_key()  # same name, other heights
    assert sc.sources["terrain.file"] == str(tmp_path / "s.toml")


def test_terrain_is_part_of_the_physical_key_and_flat_keeps_its_table():
    assert PROTOTYPE.physical()["terrain"] == {"kind": "flat"}
    keys = {on(t).physical_key() for t in (Terrain(), slope(5.0), slope(10.0),
                                           slope(10.0, 90.0))}
    assert len(keys) == 4
    again = _with_terrain({"kind": "slope", "slope_deg": 10.0, "direction_deg": 90.0})
    assert again == on(slope(10.0, 90.0))


# --- soil forces on terrain ----------------------------------------------------------------

def _forces_at(scenario, X_WB, V_WB, spins):
    """(F_W, M_W, sinkage) of the soil-force system with fixed inputs."""
    builder = DiagramBuilder()
    parts, _ = add_rover_plant(builder, scenario, time_step=0.0)
    system = ScrewSoilForces(parts.plant, parts.screws, parts.screw_params, scenario)
    ctx = fixed_inputs(parts, system, X_WB, V_WB, spins)
    S = system.slices
    system.set_soil_state(ctx, trench=RNG.uniform(0.0, 0.004, (2, S)),
                          held=RNG.uniform(-0.004, 0.004, (2, 2, S)))
    st = system.soil_state(ctx)
    return st.F_W, st.M_W, st.sinkage


def _random_state():
    from pydrake.math import RollPitchYaw

    X = RigidTransform(RollPitchYaw(*RNG.uniform(-0.05, 0.05, 2), RNG.uniform(-3, 3)),
                       [*RNG.uniform(-1, 1, 2), 0.091 + RNG.uniform(-0.004, 0.004)])
    V = np.concatenate([RNG.normal(0, 0.2, 3), RNG.normal(0, 0.05, 3)])
    return X, V, RNG.uniform(-6, 6, 2)


def test_flat_forces_equal_the_general_terrain_path_on_a_level_slope():
    """The flat fast path (the code before terrain) and the general path with the normal
    (0, 0, 1) agree to rounding, on random states."""
    for _ in range(10):
        X, V, spins = _random_state()
        seed = RNG.bit_generator.state
        F0, M0, h0 = _forces_at(PROTOTYPE, X, V, spins)
        RNG.bit_generator.state = seed  # the same trench state
        F1, M1, h1 = _forces_at(on(slope(0.0)), X, V, spins)
        np.testing.assert_allclose(F1, F0, rtol=1e-12, atol=1e-12 * np.abs(F0).max())
        np.testing.assert_allclose(M1, M0, rtol=1e-12, atol=1e-12 * np.abs(M0).max())
        np.testing.assert_allclose(h1, h0, rtol=0, atol=1e-15)


@pytest.mark.parametrize("deg, direction", [(10.0, 0.0), (25.0, 120.0)])
def test_on_a_slope_the_forces_are_the_flat_ones_rotated_with_the_rover(deg, direction):
    """A slope is flat ground turned: the rover's pose and velocity turned by the rotation
    R that takes z to the slope's normal (about the level line through the origin) give
    the flat forces turned by R (the frame U, the sinkage along the normal and the wrench
    all follow the surface)."""
    psi = math.radians(direction)
    R = (RotationMatrix.MakeZRotation(psi) @ RotationMatrix.MakeYRotation(-math.radians(deg))
         @ RotationMatrix.MakeZRotation(-psi))
    np.testing.assert_allclose(R.matrix()[:, 2], normal(slope(deg, direction), 0.0, 0.0),
                               atol=1e-15)
    for _ in range(8):
        X, V, spins = _random_state()
        seed = RNG.bit_generator.state
        F0, M0, h0 = _forces_at(PROTOTYPE, X, V, spins)
        RNG.bit_generator.state = seed
        X1 = RigidTransform(R) @ X
        V1 = np.concatenate([R.multiply(V[:3]), R.multiply(V[3:])])
        F1, M1, h1 = _forces_at(on(slope(deg, direction)), X1, V1, spins)
        Rm = R.matrix()
        assert np.abs(F0).max() > 1.0  # the rover is in the soil
        np.testing.assert_allclose(F1, F0 @ Rm.T, atol=1e-9 * np.abs(F0).max())
        np.testing.assert_allclose(M1, M0 @ Rm.T, atol=1e-9 * np.abs(M0).max())
        np.testing.assert_allclose(h1, h0, atol=1e-12)


def test_the_rover_is_set_down_on_the_slope_at_its_static_sinkage():
    sc = on(slope(12.0, 30.0))
    rd = build_rover_diagram(sc)
    h0 = rest_sinkage(rd, (0.4, -0.2))
    assert h0 < rest_sinkage(build_rover_diagram(PROTOTYPE))  # the normal load is less
    X = resting_pose(rd, 0.4, -0.2, math.radians(75.0), h0)
    np.testing.assert_allclose(X.rotation().matrix()[:, 2], normal(sc.terrain, 0.4, -0.2),
                               atol=1e-14)
    lay = rd.rover.layout
    xi = rd.forces.slice_offsets()
    for side in SIDES:
        p_WSo = X.multiply(lay.screw_offsets[side])
        p_WQ = p_WSo + np.outer(xi, X.rotation().matrix()[:, 0])
        np.testing.assert_allclose(sinkage(sc.terrain, p_WQ, lay.screw_radius), h0,
                                   atol=1e-12)
    heading = X.rotation().matrix()[:, 0]
    assert math.degrees(math.atan2(heading[1], heading[0])) == pytest.approx(75.0, abs=1e-9)


# --- behaviour on slopes (Drake runs) -------------------------------------------------------

def _uphill(result, deg):
    return float(result.pose[-1, 0] - result.pose[0, 0]) / math.cos(math.radians(deg))


def test_at_rest_on_a_gentle_slope_the_held_shear_holds_the_rover():
    """Screws held at zero speed on 5 deg (the still soil holds it up to 32.5 deg), headed
    uphill: the rover is set down with the held shear carrying the weight along the
    slope, settles (measured 0.42 mm, the normal load shifting in the first second) and
    then stays put, for any v_eps (the viscous creep of the regularised shear alone was
    6.2 mm in 60 s at 3 mm/s, and scaled with v_eps)."""
    for v_eps in (3e-3, 1e-2):
        sc = on(slope(5.0))
        sc = replace(sc, interaction=replace(sc.interaction, v_eps=v_eps))
        result = simulate((0.0, 0.0), 60.0, scenario=sc, log_period=1.0)
        moved = np.linalg.norm(result.pose[:, :3] - result.pose[0, :3], axis=1)
        assert moved[-1] <= 1e-3, v_eps
        k = int(np.argmax(result.t >= 10.0))
        assert abs(moved[-1] - moved[k]) < 2e-5, v_eps  # no creep after the settling


@pytest.mark.parametrize("deg, direction, yaw", [(10.0, 0.0, 0.0), (15.0, 90.0, 0.7)])
def test_set_down_on_a_slope_the_held_shear_balances_the_weight_along_it(deg, direction, yaw):
    """``set_down`` finds the held shear with which each unit's soil force in the tangent
    plane carries the unit's share of the weight along the slope (to 1e-9 of the weight),
    for any heading; on a slope steeper than the still soil holds it leaves none."""
    from systems.plant import build_rover_diagram
    from systems.simulation import rest_sinkage, resting_pose, set_down

    for angle, holds in ((deg, True), (40.0, False)):
        sc = on(slope(angle, direction))
        rd = build_rover_diagram(sc)
        context = rd.diagram.CreateDefaultContext()
        plant_context = rd.plant.GetMyMutableContextFromRoot(context)
        X_WB = resting_pose(rd, 0.0, 0.0, yaw, rest_sinkage(rd))
        rd.rover.floating_joint.SetPose(plant_context, X_WB)
        set_down(rd, context, X_WB)
        forces = rd.forces.GetMyContextFromRoot(context)
        held = rd.forces.held_shear(forces)
        n = normal(sc.terrain, 0.0, 0.0)
        weight = np.array([0.0, 0.0, -sc.weight_per_unit])
        F = rd.forces.soil_state(forces).F_W.sum(axis=1) + weight  # (2, 3) per unit
        tangential = F - np.outer(F @ n, n)
        if holds:
            assert np.abs(held).max() > 1e-4  # [m]: it takes a held shear
            assert np.abs(tangential).max() < 1e-8 * sc.weight_per_unit
        else:
            assert np.all(held == 0.0)


def test_side_on_to_a_gentle_slope_the_held_screws_roll_as_the_speed_loop_yields():
    """Side-on to 5 deg the load turns the held screws: the motors' proportional speed loop
    holds a torque T only at a speed error T / gain, so the rover rolls downhill by an
    amount inversely proportional to the gain, not by the soil (measured 31.3, 5.1 and
    0.76 mm in 60 s at gains 5, 50 and 500 N m s/rad)."""
    moved = {}
    for gain in (5.0, 500.0):
        vehicle = replace(PROTOTYPE.vehicle, motor=replace(PROTOTYPE.vehicle.motor, gain=gain))
        sc = replace(on(slope(5.0)), vehicle=vehicle)
        r = simulate((0.0, 0.0), 60.0, scenario=sc, log_period=1.0,
                     initial_yaw=math.radians(90.0))
        moved[gain] = float(np.linalg.norm(r.pose[-1, :3] - r.pose[0, :3]))
    assert moved[5.0] > 0.01
    assert moved[500.0] < 1e-3


def test_set_down_unsheared_the_rover_slides_until_its_held_shear_holds_it(monkeypatch):
    """Set down with no held shear (the soil has not yet taken the slope's load) on 5 deg,
    the rover slides until the held shear it builds carries the load: less in each later
    interval (measured 0.77, 1.09, 1.89, 2.35 mm at 5, 10, 30, 60 s)."""
    from systems.forces import ScrewSoilForces

    monkeypatch.setattr(ScrewSoilForces, "hold", lambda self, context, weight, normal: False)
    result = simulate((0.0, 0.0), 60.0, scenario=on(slope(5.0)), log_period=1.0)
    moved = np.linalg.norm(result.pose[:, :3] - result.pose[0, :3], axis=1)
    at = np.array([moved[int(np.argmin(abs(result.t - t)))] for t in range(0, 61, 10)])
    gains = np.diff(at)  # per 10 s: measured 1.09, 0.48, 0.32, 0.22, 0.15, 0.10 mm
    assert 1e-3 < at[-1] < 4e-3
    assert np.all(gains[1:] < 0.8 * gains[:-1])  # slowing down: it is being held


def test_straight_up_a_10_degree_slope_is_slower_with_more_slip_than_on_flat_ground():
    speeds = mode_speeds("counter-rotate", PROTOTYPE)
    flat = simulate(speeds, 20.0, scenario=PROTOTYPE)
    up = simulate(speeds, 20.0, scenario=on(slope(10.0)))
    k = int(np.argmax(flat.t >= 10.0))  # the second half, after the start-up
    v_flat = (flat.pose[-1, 0] - flat.pose[k, 0]) / (flat.t[-1] - flat.t[k])
    v_up = ((up.pose[-1, 0] - up.pose[k, 0]) / math.cos(math.radians(10.0))
            / (up.t[-1] - up.t[k]))
    s_flat, s_up = flat.logs["slip"][:, k:].mean(), up.logs["slip"][:, k:].mean()
    assert not up.events and not flat.events
    assert 0.0 < v_up < 0.9 * v_flat  # measured 22.1 and 25.9 mm/s
    assert s_up > s_flat + 0.08  # measured 0.215 and 0.085
    # it climbs along the slope, nose up with it: the height gained is the slope's over
    # the way uphill, less the deeper sinkage of the slip (measured 91 %); the weight
    # shifted to the rear slices digs them deeper (pitch measured 11.8 deg nose up)
    rise = up.pose[-1, 2] - up.pose[0, 2]
    assert 0.85 < rise / (math.tan(math.radians(10.0)) * (up.pose[-1, 0] - up.pose[0, 0])) < 1
    assert -math.radians(13.0) < up.pose[-1, 4] < -math.radians(10.0)


def test_rolling_across_the_slope_the_rover_drifts_downhill():
    """Co-rotating screws roll the rover sideways (-y) along the contour; with the uphill
    towards +x or -x it drifts downhill by more than on flat ground, mirror-wise (measured
    x drift -0.063 and +0.012 m against -0.027 m on flat ground)."""
    speeds = mode_speeds("co-rotate", PROTOTYPE)
    dx = {}
    for name, terrain in (("flat", Terrain()), ("up+x", slope(15.0, 0.0)),
                          ("up-x", slope(15.0, 180.0))):
        r = simulate(speeds, 15.0, scenario=on(terrain))
        assert not r.events
        dx[name] = float(r.pose[-1, 0] - r.pose[0, 0])
        assert r.pose[-1, 1] < -1.0  # it rolls along the contour
    assert dx["up+x"] < dx["flat"] - 0.03  # downhill is -x
    assert dx["up-x"] > dx["flat"] + 0.03  # downhill is +x


def test_a_dune_field_run_stays_finite_and_ends_with_sinkage_and_pose_in_band():
    """Counter-rotating 40 s across dunes of 1 m wavelength and 25 mm amplitude (slopes to
    9 deg): measured x 0.98 m, slice-mean sinkage 8.6-14.1 mm (8.7 mm at rest on flat
    ground), pitch within 1.4 deg of the surface's, body origin 84-93 mm above it (91 mm
    at rest on flat ground), no roll or yaw."""
    terrain = Terrain(kind="heightmap", spacing=0.05, wavelength=1.0, amplitude=0.025,
                      direction_deg=0.0, size=6.0)
    sc = on(terrain)
    r = simulate(mode_speeds("counter-rotate", sc), 40.0, scenario=sc)
    assert np.all(np.isfinite(r.state)) and not r.events
    x = r.pose[:, 0]
    assert 0.8 < x[-1] < 1.2  # it crosses a wavelength, about as far as on flat ground
    h = r.logs["mean_sinkage"]
    assert np.all((h > 0.006) & (h < 0.02))
    above = r.pose[:, 2] - height(terrain, x, r.pose[:, 1])
    assert np.all((above > 0.075) & (above < 0.095))
    pitch_surface = -np.arctan(np.gradient(height(terrain, x, 0.0), x))
    assert np.max(np.abs(r.pose[:, 4] - pitch_surface)) < math.radians(3.0)
    assert np.max(np.abs(r.pose[:, [3, 5]])) < math.radians(0.1)  # symmetric: no roll, yaw


# --- the slope rig -------------------------------------------------------------------------

@pytest.mark.parametrize("argv, message", [
    (["--tolerance", "0"], r"--tolerance must be in [0.05, 10] deg, got 0.0"),
    (["--tolerance", "nan"], r"--tolerance must be in [0.05, 10] deg, got nan"),
    (["--duration", "-1"], "--duration must be in (0, 3600] s, got -1.0"),
    (["--plot", "out.txt"], "--plot must end in .png"),
    (["--scenario", "nowhere"], "scenario must be a preset"),
])
def test_slope_command_rejects_bad_input_in_one_line(argv, message, capsys):
    assert main(["slope", *argv]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


def test_climbable_slope_rejects_a_bad_bracket_or_mode():
    from systems.rigs import climbable_slope

    with pytest.raises(ValueError, match="climbable_slope.mode must be one of climb, cross"):
        climbable_slope(PROTOTYPE, "descend")
    with pytest.raises(ValueError, match=r"climbable_slope.hi_deg must be in \[0, 45\)"):
        climbable_slope(PROTOTYPE, hi_deg=50.0)
    with pytest.raises(ValueError, match="hi_deg must exceed lo_deg"):
        climbable_slope(PROTOTYPE, lo_deg=20.0, hi_deg=10.0)


@pytest.mark.slow
def test_the_climbable_slope_is_bracketed_climbable_below_and_not_above():
    """The bisection's answer re-checked by fresh runs: the returned angle passes, the
    angle plus the tolerance fails; and the trials agree with the monotone picture."""
    from systems.rigs import _trial, climbable_slope

    res = climbable_slope(PROTOTYPE, "climb", hi_deg=30.0, tolerance_deg=1.0)
    assert 10.0 < res.angle_deg < 30.0 and res.failed_deg - res.angle_deg <= 1.0
    speeds = mode_speeds("counter-rotate", PROTOTYPE)
    args = (speeds, res.duration, res.ideal_speed, 0.1, 15.0)
    assert _trial(PROTOTYPE, "climb", res.angle_deg, *args).ok
    assert not _trial(PROTOTYPE, "climb", res.angle_deg + res.tolerance_deg, *args).ok
    passed = [t.slope_deg for t in res.trials if t.ok]
    failed = [t.slope_deg for t in res.trials if not t.ok]
    assert max(passed) < min(failed)


def test_the_drawn_terrain_mesh_lies_on_the_surface():
    from rover.terrain import mesh

    terrain = Terrain(kind="heightmap", spacing=0.1, wavelength=1.5, amplitude=0.05,
                      direction_deg=30.0, size=4.0)
    vertices, faces = mesh(terrain, (0.3, -0.2), 1.0, cells=10)
    assert vertices.shape == (3, 121) and faces.shape == (3, 200)
    assert faces.min() == 0 and faces.max() == 120
    np.testing.assert_allclose(vertices[2], height(terrain, vertices[0], vertices[1]))
    # every triangle faces up (counter-clockwise seen from above), none degenerate
    a, b, c = (vertices[:, faces[k]] for k in range(3))
    up = np.cross((b - a).T, (c - a).T)[:, 2]
    assert np.all(up > 0.0)


def test_beyond_its_grid_a_heightmap_continues_level_from_its_edge():
    terrain = Terrain(kind="heightmap", spacing=0.5, wavelength=3.0, amplitude=0.2,
                      direction_deg=45.0, size=4.0)  # nodes at -2 .. 2 m
    edge = height(terrain, 2.0, np.linspace(-1.5, 1.5, 7))
    np.testing.assert_allclose(height(terrain, 7.0, np.linspace(-1.5, 1.5, 7)), edge)
    n = normal(terrain, 7.0, 0.3)
    assert n[0] == 0.0 and n[2] > 0.9  # no slope across the edge line, the one along it


@pytest.mark.slow
def test_slope_command_for_the_large_vehicle_prints_the_bracket_and_plots(tmp_path, capsys):
    import json

    png = tmp_path / "slope.png"
    assert main(["slope", "--scenario", "large", "--mode", "climb", "--tolerance", "2",
                 "--json", "--plot", str(png)]) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["command"] == "slope" and data["parameters"]["scenario"] == "large"
    (res,) = data["results"]
    assert res["mode"] == "climb" and 15.0 < res["climbable_deg"] < 30.0  # 22.8 at 0.5 deg
    assert 0.0 < res["failed_deg"] - res["climbable_deg"] <= 2.0
    assert len(res["trials"]) == err.count("[slope] climb")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
