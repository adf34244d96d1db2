"""Fit the planner's traction surrogate to the consistent model and report its fidelity.

:func:`fit` fits the surrogate of a scenario's unit (:mod:`planning.build` calls it on
demand and caches the result). The reference is :func:`rover.traction.screw_wrench`
(``excavation=True``) at the unit's vertical
balance: for each state the geometric sinkage h is found such that f_z = load
(:func:`rover.traction.balanced_wrench`), which is what the Drake rover settles to.

What is fitted (docs/planner.md, "Surrogate"):

1. the odd polynomial of the shearing-ellipse arc length (Eq. 17), by least squares;
2. the surrogate's own static bearing sinkage (its still unit carries the load), bisection;
3. the exponent of the load-sinkage law that closes the vertical balance, by a golden-section
   search on the RMS error of the bearing sinkage over the training states.

The fit is then checked against the full model on fresh states: its largest force error, as a
fraction of the peak force, is reported and must be within :data:`TOLERANCE`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from planning.surrogate import Coefficients, Envelope, Smoothing, Surrogate
from rover.params import Screw
from rover.scenario import Scenario
from rover.traction import balanced_wrench

TOLERANCE = 0.03  # largest force error of an accepted fit, fraction of the peak force [-]
ARC_DEGREE = 6  # terms of the odd arc-length polynomial (theta^1 ... theta^11)
ARC_RANGE = 1.2  # |theta| range of the arc-length fit [rad] (theta_f < 1 rad up to h_b = 0.6 r)


def sample_envelope(n: int, rng: np.random.Generator, envelope: Envelope,
                    near_zero: float = 0.4) -> np.ndarray:
    """States (3, n) = (v_x, v_y, omega) in the envelope box.

    A fraction ``near_zero`` has log-uniform magnitudes (1e-4 to 1 of the range), so that the
    steep region around rest, of width v_eps, is sampled as well as the bulk.
    """
    lim = np.array([envelope.v_x, envelope.v_y, envelope.omega])[:, None]
    u = rng.uniform(-1.0, 1.0, (3, n))
    small = rng.random(n) < near_zero
    log_mag = np.sign(u) * 10.0 ** rng.uniform(-4.0, 0.0, (3, n))
    return lim * np.where(small, log_mag, u)


def fit_ellipse_arc(screw: Screw, degree: int = ARC_DEGREE) -> tuple[float, ...]:
    """Odd polynomial sum_k a_k theta^(2k+1) for int_0^theta r sqrt(cos^2/se^2 + sin^2)."""
    se = math.sin(screw.eta_tip)
    theta = np.linspace(0.0, ARC_RANGE, 2001)
    speed = screw.r * np.sqrt(np.cos(theta) ** 2 / se**2 + np.sin(theta) ** 2)
    arc = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(theta))])
    basis = np.stack([theta ** (2 * k + 1) for k in range(degree)], axis=1)
    coef, *_ = np.linalg.lstsq(basis, arc, rcond=None)
    return tuple(float(a) for a in coef)


def surrogate_static_sinkage(coefficients: Coefficients) -> float:
    """Bearing sinkage at which the surrogate's still unit carries the load [m]."""
    sur = Surrogate(coefficients)
    lo, hi = 0.0, coefficients.screw.r
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if sur.still_vertical_force(mid) < coefficients.load else (lo, mid)
    return 0.5 * (lo + hi)


