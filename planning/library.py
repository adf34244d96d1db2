"""The manoeuvre library: named goal poses with feasible durations, planned pose to pose.

Each entry is a goal (x [m], y [m], yaw [rad]) from the origin at rest and a duration [s],
stated for the prototype (a 0.30 m body, 5.8 cm/s ideal axial speed at 6 rad/s: the straight
metre at 2.5 cm/s on average). For another vehicle the goals' lengths scale with its body
length (:attr:`rover.params.Vehicle.length_scale`) and the durations with that length over
its ideal axial speed, so that every vehicle drives the same manoeuvres at the same share of
its abilities; the planner decides how to combine the screws.
"""

from __future__ import annotations

import math

from planning.nlp import planner
from planning.result import PlanResult
from rover.params import REFERENCE_AXIAL_SPEED, Vehicle
from rover.scenario import Scenario, resolve

#: name -> (goal pose, duration [s]) for the prototype
MANOEUVRES: dict[str, tuple[tuple[float, float, float], float]] = {
    "straight": ((1.0, 0.0, 0.0), 40.0),
    "sideways": ((0.0, 0.5, 0.0), 20.0),
    "diagonal": ((0.5, 0.5, 0.0), 40.0),
    "turn": ((0.0, 0.0, math.pi / 2), 40.0),
    "pose": ((0.6, -0.3, math.radians(45.0)), 45.0),
}


def manoeuvre(name: str, vehicle: Vehicle) -> tuple[tuple[float, float, float], float]:
    """Goal and duration of library manoeuvre ``name`` for ``vehicle`` (module docstring)."""
    if name not in MANOEUVRES:
        raise ValueError(f"manoeuvre must be one of {', '.join(MANOEUVRES)}, got {name!r}")
    (x, y, yaw), duration = MANOEUVRES[name]
    lam = vehicle.length_scale
    time_scale = lam * REFERENCE_AXIAL_SPEED / vehicle.axial_speed
    return (lam * x, lam * y, yaw), duration * time_scale


def plan_manoeuvre(name: str, scenario: Scenario | str | None = None, nodes: int = 80,
                   transcription: str = "trapezoidal") -> PlanResult:
    """Plan the library manoeuvre ``name`` for ``scenario`` (default the prototype)."""
    scenario = resolve(scenario)
    goal, duration = manoeuvre(name, scenario.vehicle)
    return planner(scenario, nodes, transcription).solve(goal, duration)


if __name__ == "__main__":  # `python -m planning.library`: fill the disk cache (map, planner)
    planner()
