"""Smooth surrogate of the consistent traction model for the planner (numpy and CasADi).

The surrogate reproduces the planar outputs of :func:`rover.traction.screw_wrench` (f_x, f_y,
m_z and the slip sinkage c4 * dig) of one screw unit that carries its nominal load, as smooth
functions of the unit's velocity (v_x, v_y) and spin omega. It is the model's own mechanics
(docs/model.md, "Consistent variant"), with three changes that make it cheap and smooth:

* every kink (``abs``, ``max``, ``clip``, ``sign``, the branch switch of Eq. 3 and of
  Eq. 7-9) is replaced by a smooth function of small width (:class:`Smoothing`);
* the contact arc is integrated with the model's own trapezoid rule
  (:func:`rover.traction.arc_rule`), so that the two differ by the smoothing only, and the
  ellipse arc length of Eq. 17 by a fitted odd polynomial;
* the vertical balance that sets the bearing sinkage is closed explicitly: one evaluation at
  the surrogate's static bearing sinkage gives f_z, and a fitted power law of the unit's
  load-sinkage curve maps the load error to the bearing sinkage (docs/planner.md).

The same code runs on numpy arrays (any shape, broadcast) and on CasADi ``SX``/``MX``
symbols, as in AeroSandbox: :func:`_ops` picks the elementary functions by the argument type.
The fitted numbers are a plain JSON file, fitted for a scenario by
:mod:`planning.fit_surrogate` and kept in the disk cache (:mod:`planning.build`).
"""

from __future__ import annotations

import json
import types
from dataclasses import asdict, dataclass, field
from pathlib import Path

import casadi as cs
import numpy as np

from rover.params import Interaction, Screw, Soil, Vehicle, check_range
from rover.traction import DIG_CORNER, REGULARISATION_KNEE, arc_rule, kernel_params

_NUMPY = types.SimpleNamespace(sqrt=np.sqrt, exp=np.exp, tanh=np.tanh, cos=np.cos, sin=np.sin,
                               arccos=np.arccos, where=np.where)
_CASADI = types.SimpleNamespace(sqrt=cs.sqrt, exp=cs.exp, tanh=cs.tanh, cos=cs.cos, sin=cs.sin,
                                arccos=cs.acos, where=cs.if_else)


def _ops(*args) -> types.SimpleNamespace:
    """Elementary functions for the arguments: CasADi's if any is a CasADi matrix, else
    numpy's."""
    if any(isinstance(a, (cs.SX, cs.MX, cs.DM)) for a in args):
        return _CASADI
    return _NUMPY


@dataclass(frozen=True)
class Smoothing:
    """Widths of the smooth replacements of the model's kinks."""

    velocity: float = 1e-4  # |.|, max and the Eq. 3 branch switch on speeds [m/s]
    displacement_fraction: float = 1e-3  # sign of a shear displacement, fraction of K [-]
    clip_fraction: float = 0.05  # corner of the d_s clip, fraction of d_s [-]
    slip: float = 0.02  # corner of the [-1, 1] clip of the blade slip [-]
    angle: float = 0.01  # front/rear switch of the normal stress at theta_m, Eq. 7 [rad]
    dig: float = 0.005  # corners of max(slip, 0) and of min(dig, 1) [-]

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            object.__setattr__(self, name, check_range("Smoothing", name, value, 0.0, 1.0,
                                                       lo_open=True))


#: The envelope's axial and lateral speeds per ideal axial speed p omega_max / 2 pi and per
#: rolling speed r omega_max (for the prototype 0.08 m/s and 0.15 m/s at 6 rad/s): a unit
#: threading forward moves at most at its ideal axial speed plus a turn's share, one rolling
#: sideways at a fraction of its tip speed.
ENVELOPE_AXIAL = 1.38
ENVELOPE_LATERAL = 0.625


@dataclass(frozen=True)
class Envelope:
    """Operating envelope of one unit over which the surrogate is fitted and checked."""

    v_x: float  # largest |v_x| of the unit's axis midpoint [m/s]
    v_y: float  # largest |v_y| [m/s]
    omega: float  # largest |omega| [rad/s], the motors' limit

    def __post_init__(self) -> None:
        for name in ("v_x", "v_y", "omega"):
            check_range("Envelope", name, getattr(self, name), 0.0, 1e4, lo_open=True)

    @classmethod
    def for_vehicle(cls, vehicle: Vehicle) -> Envelope:
        """The envelope of a vehicle's units at its motors' largest speed."""
        w = vehicle.motor.max_speed
        return cls(v_x=ENVELOPE_AXIAL * vehicle.axial_speed,
                   v_y=ENVELOPE_LATERAL * vehicle.left.screw.r * w, omega=w)


