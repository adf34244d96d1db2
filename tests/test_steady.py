"""The quasi-steady map: equilibria of the planar dynamics, spline fidelity, symmetry."""

import casadi as cs
import numpy as np
import pytest

from planning import build
from planning.build import planar_model
from planning.steady import SteadyMap, grid, grid_neighbours, steady_states
from rover.files import cache_dir


@pytest.fixture(scope="module")
def model():
    return planar_model()


@pytest.fixture(scope="module")
def steady(model):
    return model.steady_map()


@pytest.fixture(scope="module")
def fresh(model):
    """Steady states at 2000 random screw speeds, none of them a grid node."""
    rng = np.random.default_rng(7)
    wl, wr = rng.uniform(-6.0, 6.0, (2, 2000))
    v = steady_states(model, wl, wr)
    units = model.units([np.zeros_like(wl)] * 3 + [*v, wl, wr])
    return wl, wr, np.vstack([v, np.sqrt(np.stack(units.slip_sinkage_sq))])


def test_steady_states_are_equilibria_of_the_planar_dynamics(model, fresh):
    wl, wr, out = fresh
    xdot = model.rhs([np.zeros_like(wl)] * 3 + [out[0], out[1], out[2], wl, wr],
                     np.zeros((2, wl.size)))
    assert np.abs(xdot[3:5]).max() < 1e-9  # m/s^2
    assert np.abs(xdot[5]).max() < 1e-8  # rad/s^2


def test_steady_state_agrees_with_integrating_the_dynamics(model):
    """At (3, -3) rad/s (straight) and (2, 5) rad/s, after 4 s at constant speeds."""
    for speeds in ((3.0, -3.0), (2.0, 5.0)):
        x = model.simulate([0.0, 0.5, 4.0], [(0.0, 0.0), speeds, speeds])[-1]
        v = steady_states(model, [speeds[0]], [speeds[1]])[:, 0]
        np.testing.assert_allclose(x[3:6], v, atol=1e-8)


@pytest.mark.slow
def test_restart_from_a_neighbour_finds_the_same_steady_states():
    """On a 7 x 7 block of the large preset's grid where most states stall from rest (one
    screw near standstill), restarting them from converged neighbours gives the states that
    switched evolution relaxation alone finds."""
    model = planar_model("large")
    nodes = grid(3.0)
    wl, wr = (a.ravel() for a in np.meshgrid(nodes[21:28], nodes[:7], indexing="ij"))
    v = steady_states(model, wl, wr, neighbours=grid_neighbours(7))
    np.testing.assert_allclose(v, steady_states(model, wl, wr), rtol=0, atol=1e-11)


def test_spline_interpolates_the_nodes_and_casadi_agrees(model, steady):
    nodes = grid(steady.limit)[::6]
    wl, wr = (a.ravel() for a in np.meshgrid(nodes, nodes, indexing="ij"))
    v = steady_states(model, wl, wr)
    np.testing.assert_allclose(steady.evaluate(wl, wr)[0:3], v, atol=1e-12)
    rng = np.random.default_rng(3)
    w = rng.uniform(-6.0, 6.0, (2, 500))
    np.testing.assert_allclose(np.array(steady.function.map(500)(w)), steady.evaluate(*w),
                               atol=1e-14)


def _with_derivatives(f):
    """(omega, lam) -> (f, df/domega, d^2(lam . f)/domega^2) through CasADi's AD of f."""
    x, lam = cs.MX.sym("x", 2), cs.MX.sym("lam", 5)
    y = f(x)
    return cs.Function("d", [x, lam],
                       [y, cs.jacobian(y, x), cs.hessian(cs.dot(lam, y), x)[0]])


def test_c_map_derivatives_agree_with_casadis_spline(steady):
    """The C external's hand-written first and second derivatives equal CasADi's own
    derivatives of the same spline (Function.bspline): at random speeds, on the nodes (cell
    edges) and just outside the table, where IPOPT's relaxed bounds may put the speeds."""
    assert steady.function.class_name() == "External"
    ext, ref = _with_derivatives(steady.function), _with_derivatives(steady.bspline())
    rng = np.random.default_rng(11)
    nodes = grid(steady.limit)
    speeds = np.vstack([rng.uniform(-6.0, 6.0, (200, 2)), np.column_stack([nodes, nodes[::-1]]),
                        [[6.0 + 1e-7, -6.0 - 1e-7], [-6.0 - 1e-7, 6.0 + 1e-7]]])
    for w in speeds:
        lam = rng.normal(size=5)
        for a, b in zip(ext(w, lam), ref(w, lam), strict=True):
            np.testing.assert_allclose(np.array(a), np.array(b), rtol=1e-12, atol=1e-14)


