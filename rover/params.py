"""Parameters of the screw, the soil, the soil-screw interaction and the rover.

Every field is SI unless its name carries another unit (``eta_deg``). Each dataclass is
frozen and validates itself on construction: a bad value raises a ``ValueError`` that names
the field and its allowed range. Presets carry their source.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields, replace
from typing import Literal

import numpy as np

Hand = Literal["dextral", "sinistral"]

G_EARTH = 9.81  # standard gravity [m/s^2]


def check_range(owner: str, name: str, value, lo: float, hi: float, *,
                lo_open: bool = False, hi_open: bool = False) -> float:
    """``value`` as a float if it is a finite real number in the interval, else ``ValueError``.

    The one range check of the project: every parameter class and entry point uses it, so
    that every message reads ``owner.name must be in [lo, hi], got value``. numpy scalars
    are numbers; ``bool`` is not.
    """
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    message = f"{owner}.{name} must be in {interval}, got {value!r}"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating,
                                                                      np.integer)):
        raise ValueError(message)
    value = float(value)
    if not math.isfinite(value) or (value <= lo if lo_open else value < lo) \
            or (value >= hi if hi_open else value > hi):
        raise ValueError(message)
    return value


def _check_integer(obj: object, name: str, lo: int, hi: int) -> None:
    """``ValueError`` unless the field ``name`` is an integer in [lo, hi] (not a bool);
    stored as an int."""
    value = getattr(obj, name)
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
            or not lo <= value <= hi:
        raise ValueError(f"{type(obj).__name__}.{name} must be an integer in [{lo}, {hi}], "
                         f"got {value!r}")
    object.__setattr__(obj, name, int(value))


def _check(obj: object, name: str, lo: float, hi: float, **open_ends: bool) -> None:
    """:func:`check_range` on the field ``name`` of a frozen dataclass, stored as a float."""
    value = check_range(type(obj).__name__, name, getattr(obj, name), lo, hi, **open_ends)
    object.__setattr__(obj, name, value)


@dataclass(frozen=True)
class Screw:
    """Geometry of one Archimedean screw unit (paper Section 3.2)."""

    r1: float = 0.035  # cylinder radius [m], Section 5.1
    r2: float = 0.015  # blade height [m], Section 5.1
    n_turns: float = 4.0  # blade windings N [-], Section 5.1
    eta_deg: float = 16.0  # slope angle at mid-blade radius [deg], Section 5.1 / Fig. 11(b)
    hand: Hand = "dextral"  # winding direction; dextral = right-handed helix
    starts: int = 1  # number of blades (helix starts) [-]; Eq. 1 gives their common lead p

    def __post_init__(self) -> None:
        _check(self, "r1", 1e-4, 10.0)  # 0.1 mm up: below it the geometry degenerates
        _check(self, "r2", 1e-4, 10.0)
        _check(self, "n_turns", 0.0, 1000.0, lo_open=True)
        _check(self, "eta_deg", 0.0, 90.0, lo_open=True, hi_open=True)
        _check_integer(self, "starts", 1, 16)
        if self.hand not in ("dextral", "sinistral"):
            raise ValueError(f"Screw.hand must be 'dextral' or 'sinistral', got {self.hand!r}")

    @property
    def r(self) -> float:
        """Outer (blade-tip) radius r = r1 + r2 [m], Section 3.2."""
        return self.r1 + self.r2

    @property
    def eta(self) -> float:
        """Slope angle at the mid-blade radius [rad]."""
        return math.radians(self.eta_deg)

    @property
    def pitch(self) -> float:
        """Pitch p = pi (r + r1) tan(eta) [m], Eq. 1."""
        return math.pi * (self.r + self.r1) * math.tan(self.eta)

    @property
    def blade_spacing(self) -> float:
        """Axial distance between neighbouring blades, p / starts [m]."""
        return self.pitch / self.starts

    @property
    def length(self) -> float:
        """Screw length b = N p [m], Section 3.2."""
        return self.n_turns * self.pitch

    @property
    def eta_tip(self) -> float:
        """Blade angle at the tip radius r, tan(eta_tip) = p / (2 pi r) [rad].

        The shear surface of the consistent model is the cylinder of radius r, where the
        helix of pitch p is inclined by this angle, not by the mid-radius ``eta``.
        """
        return math.atan(self.pitch / (2.0 * math.pi * self.r))

    @property
    def chi(self) -> int:
        """Handedness sign: +1 dextral, -1 sinistral."""
        return 1 if self.hand == "dextral" else -1

    def mirrored(self) -> Screw:
        """The same screw with the other hand."""
        return replace(self, hand="sinistral" if self.hand == "dextral" else "dextral")


@dataclass(frozen=True)
class Soil:
    """Bekker pressure-sinkage and Mohr-Coulomb / Janosi-Hanamoto shear parameters."""

    n: float  # sinkage exponent [-], Eq. 10
    k_c: float  # cohesive modulus [N/m^(n+1)], Eq. 10
    k_phi: float  # frictional modulus [N/m^(n+2)], Eq. 10
    c: float  # cohesion [Pa], Eq. 14
    phi_deg: float  # internal friction angle [deg], Eq. 14
    K: float  # shear deformation modulus [m], Eq. 13
    density: float = 1600.0  # bulk density [kg/m^3]; rho g enters the bulldozing only (ours)
    name: str = "custom"
    source: str = ""

    def __post_init__(self) -> None:
        _check(self, "n", 0.1, 3.0)
        _check(self, "k_c", -1e7, 1e8)
        _check(self, "k_phi", 0.0, 1e10, lo_open=True)
        _check(self, "c", 0.0, 1e6)
        _check(self, "phi_deg", 0.0, 60.0, lo_open=True)
        _check(self, "K", 0.0, 1.0, lo_open=True)
        _check(self, "density", 0.0, 1e5, lo_open=True)

    @property
    def phi(self) -> float:
        """Internal friction angle [rad]."""
        return math.radians(self.phi_deg)


@dataclass(frozen=True)
class Interaction:
    """Coefficients of the soil-screw interaction (Eq. 6, 12, 27) and of the consistent model."""

    c1: float = 0.4  # peak-angle coefficient [-], Eq. 6, Section 5.1
    c2: float = 0.15  # peak-angle slip coefficient [-], Eq. 6, Section 5.1
    # exit-angle coefficient theta_r' = -c3 theta_f [-], Eq. 12: 0.5, the middle of the paper's
    # 0.2-0.8, for the vehicle presets; the paper's Section 5 setting is 0.2 (PAPER_INTERACTION)
    c3: float = 0.5
    c4: float = 0.03  # slip-sinkage coefficient [m], Eq. 27, Fig. 11(a)
    h0: float = 0.01  # static sinkage [m], Eq. 27, Section 5.1
    # The fields below are not in the paper; they belong to the consistent model (docs/model.md).
    blade_shear_ratio: float = 0.6  # along-blade / soil strength, tan(2/3 phi)/tan(phi) [-]
    bulldozing: float = 1.0  # scale on the end-face bulldozing resistance [-] (0 disables)
    # Hunt-Crossley damping of the normal stress, 1 - d v_z at slow vertical speeds [s/m]
    # (Hunt & Crossley 1975; 20 s/m damps the rover's slow vertical modes), limited to
    # 1 -+ damping_limit at fast ones, 1 - a tanh(d v_z / a): compaction, not the viscous
    # term, stops an impact (docs/model.md, "Plastic soil with memory")
    vertical_damping: float = 20.0
    damping_limit: float = 0.2  # a: largest fraction the damping moves the stress by [-]
    # Slope k_u of the elastic unloading-reloading line below the deepest sinkage so far
    # [Pa/m] (Wong 2008, Section 2.4.3: p = p_u - k_u (z_u - z); Chrono SCM's elastic
    # stiffness, 4e7 Pa/m in its deformable-soil demo, "larger than k_phi"); about 50 times
    # the paper soil's loading slope k_c / b + k_phi
    unloading_modulus: float = 4e7
    trench_time: float = 1.0  # time constant of the trench deepening towards c4 s [s]
    # Velocity regularisation at zero speed [m/s]. With 1 mm/s a screw held still while the
    # other drives creeps at the regularisation scale, its excavation flickers and the
    # simulation slows tenfold (docs/simulation.md, "Regularisation").
    v_eps: float = 3e-3

    def __post_init__(self) -> None:
        _check(self, "c1", 0.0, 1.0)
        _check(self, "c2", -1.0, 1.0)
        _check(self, "c3", 0.0, 1.0)
        _check(self, "c4", 0.0, 1.0)
        _check(self, "h0", 0.0, 1.0)
        _check(self, "blade_shear_ratio", 0.0, 1.0)
        _check(self, "bulldozing", 0.0, 10.0)
        _check(self, "vertical_damping", 0.0, 1e4)
        _check(self, "unloading_modulus", 0.0, 1e12, lo_open=True)
        _check(self, "damping_limit", 0.0, 1.0, lo_open=True)
        _check(self, "trench_time", 0.0, 100.0, lo_open=True)
        _check(self, "v_eps", 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class Motor:
    """Geared DC screw motor driven by a speed command (docs/simulation.md, "Motors").

    A proportional speed controller on a current-limited motor:
    ``tau = clip(gain (omega_cmd - omega), -torque_limit, torque_limit)`` at the screw joint,
    omega the joint speed (screw relative to the body). The rotor inertia reflected through
    the gear, ``gear_ratio**2 * rotor_inertia``, adds to the screw's own inertia about its
    axis. ``max_speed`` and ``max_acceleration`` are the limits every command, plan and
    tracker respects; nothing else in the project restates them.
    """

    max_speed: float  # largest screw speed that may be commanded [rad/s]
    max_acceleration: float  # largest planned screw acceleration [rad/s^2]
    torque_limit: float  # [N m]
    gain: float  # speed-loop gain [N m s/rad]
    rotor_inertia: float  # motor rotor [kg m^2]
    gear_ratio: float  # motor turns per screw turn [-]

    def __post_init__(self) -> None:
        _check(self, "max_speed", 0.0, 1000.0, lo_open=True)
        _check(self, "max_acceleration", 0.0, 1000.0, lo_open=True)
        _check(self, "torque_limit", 0.0, 1e6, lo_open=True)
        _check(self, "gain", 0.0, 1e7, lo_open=True)
        _check(self, "rotor_inertia", 0.0, 100.0)
        _check(self, "gear_ratio", 0.0, 1e4, lo_open=True)

    def torque(self, command, speed) -> np.ndarray:
        """Joint torque [N m] for commanded and actual joint speeds [rad/s] (the class's
        law; the command is first limited to +-max_speed)."""
        command = np.minimum(np.maximum(command, -self.max_speed), self.max_speed)
        torque = self.gain * (command - np.asarray(speed))
        return np.minimum(np.maximum(torque, -self.torque_limit), self.torque_limit)

    def shaft_energy(self, t, commands, speeds) -> float:
        """Mechanical work the motors deliver over sampled ``(N, 2)`` commands and speeds at
        times ``t`` (N,): the trapezoid integral of ``max(tau omega, 0)`` summed over the
        units [J]; braking power is not recovered."""
        power = np.maximum(self.torque(commands, speeds) * np.asarray(speeds), 0.0).sum(axis=1)
        return float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t)))

    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the screw joint, ``gear_ratio**2 * rotor_inertia`` [kg m^2]."""
        return self.gear_ratio**2 * self.rotor_inertia


