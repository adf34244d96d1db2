"""Open-loop simulation of the rover diagram: initial state, integrator, events, results.

Used by the tests, ``screw-rover simulate``, the Meshcat recorder and the benchmark, so that
all of them run the same simulation (docs/simulation.md, "Integration").
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.geometry import Meshcat
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import EventStatus

from rover.params import check_range
from rover.rigid import SIDES
from rover.scenario import Scenario
from rover.terrain import normal, sinkage, surface, tangent_frame
from rover.traction import static_sinkage
from systems.forces import LOG_PORTS
from systems.plant import RoverDiagram, build_rover_diagram

#: Longest simulation the helpers accept [s].
MAX_DURATION = 3600.0
#: Continuous-plant schemes of Drake's SimulatorConfig that :class:`Integration` accepts.
SCHEMES = ("radau1", "radau3", "implicit_euler", "velocity_implicit_euler", "runge_kutta2",
           "runge_kutta3", "semi_explicit_euler")
#: Open-loop speed modes: constant screw speeds (left, right) as fractions of the motors'
#: largest speed. They name what the screws do, not where the rover goes (that depends on
#: the hands; with the presets' dextral left unit: counter-rotate drives forward, +x;
#: co-rotate rolls towards -y; unequal turns right; left-only moves diagonally and yaws).
#: The planned goals of planning.library are another vocabulary.
SPEED_MODES = {
    "counter-rotate": (0.5, -0.5),
    "counter-rotate-back": (-0.5, 0.5),
    "co-rotate": (0.5, 0.5),
    "unequal": (0.5, -0.25),
    "left-only": (0.5, 0.0),
}


def mode_speeds(mode: str, scenario: Scenario) -> tuple[float, float]:
    """The screw speeds (left, right) [rad/s] of a :data:`SPEED_MODES` entry."""
    if mode not in SPEED_MODES:
        raise ValueError(f"mode must be one of {', '.join(SPEED_MODES)}, got {mode!r}")
    w = scenario.vehicle.motor.max_speed
    return tuple(w * f for f in SPEED_MODES[mode])


IMPLICIT = ("radau1", "radau3", "implicit_euler", "velocity_implicit_euler")
#: The largest accurate values (benchmarks/integration_range.py).
ACCURATE = {"discrete": 1e-3, "explicit accuracy": 1e-3, "explicit max_step": 1e-3,
            "implicit max_step": 0.25}


class InaccurateIntegration(RuntimeWarning):
    """An integrator setting outside the range measured accurate for this model."""


def _accurate(name: str, value: float, limit: float, why: str) -> None:
    if value > limit:
        warnings.warn(f"Integration.{name} = {value:g} is inaccurate: at most {limit:g} "
                      f"{why} (benchmarks/integration_range.py)", InaccurateIntegration,
                      stacklevel=4)


@dataclass(frozen=True)
class Integration:
    """How the diagram is integrated (docs/simulation.md, "Integration").

    The default, chosen by measurement (``benchmarks/simulation.py``): a continuous plant
    integrated by Drake's error-controlled Radau1 (implicit Euler) integrator; with the
    trench state it is the fastest within 1 % of the reference. The soil
    forces are stiff (regularisation ``v_eps``, vertical damping: eigenvalues to -2400 1/s
    while turning, -1.6e4 1/s at rest), so explicit schemes need steps below a millisecond,
    while an implicit one takes the 0.25 s longest step in steady motion.
    """

    scheme: str = "radau1"  # one of SCHEMES (continuous plant only)
    accuracy: float = 0.1  # error-control accuracy [-]
    max_step: float = 0.25  # longest step [s]; the fixed step without error control
    error_control: bool = True
    time_step: float = 0.0  # discrete plant period [s]; 0 integrates a continuous plant

    def __post_init__(self) -> None:
        if self.scheme not in SCHEMES:
            raise ValueError(f"Integration.scheme must be one of {', '.join(SCHEMES)}, "
                             f"got {self.scheme!r}")
        check_range("Integration", "accuracy", self.accuracy, 0.0, 1.0, lo_open=True)
        check_range("Integration", "max_step", self.max_step, 0.0, 10.0, lo_open=True)
        check_range("Integration", "time_step", self.time_step, 0.0, 0.1)
        # The accurate ranges, measured by benchmarks/integration_range.py (both 20 s runs
        # within 1 % of the Radau3 1e-8 reference; docs/simulation.md, "Integration").
        if self.time_step > 0.0:
            _accurate("time_step", self.time_step, ACCURATE["discrete"],
                      "for a discrete plant: longer periods drive the rover the wrong way")
        elif self.scheme not in IMPLICIT:
            name, value = (("accuracy", self.accuracy) if self.error_control
                           else ("max_step", self.max_step))
            _accurate(name, value, ACCURATE["explicit " + name],
                      f"for the explicit scheme {self.scheme}"
                      f"{'' if self.error_control else ' without error control'}: the soil "
                      "forces are stiff and coarser steps diverge")
        else:
            _accurate("max_step", self.max_step, ACCURATE["implicit max_step"],
                      "for an implicit scheme (the longest step measured accurate)")

    def simulator(self, diagram) -> Simulator:
        """A Simulator for ``diagram`` with this integrator (continuous plants only)."""
        simulator = Simulator(diagram)
        if self.time_step == 0.0:
            ApplySimulatorConfig(SimulatorConfig(
                integration_scheme=self.scheme, max_step_size=self.max_step,
                accuracy=self.accuracy, use_error_control=self.error_control), simulator)
        return simulator


DEFAULT_INTEGRATION = Integration()


@dataclass(frozen=True)
class Event:
    """Something the simulation reports rather than crashes on."""

    time: float  # [s]
    kind: str  # "sunk" (a slice at h >= r), "lifted" (no slice in the soil), "landed",
    #             "non_finite" (NaN or inf in the state), "diverged" (a speed no physical
    #             run reaches: the integrator's, not the soil's)
    side: str = ""  # "left"/"right" for "sunk", else ""


@dataclass
class SimulationResult:
    """Sampled trajectory of one simulation.

    ``t`` has the sample times [s]; ``pose`` the body pose (x, y, z [m], roll, pitch, yaw
    [rad]) per sample; ``screw_speeds`` the joint speeds (left, right) [rad/s]; ``logs`` the
    :data:`systems.forces.LOG_PORTS` values, ``(2, N)`` each (left, right).
    ``peak_sinkage`` is the deepest slice of each unit over every integrator step (not only
    the samples) [m].
    """

    t: np.ndarray
    state: np.ndarray  # (N, nq + nv) plant state [q; v]
    pose: np.ndarray  # (N, 6)
    screw_speeds: np.ndarray  # (N, 2)
    logs: dict[str, np.ndarray]
    peak_sinkage: np.ndarray  # (2,) [m]
    events: list[Event] = field(default_factory=list)
    wall_time: float = 0.0  # [s] spent in AdvanceTo
    end_time: float = 0.0  # [s] simulated (short of the duration after a terminal event)
    derivative_evaluations: int = 0  # the integrator's work (deterministic, unlike the wall)

    @property
    def xy(self) -> np.ndarray:
        """Path of the body origin in the world's x-y plane, ``(N, 2)`` [m]."""
        return self.pose[:, :2]

    def final_pose(self) -> tuple[float, float, float]:
        """Final ``(x [m], y [m], yaw [deg])`` of the body, yaw unwrapped along the path."""
        yaw = np.unwrap(self.pose[:, 5])
        return float(self.pose[-1, 0]), float(self.pose[-1, 1]), math.degrees(yaw[-1])

    def path_length(self) -> float:
        """Length of the sampled path of the body origin in the x-y plane [m]."""
        return float(np.sum(np.linalg.norm(np.diff(self.xy, axis=0), axis=1)))

    def realtime_factor(self) -> float:
        """Simulated time per wall-clock second of AdvanceTo."""
        return self.end_time / self.wall_time if self.wall_time > 0 else math.inf

    def summary(self) -> dict:
        """The ``screw-rover simulate --json`` object."""
        x, y, yaw = self.final_pose()
        out = {"final_pose": {"x": x, "y": y, "yaw_deg": yaw},
               "path_length_m": self.path_length(),
               "duration_s": self.end_time,
               "events": [{"time_s": e.time, "kind": e.kind, "side": e.side}
                          for e in self.events]}
        for k, side in enumerate(SIDES):
            out[side] = {"mean_abs_slip": float(np.mean(np.abs(self.logs["slip"][k]))),
                         "peak_sinkage_m": float(self.peak_sinkage[k])}
        return out


