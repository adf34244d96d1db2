"""Rigid-body layout of the rover shared by the Drake plant and the planar planner model.

Body frame B: x forward along both screw axes, y to the left, z up, origin at the main body's
centre of mass. The left unit is at +y, the right at -y; their hands are the scenario's (the
presets: left dextral, right sinistral, docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rover.params import Vehicle

SIDES = ("left", "right")
SLICES = 3  # evaluation slices per unit, in the Drake rover and the planar model alike


def slice_offsets(length: float, slices: int = SLICES) -> np.ndarray:
    """Centres of ``slices`` equal pieces of a unit of ``length`` along its axis, measured
    from the axis middle, front (+x) first [m]."""
    return (0.5 - (np.arange(slices) + 0.5) / slices) * length


@dataclass(frozen=True)
class Layout:
    """Sizes and mass properties of a :class:`rover.params.Vehicle`."""

    body_size: tuple[float, float, float]  # main body box (x, y, z) [m]
    body_mass: float  # [kg]
    body_inertia: tuple[float, float, float]  # principal moments about the centre [kg m^2]
    screw_mass: float  # per unit [kg]
    screw_offsets: dict[str, np.ndarray]  # axis midpoint of each unit in B [m]
    screw_hands: dict[str, str]
    screw_radius: float  # blade-tip radius r [m]
    screw_length: float  # b [m]

    @property
    def mass(self) -> float:
        return self.body_mass + 2 * self.screw_mass

    def yaw_inertia(self) -> float:
        """Moment of inertia of the whole rover about B's z axis through its origin [kg m^2].

        The body's own moment, solid cylinders of radius r for the screws (as in the plant).
        """
        box = self.body_inertia[2]
        b, r = self.screw_length, self.screw_radius
        cyl = self.screw_mass * (b**2 / 12.0 + r**2 / 4.0)
        offs = sum(self.screw_mass * float(p[0] ** 2 + p[1] ** 2)
                   for p in self.screw_offsets.values())
        return box + 2 * cyl + offs


def layout(vehicle: Vehicle) -> Layout:
    """The vehicle's layout: its body, and the units at their mountings."""
    screw = vehicle.left.screw
    return Layout(
        body_size=vehicle.body_size, body_mass=vehicle.body_mass,
        body_inertia=vehicle.body_inertia, screw_mass=vehicle.left.mass,
        screw_offsets={side: np.array(unit.mounting) for side, unit in vehicle.units.items()},
        screw_hands={side: unit.hand for side, unit in vehicle.units.items()},
        screw_radius=screw.r, screw_length=screw.length)
