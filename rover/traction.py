"""Soil-screw traction: the paper's equations as printed, and the consistent model.

Two variants share the geometry of :mod:`rover.geometry`:

* :func:`paper_traction` evaluates Eq. 1-33 as printed, for the slip-parametrised setting of
  the paper's Section 5 (prescribed slip, slip angle and sinkage). It exists for comparison.
* :func:`screw_wrench` is the consistent model used everywhere else. It takes the velocity of
  the screw unit, its spin and its sinkage, and returns the full soil wrench on the unit.

Both are vectorised: every state argument may be an array, and arrays broadcast.
Conventions (docs/model.md, "Conventions"): the *unit frame* U has x along the screw axis,
z vertical up, y = z x x horizontal; theta is the angle on the cross-section measured from
the lowest point towards +y; omega is the spin about +x (right-hand rule).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from functools import lru_cache
from typing import NamedTuple

import numba
import numpy as np

from rover.geometry import (
    contact_angles,
    ellipse_radius,
    entry_angle,
    shearing_distance,
    tangent_inclination,
)
from rover.params import G_EARTH, Interaction, Screw, Soil, check_range

N_GRID = 16  # quadrature points along the contact arc (trapezoid; <= 0.4 % of peak vs 400)
_U = np.linspace(0.0, 1.0, N_GRID)
_W = np.full(N_GRID, 1.0 / (N_GRID - 1))
_W[[0, -1]] *= 0.5
# The paper variant works on arrays that carry the grid on their leading axis, (G, ...) with
# the state shape behind it, so that per-state values broadcast against them as they are.
# The consistent model's kernel loops over the same grid with the same trapezoid rule.


def arc_rule() -> tuple[np.ndarray, np.ndarray]:
    """The quadrature of the contact arc: nodes on [0, 1] (exit to entry) and weights of
    the trapezoid rule over N_GRID points, which the planner's surrogate uses too."""
    return _U.copy(), _W.copy()


def _on_grid(values: np.ndarray, ndim: int) -> np.ndarray:
    """A grid constant (G,) shaped (G, 1, ..., 1) to broadcast against ``ndim`` state axes."""
    return values.reshape((N_GRID,) + (1,) * ndim)


def _from_entry_matrix() -> np.ndarray:
    """Upper-triangular M such that ``M @ f`` integrates f (trapezoid, over the normalised
    arc) from each grid point to the entry, the last grid point: ``M[i, j]`` is the weight
    of point j in the integral over ``[_U[i], 1]``."""
    m = np.triu(np.full((N_GRID, N_GRID), 1.0 / (N_GRID - 1)))
    m[np.arange(N_GRID), np.arange(N_GRID)] *= 0.5  # lower end of each integral
    m[:, -1] *= 0.5  # the entry
    m[-1, -1] = 0.0  # the empty integral at the entry itself
    return m


_FROM_ENTRY = _from_entry_matrix()


# The contractions over the grid are einsums rather than matmuls: for a batch a matmul is a
# BLAS call, whose worker threads stall the call whenever another process holds a core.


def _cumulative_from_entry(speed, dtheta):
    """Integral of ``speed`` (G, ...) over theta from each grid point to the entry (the last
    grid point), trapezoid; ``dtheta`` (...) is the angle the grid spans."""
    return np.einsum("ij,j...->i...", _FROM_ENTRY, speed) * dtheta


def _quadrature(values):
    """Integral of ``values`` (G, ...) over the normalised arc, trapezoid."""
    return np.einsum("j,j...->...", _W, values)


@numba.vectorize(["float64(float64, float64, float64, float64, float64, float64)"],
                 cache=True)
def _normal_stress(theta, theta_f, theta_m, theta_r, sigma_m, n):
    """Wong-Reece normal stress, Eq. 7-9 [Pa], at the angle ``theta`` of a contact with the
    angles ``theta_f, theta_m, theta_r`` and the peak stress ``sigma_m`` of Eq. 10 (a
    ufunc: arrays broadcast)."""
    # Eq. 8 ahead of the peak (theta >= theta_m); behind it Eq. 9, which maps theta in
    # [theta_r, theta_m] linearly onto [theta_f, theta_m].
    if theta < theta_m:
        theta = theta_f - (theta - theta_r) * (theta_f - theta_m) / (theta_m - theta_r)
    return sigma_m * max(math.cos(theta) - math.cos(theta_f), 0.0) ** n  # Eq. 7


# --- paper variant --------------------------------------------------------------------------


@dataclass(frozen=True)
class PaperTraction:
    """Output of :func:`paper_traction`; arrays of the broadcast state shape."""

    F: np.ndarray  # tractive effort along the blade normal, Eq. 32 [N]
    Fx: np.ndarray  # x component sgn(omega) F cos(eta), Eq. 30 for one unit [N]
    Fy: np.ndarray  # y component sgn(omega) F sin(eta), Eq. 33 for one unit [N]
    sinkage: np.ndarray  # h = h0 + c4 s, Eq. 27 [m]


