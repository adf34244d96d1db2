"""The planner's traction surrogate against the full consistent model (docs/planner.md)."""

from dataclasses import replace

import casadi as cs
import numpy as np
import pytest

from planning.build import planar_model
from planning.fit_surrogate import fit_ellipse_arc, sample_envelope
from planning.surrogate import Coefficients, Envelope
from rover.params import (
    G_EARTH,
    PAPER_SOIL,
    PROTOTYPE_SCREW,
    SOILS,
)
from rover.scenario import resolve, with_soil
from rover.traction import balanced_wrench, screw_wrench, static_sinkage

FIDELITY = 0.03  # largest force error as a fraction of the peak |force| (issue 4)
PROTOTYPE = resolve("prototype")


@pytest.fixture(scope="module")
def surrogate():
    return planar_model().surrogate


@pytest.fixture(scope="module")
def fresh(surrogate):
    """Fresh random states (a seed the fit does not use) and the balanced full model."""
    c = surrogate.coefficients
    states = sample_envelope(3000, np.random.default_rng(20261213), c.envelope)
    return states, balanced_wrench(c.screw, c.soil, c.interaction, c.load, c.gravity, *states)


def test_prototype_fit_is_for_the_prototype_and_within_tolerance(surrogate):
    c = surrogate.coefficients
    assert c.screw == PROTOTYPE_SCREW
    assert (c.soil, c.interaction) == (PAPER_SOIL, PROTOTYPE.interaction)
    assert c.load == pytest.approx(PROTOTYPE.weight_per_unit)
    assert c.gravity == G_EARTH
    assert c.envelope == Envelope.for_vehicle(PROTOTYPE.vehicle)
    assert c.fidelity["max_force_error_fraction"] <= FIDELITY
    # another soil is another physical content, so another fit (another cache key)
    dry = with_soil(PROTOTYPE, **{k: getattr(SOILS["dry_sand"], k)
                                  for k in ("n", "k_c", "k_phi", "c", "phi_deg", "K")})
    assert dry.physical_key() != PROTOTYPE.physical_key()
    assert with_soil(PROTOTYPE, name="renamed").physical_key() == PROTOTYPE.physical_key()


def test_balanced_reference_carries_the_load():
    load = PROTOTYPE.weight_per_unit
    v = np.array([0.0, 0.02, -0.01])
    w = balanced_wrench(PROTOTYPE_SCREW, PAPER_SOIL, PROTOTYPE.interaction, load, G_EARTH, v,
                        0.5 * v, [0.0, 3.0, -2.0])
    np.testing.assert_allclose(w.fz, load, rtol=1e-9)
    h_rest = static_sinkage(PROTOTYPE_SCREW, PAPER_SOIL, PROTOTYPE.interaction, load)
    assert w.sinkage[0] == pytest.approx(h_rest, abs=1e-9)


def test_forces_within_three_percent_of_peak_on_fresh_states(surrogate, fresh):
    states, ref = fresh
    out = surrogate.planar(*states)
    peak = max(np.abs(ref.fx).max(), np.abs(ref.fy).max())
    assert peak > 10.0  # the envelope reaches full thrust
    assert np.abs(out.fx - ref.fx).max() <= FIDELITY * peak
    assert np.abs(out.fy - ref.fy).max() <= FIDELITY * peak
    assert np.abs(out.mz - ref.mz).max() <= FIDELITY * np.abs(ref.mz).max()


def test_sinkages_follow_the_model(surrogate, fresh):
    states, ref = fresh
    out = surrogate.planar(*states)
    c4 = surrogate.coefficients.interaction.c4
    assert np.abs(out.slip_sinkage - ref.trench_target).max() <= FIDELITY * c4
    assert np.abs(out.bearing_sinkage - ref.bearing_sinkage).max() <= 0.5e-3
    assert ref.trench_target.max() > 0.9 * c4  # full dig is in the envelope


