"""Physical model of the screw drive rover: parameters, scenarios, geometry and traction.

Pure numpy and numba; no Drake or CasADi here. See docs/model.md for the equations and
readings, docs/scenarios.md for the scenario schema.
"""

__version__ = "0.1.0"  # the package's version, read by pyproject.toml (one source)

from rover.files import use_kernel_cache
from rover.params import (
    PAPER_INTERACTION,
    PAPER_SCREW,
    PAPER_SOIL,
    PROTOTYPE_SCREW,
    SOILS,
    Interaction,
    Motor,
    Screw,
    Soil,
    Unit,
    Vehicle,
    soil,
)
from rover.scenario import Scenario

use_kernel_cache()  # before any kernel is compiled or loaded (none of the above loads one)

_TRACTION = ("ScrewWrench", "paper_traction", "screw_wrench", "traction_curve")


def __getattr__(name: str):
    """The traction model on first use: importing it compiles or loads numba kernels, which
    ``screw-rover --help`` and the parameter classes do not need."""
    if name in _TRACTION:
        import rover.traction

        return getattr(rover.traction, name)
    raise AttributeError(f"module 'rover' has no attribute {name!r}")


__all__ = [
    "__version__", "PAPER_INTERACTION", "PAPER_SCREW", "PAPER_SOIL", "PROTOTYPE_SCREW", "SOILS",
    "Interaction", "Motor", "Scenario", "Screw", "ScrewWrench", "Soil", "Unit", "Vehicle",
    "paper_traction", "screw_wrench", "soil", "traction_curve",
]