def paper_traction(screw: Screw, soil: Soil, inter: Interaction, slip, omega=np.pi / 2,
                   slip_angle=0.0, sinkage=None) -> PaperTraction:
    """Tractive effort of one unit from Eq. 1-33 exactly as printed.

    Parameters
    ----------
    slip : array_like
        Axial slip s_x [-], Eq. 3 (the paper sweeps it from 0 to 1).
    omega : array_like
        Screw angular velocity [rad/s]; Section 5.1 uses +-pi/2.
    slip_angle : array_like
        alpha [rad], Eq. 4; Section 5 uses 0.
    sinkage : array_like, optional
        h [m]; by default Eq. 27, h = h0 + c4 s_x.

    Notes
    -----
    Readings of the ambiguous places (docs/model.md, "Paper variant"):

    * Eq. 32: theta_j is the effective exit angle theta_r' of Eq. 12, and the integral is
      taken from the exit to the entry so that a positive integrand is a forward thrust.
      The elliptic radius R stays inside the integral (it depends on theta, Eq. 21).
    * Eq. 10: sigma_m uses R(theta) of Eq. 21 at each theta.
    * Eq. 25-26: the rows of dL/dt are used as printed (delta = 0), per unit omega.
    * Eq. 6 uses s_x as printed, Eq. 27 gives the sinkage.
    """
    s = np.asarray(slip, dtype=float)
    omega = np.asarray(omega, dtype=float)
    alpha = np.asarray(slip_angle, dtype=float)
    h = inter.h0 + inter.c4 * s if sinkage is None else np.asarray(sinkage, dtype=float)
    s, omega, alpha, h = np.broadcast_arrays(s, omega, alpha, h)
    r, eta, p = screw.r, screw.eta, screw.pitch
    gamma = np.pi / 2 - eta
    theta_f, theta_m, theta_r = contact_angles(h, r, inter, s)
    theta = theta_r + (theta_f - theta_r) * _on_grid(_U, h.ndim)  # (G, ...)
    radius = ellipse_radius(theta, r, eta)  # Eq. 21
    sigma_m = (soil.k_c / screw.length + soil.k_phi) * radius**soil.n  # Eq. 10, R(theta)
    sigma = _normal_stress(theta, theta_f, theta_m, theta_r, sigma_m, soil.n)
    adv = p * (1.0 - s) / (2 * np.pi)
    ljx = adv - r * np.cos(theta) * np.sin(gamma)  # Eq. 25, as printed
    ljy = adv * np.tan(alpha) - r * (np.sin(theta) + np.cos(theta) * np.cos(gamma))
    ljz = r * np.cos(theta) + r / np.cos(gamma) * np.sin(theta)
    j = _cumulative_from_entry(np.sqrt(ljx**2 + ljy**2 + ljz**2), theta_f - theta_r)  # Eq. 26
    tau = (soil.c + sigma * np.tan(soil.phi)) * (1.0 - np.exp(-j / soil.K))  # Eq. 13-14
    xi = tangent_inclination(theta, eta)  # Eq. 20
    integrand = radius * (tau * np.cos(xi) - sigma * np.sin(xi))
    F = screw.length * np.sin(eta) * (theta_f - theta_r) * _quadrature(integrand)  # Eq. 32
    sign = np.sign(omega)
    return PaperTraction(F=F, Fx=sign * F * np.cos(eta), Fy=sign * F * np.sin(eta), sinkage=h)


# --- consistent variant ---------------------------------------------------------------------


@dataclass(frozen=True)
class ScrewWrench:
    """Soil wrench on one screw unit and the state that produced it.

    Forces are expressed in the unit frame U (x along the axis, z up); moments are about the
    point of the screw axis at the middle of its length. All fields are arrays of the
    broadcast state shape.
    """

    fx: np.ndarray  # axial force [N]
    fy: np.ndarray  # lateral force [N]
    fz: np.ndarray  # vertical (support) force [N]
    mx: np.ndarray  # moment about the screw axis; -mx is the motor's load torque [N m]
    my: np.ndarray  # moment about U's y axis [N m]
    mz: np.ndarray  # moment about U's z axis [N m]
    thrust: np.ndarray  # across-blade shear force, along the blade normal n [N]
    bulldozing: np.ndarray  # axial end-face resistance, included in fx [N]
    slip: np.ndarray  # axial slip s_x of Eq. 3 (regularised) [-]
    slip_angle: np.ndarray  # alpha of Eq. 4 [rad]
    blade_slip: np.ndarray  # slip along the blade normal, sets theta_m of Eq. 6 [-]
    sinkage: np.ndarray  # geometric sinkage h of the blade tips [m]
    bearing_sinkage: np.ndarray  # sinkage below the excavated surface that the soil bears [m]
    contact_area: np.ndarray  # soil-screw contact area [m^2]
    normal_load: np.ndarray  # integral of the normal stress over the contact [N]
    trench_target: np.ndarray  # steady trench depth c4 dig the slip digs towards [m]
    hold_rate_n: np.ndarray  # d/dt of the held shear displacement across the blade [m/s]
    hold_rate_t: np.ndarray  # d/dt of the held shear displacement along the blade [m/s]


REGULARISATION_KNEE = 8.0 / 3.0  # speed / v_eps above which every speed ratio is exact [-]


@numba.njit(cache=True)
def regularised_speed(speed, v_eps):
    """``|speed|`` raised to no less than ``v_eps`` near zero, smoothly (C2): ``|speed|``
    above the knee ``s_k = REGULARISATION_KNEE v_eps`` (8 mm/s for 3 mm/s), below it the
    even quartic ``s_k (3/8 + 3/4 q - 1/8 q^2)``, ``q = (speed / s_k)^2``, whose value, slope
    and curvature match at the knee; the floor, v_eps at rest, is the old
    ``|speed| + v_eps``'s.

    The denominator of every speed ratio of the model (Eq. 3, the slip angle of Eq. 4, the
    shear displacement): a ratio is exact, so rate-independent, wherever its denominator
    speed exceeds the knee, and finite at rest (docs/model.md, "Regularisation").
    """
    a = abs(speed)
    knee = REGULARISATION_KNEE * v_eps
    if a >= knee:
        return a
    q = a * a / (knee * knee)
    return knee * (0.375 + q * (0.75 - 0.125 * q))