def test_sinistral_unit_matches_the_model(surrogate, fresh):
    states, _ = fresh
    states = states[:, :600]
    c = surrogate.coefficients
    ref = balanced_wrench(c.screw.mirrored(), c.soil, c.interaction, c.load, c.gravity,
                          *states)
    out = surrogate.planar(*states, hand="sinistral")
    peak = max(np.abs(ref.fx).max(), np.abs(ref.fy).max())
    assert np.abs(out.fx - ref.fx).max() <= FIDELITY * peak
    assert np.abs(out.fy - ref.fy).max() <= FIDELITY * peak


def test_numpy_and_casadi_are_one_code_path(surrogate):
    v = cs.SX.sym("v", 3)
    w = surrogate.planar(v[0], v[1], v[2], "sinistral")
    f = cs.Function("f", [v], [cs.vertcat(w.fx, w.fy, w.mz, w.slip_sinkage)])
    states = sample_envelope(50, np.random.default_rng(1), surrogate.coefficients.envelope)
    num = surrogate.planar(*states, hand="sinistral")
    sym = np.array(f.map(states.shape[1])(states))
    np.testing.assert_allclose(sym, np.stack([num.fx, num.fy, num.mz, num.slip_sinkage]),
                               rtol=1e-12, atol=1e-12)


def test_smooth_and_finite_at_rest(surrogate):
    v = cs.SX.sym("v", 3)
    w = surrogate.planar(v[0], v[1], v[2])
    out = cs.vertcat(w.fx, w.fy, w.mz, w.slip_sinkage)
    hess = cs.Function("h", [v], [cs.jacobian(out, v), cs.hessian(w.slip_sinkage, v)[0]])
    for point in ([0.0, 0.0, 0.0], [1e-6, -1e-6, 1e-6], [0.03, 0.0, 3.0]):
        jac, h = (np.array(m) for m in hess(point))
        assert np.all(np.isfinite(jac)) and np.all(np.isfinite(h))
    zero = surrogate.planar(0.0, 0.0, 0.0)
    assert abs(zero.fx) < 1e-9 and abs(zero.fy) < 1e-9
    assert abs(zero.slip_sinkage) < 2e-5  # the rounded onset of digging: < 0.02 mm


def test_coefficients_round_trip(tmp_path, surrogate):
    path = tmp_path / "coef.json"
    path.write_text(surrogate.coefficients.to_json_text())
    assert Coefficients.from_json(path) == surrogate.coefficients


def test_ellipse_arc_polynomial_matches_quadrature():
    coef = fit_ellipse_arc(PROTOTYPE_SCREW)
    theta = np.linspace(0.0, 1.0, 11)
    se = np.sin(PROTOTYPE_SCREW.eta_tip)
    fine = np.linspace(0.0, theta[:, None], 4001, axis=1)[..., 0]
    speed = PROTOTYPE_SCREW.r * np.sqrt(np.cos(fine) ** 2 / se**2 + np.sin(fine) ** 2)
    arc = np.trapezoid(speed, fine, axis=1)
    poly = sum(a * theta ** (2 * k + 1) for k, a in enumerate(coef))
    np.testing.assert_allclose(poly, arc, atol=1e-6)


def test_bad_input(surrogate):
    with pytest.raises(ValueError, match="hand"):
        surrogate.planar(0.0, 0.0, 0.0, hand="left")
    with pytest.raises(ValueError, match=r"Coefficients\.load must be in \(0, 1e\+07\]"):
        replace(surrogate.coefficients, load=-1.0)
    with pytest.raises(ValueError, match=r"Envelope\.v_x must be in \(0, 10000\]"):
        replace(surrogate.coefficients.envelope, v_x=0.0)


def test_surrogate_matches_full_model_at_the_static_sinkage(surrogate):
    """A still unit: the surrogate's bearing sinkage is the model's static sinkage."""
    c = surrogate.coefficients
    h = static_sinkage(c.screw, c.soil, c.interaction, c.load, gravity=c.gravity)
    out = surrogate.planar(0.0, 0.0, 0.0)
    assert float(out.bearing_sinkage) == pytest.approx(h, abs=0.3e-3)
    ref = screw_wrench(c.screw, c.soil, c.interaction, 0.0, 0.0, 0.0, 0.0, h,
                       gravity=c.gravity)
    assert float(ref.fz) == pytest.approx(c.load, rel=1e-6)
