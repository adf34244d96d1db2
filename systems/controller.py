"""Closed-loop tracking of a plan: a LeafSystem that turns the measured pose into screw speeds.

The law is the time-varying LQR of :mod:`planning.tvlqr` on the quasi-static pose dynamics,
w = w_ref(t) - K(t) (p - p_ref(t)), sampled at the gains' period and held in between (a
discrete controller, as on the rover's computer), within the motors' speed limit. The plan
being tracked is state of the controller's context, so that a new plan (a correction,
:func:`systems.closed_loop.run_closed_loop`) can replace it in the middle of a run.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from planning.tvlqr import TrackingGains
from systems.plant import RoverPlant


def planar_pose(q_floating) -> np.ndarray:
    """(x, y, yaw) of a QuaternionFloatingJoint's positions [qw, qx, qy, qz, x, y, z]."""
    qw, qx, qy, qz = q_floating[:4]
    yaw = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    return np.array([q_floating[4], q_floating[5], yaw])


class ScrewSpeedTracker(LeafSystem):
    """Tracks a plan with screw-speed commands.

    Input ``state``: the plant state ``[q; v]``. Output ``commanded_speeds``: (left, right)
    [rad/s], updated every ``gains.t[1] - gains.t[0]`` seconds. Abstract state: the tracked
    ``(gains, start time)``, ``gains`` from the constructor starting at t = 0 by default.
    """

    def __init__(self, rover: RoverPlant, gains: TrackingGains, max_speed: float):
        super().__init__()
        if not max_speed > 0.0:
            raise ValueError(f"max_speed must be > 0 rad/s, got {max_speed!r}")
        self._max_speed = max_speed
        self._plan = self.DeclareAbstractState(AbstractValue.Make((gains, 0.0)))
        self._q0 = rover.floating_joint.position_start()
        plant = rover.plant
        self._state = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities())
        period = float(gains.t[1] - gains.t[0])
        self._command = self.DeclareDiscreteState(2)
        self.DeclarePeriodicDiscreteUpdateEvent(period, 0.0, self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._update)
        self.DeclareStateOutputPort("commanded_speeds", self._command)

    def set_plan(self, context, gains: TrackingGains, start: float) -> None:
        """Track ``gains`` from simulated time ``start`` [s] on (in this system's context).

        The new gains must have the control period of the constructor's."""
        old, _ = context.get_abstract_state(self._plan).get_value()
        if not np.isclose(gains.t[1] - gains.t[0], old.t[1] - old.t[0]):
            raise ValueError("gains must have the control period of the tracker's first plan")
        context.get_mutable_abstract_state(self._plan).set_value((gains, float(start)))

    def _update(self, context, discrete_state) -> None:
        x = self._state.Eval(context)
        pose = planar_pose(x[self._q0:self._q0 + 7])
        gains, start = context.get_abstract_state(self._plan).get_value()
        discrete_state.set_value(self._command, gains.command(
            context.get_time() - start, pose, self._max_speed))
