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
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from rover.geometry import contact_angles, ellipse_radius, shearing_distance, tangent_inclination
from rover.params import Interaction, Screw, Soil

N_GRID = 16  # quadrature points along the contact arc (trapezoid; <= 0.4 % of peak vs 400)
_U = np.linspace(0.0, 1.0, N_GRID)
_W = np.full(N_GRID, 1.0 / (N_GRID - 1))
_W[[0, -1]] *= 0.5
# Arrays on the contact arc carry the grid on their leading axis, (G, ...) with the state
# shape behind it, so that per-state values broadcast against them as they are.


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


def _normal_stress(theta, theta_f, theta_m, theta_r, sigma_m, n: float):
    """Wong-Reece normal stress, Eq. 7-9 [Pa], at the angles ``theta`` (G, ...) of contacts
    with the angles ``theta_f, theta_m, theta_r`` (...) and the peak stress ``sigma_m`` of
    Eq. 10."""
    # Eq. 8 ahead of the peak (theta >= theta_m); behind it Eq. 9, which maps theta in
    # [theta_r, theta_m] linearly onto [theta_f, theta_m].
    slope = (theta_f - theta_m) / np.where(theta_m - theta_r > 0.0, theta_m - theta_r, 1.0)
    mapped = theta_f - (theta - theta_r) * slope
    big_theta = np.cos(np.where(theta >= theta_m, theta, mapped)) - np.cos(theta_f)
    return sigma_m * np.maximum(big_theta, 0.0) ** n  # Eq. 7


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


def _broadcast_states(*values):
    """The values as float arrays of their common broadcast shape, 0-d ones as numpy scalars
    (``x[()]``): their arithmetic is an order of magnitude cheaper than that of 0-d arrays,
    which matters for a single state."""
    arrays = [np.asarray(v, dtype=float) for v in values]
    shape = np.broadcast(*arrays).shape
    return [(a if a.shape == shape else np.broadcast_to(a, shape))[()] for a in arrays]


def regularised_slip(v_ideal, v, v_eps):
    """Eq. 3 with the signed denominators, made finite at zero speed.

    ``(v_ideal - v) / v_ideal`` while ``|v_ideal| >= |v|`` (driving), ``(v_ideal - v) / v``
    otherwise (braking); the denominator's magnitude is raised by ``v_eps`` so that the
    result is 0 at rest, and the result is limited to [-1, 1], the range the paper gives.
    """
    den = np.where(abs(v_ideal) >= abs(v), v_ideal, v)
    den = den + np.copysign(v_eps, den)
    return np.minimum(np.maximum((v_ideal - v) / den, -1.0), 1.0)