@dataclass(frozen=True)
class Coefficients:
    """Everything the surrogate needs: the model's parameters and the fitted numbers."""

    screw: Screw  # the dextral unit (the sinistral one is its mirror image)
    soil: Soil
    interaction: Interaction
    load: float  # vertical load carried by the unit [N] (Scenario.weight_per_unit)
    gravity: float  # [m/s^2], for the soil's unit weight in the bulldozing term
    h_static: float  # bearing sinkage at which the surrogate's still unit carries load [m]
    load_exponent: float  # p of f_z ~ h_b^p used to close the vertical balance [-], fitted
    ellipse_arc: tuple[float, ...]  # odd-polynomial coefficients of the arc length of Eq. 17
    envelope: Envelope
    smoothing: Smoothing = field(default_factory=Smoothing)
    fidelity: dict[str, float] = field(default_factory=dict)  # report of the fit

    def __post_init__(self) -> None:
        if self.screw.hand != "dextral":
            raise ValueError(f"Coefficients.screw.hand must be 'dextral', got "
                             f"{self.screw.hand!r}")
        for name, lo, hi in (("load", 0.0, 1e7), ("gravity", 0.0, 100.0),
                             ("h_static", 0.0, self.screw.r), ("load_exponent", 0.1, 10.0)):
            object.__setattr__(self, name, check_range("Coefficients", name,
                                                       getattr(self, name), lo, hi,
                                                       lo_open=True))

    def to_json_text(self) -> str:
        """The coefficients as plain JSON (read back by :meth:`from_json`)."""
        data = asdict(self)
        data["ellipse_arc"] = list(self.ellipse_arc)
        return json.dumps(data, indent=2) + "\n"

    @classmethod
    def from_json(cls, path: str | Path) -> Coefficients:
        """Read coefficients written by :meth:`to_json_text`."""
        data = json.loads(Path(path).read_text())
        return cls(screw=Screw(**data["screw"]), soil=Soil(**data["soil"]),
                   interaction=Interaction(**data["interaction"]), load=data["load"],
                   gravity=data["gravity"], h_static=data["h_static"],
                   load_exponent=data["load_exponent"],
                   ellipse_arc=tuple(data["ellipse_arc"]),
                   smoothing=Smoothing(**data["smoothing"]),
                   envelope=Envelope(**data["envelope"]), fidelity=data["fidelity"])


@dataclass(frozen=True)
class PlanarWrench:
    """Planar outputs of the surrogate for one unit (arrays or CasADi expressions).

    Forces in the unit frame U, moment about U's z axis through the axis midpoint, as in
    :class:`rover.traction.ScrewWrench`.
    """

    fx: object  # axial force [N]
    fy: object  # lateral force [N]
    mz: object  # moment about the vertical [N m]
    slip_sinkage: object  # c4 * dig, the slip-induced sinkage h - h_b of Eq. 27 [m]
    bearing_sinkage: object  # h_b from the vertical balance [m]
    fz: object  # vertical force of the balanced evaluation (close to the load) [N]