@numba.njit(cache=True)
def soft_positive(x, corner):
    """max(x, 0) rounded (C1) over ``corner``: 0 for x <= 0, x^2 / 2 corner below the
    corner, x - corner / 2 above it."""
    if x <= 0.0:
        return 0.0
    return x * x / (2.0 * corner) if x < corner else x - 0.5 * corner


@numba.vectorize(["float64(float64, float64, float64)"], cache=True)
def regularised_slip(v_ideal, v, v_eps):
    """Eq. 3 with the signed denominators, made finite at zero speed (a ufunc).

    ``(v_ideal - v) / v_ideal`` while ``|v_ideal| >= |v|`` (driving), ``(v_ideal - v) / v``
    otherwise (braking); the denominator's magnitude is :func:`regularised_speed`, exact
    above its knee (8/3 ``v_eps``) and finite at rest, so that the result is 0 at rest,
    and the result is limited to [-1, 1], the range the paper gives.
    """
    den = v_ideal if abs(v_ideal) >= abs(v) else v
    return min(max((v_ideal - v) / math.copysign(regularised_speed(den, v_eps), den), -1.0),
               1.0)


def screw_wrench(screw: Screw, soil: Soil, inter: Interaction, v_x, v_y, v_z, omega, sinkage,
                 *, excavation: bool = True, trench=None, compaction=None, held_n=0.0,
                 held_t=0.0, length_fraction: float = 1.0,
                 gravity: float = G_EARTH) -> ScrewWrench:
    """Soil wrench on one screw unit, consistent variant (docs/model.md, "Consistent model").

    Parameters
    ----------
    screw, soil, inter
        Parameters; ``screw.hand`` selects the helix.
    v_x, v_y, v_z : array_like
        Velocity of the axis midpoint in the unit frame U [m/s].
    omega : array_like
        Spin of the screw about +x of U [rad/s].
    sinkage : array_like
        Depth of the lowest blade tip below the undisturbed surface [m]; <= 0 is airborne.
    excavation : bool
        If true (dynamic simulation) the soil bears on the floor of a trench dug by slip,
        ``h_b = h - c4 |s|`` (Eq. 27 read as excavation); if false (the paper's Section 5
        setting, where the sinkage is prescribed by Eq. 27) the soil bears at ``h``.
    trench : array_like, optional
        Depth of the trench actually dug [m], a state of the caller that follows
        ``trench_target`` with a lag (the Drake system does this); when given it replaces
        the steady trench ``c4 |s|`` of ``excavation``.
    compaction : array_like, optional
        The soil's memory [m]: the depth below the undisturbed surface to which the ground
        under the unit has been compacted so far (the deepest sinkage of the tips there), a
        state of the caller (the Drake system keeps it per slice). Where ``sinkage`` is at
        or below it the soil is loaded plastically along Bekker's curve, as without memory;
        above it (a unit rising out of its rut, or set back into it) the soil unloads and
        reloads along the stiff elastic line of ``interaction.unloading_modulus``. By
        default the soil is virgin (``compaction = sinkage``): the Section 5 setting.
    held_n, held_t : array_like
        Held shear displacement across (along n) and along (t) the blade [m], uniform over
        the contact, a state of the caller (the Drake system keeps it per slice, following
        the rates ``hold_rate_n`` and ``hold_rate_t``): what holds a still screw under a
        static load (docs/model.md, "Held shear"). 0 by default: steady states above the
        regularisation's knee, where it is 0, and the Section 5 setting.
    length_fraction : float
        Fraction of the screw length this call stands for (a slice of the unit), in (0, 1].
    gravity : float
        [m/s^2]; the soil's unit weight in the bulldozing term is density x gravity. The
        scenario's gravity wherever a scenario is simulated; Earth's for the paper's setting.

    Notes
    -----
    The surface of radius r is anisotropic for shear. Its sliding velocity against the
    undisturbed soil, body velocity plus ``omega x r``, is split into the blade normal n and
    the blade tangent t of the helix at radius r (angle ``eta_tip``). Across the blade the
    shear follows Eq. 13-14 with a displacement ``j = clip(s_n l_E, -d_s, d_s)``: the
    blade-normal slip (Eq. 3 along n) times the arc of the shearing ellipse from entry
    (Eq. 17), capped by the shearing distance d_s (Eq. 29). Along the blade a weaker shear,
    ``blade_shear_ratio`` of the strength, slides soil along the blade. Normal stress is
    Eq. 7-10 with R = r (local depth below the surface, Bekker) on the contact arc
    [-c3 theta_f, theta_f] of Eq. 11-12, whose entry faces the lateral motion (the two
    orientations are blended smoothly through v_y). An end-face bulldozing resistance
    (Wong 2008, Eq. 2.84) opposes axial motion.

    Plastic soil with memory (Wong 2008, Section 2.4.3, unloading-reloading; Chrono's SCM
    elastic stiffness): with the sinkage ``delta = compaction - sinkage`` above the rut,
    the normal stress at every point of the arc is the virgin stress of the rut's depth
    minus ``k_u delta``, limited to >= 0, ``sigma = max(sigma_load(theta; h_rut) - k_u delta,
    0)``; the contact arc is the part of the rut's arc where that is positive, so it shrinks
    to the peak angle and vanishes at ``k_u delta = sigma_max``. The vertical damping
    factor ``1 - a tanh(d v_z / a)`` (``a = interaction.damping_limit``) multiplies the
    result.
    """
    if type(length_fraction) is not float or not 0.0 < length_fraction <= 1.0:  # hot path
        length_fraction = check_range("screw_wrench", "length_fraction", length_fraction,
                                      0.0, 1.0, lo_open=True)
    params, wrench = kernel_constants(screw, soil, inter, gravity)
    inputs = (v_x, v_y, v_z, omega, sinkage, 0.0 if trench is None else trench,
              sinkage if compaction is None else compaction, held_n, held_t)
    shape = np.broadcast_shapes(*(np.shape(a) for a in inputs))
    states = np.empty((len(inputs),) + shape)
    for i, a in enumerate(inputs):
        states[i] = a
    if not np.isfinite(states).all():  # one pass over a small array; the kernel's inputs
        names = ("v_x", "v_y", "v_z", "omega", "sinkage", "trench", "compaction", "held_n",
                 "held_t")
        bad = [n for n, row in zip(names, states, strict=True) if not np.isfinite(row).all()]
        raise ValueError(f"screw_wrench: {', '.join(bad)} must be finite")
    mode = TRENCH if trench is not None else EXCAVATION if excavation else PRESCRIBED
    out = wrench_kernel(params, wrench, states.reshape(len(inputs), -1), mode,
                         float(length_fraction))
    return ScrewWrench(*out.T.reshape((N_FIELDS,) + shape))