def rest_sinkage(rd: RoverDiagram, xy: tuple[float, float] = (0.0, 0.0)) -> float:
    """Sinkage at which each unit carries half the rover's weight at rest at ``xy`` [m].

    Static balance along the surface normal n there, :func:`rover.traction.static_sinkage`
    under the normal load, half the weight times n_z (the full half weight on flat ground);
    ``ValueError`` if the soil cannot carry the rover above the screws' radius.
    """
    sc = rd.scenario
    n_z = 1.0 if sc.terrain.kind == "flat" else float(normal(sc.terrain, *xy)[2])
    return static_sinkage(rd.rover.screw_params[SIDES[0]], sc.soil, sc.interaction,
                          sc.weight_per_unit * n_z, gravity=sc.gravity)


def body_height(rd: RoverDiagram, sinkage: float) -> float:
    """Height of the body origin when both units are level at ``sinkage`` [m]."""
    lay = rd.rover.layout
    return lay.screw_radius - sinkage - float(lay.screw_offsets[SIDES[0]][2])


def initial_height(rd: RoverDiagram) -> float:
    """Body height of the level rover at rest in static balance [m]."""
    return body_height(rd, rest_sinkage(rd))


def set_down(rd: RoverDiagram, context, X_WB: RigidTransform, *, at_rest: bool = True
             ) -> None:
    """Let the soil take the rover just placed at ``X_WB`` (in the root ``context``): the
    ground compacted to the slices' sinkage (``press_in``: it carries the normal load) and,
    on a slope and ``at_rest``, the held shear that carries the weight's part along the
    surface under the body (``hold``; docs/model.md, "Held shear")."""
    forces = rd.forces.GetMyMutableContextFromRoot(context)
    rd.forces.press_in(forces)
    if at_rest and rd.scenario.terrain.kind != "flat":
        xy = X_WB.translation()[:2]
        rd.forces.hold(forces, np.array([0.0, 0.0, -rd.scenario.weight_per_unit]),
                       normal(rd.scenario.terrain, *xy))


