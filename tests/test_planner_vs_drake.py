"""The planar model against the Drake rover, driven by the same screw-speed profile.

The planned screw speeds (linear between knots) are the Drake rover's commanded speeds
(open loop, speed-controlled motors, three slices per unit, trench with memory, free pitch,
roll and heave) and the planar model's screw speeds. Stated tolerance: the two paths agree
within 5 % of the distance travelled plus 5 mm, and the headings within 2 degrees (measured:
1.1 cm on the 0.4 m straight, 1.6 cm and 0.43 degrees on the 0.3 m sideways move); the
difference comes from what the planar model leaves out (the motors' speed droop, load
transfer between the units through roll and pitch, the trench's lag) and from the surrogate.
"""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from planning.build import planar_model
from planning.nlp import Planner
from systems.controller import planar_pose
from systems.plant import build_rover_diagram
from systems.simulation import DEFAULT_INTEGRATION, body_height, rest_sinkage

CASES = {"straight": ((0.4, 0.0, 0.0), 20.0), "sideways": ((0.0, 0.3, 0.0), 15.0)}


def drake_path(t, speeds, sample):
    """Body (x, y, yaw) of the Drake rover under commanded ``speeds`` (K, 2) at ``sample``."""
    rd = build_rover_diagram()
    builder = DiagramBuilder()
    rover = builder.AddSystem(rd.diagram)
    source = builder.AddSystem(TrajectorySource(PiecewisePolynomial.FirstOrderHold(
        t, np.asarray(speeds).T)))
    builder.Connect(source.get_output_port(), rover.GetInputPort("commanded_speeds"))
    log = LogVectorOutput(rover.GetOutputPort("state"), builder, 0.05)
    diagram = builder.Build()
    simulator = DEFAULT_INTEGRATION.simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = rd.plant.GetMyMutableContextFromRoot(context)
    rd.rover.floating_joint.SetPose(plant_context, RigidTransform(
        RollPitchYaw(0.0, 0.0, 0.0), [0.0, 0.0, body_height(rd, rest_sinkage(rd))]))
    simulator.Initialize()
    simulator.AdvanceTo(float(t[-1]))
    data = log.FindLog(context)
    q0 = rd.rover.floating_joint.position_start()
    pose = np.array([planar_pose(q) for q in data.data()[q0:q0 + 7].T])
    pose[:, 2] = np.unwrap(pose[:, 2])
    return np.stack([np.interp(sample, data.sample_times(), p) for p in pose.T], axis=1)


@pytest.fixture(scope="module")
def planner():
    return Planner(planar_model(), transcription="hermite-simpson", nodes=40)


@pytest.mark.parametrize("name", list(CASES))
def test_planar_and_drake_paths_agree(planner, name):
    goal, duration = CASES[name]
    plan = planner.solve(goal, duration)
    assert plan.goal_reached
    planar = planar_model().simulate(plan.t, plan.x[:, 6:8])[:, :3]
    drake = drake_path(plan.t, plan.x[:, 6:8], plan.t)
    distance = float(np.hypot(*goal[:2]))
    gap = np.hypot(*(drake[:, :2] - planar[:, :2]).T)
    assert gap.max() < 0.05 * distance + 0.005, gap.max()
    assert np.abs(drake[:, 2] - planar[:, 2]).max() < np.radians(2.0)
    # and the Drake rover ends near the goal the plan was made for
    assert np.hypot(*(drake[-1, :2] - goal[:2])) < 0.05 * distance + 0.005