DIG_CORNER = 0.02  # slip below which the excavation's onset is rounded (C1) [-]
RUT_CORNER = 2e-5  # height above the rut below which the unloading's onset is rounded [m]
EXCAVATION, PRESCRIBED, TRENCH = 0, 1, 2  # where the soil bears, see screw_wrench
N_FIELDS = len(fields(ScrewWrench))


@numba.njit(cache=True)
def wrench_kernel(p, wrench, states, mode, length_fraction):
    """:func:`screw_wrench` of the states (9, n) (v_x, v_y, v_z, omega, sinkage, trench,
    compaction, held shear across and along the blade): the ScrewWrench fields (n, 18), in
    their order. ``mode`` is EXCAVATION,
    PRESCRIBED or TRENCH (where the soil bears, see :func:`screw_wrench`). Called directly,
    without :func:`screw_wrench`'s checks, by compiled code that has its states at hand (the
    Drake force system).

    ``p`` is the :class:`KernelParams` of the parameters; ``wrench`` is
    :func:`_wrench_matrix`.
    """
    r, chi, eps, ce, se, inv_se, lead = p.r, p.chi, p.v_eps, p.ce, p.se, p.inv_se, p.lead
    length, d_s, tan_phi, sigma_m, c, K, n_exp = (p.length, p.d_s, p.tan_phi, p.sigma_m, p.c,
                                                  p.K, p.n)
    c1, c2, c3, c4, damping_rate, shear_ratio = (p.c1, p.c2, p.c3, p.c4, p.vertical_damping,
                                                 p.blade_shear_ratio)
    k_pc, k_pg, unit_weight, bulldozing = p.k_pc, p.k_pg, p.unit_weight, p.bulldozing
    k_u, damping_limit = p.unloading_modulus, p.damping_limit
    cs_ = chi * se
    out = np.empty((states.shape[1], N_FIELDS))
    tp, cos_tp, sin_tp, arc_e = (np.empty(N_GRID), np.empty(N_GRID), np.empty(N_GRID),
                                 np.empty(N_GRID))
    integrals = np.empty((2, 9))  # per orientation: (tau_n, tau_t, sigma) x (1, cos, sin)
    w = np.empty(8)
    for i in range(states.shape[1]):
        vx, vy, vz, om, h, trench = (states[0, i], states[1, i], states[2, i],
                                      states[3, i], states[4, i], states[5, i])
        held_n, held_t = states[7, i], states[8, i]
        # Height above the rut floor, rounded (C1) over RUT_CORNER so that the implicit
        # integrator's Newton iterations do not meet the virgin/elastic kink.
        delta = soft_positive(states[6, i] - h, RUT_CORNER)
        rut = h + delta  # the depth compacted so far, this sinkage included
        # Slip: axial (Eq. 3) for reporting, along the blade normal for the model.
        slip = regularised_slip(lead * om, vx, eps)  # ideal axial speed chi p omega / 2 pi
        slip_angle = math.atan2(vy, regularised_speed(vx, eps))  # Eq. 4, finite at rest
        w_ideal = cs_ * r * om  # speed of the blade across itself, along n
        w_body = vx * ce - cs_ * vy  # body velocity along n at the lowest point
        # Held shear (docs/model.md, "Held shear"): the displacement the regularised ratios
        # below miss, u (1 / |v| - 1 / rho(v)) d_s in steady sliding, integrated as a state,
        # dD/dt = u (1 - |v| / rho(v)) - D |v| / d_s: 0 above the knee, the whole sliding
        # u at rest, where it holds a static load without creep. u and v at the lowest
        # point: across the blade the sliding w_body - w_ideal against the larger of the
        # two speeds (the ratio's), along it u_t against its own speed.
        ref_n = max(abs(w_ideal), abs(w_body))
        rho_n = regularised_speed(ref_n, eps)  # also the blade-normal slip's denominator
        hold_rate_n = (w_body - w_ideal) * (1.0 - ref_n / rho_n) - held_n * ref_n / d_s
        u_t0 = cs_ * vx + ce * (vy + r * om)
        hold_rate_t = (u_t0 * (1.0 - abs(u_t0) / regularised_speed(u_t0, eps))
                       - held_t * abs(u_t0) / d_s)
        # Blade-normal slip: Eq. 3 along n where it is driving, (w_ideal - w) w_ideal / max^2
        # in general, which is continuous everywhere (also where w and w_ideal have opposite
        # signs, where Eq. 3 jumps from +1 to -1) and 0 for a still screw. It sets theta_m
        # (Eq. 6).
        drive = (w_ideal - w_body) * w_ideal / rho_n**2
        blade_slip = min(max(drive, -1.0), 1.0)
        # Slip sinkage (Eq. 27, stated for driving, 0 <= s <= 1) is the blades digging: only
        # a driving screw digs, not a braking one (the soil turning a free screw), nor a
        # still one. The positive part enters as p^2 / sqrt(p^2 + DIG_CORNER^2), which is C1.
        pos2 = max(drive, 0.0) ** 2
        trench_target = c4 * min(pos2 / math.sqrt(pos2 + DIG_CORNER**2), 1.0)
        dug = trench if mode == TRENCH else trench_target if mode == EXCAVATION else 0.0
        h_b = max(h - dug, 0.0)
        # The stress law lives on the rut's arc (Eq. 11-12 at the compacted bearing depth);
        # the contact arc [theta_r, theta_f] is the part of it that the elastic line loads.
        theta_fm, theta_m, theta_rm, unload, theta_f, theta_r = _plastic_arc(
            max(rut - dug, 0.0), delta, h_b, r, c1 + c2 * blade_slip, c3, sigma_m, n_exp,
            k_u)
        span = theta_f - theta_r
        # Hunt-Crossley damping 1 - d v_z at slow vertical speeds, limited to +-damping_limit
        # at fast ones: it damps the slow vertical modes, while compaction, not the viscous
        # term, stops an impact.
        damping = 1.0 - damping_limit * math.tanh(damping_rate * vz / damping_limit)
        lateral = math.tanh(vy / eps)  # the entry faces the lateral motion
        for g in range(N_GRID):
            tp[g] = theta_r + span * _U[g]  # angle from the front
            cos_tp[g], sin_tp[g] = math.cos(tp[g]), math.sin(tp[g])
        # Shear displacement along n from entry: arc of the shearing ellipse (Eq. 17).
        arc_e[N_GRID - 1] = 0.0
        dl = 0.5 * r * span / (N_GRID - 1)
        for g in range(N_GRID - 2, -1, -1):
            arc_e[g] = arc_e[g + 1] + dl * (math.hypot(cos_tp[g] * inv_se, sin_tp[g])
                                            + math.hypot(cos_tp[g + 1] * inv_se,
                                                         sin_tp[g + 1]))
        integrals[:] = 0.0
        for g in range(N_GRID):
            sigma = damping * max(_normal_stress(tp[g], theta_fm, theta_m, theta_rm, sigma_m,
                                                 n_exp) - unload, 0.0)  # Eq. 7-10, unloaded
            tau_max = c + tan_phi * sigma  # Eq. 14
            arc_c = r * (theta_f - tp[g])  # shear displacement along t: arc of the circle
            # Two orientations, entry at +y (o = 0) and at -y (o = 1): the actual angle is
            # theta = +-tp, so cos(theta) = cos(tp) and sin(theta) = +-sin(tp).
            for o in range(2):
                sign = 1.0 - 2.0 * o
                sin_th = sign * sin_tp[g]
                # Sliding velocity of the surface at theta: axial and circumferential.
                u_body = vy * cos_tp[g] + vz * sin_th  # body velocity along e_theta
                u_theta = u_body + r * om
                w_pt = ce * vx - cs_ * u_body  # body velocity along n at theta
                u_n = ce * vx - cs_ * u_theta
                u_t = cs_ * vx + ce * u_theta
                j_n = min(max(u_n / regularised_speed(max(abs(w_pt), abs(w_ideal)), eps)
                              * arc_e[g] + held_n, -d_s), d_s)
                j_t = u_t / regularised_speed(u_t, eps) * arc_c + held_t
                # Eq. 13 along n and t; dividing both by sqrt(1 + tau_t^2 / tau_max^2) keeps
                # the combined shear inside the Mohr-Coulomb strength of Eq. 14.
                m_n = math.copysign(math.expm1(abs(j_n) / -K), j_n)
                m_t = math.copysign(math.expm1(abs(j_t) / -K), j_t) * shear_ratio
                scale = tau_max / math.hypot(1.0, m_t)
                wq = (0.5 + 0.5 * sign * lateral) * _W[g]  # orientation blend, quadrature
                for a, stress in enumerate((m_n * scale, m_t * scale, sigma)):
                    integrals[o, 3 * a] += wq * stress
                    integrals[o, 3 * a + 1] += wq * stress * cos_tp[g]
                    integrals[o, 3 * a + 2] += wq * stress * sin_th
        # The wrench is linear in the integrals. Adding the orientations after integrating
        # each keeps mirror-image contributions cancelling exactly.
        dA = length * length_fraction * r * span  # area per unit of the normalised arc
        for a in range(8):
            w[a] = 0.0
            for b in range(9):
                w[a] += wrench[a, b] * (integrals[0, b] + integrals[1, b])
            w[a] *= dA
        bull = (_bulldozing(h_b, r, c, unit_weight, k_pc, k_pg, bulldozing)
                * length_fraction * vx / regularised_speed(vx, eps))  # sgn v_x above the knee
        row = out[i]
        row[0], row[1], row[2], row[3], row[4], row[5], row[6] = (w[0] - bull, w[1], w[2],
                                                                  w[3], w[4], w[5], w[6])
        row[7], row[8], row[9], row[10], row[11], row[12] = (bull, slip, slip_angle,
                                                             blade_slip, h, h_b)
        row[13], row[14], row[15] = dA, w[7], trench_target
        row[16], row[17] = hold_rate_n, hold_rate_t
    return out


