"""Physical model of the screw drive rover: parameters, geometry and soil-screw traction.

Pure numpy; no Drake or CasADi here. See docs/model.md for the equations and readings.
"""

from rover.params import (
    PAPER_INTERACTION,
    PAPER_SCREW,
    PAPER_SOIL,
    PROTOTYPE_ROVER,
    PROTOTYPE_SCREW,
    SOILS,
    Interaction,
    Rover,
    Screw,
    Soil,
    soil,
)
from rover.traction import ScrewWrench, paper_traction, screw_wrench, traction_curve

__all__ = [
    "PAPER_INTERACTION", "PAPER_SCREW", "PAPER_SOIL", "PROTOTYPE_ROVER", "PROTOTYPE_SCREW",
    "SOILS", "Interaction", "Rover", "Screw", "ScrewWrench", "Soil", "paper_traction",
    "screw_wrench", "soil", "traction_curve",
]