def _vector(owner: str, name: str, value, lo: float, hi: float, **open_ends) -> tuple:
    """A 3-vector field as a tuple of floats, each checked by :func:`check_range`."""
    if isinstance(value, (str, bytes)) or not hasattr(value, "__len__") or len(value) != 3:
        raise ValueError(f"{owner}.{name} must be three numbers in [{lo:g}, {hi:g}], "
                         f"got {value!r}")
    return tuple(check_range(owner, f"{name}[{i}]", v, lo, hi, **open_ends)
                 for i, v in enumerate(value))


@dataclass(frozen=True)
class Unit:
    """One screw unit of a vehicle: the screw, its mass and where it is mounted."""

    core_radius: float  # cylinder radius r1 [m], Section 3.2
    blade_height: float  # blade height r2 [m], Section 3.2
    blade_angle_deg: float  # blade slope angle eta at the mid-blade radius [deg], Eq. 1
    turns: float  # blade windings N [-]; the length is b = N p, Section 3.2
    starts: int  # number of blades (helix starts) [-]
    hand: Hand  # "dextral" (right-handed helix) or "sinistral"
    mass: float  # [kg]
    mounting: tuple[float, float, float]  # axis midpoint in the body frame B [m]

    def __post_init__(self) -> None:
        _check(self, "core_radius", 1e-4, 10.0)
        _check(self, "blade_height", 1e-4, 10.0)
        _check(self, "blade_angle_deg", 0.0, 90.0, lo_open=True, hi_open=True)
        _check(self, "turns", 0.0, 1000.0, lo_open=True)
        _check_integer(self, "starts", 1, 16)
        if self.hand not in ("dextral", "sinistral"):
            raise ValueError(f"Unit.hand must be 'dextral' or 'sinistral', got {self.hand!r}")
        _check(self, "mass", 0.0, 1e6, lo_open=True)
        object.__setattr__(self, "mounting", _vector("Unit", "mounting", self.mounting,
                                                     -100.0, 100.0))

    @property
    def screw(self) -> Screw:
        """The unit's screw."""
        return Screw(r1=self.core_radius, r2=self.blade_height, n_turns=self.turns,
                     eta_deg=self.blade_angle_deg, hand=self.hand, starts=self.starts)