def _wrench_matrix(ce: float, se: float, chi: int, r: float) -> np.ndarray:
    """Wrench per unit of contact area from the integrals of the stresses over the contact.

    Columns: (tau_n, tau_t, sigma), each integrated against (1, cos theta, sin theta), in
    that order. Rows: (fx, fy, fz, mx, my, mz, thrust, normal load). The traction on the
    screw is -sigma e_r - tau_n n - tau_t t, with e_r = (0, sin, -cos)(theta) and
    n = cos(eta) x - chi sin(eta) e_theta,  t = chi sin(eta) x + cos(eta) e_theta: its axial
    part is f_x = -cos(eta) tau_n - chi sin(eta) tau_t, its part along e_theta =
    (0, cos, sin)(theta) is f_th = chi sin(eta) tau_n - cos(eta) tau_t. At radius r:
    fx = int f_x, fy = int (f_th cos - sigma sin), fz = int (f_th sin + sigma cos),
    mx = r int f_th, my = -r int f_x cos, mz = -r int f_x sin, thrust = -int tau_n (along n),
    normal load = int sigma.
    """
    cs = chi * se
    one, cos, sin = 0, 1, 2
    n, t, s = 0, 3, 6  # column blocks of tau_n, tau_t, sigma
    m = np.zeros((8, 9))
    m[0, [n + one, t + one]] = -ce, -cs  # fx
    m[1, [n + cos, t + cos, s + sin]] = cs, -ce, -1.0  # fy
    m[2, [n + sin, t + sin, s + cos]] = cs, -ce, 1.0  # fz
    m[3, [n + one, t + one]] = r * cs, -r * ce  # mx
    m[4, [n + cos, t + cos]] = r * ce, r * cs  # my
    m[5, [n + sin, t + sin]] = r * ce, r * cs  # mz
    m[6, n + one] = -1.0  # thrust
    m[7, s + one] = 1.0  # normal load
    m.flags.writeable = False  # shared by the calls with these parameters
    return m


