"""Plan, then track the plan in the Drake rover: the closed loop users run.

:func:`run_closed_loop` tracks a plan made for a scenario: the time-varying LQR gains
(:mod:`planning.tvlqr`) and any correction plans come from that scenario's planar model, and
the Drake rover (:mod:`systems.plant`) is built from the *world* scenario, the same one
unless a model mismatch is asked for explicitly; the tracker
(:class:`systems.controller.ScrewSpeedTracker`) closes the loop. An optional push shoves the
body aside in the middle of the run.

With ``controller="mpc"`` the tracker is the receding-horizon controller of
:mod:`systems.mpc` instead: it replans from the measured pose at 5 Hz, around the keep-out
circles, and no correction plans follow (the replans are the corrections).

If the rover ends the plan and its settling time off the goal (more than
:data:`CORRECTION_TOLERANCE`, typically on a soil unlike the planner's), the run plans a
correction from where the rover stands to the goal and tracks it, at most ``corrections``
times (on a slope past :data:`SLOPE_CORRECTION_TOLERANCE`). At rest the heading is not
linearly controllable (the weakly resisted mode, turning in place takes a manoeuvre), so
linear feedback alone leaves heading errors that only a new pose-to-pose plan removes.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from planning.build import planar_model
from planning.nlp import planner as scenario_planner
from planning.nlp import rover_radius
from planning.problem import default_duration
from planning.result import PlanResult
from planning.tvlqr import tvlqr, wrap
from rover.obstacles import clearance
from rover.obstacles import obstacles as check_obstacles
from rover.rigid import SIDES
from rover.scenario import Scenario, resolve
from systems.controller import ScrewSpeedTracker, planar_pose
from systems.mpc import MpcOptions, RecedingHorizonController, timing
from systems.plant import build_rover_diagram
from systems.simulation import (
    DEFAULT_INTEGRATION,
    EventMonitor,
    Integration,
    body_height,
    rest_sinkage,
    resting_pose,
    set_down,
)

#: The closed loop's integrator: the default one with steps of at most 1/64 s. The tracker
#: updates at 20 Hz; with the open-loop default's 0.25 s steps the error control let the
#: diagonal drift 7 cm off its plan, with 1/64 s (the visualiser's period) 1.6 cm.
CLOSED_LOOP_INTEGRATION = replace(DEFAULT_INTEGRATION, max_step=1.0 / 64)
SETTLE = 6.0  # simulated time after the plan's end, to let the tracker settle at the goal [s]
#: Final position error, as a fraction of the planned path length or of the body length
#: whichever is longer [-], and heading error [rad] above which a correction is planned
#: (for the prototype's straight metre 1 cm: half the tracking tolerance of the tests).
CORRECTION_TOLERANCE = (0.01, math.radians(1.0))
#: :data:`CORRECTION_TOLERANCE` on a slope (docs/planner.md, "On a slope"). A correction
#: there is a move of a few millimetres, mostly sideways uphill or downhill, where rolling
#: turns the rover (0.7 deg/s rolling uphill across a 10 deg slope at 0.25 rad/s): with
#: the level ground's tolerance each of three corrections after an across-slope plan that
#: ended 6 mm and 0.2 deg off turned the rover 2 deg further off. Past 1.5 deg or 3 % of
#: the path a correction still pays.
SLOPE_CORRECTION_TOLERANCE = (0.03, math.radians(1.5))
CONTROLLERS = ("tvlqr", "mpc")


@dataclass
class ClosedLoopResult:
    """A tracked run: samples, the plan it tracked and the tracking figures."""

    plan: PlanResult
    t: np.ndarray  # (N,) [s]
    pose: np.ndarray  # (N, 3) driven x, y [m], yaw [rad] (unwrapped)
    reference: np.ndarray  # (N, 3) planned pose at the same times (held after the end)
    screw_speeds: np.ndarray  # (N, 2) joint speeds (left, right) [rad/s]
    commands: np.ndarray  # (N, 2) commanded speeds [rad/s]
    slip: np.ndarray  # (2, N) axial slip per unit [-]
    sinkage: np.ndarray  # (2, N) peak sinkage over each unit's slices [m]
    mean_sinkage: np.ndarray  # (2, N) sinkage at each unit's middle (mean of its slices) [m]
    planned_peak_sinkage: dict[str, float]  # from the plan's surrogate [m]
    events: list = field(default_factory=list)
    corrections: list = field(default_factory=list)  # plans tracked after the first one
    wall_time: float = 0.0  # [s]
    controller: str = "tvlqr"
    goal: tuple | None = None  # the goal at the end of the run (default: the plan's) [m, rad]
    energy: float = 0.0  # motors' shaft work [J] (rover.params.Motor.shaft_energy)
    replans: list = field(default_factory=list)  # systems.mpc.Replan, for "mpc"
    mpc_period: float = 0.0  # replanning period [s], for "mpc"
    obstacles: tuple = ()  # keep-out regions (rover.obstacles) [m]
    #: Radius [m] of the circle about the body origin that holds the body and the screws
    #: (planning.nlp.rover_radius of the simulated vehicle)
    rover_radius: float = 0.0

    def min_clearance(self, radius: float) -> float:
        """Smallest distance [m] between the driven path's circle of ``radius`` about the
        body origin and any keep-out region (negative: it entered one); inf without any."""
        return min((float(clearance(self.pose[:, 0], self.pose[:, 1], o).min()) - radius
                    for o in self.obstacles), default=math.inf)

    def metrics(self) -> dict:
        """The ``screw-rover run --json`` figures."""
        goal = np.asarray(self.plan.goal if self.goal is None else self.goal)
        err = self.pose[-1] - goal
        during = self.t <= self.plan.duration + 1e-9
        path_err = np.linalg.norm(self.pose[during, :2] - self.reference[during, :2], axis=1)
        out = {
            "final_position_error_m": float(np.hypot(err[0], err[1])),
            "final_heading_error_deg": float(abs(math.degrees(wrap(err[2])))),
            "rms_path_error_m": float(np.sqrt(np.mean(path_err**2))),
            "final_pose": {"x": float(self.pose[-1, 0]), "y": float(self.pose[-1, 1]),
                           "yaw_deg": math.degrees(float(self.pose[-1, 2]))},
            "goal": {"x": float(goal[0]), "y": float(goal[1]),
                     "yaw_deg": math.degrees(float(goal[2]))},
            "plan_status": self.plan.status,
            "goal_reached_by_plan": bool(self.plan.goal_reached),
            "events": [{"time": e.time, "kind": e.kind, "side": e.side} for e in self.events],
            "corrections": [{"start": {"x": float(c.start[0]), "y": float(c.start[1]),
                                       "yaw_deg": math.degrees(float(c.start[2]))},
                             "status": c.status,
                             "duration_s": c.duration} for c in self.corrections],
            "wall_time_s": self.wall_time,
            "controller": self.controller,
            "energy_j": self.energy,
        }
        if self.controller == "mpc":
            out["mpc"] = timing(self.replans, self.mpc_period)
        if self.obstacles:  # negative: the rover's circle entered a keep-out region
            out["obstacle_clearance_m"] = self.min_clearance(self.rover_radius)
        for k, side in enumerate(SIDES):
            out[side] = {"peak_sinkage_m": float(np.max(self.sinkage[k])),
                         "peak_mid_sinkage_m": float(np.max(self.mean_sinkage[k])),
                         "planned_peak_sinkage_m": float(self.planned_peak_sinkage[side]),
                         "peak_abs_slip": float(np.max(np.abs(self.slip[k]))),
                         "mean_abs_slip": float(np.mean(np.abs(self.slip[k])))}
        return out


@dataclass(frozen=True)
class Push:
    """A shove at ``time`` [s]: the body is moved by ``shift`` (x, y) [m] in the world and
    turned by ``turn`` [rad] about the vertical, instantly.

    A velocity kick is no disturbance on this soil: its forces damp the body's velocity
    within milliseconds (a 5 cm/s sideways kick moved the rover 0.2 mm off its path)."""

    time: float
    shift: tuple[float, float] = (0.0, 0.0)
    turn: float = 0.0


def run_closed_loop(plan: PlanResult, *, scenario: Scenario | str | None = None,
                    world: Scenario | str | None = None, push: Push | None = None,
                    integration: Integration = CLOSED_LOOP_INTEGRATION, log_period: float = 0.05,
                    settle: float = SETTLE, corrections: int = 3,
                    meshcat=None, controller: str = "tvlqr", obstacles=(),
                    mpc: MpcOptions | None = None,
                    goal_change: tuple[float, tuple] | None = None) -> ClosedLoopResult:
    """Track ``plan``, made for ``scenario``, with the Drake rover of ``world``.

    ``controller`` is ``"tvlqr"`` (the plan tracked with time-varying LQR gains, then up to
    ``corrections`` correction plans) or ``"mpc"`` (receding-horizon replanning with
    ``mpc`` options, :mod:`systems.mpc`, around ``obstacles``, keep-out circles and convex
    polygons (:mod:`rover.obstacles`); ``goal_change`` = (time [s], new goal) moves the
    goal during the run, for ``"mpc"`` only).

    ``scenario`` (default: the prototype preset) gives the tracker's gains and the
    correction plans; ``world`` (default: ``scenario``) is what the Drake rover is built
    from, so a different world is an explicit model mismatch. The plan must have been made
    for ``scenario``. After the plan and ``settle`` seconds, up to ``corrections``
    correction plans (from the pose reached to the goal) are tracked while the rover is off
    the goal by more than :data:`CORRECTION_TOLERANCE`.
    """
    scenario = resolve(scenario)
    world = scenario if world is None else resolve(world)
    if plan.scenario_key and plan.scenario_key != scenario.physical_key():
        raise ValueError(f"plan must be made for the scenario {scenario.name!r} (its "
                         f"physical key {scenario.physical_key()} differs from the plan's "
                         f"{plan.scenario_key})")
    if not (isinstance(corrections, int) and 0 <= corrections <= 10):
        raise ValueError(f"corrections must be an integer in [0, 10], got {corrections!r}")
    if not plan.success:
        raise ValueError(f"plan must be a successful plan, got status {plan.status!r}")
    if controller not in CONTROLLERS:
        raise ValueError(f"controller must be one of {', '.join(CONTROLLERS)}, got "
                         f"{controller!r}")
    if goal_change is not None and controller != "mpc":
        raise ValueError("goal_change needs controller 'mpc'")
    obstacles = check_obstacles(obstacles)
    planar = planar_model(scenario)
    gains = tvlqr(planar, plan.t, plan.x, hold=settle + 1.0)
    rd = build_rover_diagram(world, time_step=integration.time_step, meshcat=meshcat)
    builder = DiagramBuilder()
    rover = builder.AddSystem(rd.diagram)
    if controller == "mpc":
        mpc = mpc or MpcOptions()
        nlp = scenario_planner(scenario, mpc.nodes, solver=mpc.solver,
                               obstacles=len(obstacles), tracking=mpc.tracking > 0.0)
        tracker = builder.AddSystem(RecedingHorizonController(rd.rover, nlp, plan, obstacles,
                                                              mpc))
        corrections = 0
    else:
        tracker = builder.AddSystem(ScrewSpeedTracker(rd.rover, gains, rd.motor.max_speed))
    builder.Connect(rover.GetOutputPort("state"), tracker.get_input_port())
    builder.Connect(tracker.get_output_port(), rover.GetInputPort("commanded_speeds"))
    state_log = LogVectorOutput(rover.GetOutputPort("state"), builder, log_period)
    command_log = LogVectorOutput(tracker.get_output_port(), builder, log_period)
    unit_logs = {name: LogVectorOutput(rover.GetOutputPort(name), builder, log_period)
                 for name in ("slip", "sinkage", "mean_sinkage")}
    diagram = builder.Build()

    simulator = integration.simulator(diagram)
    context = simulator.get_mutable_context()
    plant_context = rd.plant.GetMyMutableContextFromRoot(context)
    x0, y0, yaw0 = plan.start
    if rd.scenario.terrain.kind == "flat":
        X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, yaw0),
                              [x0, y0, body_height(rd, rest_sinkage(rd))])
    else:  # set down on the terrain with the body origin above the plan's start (x0, y0)
        X_WB = start_pose(rd, x0, y0, yaw0)
    rd.rover.floating_joint.SetPose(plant_context, X_WB)
    set_down(rd, context, X_WB)
    monitor = EventMonitor(rd, stop_on_sinking=True)
    simulator.set_monitor(monitor)
    simulator.Initialize()
    end = plan.duration + settle
    if rd.visualizer is not None:
        rd.visualizer.StartRecording()
    start = time.perf_counter()
    tracker_context = tracker.GetMyMutableContextFromRoot(context)
    goal = np.asarray(plan.goal)
    events = []
    if push is not None and 0.0 < push.time < end:
        events.append((push.time, "push"))
    if goal_change is not None:
        if not 0.0 < goal_change[0] < end:
            raise ValueError(f"goal_change time must be in (0, {end:g}) s, got "
                             f"{goal_change[0]!r}")
        events.append((goal_change[0], "goal"))
    for when, kind in sorted(events):
        simulator.AdvanceTo(when)
        if kind == "push":
            joint = rd.rover.floating_joint
            pose = joint.GetPose(plant_context)
            joint.SetPose(plant_context, RigidTransform(
                RotationMatrix.MakeZRotation(push.turn) @ pose.rotation(),
                pose.translation() + np.array([push.shift[0], push.shift[1], 0.0])))
        else:
            goal = np.asarray(goal_change[1], dtype=float)
            tracker.set_goal(tracker_context, goal)
            end = max(end, tracker_context.get_abstract_state(0).get_value()[3] + settle)
    simulator.AdvanceTo(end)
    q0 = rd.rover.floating_joint.position_start()
    done = []
    tolerance = CORRECTION_TOLERANCE if planar.slope is None else SLOPE_CORRECTION_TOLERANCE
    reach = tolerance[0] * max(plan.path_length(), scenario.vehicle.body_size[0])
    for _ in range(corrections):
        pose = planar_pose(rd.plant.GetPositions(plant_context)[q0:q0 + 7])
        err = goal - pose
        err[2] = wrap(err[2])
        if (np.hypot(err[0], err[1]) <= reach
                and abs(err[2]) <= tolerance[1]) or monitor.events:
            break
        fix = scenario_planner(scenario, len(plan.t) - 1, plan.transcription).solve(
            pose + err, default_duration(err, scenario.vehicle, pose[2]), start=pose)
        if not fix.success:
            break
        done.append(fix)
        now = context.get_time()
        tracker.set_plan(tracker_context, tvlqr(planar, fix.t, fix.x, hold=settle + 1.0), now)
        simulator.AdvanceTo(now + fix.duration + settle)
    wall = time.perf_counter() - start
    if rd.visualizer is not None:
        rd.visualizer.StopRecording()
        rd.visualizer.PublishRecording()

    log = state_log.FindLog(context)
    t, x = log.sample_times(), log.data()
    pose = np.array([planar_pose(x[q0:q0 + 7, i]) for i in range(t.size)])
    pose[:, 2] = np.unwrap(pose[:, 2])
    reference = np.array([gains_reference(gains, ti) for ti in t])
    reference[:, 2] = pose[:, 2] + wrap(reference[:, 2] - pose[:, 2])
    summary = plan.summary(planar)
    commands = command_log.FindLog(context).data().T
    speeds = x[rd.rover.speed_indices(), :].T
    return ClosedLoopResult(
        plan=plan, t=t, pose=pose, reference=reference,
        screw_speeds=speeds, commands=commands,
        slip=unit_logs["slip"].FindLog(context).data(),
        sinkage=unit_logs["sinkage"].FindLog(context).data(),
        mean_sinkage=unit_logs["mean_sinkage"].FindLog(context).data(),
        planned_peak_sinkage=summary["peak_sinkage_m"], events=list(monitor.events),
        corrections=done, wall_time=wall, controller=controller, goal=tuple(goal),
        energy=rd.motor.shaft_energy(t, commands, speeds),
        replans=list(tracker.log) if controller == "mpc" else [],
        mpc_period=mpc.period if controller == "mpc" else 0.0, obstacles=obstacles,
        rover_radius=rover_radius(world.vehicle))


def start_pose(rd, x0: float, y0: float, yaw0: float) -> RigidTransform:
    """The rover resting on the terrain (:func:`systems.simulation.resting_pose`) with its
    body origin's horizontal position at (x0, y0) [m], the planner's pose: on a slope the
    origin stands off the surface along the tilted normal, so the surface point under it
    lies uphill of (x0, y0) (by 16 mm for the prototype on 10 deg). Found by fixed-point
    iteration (exact after one step on a plane)."""
    x, y = x0, y0
    for _ in range(4):
        X_WB = resting_pose(rd, x, y, yaw0, rest_sinkage(rd, (x, y)))
        p = X_WB.translation()
        x, y = x + x0 - p[0], y + y0 - p[1]
    return X_WB


def gains_reference(gains, time: float) -> np.ndarray:
    """Planned pose at ``time`` (held at the goal after the plan)."""
    k = int(np.clip(np.searchsorted(gains.t, time, side="right") - 1, 0, len(gains.t) - 1))
    return gains.p_ref[k].copy()