@dataclass(frozen=True)
class Vehicle:
    """A screw vehicle: a rigid main body, a left (+y) and a right (-y) unit, their motors.

    The two units must be mirror images: the same screw of opposite hands, mounted at
    (x, y, z) and (x, -y, z) with y > 0 for the left one (the force system evaluates the
    two units as one mirrored pair, docs/scenarios.md).
    """

    name: str
    body_mass: float  # main body without the units [kg]
    body_size: tuple[float, float, float]  # main body box (x, y, z) [m], drawn and reported
    body_inertia: tuple[float, float, float]  # principal moments about the body's centre
    #                                          of mass, along B's axes [kg m^2]
    left: Unit
    right: Unit
    motor: Motor

    def __post_init__(self) -> None:
        _check(self, "body_mass", 0.0, 1e7, lo_open=True)
        object.__setattr__(self, "body_size", _vector("Vehicle", "body_size", self.body_size,
                                                      0.0, 100.0, lo_open=True))
        object.__setattr__(self, "body_inertia", _vector(
            "Vehicle", "body_inertia", self.body_inertia, 0.0, 1e9, lo_open=True))
        a, b, c = self.body_inertia
        if a + b < c or b + c < a or a + c < b:
            raise ValueError(f"Vehicle.body_inertia must satisfy the triangle inequality "
                             f"(a rigid body's moments), got {self.body_inertia!r}")
        left, right = self.left, self.right
        if left.mounting[1] <= 0.0:
            raise ValueError(f"Vehicle.left.mounting[1] must be > 0 m (the left unit is at "
                             f"+y), got {left.mounting[1]!r}")
        mirror = replace(left, hand=right.hand,
                         mounting=(left.mounting[0], -left.mounting[1], left.mounting[2]))
        if left.hand == right.hand or mirror != right:
            raise ValueError("Vehicle.right must be the mirror image of Vehicle.left (the same "
                             "screw and mass, the other hand, mounting y negated)")

    @property
    def units(self) -> dict[str, Unit]:
        """Side to unit, left first (the order of :data:`rover.rigid.SIDES`)."""
        return {"left": self.left, "right": self.right}

    @property
    def mass(self) -> float:
        """Total mass [kg]."""
        return self.body_mass + self.left.mass + self.right.mass

    @property
    def length_scale(self) -> float:
        """Body length over the prototype's, :data:`REFERENCE_LENGTH` [-]: what the
        manoeuvre library, the planner's tolerances and the tracker's weights scale by."""
        return self.body_size[0] / REFERENCE_LENGTH

    @property
    def axial_speed(self) -> float:
        """Ideal axial speed of a unit at the motors' largest speed, p omega_max / 2 pi [m/s]."""
        return self.left.screw.pitch * self.motor.max_speed / (2 * math.pi)