class KernelParams(NamedTuple):
    """Parameter-only quantities of :func:`wrench_kernel`, by name (numba takes a
    NamedTuple of floats as one argument)."""

    r: float  # tip radius [m]
    chi: float  # handedness sign, +1 dextral [-]
    v_eps: float  # velocity regularisation [m/s]
    ce: float  # cos of the blade angle at the tip [-]
    se: float  # sin of it [-]
    inv_se: float  # 1 / se [-]
    lead: float  # ideal axial speed per spin, chi p / 2 pi [m/rad]
    length: float  # screw length b [m]
    d_s: float  # effective shearing distance, Eq. 29 [m]
    tan_phi: float  # [-]
    sigma_m: float  # peak normal stress factor of Eq. 10 with R = r, (k_c / b + k_phi) r^n
    c: float  # cohesion [Pa]
    K: float  # shear deformation modulus [m]
    n: float  # sinkage exponent [-]
    c1: float
    c2: float
    c3: float
    c4: float  # [m]
    vertical_damping: float  # [s/m]
    unloading_modulus: float  # slope k_u of the elastic unloading-reloading line [Pa/m]
    damping_limit: float  # largest fraction by which the vertical damping moves the stress
    blade_shear_ratio: float  # [-]
    k_pc: float  # bulldozing coefficient (N_c - tan phi) cos^2 phi [-]
    k_pg: float  # bulldozing coefficient (2 N_gamma / tan phi + 1) cos^2 phi [-]
    unit_weight: float  # soil density x gravity [N/m^3]
    bulldozing: float  # scale on the bulldozing resistance [-]


@lru_cache(maxsize=64)
def kernel_constants(screw: Screw, soil: Soil, inter: Interaction,
                     gravity: float) -> tuple[KernelParams, np.ndarray]:
    """Parameter-only quantities of :func:`screw_wrench`, computed (and ``gravity`` checked)
    once per parameter set: the :class:`KernelParams` and the wrench matrix of
    :func:`_wrench_matrix`."""
    gravity = check_range("screw_wrench", "gravity", gravity, 0.0, 100.0, lo_open=True)
    eta = screw.eta_tip
    tphi = math.tan(soil.phi)
    n_q = math.exp(math.pi * tphi) * math.tan(math.pi / 4 + soil.phi / 2) ** 2
    n_c = (n_q - 1.0) / tphi  # Terzaghi / Prandtl
    n_gamma = 2.0 * (n_q + 1.0) * tphi  # Vesic
    cos2 = math.cos(soil.phi) ** 2
    params = KernelParams(
        r=screw.r, chi=float(screw.chi), v_eps=inter.v_eps,
        ce=math.cos(eta), se=math.sin(eta), inv_se=1.0 / math.sin(eta),  # at the tip
        lead=screw.chi * screw.pitch / (2 * math.pi), length=screw.length,
        d_s=shearing_distance(screw), tan_phi=tphi,
        sigma_m=(soil.k_c / screw.length + soil.k_phi) * screw.r**soil.n,
        c=soil.c, K=soil.K, n=soil.n, c1=inter.c1, c2=inter.c2, c3=inter.c3, c4=inter.c4,
        vertical_damping=inter.vertical_damping, unloading_modulus=inter.unloading_modulus,
        damping_limit=inter.damping_limit,
        blade_shear_ratio=inter.blade_shear_ratio,
        k_pc=(n_c - tphi) * cos2, k_pg=(2.0 * n_gamma / tphi + 1.0) * cos2,
        unit_weight=soil.density * gravity, bulldozing=inter.bulldozing)
    return params, _wrench_matrix(math.cos(eta), math.sin(eta), screw.chi, screw.r)


