"""Rigid-body layout of the rover shared by the Drake plant and the planar planner model.

Body frame B: x forward along both screw axes, y to the left, z up, origin at the main body's
centre. The left unit (+y) is dextral, the right unit (-y) sinistral (docs/model.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rover.params import Rover, Screw

SIDES = ("left", "right")
SLICES = 3  # evaluation slices per unit, in the Drake rover and the planar model alike


def slice_offsets(length: float, slices: int = SLICES) -> np.ndarray:
    """Centres of ``slices`` equal pieces of a unit of ``length`` along its axis, measured
    from the axis middle, front (+x) first [m]."""
    return (0.5 - (np.arange(slices) + 0.5) / slices) * length


@dataclass(frozen=True)
class Layout:
    """Sizes and mass properties derived from :class:`Rover` and :class:`Screw`."""

    body_size: tuple[float, float, float]  # main body box (x, y, z) [m]
    body_mass: float  # [kg]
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

        Box for the body, solid cylinders of radius r1..r for the screws (as in the plant).
        """
        lx, ly, _ = self.body_size
        box = self.body_mass * (lx**2 + ly**2) / 12.0
        b, r = self.screw_length, self.screw_radius
        cyl = self.screw_mass * (b**2 / 12.0 + r**2 / 4.0)
        offs = sum(self.screw_mass * float(p[0] ** 2 + p[1] ** 2)
                   for p in self.screw_offsets.values())
        return box + 2 * cyl + offs


def layout(rover: Rover, screw: Screw) -> Layout:
    """The rover's layout: body box between the screws, screws below the body centre."""
    half = rover.screw_spacing / 2
    body = (rover.body_length, max(rover.screw_spacing - 2 * screw.r - 0.01, 0.05),
            rover.body_height / 2)
    return Layout(
        body_size=body,
        body_mass=rover.mass - 2 * rover.screw_mass,
        screw_mass=rover.screw_mass,
        screw_offsets={"left": np.array([0.0, half, -rover.screw_drop]),
                       "right": np.array([0.0, -half, -rover.screw_drop])},
        screw_hands={"left": "dextral", "right": "sinistral"},
        screw_radius=screw.r,
        screw_length=screw.length,
    )
