"""Parameters of the screw, the soil, the soil-screw interaction and the rover.

Every field is SI unless its name carries another unit (``eta_deg``). Each dataclass is
frozen and validates itself on construction: a bad value raises a ``ValueError`` that names
the field and its allowed range. Presets carry their source.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields, replace
from typing import Literal

Hand = Literal["dextral", "sinistral"]

G_EARTH = 9.81  # standard gravity [m/s^2]


def _check(obj: object, name: str, lo: float, hi: float, *, lo_open: bool = False,
           hi_open: bool = False) -> None:
    """Raise ValueError unless ``lo <= obj.name <= hi`` (open where asked) and finite."""
    value = getattr(obj, name)
    interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
    message = f"{type(obj).__name__}.{name} must be in {interval}, got {value!r}"
    if not isinstance(value, (int, float)) or isinstance(value, bool) or not math.isfinite(value):
        raise ValueError(message)
    if (value <= lo if lo_open else value < lo) or (value >= hi if hi_open else value > hi):
        raise ValueError(message)


@dataclass(frozen=True)
class Screw:
    """Geometry of one Archimedean screw unit (paper Section 3.2)."""

    r1: float = 0.035  # cylinder radius [m], Section 5.1
    r2: float = 0.015  # blade height [m], Section 5.1
    n_turns: float = 4.0  # blade windings N [-], Section 5.1
    eta_deg: float = 16.0  # slope angle at mid-blade radius [deg], Section 5.1 / Fig. 11(b)
    hand: Hand = "dextral"  # winding direction; dextral = right-handed helix

    def __post_init__(self) -> None:
        _check(self, "r1", 0.0, 10.0, lo_open=True)
        _check(self, "r2", 0.0, 10.0, lo_open=True)
        _check(self, "n_turns", 0.0, 1000.0, lo_open=True)
        _check(self, "eta_deg", 0.0, 90.0, lo_open=True, hi_open=True)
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
    unit_weight: float = 15.7e3  # bulk unit weight rho g [N/m^3], bulldozing only, Earth (ours)
    name: str = "custom"
    source: str = ""

    def __post_init__(self) -> None:
        _check(self, "n", 0.1, 3.0)
        _check(self, "k_c", -1e7, 1e8)
        _check(self, "k_phi", 0.0, 1e10, lo_open=True)
        _check(self, "c", 0.0, 1e6)
        _check(self, "phi_deg", 0.0, 60.0, lo_open=True)
        _check(self, "K", 0.0, 1.0, lo_open=True)
        _check(self, "unit_weight", 0.0, 1e6, lo_open=True)

    @property
    def phi(self) -> float:
        """Internal friction angle [rad]."""
        return math.radians(self.phi_deg)


@dataclass(frozen=True)
class Interaction:
    """Coefficients of the soil-screw interaction (Eq. 6, 12, 27) and of the consistent model."""

    c1: float = 0.4  # peak-angle coefficient [-], Eq. 6, Section 5.1
    c2: float = 0.15  # peak-angle slip coefficient [-], Eq. 6, Section 5.1
    c3: float = 0.5  # exit-angle coefficient theta_r' = -c3 theta_f [-], Eq. 12; middle of 0.2-0.8
    c4: float = 0.03  # slip-sinkage coefficient [m], Eq. 27, Fig. 11(a)
    h0: float = 0.01  # static sinkage [m], Eq. 27, Section 5.1
    # The fields below are not in the paper; they belong to the consistent model (docs/model.md).
    blade_shear_ratio: float = 0.6  # along-blade / soil strength, tan(2/3 phi)/tan(phi) [-]
    bulldozing: float = 1.0  # scale on the end-face bulldozing resistance [-] (0 disables)
    vertical_damping: float = 20.0  # Hunt-Crossley dissipation of the vertical force [s/m]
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
        _check(self, "trench_time", 0.0, 100.0, lo_open=True)
        _check(self, "v_eps", 0.0, 1.0, lo_open=True)


@dataclass(frozen=True)
class Rover:
    """The rover: a main body and two screw units, left (+y) and right (-y)."""

    mass: float = 6.4  # total mass [kg], Section 2.2
    body_length: float = 0.30  # [m], Section 2.2 (overall longitudinal length)
    body_width: float = 0.30  # [m], Section 2.2 (overall width)
    body_height: float = 0.20  # [m], Section 2.2 (overall height)
    screw_mass: float = 0.6  # mass of one screw unit, part of ``mass`` [kg] (our estimate)
    screw_spacing: float = 0.22  # lateral distance between the two screw axes [m] (our estimate)
    screw_drop: float = 0.06  # screw axes below the body's centre of mass [m] (our estimate)
    gravity: float = G_EARTH  # [m/s^2]; the prototype was tested on Earth

    def __post_init__(self) -> None:
        _check(self, "mass", 0.0, 1e4, lo_open=True)
        for name in ("body_length", "body_width", "body_height", "screw_spacing"):
            _check(self, name, 0.0, 100.0, lo_open=True)
        _check(self, "screw_mass", 0.0, self.mass / 2, lo_open=True, hi_open=True)
        _check(self, "screw_drop", 0.0, 100.0)
        _check(self, "gravity", 0.0, 100.0, lo_open=True)

    @property
    def weight_per_unit(self) -> float:
        """Nominal load carried by each screw unit [N]."""
        return 0.5 * self.mass * self.gravity


# --- presets -------------------------------------------------------------------------------

#: Screw of the Section 5.1 simulations (r1 = 35 mm, r2 = 15 mm, N = 4, eta = 16 deg).
PAPER_SCREW = Screw()
#: Screw of the prototype, Section 2.2: 55 mm cylinder diameter, 12.5 mm blades, 16 deg, N = 4.
PROTOTYPE_SCREW = Screw(r1=0.0275, r2=0.0125, n_turns=4.0, eta_deg=16.0)
#: Section 5.1 interaction coefficients: c1, c2, h0 as given, c3 = 0.5 and c4 = 0.03 m from
#: the ranges 0.2-0.8 and 0.01-0.03 m (Fig. 11 panels set their own c3, c4).
PAPER_INTERACTION = Interaction()
#: The prototype rover of Section 2.2 (6.4 kg, about 300 x 300 x 200 mm).
PROTOTYPE_ROVER = Rover()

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