#: The prototype's body length [m] (Section 2.2), motor speed [rad/s] and acceleration
#: [rad/s^2] (the `prototype` preset): the references that Vehicle.length_scale, the
#: planner's weights and the tracker's gains are normalised by, so that the prototype's
#: figures stay those it was tuned with and every other vehicle scales from them.
REFERENCE_LENGTH = 0.30
REFERENCE_SPEED = 6.0
REFERENCE_ACCELERATION = 2.0


# --- presets -------------------------------------------------------------------------------

#: Screw of the Section 5.1 simulations (r1 = 35 mm, r2 = 15 mm, N = 4, eta = 16 deg).
PAPER_SCREW = Screw()
#: Screw of the prototype, Section 2.2: 55 mm cylinder diameter, 12.5 mm blades, 16 deg, N = 4.
PROTOTYPE_SCREW = Screw(r1=0.0275, r2=0.0125, n_turns=4.0, eta_deg=16.0)
#: The prototype's ideal axial speed at REFERENCE_SPEED, p omega / 2 pi [m/s].
REFERENCE_AXIAL_SPEED = PROTOTYPE_SCREW.pitch * REFERENCE_SPEED / (2 * math.pi)
#: The paper's Section 5 setting: c1, c2, h0 as Section 5.1 gives them, and c3 = 0.2,
#: c4 = 0.03 m, the values the Fig. 11 captions hold fixed while they vary the others
#: ((a) eta with c3 = 0.2, c4 = 0.03; (b) c3 with eta = 16 deg, c4 = 0.03; (c) c4 with
#: eta = 16 deg, c3 = 0.2). Section 5.1 gives only the ranges c3 0.2-0.8, c4 0.01-0.03 m.
#: The vehicle presets (scenarios/) keep Interaction's default c3 = 0.5, the middle of that
#: range (docs/model.md, "Which Section 5.2 statements each variant reproduces").
PAPER_INTERACTION = Interaction(c3=0.2)