def kernel_params(screw: Screw, soil: Soil, inter: Interaction,
                  gravity: float = G_EARTH) -> KernelParams:
    """The parameter-only quantities of the consistent model (its kernel's, and the
    planner's surrogate's)."""
    return kernel_constants(screw, soil, inter, gravity)[0]


@numba.njit(cache=True)
def _plastic_arc(h_rut, delta, h_b, r, peak_fraction, c3, sigma_m, n, k_u):
    """The arcs of a unit bearing at ``h_b`` on ground compacted to the bearing depth
    ``h_rut``, ``delta`` [m] below the unit's current sinkage (>= 0).

    Returns ``(theta_fm, theta_m, theta_rm, unload, theta_f, theta_r)``: the rut's entry, peak
    and exit angles (Eq. 11, 6, 12 at ``h_rut``; ``peak_fraction`` = c1 + c2 s), the stress
    ``unload = k_u delta`` [Pa] that the elastic line takes off the rut's virgin stress, and
    the contact arc ``[theta_r, theta_f]`` on which ``sigma_load(theta; h_rut) > unload``
    (the rut's arc when delta = 0). Wong-Reece's stress (Eq. 7-9) is monotonic on either side
    of theta_m, so the arc's ends solve ``sigma_m (cos t - cos theta_fm)^n = unload`` in
    front and its image through Eq. 9's linear map behind; an unload at or above the peak
    stress leaves an empty arc at theta_m. ``h_b <= 0`` is airborne: an empty arc.
    """
    theta_fm = entry_angle(h_rut, r)
    theta_m = peak_fraction * theta_fm
    theta_rm = -c3 * theta_fm
    unload = k_u * delta
    if h_b <= 0.0 or theta_fm <= 0.0:
        return theta_fm, theta_m, theta_rm, unload, 0.0, 0.0
    if unload <= 0.0:
        return theta_fm, theta_m, theta_rm, 0.0, theta_fm, theta_rm
    cos_f = math.cos(theta_fm) + (unload / sigma_m) ** (1.0 / n)
    if cos_f >= math.cos(theta_m):  # the elastic line has left the peak too
        return theta_fm, theta_m, theta_rm, unload, theta_m, theta_m
    theta_f = math.acos(cos_f)
    theta_r = theta_rm + (theta_fm - theta_f) * (theta_m - theta_rm) / (theta_fm - theta_m)
    # Within the arc of the unit's own bearing depth: the soil does not spring back above
    # the surface it bears on (for n < 1 the elastic line would, by tens of micrometres).
    theta_b = entry_angle(h_b, r)
    theta_f = min(theta_f, theta_b)
    return theta_fm, theta_m, theta_rm, unload, theta_f, min(max(theta_r, -c3 * theta_b),
                                                            theta_f)


@numba.njit(cache=True)
def _bulldozing(h, r, c, unit_weight, k_pc, k_pg, coefficient):
    """End-face bulldozing resistance of a unit sunk by h [N] (Wong 2008, Eq. 2.84).

    ``R_b = w (0.67 c h K_pc + 0.5 gamma_s h^2 K_pgamma)`` over the chord ``w = 2 r sin
    theta_f`` of the sunken end face, with ``K_pc = (N_c - tan phi) cos^2 phi`` and
    ``K_pgamma = (2 N_gamma / tan phi + 1) cos^2 phi`` (Terzaghi N_c, Vesic N_gamma),
    times the interaction's ``bulldozing`` coefficient.
    """
    h = min(max(h, 0.0), r)
    chord = 2.0 * math.sqrt(2 * r * h - h * h)
    return coefficient * chord * h * (0.67 * c * k_pc + 0.5 * unit_weight * k_pg * h)


# --- traction curves (Section 5) ------------------------------------------------------------


@dataclass(frozen=True)
class TractionCurve:
    """F-s curve of one unit in the paper's Section 5 setting."""

    slip: np.ndarray  # [-]
    Fx: np.ndarray  # force along the unit's driving direction [N]
    Fy: np.ndarray  # lateral force [N]
    sinkage: np.ndarray  # h = h0 + c4 s [m]


CREEP = 1e-4  # least axial speed of a Section 5 curve, a fraction of the ideal one [-]