def resting_pose(rd: RoverDiagram, x: float, y: float, yaw: float, sinkage: float
                 ) -> RigidTransform:
    """Pose X_WB of the rover resting on the terrain at (x [m], y [m], yaw [rad]), both
    units at ``sinkage`` [m] along the normal: B's z along the surface normal at (x, y), its
    x along the heading projected on the tangent plane, its origin above the surface point
    at the level rover's height :func:`body_height` along the normal (exact on a plane; the
    tangent plane at the body's (x, y) on a heightmap)."""
    terrain = rd.scenario.terrain
    z, n = surface(terrain, x, y)
    R = tangent_frame(terrain, x, y, yaw)
    p = np.array([x, y, float(z)]) + body_height(rd, sinkage) * n
    return RigidTransform(RotationMatrix(R), p)


def simulate(speeds: tuple[float, float], duration: float, *,
             scenario: Scenario | str | None = None,
             integration: Integration = DEFAULT_INTEGRATION, log_period: float = 0.25,
             initial_yaw: float = 0.0, initial_xy: tuple[float, float] = (0.0, 0.0),
             initial_sinkage: float | None = None,
             initial_velocity: np.ndarray | None = None, stop_on_sinking: bool = True,
             meshcat: Meshcat | None = None, diagram: RoverDiagram | None = None,
             **build_kwargs) -> SimulationResult:
    """Simulate the rover on the scenario's terrain with constant commanded screw speeds.

    Parameters
    ----------
    speeds : (float, float)
        Commanded joint speeds (left, right) [rad/s] about B's +x, within the motor's
        ``max_speed``, from t = 0 (:func:`mode_speeds` for the named modes).
        The rover starts at rest at its static sinkage (unless
        told otherwise below), screws stopped; the motors spin them up.
    duration : float
        Simulated time [s], in (0, MAX_DURATION].
    scenario : Scenario, preset name or TOML path, optional
        What is simulated (default: the prototype preset).
    integration : Integration
        Integrator (continuous plant) or discrete plant period.
    log_period : float
        Sampling period of the logs [s], in (0, 10]; it also bounds the integrator's step
        (the default equals the default longest step).
    initial_yaw : float
        Initial heading [rad].
    initial_xy : (float, float)
        Initial (x, y) of the body origin in W [m]; the rover rests on the terrain there
        (:func:`resting_pose`: height, roll and pitch from the surface).
    initial_sinkage : float, optional
        Initial sinkage of both units along the surface normal [m], negative for a rover
        dropped from above the soil; by default the static balance, :func:`rest_sinkage`.
    initial_velocity : array_like, optional
        Initial spatial velocity of the body in W, ``[w_WB; v_WB]`` (6,) [rad/s, m/s].
    stop_on_sinking : bool
        End the run at a "sunk" event (the soil model holds for h < r only).
    meshcat : Meshcat, optional
        Visualise the run and record it as Meshcat's animation (published, so that
        ``meshcat.StaticHtml()`` holds it); the visualizer publishes every 1/64 s, which
        also bounds the integrator's step.
    diagram : RoverDiagram, optional
        A diagram to reuse (a study runs many simulations of one scenario), built by
        :func:`systems.plant.build_rover_diagram` with a ``log_period``; ``scenario``,
        ``meshcat``, ``log_period`` and ``build_kwargs`` then come from it.
    **build_kwargs
        Passed to :func:`systems.plant.build_rover_diagram` (``powered``, ``slices``,
        ``excavation``).

    Returns
    -------
    SimulationResult
        Samples every ``log_period`` and the events met.
    """
    check_range("simulate", "duration", duration, 0.0, MAX_DURATION, lo_open=True)
    command = np.asarray(speeds, dtype=float)
    if command.shape != (2,) or not np.all(np.isfinite(command)):
        raise ValueError(f"speeds must be two finite numbers (left, right) [rad/s], "
                         f"got {speeds!r}")
    if diagram is None:
        rd = build_rover_diagram(scenario, time_step=integration.time_step,
                                 log_period=log_period, meshcat=meshcat, **build_kwargs)
    elif scenario is not None or meshcat is not None or build_kwargs or not diagram.loggers:
        raise ValueError("simulate: give a diagram (built with a log_period) or the scenario "
                         "and build options, not both")
    else:
        rd = diagram
    if np.any(np.abs(command) > rd.motor.max_speed):
        raise ValueError(f"speeds must be within +-{rd.motor.max_speed:g} rad/s (vehicle."
                         f"motor.max_speed), got ({command[0]:g}, {command[1]:g})")
    simulator = integration.simulator(rd.diagram)
    context = simulator.get_mutable_context()
    plant_context = rd.plant.GetMyMutableContextFromRoot(context)
    xy = np.asarray(initial_xy, dtype=float)
    if xy.shape != (2,) or not np.all(np.isfinite(xy)):
        raise ValueError(f"initial_xy must be two finite numbers (x, y) [m], got "
                         f"{initial_xy!r}")
    h0 = rest_sinkage(rd, tuple(xy)) if initial_sinkage is None else initial_sinkage
    check_range("simulate", "initial_sinkage", h0, -1.0, rd.rover.layout.screw_radius)
    if rd.scenario.terrain.kind == "flat":
        X_WB = RigidTransform(RollPitchYaw(0.0, 0.0, initial_yaw),
                              [*xy, body_height(rd, h0)])
    else:
        X_WB = resting_pose(rd, *xy, initial_yaw, h0)
    rd.rover.floating_joint.SetPose(plant_context, X_WB)
    if initial_velocity is not None:
        V_WB = np.asarray(initial_velocity, dtype=float)
        if V_WB.shape != (6,) or not np.all(np.isfinite(V_WB)):
            raise ValueError(f"initial_velocity must be 6 finite numbers [w_WB; v_WB], "
                             f"got {initial_velocity!r}")
        rd.rover.floating_joint.set_angular_velocity(plant_context, V_WB[:3])
        rd.rover.floating_joint.set_translational_velocity(plant_context, V_WB[3:])
    rd.diagram.GetInputPort("commanded_speeds").FixValue(context, command)
    set_down(rd, context, X_WB, at_rest=initial_velocity is None)

    monitor = EventMonitor(rd, stop_on_sinking=stop_on_sinking)
    simulator.set_monitor(monitor)
    if rd.visualizer is not None:
        rd.visualizer.StartRecording()
    simulator.Initialize()
    start = time.perf_counter()
    simulator.AdvanceTo(duration)
    wall = time.perf_counter() - start
    if rd.visualizer is not None:
        rd.visualizer.StopRecording()
        rd.visualizer.PublishRecording()
    result = collect(rd, context, monitor, wall)
    result.derivative_evaluations = simulator.get_integrator().get_num_derivative_evaluations()
    return result