SOILS: dict[str, Soil] = {
    s.name: s
    for s in (
        Soil(n=1.0, k_c=1379.0, k_phi=814.4e3, c=170.0, phi_deg=35.0, K=0.018,
             name="paper",
             source="Section 5.1 of the paper (k_c, k_phi after Ishigami 2007; c, phi, K the "
                    "nominal lunar soil)"),
        Soil(n=1.0, k_c=1.4e3, k_phi=820e3, c=170.0, phi_deg=35.0, K=0.018,
             name="lunar_nominal",
             source="nominal lunar soil, Wong, Theory of Ground Vehicles, 4th ed. (2008)"),
        Soil(n=1.0, k_c=1.37e3, k_phi=814e3, c=800.0, phi_deg=37.2, K=0.018,
             name="ishigami_2007",
             source="lunar regolith simulant, Ishigami et al., J. Field Robotics 24(3), 2007"),
        Soil(n=1.1, k_c=0.99e3, k_phi=1528.43e3, c=1040.0, phi_deg=28.0, K=0.01,
             name="dry_sand",
             source="dry sand, Wong, Theory of Ground Vehicles, 4th ed. (2008), Table 2.3"),
        Soil(n=0.79, k_c=102e3, k_phi=5301e3, c=1300.0, phi_deg=31.1, K=0.012,
             name="lete_sand",
             source="LETE sand, Wong, Theory of Ground Vehicles, 4th ed. (2008), Table 2.3"),
    )
}
PAPER_SOIL = SOILS["paper"]


def soil(name: str) -> Soil:
    """Soil preset by name; ``ValueError`` listing the names if unknown."""
    try:
        return SOILS[name]
    except KeyError:
        raise ValueError(f"soil must be one of {', '.join(SOILS)}, got {name!r}") from None


def field_names(cls: type) -> list[str]:
    """Names of a parameter dataclass's fields, for command-line overrides."""
    return [f.name for f in fields(cls)]