def screw_wrench(screw: Screw, soil: Soil, inter: Interaction, v_x, v_y, v_z, omega, sinkage,
                 *, excavation: bool = True, trench=None,
                 length_fraction: float = 1.0) -> ScrewWrench:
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
    length_fraction : float
        Fraction of the screw length this call stands for (a slice of the unit), in (0, 1].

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
    """
    k = _constants(screw, soil, inter)
    v_x, v_y, v_z, omega, h = _broadcast_states(v_x, v_y, v_z, omega, sinkage)
    r, chi, eps, ce, se = screw.r, k.chi, inter.v_eps, k.ce, k.se

    # Slip: axial (Eq. 3) for reporting, along the blade normal for the model.
    slip = regularised_slip(k.lead * omega, v_x, eps)  # ideal axial speed chi p omega / 2 pi
    slip_angle = np.arctan2(v_y, abs(v_x) + eps)  # Eq. 4, finite at rest
    w_ideal = chi * se * r * omega  # speed of the blade across itself, along n
    w_body = v_x * ce - chi * se * v_y  # body velocity along n at the lowest point
    # Blade-normal slip: Eq. 3 along n where it is driving, (w_ideal - w) w_ideal / max^2 in
    # general, which is continuous everywhere (also where w and w_ideal have opposite signs,
    # where Eq. 3 jumps from +1 to -1) and 0 for a still screw. It sets theta_m (Eq. 6).
    scale2 = np.maximum(abs(w_ideal), abs(w_body)) ** 2 + eps**2
    drive = (w_ideal - w_body) * w_ideal / scale2
    blade_slip = np.minimum(np.maximum(drive, -1.0), 1.0)
    # Slip sinkage (Eq. 27, stated for driving, 0 <= s <= 1) is the blades digging: only a
    # driving screw digs, not a braking one (the soil turning a free screw), nor a still one.
    # The positive part enters as p^2 / sqrt(p^2 + DIG_CORNER^2), which is C1.
    pos2 = np.maximum(drive, 0.0) ** 2
    trench_target = inter.c4 * np.minimum(pos2 / np.sqrt(pos2 + DIG_CORNER**2), 1.0)
    if trench is not None:
        h_b = np.maximum(h - np.asarray(trench, dtype=float), 0.0)
    elif excavation:
        h_b = np.maximum(h - trench_target, 0.0)
    else:
        h_b = np.maximum(h, 0.0)

    theta_f, theta_m, theta_r = contact_angles(h_b, r, inter, blade_slip)
    span = theta_f - theta_r
    tp = theta_r + span * _on_grid(_U, np.ndim(span))  # angle from the front, (G, ...)
    cos_tp, sin_tp = np.cos(tp), np.sin(tp)
    damping = np.maximum(0.0, 1.0 - inter.vertical_damping * v_z)  # Hunt-Crossley
    sigma = _normal_stress(tp, theta_f, theta_m, theta_r, k.sigma_m * damping, soil.n)  # R = r
    tau_max = soil.c + k.tan_phi * sigma  # Eq. 14

    # Two orientations, entry at +y (o = +1) and at -y (o = -1), stacked on a leading axis.
    # The actual angle is theta = o tp: cos(theta) = cos(tp) for both, sin(theta) = o sin(tp).
    lateral = np.tanh(v_y / eps)  # entry faces the lateral motion
    weight = np.array((0.5 + 0.5 * lateral, 0.5 - 0.5 * lateral))  # of o = +1, -1, (2, ...)
    sin_th = np.array((sin_tp, -sin_tp))  # (2, G, ...)

    # Sliding velocity of the surface at theta: axial and circumferential components.
    u_body = v_y * cos_tp + v_z * sin_th  # body velocity along e_theta
    u_theta = u_body + r * omega
    w_pt = ce * v_x - chi * se * u_body  # body velocity along n at theta
    u_n = ce * v_x - chi * se * u_theta
    u_t = chi * se * v_x + ce * u_theta
    # Shear displacements from entry: arc of the shearing ellipse (n), of the circle (t).
    arc_e = _cumulative_from_entry(np.hypot(cos_tp * k.inv_se, sin_tp),
                                   r * span)  # |dP_E/dtheta| of Eq. 17 integrated
    arc_c = r * (theta_f - tp)
    den_n = np.maximum(abs(w_pt), abs(w_ideal)) + eps
    j_n = np.minimum(np.maximum(u_n / den_n * arc_e, -k.d_s), k.d_s)
    j_t = u_t / (abs(u_t) + eps) * arc_c
    # Eq. 13 along n and t; dividing both by sqrt(1 + tau_t^2 / tau_max^2) keeps the combined
    # shear inside the Mohr-Coulomb strength of Eq. 14 at every point.
    j = np.array((j_n, j_t))
    m = np.copysign(np.expm1(abs(j) / -soil.K), j)
    m[1] *= inter.blade_shear_ratio
    stress = np.empty((3,) + j_n.shape)  # (tau_n, tau_t, sigma) on both orientations
    np.multiply(m, tau_max / np.hypot(1.0, m[1]), out=stress[:2])
    stress[2] = sigma

    # The wrench is linear in the stresses: integrate them against 1, cos(theta), sin(theta)
    # with the quadrature weights, into which the orientation blend is folded. Integrating
    # each orientation first and adding the two keeps mirror-image contributions cancelling
    # exactly.
    w_q = weight[:, None] * _on_grid(_W, np.ndim(span))  # (2, G, ...)
    basis = np.array((w_q, w_q * cos_tp, w_q * sin_th))  # (3, 2, G, ...)
    per_side = np.einsum("sog...,jog...->osj...", stress, basis)
    integrals = (per_side[0] + per_side[1]).reshape((9,) + np.shape(span))
    dA = (k.length * length_fraction * r) * span  # area per unit of the normalised arc
    fx, fy, fz, mx, my, mz, thrust, normal_load = dA * np.einsum("wi,i...->w...", k.wrench,
                                                                 integrals)
    bull = _bulldozing(h_b, r, k, soil, inter) * (length_fraction * np.tanh(v_x / eps))
    return ScrewWrench(
        fx=fx - bull, fy=fy, fz=fz, mx=mx, my=my, mz=mz, thrust=thrust, bulldozing=bull,
        slip=slip, slip_angle=slip_angle, blade_slip=blade_slip, sinkage=h,
        bearing_sinkage=h_b, contact_area=dA, normal_load=normal_load,
        trench_target=trench_target,
    )


DIG_CORNER = 0.02  # slip below which the excavation's onset is rounded (C1) [-]


@dataclass(frozen=True)
class _Constants:
    chi: int
    ce: float  # cos(eta_tip)
    se: float  # sin(eta_tip)
    inv_se: float  # 1 / sin(eta_tip) = sec(gamma) at the tip
    lead: float  # chi p / 2 pi: ideal axial speed per unit spin [m/rad]
    length: float  # screw length b [m]
    d_s: float  # Eq. 29 [m]
    tan_phi: float
    sigma_m: float  # peak normal stress factor of Eq. 10 with R = r, (k_c / b + k_phi) r^n [Pa]
    k_pc: float  # bulldozing cohesive coefficient [-]
    k_pg: float  # bulldozing weight coefficient [-]
    wrench: np.ndarray  # (8, 9), see _wrench_matrix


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


@lru_cache(maxsize=64)
def _constants(screw: Screw, soil: Soil, inter: Interaction) -> _Constants:
    """Parameter-only quantities of :func:`screw_wrench`, computed once per parameter set."""
    eta = screw.eta_tip
    tphi = math.tan(soil.phi)
    n_q = math.exp(math.pi * tphi) * math.tan(math.pi / 4 + soil.phi / 2) ** 2
    n_c = (n_q - 1.0) / tphi  # Terzaghi / Prandtl
    n_gamma = 2.0 * (n_q + 1.0) * tphi  # Vesic
    cos2 = math.cos(soil.phi) ** 2
    return _Constants(
        chi=screw.chi, ce=math.cos(eta), se=math.sin(eta), inv_se=1.0 / math.sin(eta),
        lead=screw.chi * screw.pitch / (2 * math.pi), length=screw.length,
        d_s=shearing_distance(screw),
        tan_phi=tphi, sigma_m=(soil.k_c / screw.length + soil.k_phi) * screw.r**soil.n,
        k_pc=(n_c - tphi) * cos2, k_pg=(2.0 * n_gamma / tphi + 1.0) * cos2,
        wrench=_wrench_matrix(math.cos(eta), math.sin(eta), screw.chi, screw.r),
    )


def _bulldozing(h, r: float, k: _Constants, soil: Soil, inter: Interaction):
    """End-face bulldozing resistance of a unit sunk by h [N] (Wong 2008, Eq. 2.84).

    ``R_b = w (0.67 c h K_pc + 0.5 gamma_s h^2 K_pgamma)`` over the chord ``w = 2 r sin
    theta_f`` of the sunken end face, with ``K_pc = (N_c - tan phi) cos^2 phi`` and
    ``K_pgamma = (2 N_gamma / tan phi + 1) cos^2 phi`` (Terzaghi N_c, Vesic N_gamma).
    """
    h = np.minimum(np.maximum(h, 0.0), r)
    chord = 2.0 * np.sqrt(2 * r * h - h * h)
    return inter.bulldozing * chord * h * (0.67 * soil.c * k.k_pc
                                           + 0.5 * soil.unit_weight * k.k_pg * h)


# --- traction curves (Section 5) ------------------------------------------------------------


@dataclass(frozen=True)
class TractionCurve:
    """F-s curve of one unit in the paper's Section 5 setting."""

    slip: np.ndarray  # [-]
    Fx: np.ndarray  # force along the unit's driving direction [N]
    Fy: np.ndarray  # lateral force [N]
    sinkage: np.ndarray  # h = h0 + c4 s [m]