class Surrogate:
    """Smooth planar wrench of a loaded screw unit, for numpy arrays or CasADi symbols.

    Parameters
    ----------
    coefficients : Coefficients
        Model parameters and fitted numbers (:func:`planning.build.planar_model` fits them
        for a scenario).
    """

    def __init__(self, coefficients: Coefficients):
        self.coefficients = c = coefficients
        self._u, self._w = arc_rule()  # nodes on [0, 1] of the arc, from exit to entry
        p = kernel_params(c.screw, c.soil, c.interaction, c.gravity)  # the model's constants
        self._ce, self._se, self._d_s, self._tan_phi = p.ce, p.se, p.d_s, p.tan_phi
        self._sigma_m = p.sigma_m  # Eq. 10 with R = r
        self._bull_c = 0.67 * p.c * p.k_pc  # Wong 2008, Eq. 2.84
        self._bull_g = 0.5 * p.unit_weight * p.k_pg

    # --- smooth elementary functions ---------------------------------------------------

    @staticmethod
    def _sabs(o, x, d):
        return o.sqrt(x * x + d * d)

    @staticmethod
    def _smax(o, a, b, d):
        return 0.5 * (a + b + o.sqrt((a - b) ** 2 + d * d))

    @staticmethod
    def _smin(o, a, b, d):
        return 0.5 * (a + b - o.sqrt((a - b) ** 2 + d * d))

    @staticmethod
    def _rate(o, speed, eps):
        """A speed magnitude (>= 0) raised to no less than ``eps`` near zero (C2): the
        model's :func:`rover.traction.regularised_speed`, exact above its knee."""
        knee = REGULARISATION_KNEE * eps
        q = speed * speed / (knee * knee)
        return o.where(speed >= knee, speed, knee * (0.375 + q * (0.75 - 0.125 * q)))

    @staticmethod
    def _sclip(o, x, c, d):
        """Smooth clip of x to [-c, c] with corners of width d."""
        return 0.5 * (o.sqrt((x + c) ** 2 + d * d) - o.sqrt((x - c) ** 2 + d * d))

    def _mobilised(self, o, j):
        """Smooth sgn(j) (1 - exp(-|j| / K)), Eq. 13 without tau_max."""
        K = self.coefficients.soil.K
        q = o.sqrt(j * j + (self.coefficients.smoothing.displacement_fraction * K) ** 2)
        return (1.0 - o.exp(-q / K)) * j / q

    def _arc(self, o, theta):
        """Arc length of the shearing ellipse from the lowest point to theta [m], Eq. 17.

        Odd polynomial fitted to ``int_0^theta r sqrt(cos^2 / sin^2(eta_tip) + sin^2)``.
        """
        t2 = theta * theta
        acc = 0.0
        for a in reversed(self.coefficients.ellipse_arc):
            acc = acc * t2 + a
        return acc * theta

    # --- the model ---------------------------------------------------------------------

    def _slips(self, o, v_x, v_y, omega):
        """Blade-normal slip and the spin-driven dig of a dextral unit (docs/model.md, 3, 10).

        Both use the ratio ``(w_ideal - w) w_ideal / rho(max(|w|, |w_ideal|))^2``, with
        rho a smooth max(., v_eps), as the model's ``regularised_speed`` (exact above its knee):
        the slip is the ratio limited to [-1, 1] (Eq. 3 along n where it drives, continuous
        everywhere); the dig is its driving part p = max(ratio, 0), rounded as
        ``p^2 / sqrt(p^2 + DIG_CORNER^2)`` and limited to 1, as in the model.
        """
        c, sm = self.coefficients, self.coefficients.smoothing
        eps, dv, r = c.interaction.v_eps, sm.velocity, c.screw.r
        w_i = self._se * r * omega  # blade speed across itself, along n
        w_b = self._ce * v_x - self._se * v_y  # body velocity along n at the lowest point
        big = self._smax(o, self._sabs(o, w_i, dv), self._sabs(o, w_b, dv), dv)
        den = self._rate(o, big, eps)
        ratio = (w_i - w_b) * w_i / (den * den)
        blade_slip = self._sclip(o, ratio, 1.0, sm.slip)
        pos = self._smax(o, ratio, 0.0, sm.dig)
        dig = pos * pos / o.sqrt(pos * pos + DIG_CORNER**2)
        return blade_slip, self._smin(o, dig, 1.0, sm.dig)

    def _contact(self, o, v_x, v_y, omega, blade_slip, h_b, *, vertical_only=False):
        """Contact forces (fx, fy, fz, mz) of a dextral unit bearing at h_b (Eq. 6-14)."""
        c, sm = self.coefficients, self.coefficients.smoothing
        screw, soil, inter = c.screw, c.soil, c.interaction
        r, eps, dv, ce, se = screw.r, inter.v_eps, sm.velocity, self._ce, self._se
        theta_f = o.arccos(1.0 - h_b / r)  # Eq. 11
        theta_r = -inter.c3 * theta_f  # Eq. 12
        theta_m = (inter.c1 + inter.c2 * blade_slip) * theta_f  # Eq. 6
        span = theta_f - theta_r
        arc_f = self._arc(o, theta_f)
        w_i = se * r * omega
        a_i = self._sabs(o, w_i, dv)
        side = o.tanh(v_y / eps)  # entry faces the lateral motion (two orientations blended)
        fx = fy = fz = mz = 0.0
        for u, weight in zip(self._u, self._w, strict=True):
            tp = theta_r + span * u  # angle from the front
            cth, sth = o.cos(tp), o.sin(tp)
            front = cth - o.cos(theta_f)  # Eq. 8
            rear = o.cos(theta_f - (tp - theta_r) / (theta_m - theta_r)
                         * (theta_f - theta_m)) - o.cos(theta_f)  # Eq. 9
            ahead = 0.5 * (1.0 + o.tanh((tp - theta_m) / sm.angle))
            shape = self._smax(o, ahead * front + (1.0 - ahead) * rear, 0.0, 1e-12)
            sigma = self._sigma_m * shape**soil.n  # Eq. 7, 10
            tau_max = soil.c + self._tan_phi * sigma  # Eq. 14
            u_theta = v_y * cth + r * omega  # circumferential sliding speed
            w_pt = ce * v_x - se * v_y * cth  # body velocity along n at tp
            u_n = ce * v_x - se * u_theta
            u_t = se * v_x + ce * u_theta
            den = self._rate(o, self._smax(o, self._sabs(o, w_pt, dv), a_i, dv), eps)
            j_n = self._sclip(o, u_n / den * (arc_f - self._arc(o, tp)), self._d_s,
                              sm.clip_fraction * self._d_s)
            j_t = u_t / self._rate(o, self._sabs(o, u_t, dv), eps) * r * (theta_f - tp)
            m_n = self._mobilised(o, j_n)
            m_t = inter.blade_shear_ratio * self._mobilised(o, j_t)
            scale = tau_max / o.sqrt(1.0 + m_t * m_t)  # Mohr-Coulomb bound of the model
            tau_n, tau_t = m_n * scale, m_t * scale
            f_x = -ce * tau_n - se * tau_t
            f_th = se * tau_n - ce * tau_t
            fz = fz + weight * (side * f_th * sth + sigma * cth)
            if not vertical_only:
                fx = fx + weight * f_x
                fy = fy + weight * (f_th * cth - side * sigma * sth)
                mz = mz - weight * side * r * sth * f_x
        dA = screw.length * r * span
        return dA * fx, dA * fy, dA * fz, dA * mz

    def _bulldozing(self, o, h, v_x):
        """End-face bulldozing resistance of a unit sunk by h (Wong 2008, Eq. 2.84) [N]."""
        c = self.coefficients
        r = c.screw.r
        chord = 2.0 * o.sqrt(2.0 * r * h - h * h)
        return (c.interaction.bulldozing * chord * h * (self._bull_c + self._bull_g * h)
                * v_x / self._rate(o, self._sabs(o, v_x, c.smoothing.velocity),
                                   c.interaction.v_eps))

    def still_vertical_force(self, h_b: float) -> float:
        """Vertical force of a still unit whose soil bears at h_b [N] (surrogate quadrature)."""
        return float(self._contact(_NUMPY, 0.0, 0.0, 0.0, 0.0, h_b, vertical_only=True)[2])

    def planar(self, v_x, v_y, omega, hand: str = "dextral") -> PlanarWrench:
        """Planar wrench of a unit carrying the nominal load.

        Parameters
        ----------
        v_x, v_y : array_like or casadi symbol
            Velocity of the unit's axis midpoint in its frame U [m/s].
        omega : array_like or casadi symbol
            Spin about U's +x [rad/s].
        hand : {"dextral", "sinistral"}
            The unit's hand; the sinistral unit is the dextral one mirrored (y -> -y).

        Returns
        -------
        PlanarWrench

        Notes
        -----
        The vertical balance f_z(h_b) = load is closed by one explicit step: with the still
        unit's load-sinkage law f_z ~ h_b^p (fitted exponent p), the bearing sinkage is
        ``h_b = h_static (load / f_z(h_static))^(1/p)`` where f_z(h_static) is the vertical
        force at the current velocities; h_b sets the contact and the end-face bulldozing.
        The geometric sinkage is ``h = h_b + c4 dig`` (Eq. 27 read as excavation,
        docs/model.md item 10).
        """
        if hand not in ("dextral", "sinistral"):
            raise ValueError(f"hand must be 'dextral' or 'sinistral', got {hand!r}")
        o = _ops(v_x, v_y, omega)
        mirror = -1.0 if hand == "sinistral" else 1.0
        v_y, omega = mirror * v_y, mirror * omega
        c = self.coefficients
        blade_slip, dig = self._slips(o, v_x, v_y, omega)
        fz0 = self._contact(o, v_x, v_y, omega, blade_slip, c.h_static, vertical_only=True)[2]
        h_b = c.h_static * (c.load / fz0) ** (1.0 / c.load_exponent)
        fx, fy, fz, mz = self._contact(o, v_x, v_y, omega, blade_slip, h_b)
        fx = fx - self._bulldozing(o, h_b, v_x)
        return PlanarWrench(fx=fx, fy=mirror * fy, mz=mirror * mz,
                            slip_sinkage=c.interaction.c4 * dig,
                            bearing_sinkage=h_b, fz=fz)