def fidelity(surrogate: Surrogate, states: np.ndarray, hand: str = "dextral") -> dict:
    """Errors of the surrogate against the balanced full model on ``states`` (3, n).

    Returns the max and RMS |error| of fx, fy [N], mz [N m], the slip sinkage (against the
    model's ``trench_target``) and the bearing sinkage [m], the peak |force| of the reference
    (largest |fx| or |fy|), and the largest force error as a fraction of that peak.
    """
    c = surrogate.coefficients
    screw = replace(c.screw, hand=hand)
    ref = balanced_wrench(screw, c.soil, c.interaction, c.load, c.gravity, *states)
    sur = surrogate.planar(*states, hand=hand)
    errors = {
        "fx": np.abs(sur.fx - ref.fx), "fy": np.abs(sur.fy - ref.fy),
        "mz": np.abs(sur.mz - ref.mz),
        "slip_sinkage": np.abs(sur.slip_sinkage - ref.trench_target),
        "bearing_sinkage": np.abs(sur.bearing_sinkage - ref.bearing_sinkage),
    }
    peak = float(max(np.abs(ref.fx).max(), np.abs(ref.fy).max()))
    out: dict[str, float] = {"samples": int(states.shape[1]), "peak_force": peak,
                             "peak_fx": float(np.abs(ref.fx).max()),
                             "peak_fy": float(np.abs(ref.fy).max()),
                             "peak_mz": float(np.abs(ref.mz).max())}
    for name, err in errors.items():
        out[f"max_{name}"] = float(err.max())
        out[f"rms_{name}"] = float(np.sqrt(np.mean(err**2)))
    out["max_force_error_fraction"] = max(out["max_fx"], out["max_fy"]) / peak
    return out


def fit(scenario: Scenario, *, samples: int = 20000, seed: int = 0,
        smoothing: Smoothing | None = None,
        progress: Callable[[str], None] | None = None) -> Coefficients:
    """Fit the surrogate of the scenario's units (module docstring), with its fidelity.

    The fidelity is measured on a second, independent sample set (seed + 1) and stored in
    the coefficients with the :data:`TOLERANCE` it is held to; ``progress`` receives it as
    one line.
    """
    screw = replace(scenario.vehicle.left.screw, hand="dextral")
    envelope = Envelope.for_vehicle(scenario.vehicle)
    coef = Coefficients(screw=screw, soil=scenario.soil, interaction=scenario.interaction,
                        load=scenario.weight_per_unit, gravity=scenario.gravity,
                        h_static=0.5 * screw.r, load_exponent=1.5,
                        ellipse_arc=fit_ellipse_arc(screw), envelope=envelope,
                        smoothing=smoothing or Smoothing())
    coef = replace(coef, h_static=surrogate_static_sinkage(coef))
    train = sample_envelope(samples, np.random.default_rng(seed), envelope)
    ref = balanced_wrench(screw, coef.soil, coef.interaction, coef.load, coef.gravity,
                          *train).bearing_sinkage
    coef = replace(coef, load_exponent=_fit_exponent(coef, train, ref))
    test = sample_envelope(samples // 2, np.random.default_rng(seed + 1), envelope)
    report = dict(fidelity(Surrogate(coef), test), tolerance=TOLERANCE)
    if progress is not None:
        progress(f"surrogate fitted: largest force error "
                 f"{100 * report['max_force_error_fraction']:.2f} % of the peak "
                 f"{report['peak_force']:.4g} N (tolerance {100 * TOLERANCE:g} %)")
    return replace(coef, fidelity=report)


def _fit_exponent(coef: Coefficients, train: np.ndarray, ref: np.ndarray) -> float:
    """The load-sinkage exponent that minimises the RMS bearing-sinkage error (golden
    section on [0.5, 3])."""

    def rms(p: float) -> float:
        sur = Surrogate(replace(coef, load_exponent=p))
        return float(np.sqrt(np.mean((sur.planar(*train).bearing_sinkage - ref) ** 2)))

    lo, hi = 0.5, 3.0
    g = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - g * (hi - lo), lo + g * (hi - lo)
    fa, fb = rms(a), rms(b)
    for _ in range(30):
        if fa < fb:
            hi, b, fb = b, a, fa
            a = hi - g * (hi - lo)
            fa = rms(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + g * (hi - lo)
            fb = rms(b)
    return 0.5 * (lo + hi)