def traction_curve(variant: str, screw: Screw, soil: Soil, inter: Interaction, slip,
                   omega: float = np.pi / 2, slip_angle: float = 0.0,
                   gravity: float = G_EARTH) -> TractionCurve:
    """F_x(s_x) of one unit at prescribed slip with h = h0 + c4 s_x (Section 5.1, Eq. 27).

    For the consistent variant the unit moves with v_x = p omega (1 - s) / 2 pi and
    v_y = v_x tan(alpha) (Eq. 5), and Fx is the axial force in the unit's driving direction.
    The curve is quasi-static: it is evaluated in the limit of a vanishing regularisation
    velocity (``v_eps`` = 1e-6 of the ideal axial speed), which otherwise fades the
    bulldozing out as the axial speed p omega (1 - s) / 2 pi falls below ``v_eps`` near
    s = 1. At s = 1 itself the unit stands still and the regularised bulldozing, a static
    reaction, would be zero: a jump of the curve (4.7 N at s = 0.99 to 131 N at 1 for the
    Section 5 setting). The curve takes its limit from below there instead: the axial speed
    is held at no less than ``CREEP`` = 1e-4 of the ideal one (100 ``v_eps``), which moves
    no other term by more than 1e-4 of its value (docs/model.md, "Regularisation").
    """
    s = np.asarray(slip, dtype=float)
    if not (np.isfinite(s).all() and np.all(np.abs(s) <= 1.0)):
        raise ValueError("traction_curve: slip must be finite and in [-1, 1] (Eq. 3)")
    omega = check_range("traction_curve", "omega", omega, -1e4, 1e4)
    if abs(omega) < 1e-6:
        raise ValueError(f"traction_curve: |omega| must be at least 1e-6 rad/s (the slip of "
                         f"Eq. 3 is undefined for a still screw), got {omega!r}")
    check_range("traction_curve", "slip_angle", slip_angle, -np.pi / 2, np.pi / 2)
    h_max = inter.h0 + inter.c4 * float(np.max(s, initial=0.0))
    if h_max >= screw.r:
        raise ValueError(f"h0 + c4 * max(slip) must stay below the tip radius r = {screw.r:g} m "
                         f"(the model assumes h < r, Section 3.4.3), got {h_max:g} m; lower c4 "
                         "or the slip range")
    if variant == "paper":
        out = paper_traction(screw, soil, inter, s, omega, slip_angle)
        return TractionCurve(slip=s, Fx=out.Fx, Fy=out.Fy, sinkage=out.sinkage)
    if variant != "consistent":
        raise ValueError(f"variant must be 'paper' or 'consistent', got {variant!r}")
    v_ideal = screw.chi * screw.pitch * omega / (2 * np.pi)
    if not (math.isfinite(v_ideal) and v_ideal != 0.0):
        raise ValueError(f"omega must be a finite non-zero screw speed [rad/s], got {omega!r}")
    v_x = v_ideal * np.maximum(1.0 - s, CREEP)  # Eq. 5; s = 1 as the limit from below
    h = inter.h0 + inter.c4 * s  # Eq. 27
    out = screw_wrench(screw, soil, replace(inter, v_eps=1e-6 * abs(v_ideal)), v_x,
                       v_x * np.tan(slip_angle), 0.0, omega, h, excavation=False,
                       gravity=gravity)
    drive = np.sign(v_ideal)
    return TractionCurve(slip=s, Fx=drive * out.fx, Fy=drive * out.fy, sinkage=h)


def static_sinkage(screw: Screw, soil: Soil, inter: Interaction, load: float,
                   length_fraction: float = 1.0, gravity: float = G_EARTH) -> float:
    """Sinkage at which a still unit carries ``load`` [N] vertically (bisection) [m].

    This is the vertical force balance that replaces Eq. 27's h0 in the dynamic model.
    ``ValueError`` if the load is not positive or exceeds what the unit bears at h = r.
    """
    if not load > 0.0:
        raise ValueError(f"load must be > 0 N, got {load!r}")

    def fz(h: float) -> float:
        return float(screw_wrench(screw, soil, inter, 0.0, 0.0, 0.0, 0.0, h,
                                  length_fraction=length_fraction, gravity=gravity).fz)

    lo, hi = 0.0, screw.r
    if fz(hi) < load:
        raise ValueError(f"load must be below {fz(hi):.4g} N (the unit sunk to its radius), "
                         f"got {load:.4g} N")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fz(mid) < load else (lo, mid)
    return 0.5 * (lo + hi)


def balanced_wrench(screw: Screw, soil: Soil, inter: Interaction, load: float, gravity: float,
                    v_x, v_y, omega, *, iterations: int = 48) -> ScrewWrench:
    """Full model at the vertical balance: the sinkage h at which f_z = load (bisection).

    Parameters
    ----------
    screw, soil, inter
        Model parameters (``screw.hand`` selects the helix).
    load : float
        Vertical load on the unit [N].
    gravity : float
        [m/s^2].
    v_x, v_y, omega : array_like
        Unit velocity in U [m/s] and spin [rad/s], v_z = 0.
    iterations : int
        Bisection steps on h in [0, 2 r] (the trench floor may lie below r).

    Returns
    -------
    ScrewWrench
        :func:`rover.traction.screw_wrench` with ``excavation=True`` at the balanced h.
    """
    v_x, v_y, omega = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in
                                            (v_x, v_y, omega)))
    lo, hi = np.zeros(v_x.shape), np.full(v_x.shape, 2.0 * screw.r)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        low = screw_wrench(screw, soil, inter, v_x, v_y, 0.0, omega, mid,
                           gravity=gravity).fz < load
        lo, hi = np.where(low, mid, lo), np.where(low, hi, mid)
    return screw_wrench(screw, soil, inter, v_x, v_y, 0.0, omega, 0.5 * (lo + hi),
                        gravity=gravity)
