"""Receding-horizon tracking: a discrete LeafSystem that replans from the measured pose.

Every ``period`` seconds of simulated time (5 Hz by default) the controller plans again,
with the scenario's planner (:class:`planning.nlp.Planner`), from the measured pose and the
screw speeds commanded at that time to the goal at rest, around the keep-out regions. The
horizon is the time left of the nominal manoeuvre, and once less is left than the motors
need to start and stop (2 omega_max / omega_dot_max, 6 s for the prototype), that time: it
shrinks with the manoeuvre, then shifts with the clock. (A horizon held at the duration the
whole move would take, planning.problem.default_duration, procrastinates: each replan
plans the same leisurely manoeuvre from where the rover stands, whose first 0.2 s barely
start the screws, and the straight metre never left the start.) Each solve
is warm-started from the previous plan, shifted to the current time. Between replans the
commanded screw speeds follow the last plan (its knots interpolated linearly) every
``command_period`` seconds.

A solve that fails, or whose wall time exceeds ``budget`` seconds, is discarded: the
controller keeps following the last plan and logs the fallback (:attr:`log`). The solve runs
inside the discrete update, so the simulated clock does not advance while it runs; the
budget (default: the period) is what makes the controller real-time on this machine, and
the log's compute times are the measurement of it.

Along the first plan (the reference), each replan also pays for the squared pose error
against it, shifted to the current time (``MpcOptions.tracking`` weighs its time integral
[m^2 s] against the sinkage integral's). Without it the controller re-optimises what is
left of the manoeuvre alone, and since a rover standing still digs nothing, every replan
put off the start: the straight metre set off about 8 s after the plan and drove at full
speed, 19 cm RMS off the plan (final errors 0.6-3.8 mm over the library).

The goal can be moved during a run (:meth:`set_goal`); the next replan goes there, and the
reference is dropped (it leads to the old goal).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import LeafSystem

from planning.nlp import Planner
from planning.problem import default_duration
from planning.result import PlanResult
from planning.tvlqr import wrap
from rover.obstacles import obstacles as check_obstacles
from systems.controller import planar_pose
from systems.plant import RoverPlant


@dataclass(frozen=True)
class MpcOptions:
    """Settings of the receding-horizon controller."""

    period: float = 0.2  # replanning period [s] of simulated time (5 Hz)
    command_period: float = 0.05  # screw-speed command period [s] (20 Hz, as the tracker)
    budget: float | None = None  # wall time a solve may take [s]; default: the period
    nodes: int = 40  # collocation intervals of each replan
    solver: str = "ipopt"  # "ipopt" or "fatrop"
    tracking: float = 1.0  # weight of the reference's pose error [-], 0: to the goal alone

    def __post_init__(self) -> None:
        if not 0.01 <= self.period <= 10.0:
            raise ValueError(f"period must be in [0.01, 10] s, got {self.period!r}")
        if not (0.001 <= self.command_period <= self.period):
            raise ValueError(f"command_period must be in [0.001 s, period], got "
                             f"{self.command_period!r}")
        if abs(self.period / self.command_period - round(self.period / self.command_period)) \
                > 1e-9:
            raise ValueError("period must be a whole multiple of command_period, got "
                             f"{self.period!r} and {self.command_period!r}")
        if self.budget is not None and not 0.0 < self.budget <= 60.0:
            raise ValueError(f"budget must be in (0, 60] s, got {self.budget!r}")
        if not 0.0 <= self.tracking <= 1e6:
            raise ValueError(f"tracking must be in [0, 1e6], got {self.tracking!r}")


@dataclass(frozen=True)
class Replan:
    """One replanning step of the log."""

    time: float  # simulated time [s]
    compute: float  # wall time of the solve [s]
    accepted: bool  # False: the solve failed or was late, the last plan was kept
    status: str  # the solver's word
    horizon: float  # duration of the plan asked for [s]
    iterations: int


class RecedingHorizonController(LeafSystem):
    """Replans at ``options.period`` from the measured pose and commands screw speeds.

    Input ``state``: the plant state ``[q; v]``. Output ``commanded_speeds`` (left, right)
    [rad/s]. Abstract state: the plan followed, the simulated time it starts at, the goal
    and the nominal end time. ``plan`` is the first plan (from the start at rest) and the
    reference, made with ``planner`` (built with ``tracking=True`` if
    ``options.tracking`` > 0); ``obstacles`` the keep-out regions
    (:mod:`rover.obstacles`).
    """

    def __init__(self, rover: RoverPlant, planner: Planner, plan: PlanResult,
                 obstacles=(), options: MpcOptions = MpcOptions()):
        super().__init__()
        self._planner = planner
        self._options = options
        self._budget = options.period if options.budget is None else options.budget
        self._obstacles = check_obstacles(obstacles)
        if options.tracking > 0.0 and not planner.tracking:
            raise ValueError("planner must be built with tracking=True for options.tracking")
        self._reference = plan if options.tracking > 0.0 else None
        self._ratio = int(round(options.period / options.command_period))
        self._q0 = rover.floating_joint.position_start()
        self._limit = planner.limits.omega
        plant = rover.plant
        self._state = self.DeclareVectorInputPort(
            "state", plant.num_positions() + plant.num_velocities())
        self._plan = self.DeclareAbstractState(AbstractValue.Make(
            (plan, 0.0, tuple(plan.goal), float(plan.duration))))
        self._command = self.DeclareDiscreteState(2)
        self._tick = self.DeclareDiscreteState(1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(options.command_period, 0.0, self._update)
        self.DeclareStateOutputPort("commanded_speeds", self._command)
        #: The replanning steps of the runs of this system (appended by the updates).
        self.log: list[Replan] = []

    def set_goal(self, context, goal) -> None:
        """Move the goal (x [m], y [m], yaw [rad]) in this system's context; the next
        replan goes there, over at least the duration that move needs."""
        plan, start, _, end = context.get_abstract_state(self._plan).get_value()
        self._reference = None  # it leads to the old goal
        pose = planar_pose(self._state.Eval(context)[self._q0:self._q0 + 7])
        move = np.asarray(goal, dtype=float) - pose
        need = default_duration(move, self._planner.model.scenario.vehicle, pose[2])
        end = max(end, context.get_time() + need)
        context.get_mutable_abstract_state(self._plan).set_value(
            (plan, start, tuple(map(float, goal)), end))

    def _update(self, context, state) -> None:
        now = context.get_time()
        tick = int(context.get_discrete_state(self._tick).get_value()[0])
        plan, start, goal, end = context.get_abstract_state(self._plan).get_value()
        if tick > 0 and tick % self._ratio == 0:
            x = self._state.Eval(context)
            pose = planar_pose(x[self._q0:self._q0 + 7])
            # The plan starts from the speeds commanded now (the motors' reference, which
            # the screws follow within a few tens of ms): from the measured speeds, which
            # lag the command, each plan would begin a little slower and never catch up.
            speeds = np.clip(context.get_discrete_state(self._command).get_value(),
                             -self._limit, self._limit)
            plan, start = self._replan(now, pose, speeds, plan, start, np.asarray(goal), end)
            state.get_mutable_abstract_state(self._plan).set_value((plan, start, goal, end))
        speeds = _speeds_at(plan, now - start)
        state.get_mutable_discrete_state(self._command).set_value(
            np.clip(speeds, -self._limit, self._limit))
        state.get_mutable_discrete_state(self._tick).set_value([tick + 1])

    def _replan(self, now, pose, speeds, plan, start, goal, end):
        lim = self._planner.limits
        err = goal - pose
        err[2] = wrap(err[2])
        horizon = max(end - now, 2.0 * lim.omega / lim.omega_dot)
        guess = _shifted(plan, now - start, horizon)
        track = {}
        if self._reference is not None:
            ref = self._reference
            knots = now + np.linspace(0.0, horizon, self._planner.nodes + 1)
            poses = np.column_stack([np.interp(knots, ref.t, ref.x[:, i]) for i in range(3)])
            poses[:, 2] = pose[2] + wrap(poses[:, 2] - pose[2])
            track = {"reference": poses, "reference_weight": self._options.tracking}
        tic = time.perf_counter()
        new = self._planner.solve(pose + err, horizon, pose, initial_guess=guess,
                                  start_speeds=speeds, obstacles=self._obstacles, check=False,
                                  **track)
        compute = time.perf_counter() - tic
        ok = new.success and compute <= self._budget
        self.log.append(Replan(time=now, compute=compute, accepted=ok, status=new.status,
                               horizon=horizon, iterations=new.stats["iterations"]))
        return (new, now) if ok else (plan, start)


def _speeds_at(plan: PlanResult, tau: float) -> np.ndarray:
    """Planned screw speeds at ``tau`` seconds into the plan (zero after its end)."""
    if tau >= plan.t[-1]:
        return np.zeros(2)
    return np.array([np.interp(tau, plan.t, plan.x[:, i]) for i in (6, 7)])


def _shifted(plan: PlanResult, elapsed: float, horizon: float) -> PlanResult:
    """The plan from ``elapsed`` seconds on, over ``horizon`` seconds (held at its end)."""
    t = np.linspace(0.0, horizon, 2 * len(plan.t))
    src = np.clip(elapsed + t, 0.0, plan.t[-1])
    x = np.column_stack([np.interp(src, plan.t, plan.x[:, i]) for i in range(plan.x.shape[1])])
    u = np.column_stack([np.interp(src, plan.t, plan.u[:, i]) for i in range(plan.u.shape[1])])
    after = elapsed + t > plan.t[-1]
    x[after, 3:] = 0.0
    u[after] = 0.0
    return replace(plan, t=t, x=x, u=u, duration=float(horizon), x_mid=None, u_mid=None)


def timing(log: list[Replan], period: float) -> dict:
    """Compute time per replan against the period: median, worst, share within it."""
    compute = np.array([r.compute for r in log]) if log else np.zeros(1)
    return {"replans": len(log), "fallbacks": sum(not r.accepted for r in log),
            "median_compute_s": float(np.median(compute)),
            "worst_compute_s": float(np.max(compute)),
            "period_s": float(period),
            "within_period": float(np.mean(compute <= period)),
            "worst_fraction_of_period": float(np.max(compute) / period),
            "median_iterations": float(np.median([r.iterations for r in log])) if log
            else math.nan}