class EventMonitor:
    """Simulator monitor: sinking, lift-off, landing and non-finite states, peak sinkage.

    After every integrator step: a slice at sinkage ``h >= r`` is a "sunk" event (the soil
    model holds for h < r); no slice of either unit in the soil is a "lifted" event and the
    return to it a "landed" one; a NaN or infinite state ends the run as a "non_finite"
    event. Sinkage is computed from the screw poses and the terrain, along the surface
    normal as the soil forces measure it (no soil-model evaluation).
    """

    def __init__(self, rd: RoverDiagram, *, stop_on_sinking: bool):
        self.events: list[Event] = []
        self.peak_sinkage = np.full(2, -np.inf)
        self._rd = rd
        self._stop_on_sinking = stop_on_sinking
        self._xi = rd.forces.slice_offsets()
        self._r = rd.rover.layout.screw_radius
        self._airborne = False
        self._terrain = rd.scenario.terrain
        # Bounds no physical run reaches: speed-controlled screws do not spin at three times
        # the motors' limit, nor does the body move at 10 m/s plus ten times its ideal speed.
        vehicle = rd.scenario.vehicle
        self._spin_limit = 3.0 * vehicle.motor.max_speed
        self._speed_limit = 10.0 + 10.0 * vehicle.axial_speed
        plant, joint = rd.plant, rd.rover.floating_joint
        self._speeds = np.asarray(rd.rover.speed_indices())
        v0 = plant.num_positions() + joint.velocity_start()
        self._translational = np.arange(v0 + 3, v0 + 6)

    def __call__(self, root_context) -> EventStatus:
        rd = self._rd
        plant_context = rd.plant.GetMyContextFromRoot(root_context)
        t = root_context.get_time()
        state = rd.plant.GetPositionsAndVelocities(plant_context)
        if not np.all(np.isfinite(state)):
            self.events.append(Event(t, "non_finite"))
            return EventStatus.ReachedTermination(rd.diagram, "non-finite state")
        if np.any(np.abs(state[self._speeds]) > self._spin_limit) \
                or np.linalg.norm(state[self._translational]) > self._speed_limit:
            self.events.append(Event(t, "diverged"))  # numerical, not physical
            return EventStatus.ReachedTermination(rd.diagram, "the integration diverged")
        in_soil = False
        status = EventStatus.Succeeded()
        for k, side in enumerate(SIDES):
            X_WS = rd.plant.EvalBodyPoseInWorld(plant_context, rd.rover.screws[side])
            if self._terrain.kind == "flat":
                h = self._r - (X_WS.translation()[2]
                               + X_WS.rotation().matrix()[2, 0] * self._xi)
            else:
                p_WQ = X_WS.translation() + np.outer(self._xi, X_WS.rotation().matrix()[:, 0])
                h = sinkage(self._terrain, p_WQ, self._r)
            deepest = float(h.max())
            in_soil |= deepest > 0.0
            if deepest >= self._r > self.peak_sinkage[k]:
                self.events.append(Event(t, "sunk", side))
                if self._stop_on_sinking:
                    status = EventStatus.ReachedTermination(rd.diagram, f"{side} unit sunk")
            self.peak_sinkage[k] = max(self.peak_sinkage[k], deepest)
        if in_soil == self._airborne:
            self._airborne = not in_soil
            self.events.append(Event(t, "lifted" if self._airborne else "landed"))
        return status


def collect(rd: RoverDiagram, context, monitor: EventMonitor, wall_time: float
            ) -> SimulationResult:
    """Assemble a :class:`SimulationResult` from the diagram's loggers after a run."""
    log = rd.loggers["state"].FindLog(context)
    t, x = log.sample_times(), log.data()
    floating = rd.rover.floating_joint
    q0 = floating.position_start()
    pose = np.empty((t.size, 6))
    for i in range(t.size):
        quat = x[q0:q0 + 4, i]
        pose[i, :3] = x[q0 + 4:q0 + 7, i]
        pose[i, 3:] = RollPitchYaw(Quaternion(quat / np.linalg.norm(quat))).vector()
    logs = {name: rd.loggers[name].FindLog(context).data() for name in LOG_PORTS}
    return SimulationResult(t=t, state=x.T, pose=pose,
                            screw_speeds=x[rd.rover.speed_indices(), :].T, logs=logs,
                            peak_sinkage=monitor.peak_sinkage.copy(), events=monitor.events,
                            wall_time=wall_time, end_time=context.get_time())