def test_c_map_reports_a_speed_that_is_not_a_number(steady):
    with pytest.raises(RuntimeError, match="Evaluation failed"):
        steady.function(np.array([np.nan, 0.0]))


def test_without_a_compiler_the_map_is_casadis_spline(steady, monkeypatch):
    monkeypatch.setattr("planning.compiled.shutil.which", lambda name: None)
    bare = SteadyMap(limit=steady.limit, control=steady.control)
    assert bare.function.class_name() != "External"
    w = np.random.default_rng(2).uniform(-6.0, 6.0, (2, 100))
    np.testing.assert_allclose(np.array(bare.function.map(100)(w)), steady.evaluate(*w),
                               atol=1e-14)


def test_spline_fidelity_between_the_nodes(steady, fresh):
    """Against steady states off the grid: velocities within 1.5 % of their peak at worst
    (measured 0.17, 0.80, 0.93 % for v_x, v_y, yaw rate; RMS 0.02, 0.04, 0.07 %), the RMS
    slip sinkage within 10 % of its peak (measured 6.1-6.2 %, where a unit's screw speed
    crosses zero and its slip jumps within a few v_eps; RMS 0.6 %). The worst velocities
    are at fast co-rotation, near the table's corners, where the nodes are 0.41 rad/s apart;
    on the uniform grid of 0.25 rad/s they were where one screw turns at 0.35-0.42 rad/s
    (0.33, 0.38, 1.13 %), its blade under the regularisation's knee, and the sinkage's 12 %
    off."""
    wl, wr, ref = fresh
    err = np.abs(steady.evaluate(wl, wr) - ref)
    peak = np.abs(ref).max(axis=1)
    assert np.all(err[0:3].max(axis=1) < 0.015 * peak[0:3])
    assert np.all(np.sqrt(np.mean(err[0:3] ** 2, axis=1)) < 1.5e-3 * peak[0:3])
    assert np.all(err[3:5].max(axis=1) < 0.1 * peak[3:5])
    assert np.all(np.sqrt(np.mean(err[3:5] ** 2, axis=1)) < 0.01 * peak[3:5])


def test_mirror_symmetry(steady):
    """The rover's mirror image in its x-z plane swaps the sides and the hands: speeds
    (w_L, w_R) -> (-w_R, -w_L) give (v_x, -v_y, -r) and swapped sinkage."""
    rng = np.random.default_rng(5)
    wl, wr = rng.uniform(-6.0, 6.0, (2, 300))
    a, b = steady.evaluate(wl, wr), steady.evaluate(-wr, -wl)
    np.testing.assert_allclose(b[[0, 1, 2, 3, 4]] * np.array([1, -1, -1, 1, 1])[:, None],
                               a[[0, 1, 2, 4, 3]], atol=1e-9)


def test_at_rest_nothing_moves_or_digs(steady):
    """Still screws: no motion, and no slip sinkage beyond the surrogate's rounded onset of
    the dig (0.009 mm)."""
    out = steady.evaluate(0.0, 0.0)
    np.testing.assert_allclose(out[0:3], 0.0, atol=1e-12)
    assert np.all(out[3:5] < 1e-5)


def test_speeds_outside_the_table_are_refused(steady):
    with pytest.raises(ValueError, match=r"omega_right must be within \[-6, 6\] rad/s"):
        steady.evaluate(1.0, 6.5)


def test_disk_cache_returns_the_same_map(model, steady, tmp_path, monkeypatch):
    """planning.build tabulates the map once, writes it to the disk cache under the
    scenario's physical key, and a fresh process (here: an emptied in-process cache) reads
    it back unchanged and silently; within a process the model is one object."""
    assert planar_model() is model
    key = model.scenario.physical_key()
    surrogate_file = cache_dir() / f"surrogate-{key}.json"
    assert surrogate_file.is_file()
    monkeypatch.setenv("SCREW_ROVER_CACHE", str(tmp_path))
    for part in (surrogate_file, surrogate_file.with_name(surrogate_file.name + ".sha256")):
        (tmp_path / part.name).write_bytes(part.read_bytes())  # skip the fit
    monkeypatch.setattr(build, "_MODELS", {})
    said = []
    first = planar_model(progress=said.append)
    assert any("tabulating" in line for line in said)
    assert not any("fitting" in line for line in said)
    assert [p.name for p in tmp_path.glob("steady-*.npy")] == [f"steady-{key}.npy"]
    monkeypatch.setattr(build, "_MODELS", {})
    said.clear()
    again = planar_model(progress=said.append)
    assert not said  # read back, nothing built
    np.testing.assert_array_equal(first.steady_map().control, again.steady_map().control)
    np.testing.assert_array_equal(first.steady_map().control, steady.control)