def traction_curve(variant: str, screw: Screw, soil: Soil, inter: Interaction, slip,
                   omega: float = np.pi / 2, slip_angle: float = 0.0) -> TractionCurve:
    """F_x(s_x) of one unit at prescribed slip with h = h0 + c4 s_x (Section 5.1, Eq. 27).

    For the consistent variant the unit moves with v_x = p omega (1 - s) / 2 pi and
    v_y = v_x tan(alpha) (Eq. 5), and Fx is the axial force in the unit's driving direction.
    The curve is quasi-static: it is evaluated in the limit of a vanishing regularisation
    velocity (``v_eps`` = 1e-7 m/s), which otherwise fades the bulldozing out as the axial
    speed p omega (1 - s) / 2 pi falls below ``v_eps`` near s = 1.
    """
    s = np.asarray(slip, dtype=float)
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
    v_x = v_ideal * (1.0 - s)  # Eq. 5
    h = inter.h0 + inter.c4 * s  # Eq. 27
    out = screw_wrench(screw, soil, replace(inter, v_eps=1e-7), v_x, v_x * np.tan(slip_angle),
                       0.0, omega, h, excavation=False)
    drive = np.sign(v_ideal)
    return TractionCurve(slip=s, Fx=drive * out.fx, Fy=drive * out.fy, sinkage=h)


def static_sinkage(screw: Screw, soil: Soil, inter: Interaction, load: float,
                   length_fraction: float = 1.0) -> float:
    """Sinkage at which a still unit carries ``load`` [N] vertically (bisection) [m].

    This is the vertical force balance that replaces Eq. 27's h0 in the dynamic model.
    ``ValueError`` if the load is not positive or exceeds what the unit bears at h = r.
    """
    if not load > 0.0:
        raise ValueError(f"load must be > 0 N, got {load!r}")

    def fz(h: float) -> float:
        return float(screw_wrench(screw, soil, inter, 0.0, 0.0, 0.0, 0.0, h,
                                  length_fraction=length_fraction).fz)

    lo, hi = 0.0, screw.r
    if fz(hi) < load:
        raise ValueError(f"load must be below {fz(hi):.4g} N (the unit sunk to its radius), "
                         f"got {load:.4g} N")
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fz(mid) < load else (lo, mid)
    return 0.5 * (lo + hi)
