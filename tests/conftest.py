"""Shared fixtures and helpers: the paper's Section 5.1 parameter set; the soil-mismatch
worlds of the closed-loop tests; a soil-force system's context with fixed inputs."""

from dataclasses import replace

import pytest

from rover.params import PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL
from rover.rigid import SIDES
from rover.scenario import resolve, with_soil

PROTOTYPE = resolve("prototype")
#: The parameters the closed-loop tests put 25 % off in the simulated world.
MISMATCH = [("soil", "k_phi"), ("soil", "phi_deg"), ("soil", "K"), ("interaction", "c4")]


def mismatched(where: str, field: str, factor: float):
    """The prototype scenario with one soil or interaction parameter scaled: the world."""
    if where == "soil":
        return with_soil(PROTOTYPE, **{field: getattr(PROTOTYPE.soil, field) * factor})
    return replace(PROTOTYPE, interaction=replace(
        PROTOTYPE.interaction, **{field: getattr(PROTOTYPE.interaction, field) * factor}))


@pytest.fixture
def paper_set():
    return PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION


def fixed_inputs(parts, system, X_WB, V_WB, spins):
    """A context of ``system`` whose input is the plant's state for a body pose X_WB, body
    spatial velocity V_WB (in W) and joint speeds ``spins`` (left, right)."""
    plant = parts.plant
    pc = plant.CreateDefaultContext()
    parts.floating_joint.SetPose(pc, X_WB)
    parts.floating_joint.set_angular_velocity(pc, V_WB[:3])
    parts.floating_joint.set_translational_velocity(pc, V_WB[3:])
    for side, w in zip(SIDES, spins, strict=True):
        parts.joints[side].set_angular_rate(pc, w)
    ctx = system.CreateDefaultContext()
    system.GetInputPort("state").FixValue(ctx, plant.GetPositionsAndVelocities(pc))
    return ctx
