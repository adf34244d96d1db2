"""The manoeuvre library: named goal poses with feasible durations, planned pose to pose.

Each entry is a goal (x [m], y [m], yaw [rad]) from the origin at rest and a duration [s]
that leaves margin at the 6 rad/s speed limit (ideal axial speed p omega / 2 pi = 5.8 cm/s,
so the straight metre at 2.5 cm/s on average); the planner decides how to combine the screws.
"""

from __future__ import annotations

import math
from functools import cache

from planning.problem import Planner, PlanResult

#: name -> (goal pose, duration [s])
MANOEUVRES: dict[str, tuple[tuple[float, float, float], float]] = {
    "straight": ((1.0, 0.0, 0.0), 40.0),
    "sideways": ((0.0, 0.5, 0.0), 20.0),
    "diagonal": ((0.5, 0.5, 0.0), 40.0),
    "turn": ((0.0, 0.0, math.pi / 2), 40.0),
    "pose": ((0.6, -0.3, math.radians(45.0)), 45.0),
}


@cache
def planner(nodes: int = 80, transcription: str = "trapezoidal") -> Planner:
    """The library's planner (built once per grid; the NLP takes the goal as a parameter)."""
    return Planner(nodes=nodes, transcription=transcription)


def plan_manoeuvre(name: str, nodes: int = 80,
                   transcription: str = "trapezoidal") -> PlanResult:
    """Plan the library manoeuvre ``name``; ValueError listing the names if unknown."""
    if name not in MANOEUVRES:
        raise ValueError(f"manoeuvre must be one of {', '.join(MANOEUVRES)}, got {name!r}")
    goal, duration = MANOEUVRES[name]
    return planner(nodes, transcription).solve(goal, duration)


if __name__ == "__main__":  # `python -m planning.library`: fill the disk cache (map, planner)
    planner()
