"""The rover as a Drake MultibodyPlant: floating main body, two screws on revolute joints.

Frames (docs/simulation.md, "Frames"): world W with z up and the undisturbed soil surface
the scenario's terrain (z = 0 when flat); body frame B of :mod:`rover.rigid` (x forward
along both screw axes, y left, z up, origin at the body box centre); screw frames L and R
with origin at the middle of each screw axis and x along it. Both revolute joints turn about
B's +x, so a joint speed is the spin of the screw about +x relative to the body [rad/s].
There is no Drake contact geometry: every soil force comes from
:class:`systems.forces.ScrewSoilForces`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    Box,
    Cylinder,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Sphere,
)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import (
    FixedOffsetFrame,
    QuaternionFloatingJoint,
    RevoluteJoint,
    SpatialInertia,
    UnitInertia,
)
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    Adder,
    Gain,
    LogVectorOutput,
    MatrixGain,
    Saturation,
    VectorLogSink,
)

from rover.params import Motor, Screw, check_range
from rover.rigid import SIDES, SLICES, Layout, layout
from rover.scenario import Scenario, resolve
from rover.terrain import tangent_frame
from systems.forces import LOG_PORTS, ScrewSoilForces, add_screw_soil_forces

BODY_COLOUR = np.array([0.25, 0.35, 0.55, 1.0])
CORE_COLOUR = np.array([0.72, 0.72, 0.75, 1.0])
#: Blade colour by hand, so that the hand is visible as well as the helix.
BLADE_COLOURS = {"dextral": np.array([0.90, 0.45, 0.10, 1.0]),
                 "sinistral": np.array([0.15, 0.60, 0.30, 1.0])}
MARKER_COLOUR = np.array([0.85, 0.10, 0.10, 1.0])
GROUND_COLOUR = np.array([0.80, 0.72, 0.52, 1.0])
BLADE_SEGMENTS_PER_TURN = 24  # boxes per helix turn in the visual
GROUND_SIZE = 20.0  # side of the square ground visual, per unit of Vehicle.length_scale [m]


def screw_motors(motor: Motor, powered: bool, num_states: int,
                 speed_indices: list[int]) -> Diagram:
    """Speed-commanded screw motors: commanded joint speeds to joint torques.

    Parameters
    ----------
    motor : Motor
        Motor parameters, the same for both units.
    powered : bool
        False for unpowered motors: zero torque, the screws turn freely (with the
        reflected rotor inertia).
    num_states : int
        Size of the plant state vector ``[q; v]`` on the ``state`` input.
    speed_indices : sequence of int
        Indices of the left and right joint speeds in that vector.

    Returns
    -------
    Diagram
        Input ports: ``commanded_speeds`` (left, right) [rad/s] about each joint's axis
        (B's +x), ``state`` the plant state. Output port: ``torques`` (left, right) [N m], in
        the plant's actuator order.

    Notes
    -----
    The law is :meth:`rover.params.Motor.torque`'s, ``clip(gain (clip(command, +-max_speed)
    - speed), +-torque_limit)``, built from Drake's compiled primitives (two Saturations, a
    Gain, a MatrixGain that picks the speeds out of the state, an Adder): the simulation
    evaluates it at every derivative evaluation, where a Python system costs several times
    the plant's own dynamics (docs/simulation.md, "Speed"). ``tests/test_plant.py`` checks
    it against ``Motor.torque``.
    """
    gain = motor.gain if powered else 0.0
    select = np.zeros((2, num_states))
    select[[0, 1], list(speed_indices)] = -gain
    builder = DiagramBuilder()
    command = builder.AddSystem(Saturation(np.full(2, -motor.max_speed),
                                           np.full(2, motor.max_speed)))
    scale = builder.AddSystem(Gain(gain, 2))
    speeds = builder.AddSystem(MatrixGain(select))
    add = builder.AddSystem(Adder(2, 2))
    limit = builder.AddSystem(Saturation(np.full(2, -motor.torque_limit),
                                         np.full(2, motor.torque_limit)))
    builder.Connect(command.get_output_port(), scale.get_input_port())
    builder.Connect(scale.get_output_port(), add.get_input_port(0))
    builder.Connect(speeds.get_output_port(), add.get_input_port(1))
    builder.Connect(add.get_output_port(), limit.get_input_port())
    builder.ExportInput(command.get_input_port(), "commanded_speeds")
    builder.ExportInput(speeds.get_input_port(), "state")
    builder.ExportOutput(limit.get_output_port(), "torques")
    diagram = builder.Build()
    diagram.set_name("screw_motors")
    return diagram


@dataclass(frozen=True)
class RoverPlant:
    """Handles to the rover's parts inside a MultibodyPlant."""

    plant: MultibodyPlant
    layout: Layout
    body: object  # the main body (RigidBody)
    floating_joint: QuaternionFloatingJoint  # world -> B
    screws: dict[str, object]  # side -> screw RigidBody
    joints: dict[str, RevoluteJoint]  # side -> screw joint about B's +x
    screw_params: dict[str, Screw]  # side -> Screw with that side's hand

    def speed_indices(self) -> list[int]:
        """Indices of the left and right joint speeds in the plant state ``[q; v]``."""
        nq = self.plant.num_positions()
        return [nq + self.joints[s].velocity_start() for s in SIDES]


def helix_points(screw: Screw, radius: float, n: int) -> np.ndarray:
    """Points of the blade helix at ``radius`` in the screw frame, ``(n, 3)`` [m].

    x = chi p phi / (2 pi) along the axis, centred on the screw's middle; phi about +x.
    A dextral (chi = +1) helix advances along +x when turned about +x, as a right-handed
    screw does, so a dextral unit spinning at +omega drives towards +x.
    """
    phi = np.linspace(0.0, 2 * math.pi * screw.n_turns, n)
    x = screw.chi * screw.pitch * phi / (2 * math.pi) - screw.chi * screw.length / 2
    return np.column_stack([x, radius * np.cos(phi), radius * np.sin(phi)])


def _register_screw_visuals(plant: MultibodyPlant, body, screw: Screw, name: str) -> None:
    """Core cylinder, a helix of blade boxes in the hand's colour, and a spin marker."""
    rx = RotationMatrix.MakeYRotation(math.pi / 2)  # Drake cylinders lie along their z
    plant.RegisterVisualGeometry(body, RigidTransform(rx), Cylinder(screw.r1, screw.length),
                                 f"{name}_core", CORE_COLOUR)
    n = int(BLADE_SEGMENTS_PER_TURN * screw.n_turns) + 1
    mid = 0.5 * (screw.r1 + screw.r)
    pts = helix_points(screw, mid, n)
    for i in range(n - 1):
        a, b = pts[i], pts[i + 1]
        tangent = (b - a) / np.linalg.norm(b - a)
        centre = 0.5 * (a + b)
        radial = np.array([0.0, centre[1], centre[2]]) / np.hypot(centre[1], centre[2])
        R = np.column_stack([tangent, radial, np.cross(tangent, radial)])
        seg = Box(float(np.linalg.norm(b - a)) * 1.15, screw.r2, 0.05 * screw.r)
        plant.RegisterVisualGeometry(body, RigidTransform(RotationMatrix(R), centre), seg,
                                     f"{name}_blade_{i}", BLADE_COLOURS[screw.hand])
    # One marker on the core near the front end, so that spin is visible from the side.
    marker = RigidTransform([0.45 * screw.length, 0.0, screw.r1])
    plant.RegisterVisualGeometry(body, marker, Sphere(0.15 * screw.r), f"{name}_marker",
                                 MARKER_COLOUR)


def _register_ground(plant: MultibodyPlant, scenario: Scenario) -> None:
    """The ground's visual: a thin box whose top face is the surface, flat or tilted to the
    slope; a heightmap is drawn as a mesh by :mod:`systems.recording` instead."""
    terrain, scale = scenario.terrain, scenario.vehicle.length_scale
    if terrain.kind == "heightmap":
        return
    R = RotationMatrix(tangent_frame(terrain, 0.0, 0.0, 0.0))
    ground = RigidTransform(R, R.multiply(np.array([0.0, 0.0, -0.01 * scale])))
    size = GROUND_SIZE * scale
    plant.RegisterVisualGeometry(plant.world_body(), ground, Box(size, size, 0.02 * scale),
                                 "ground", GROUND_COLOUR)


def add_rover_plant(builder: DiagramBuilder, scenario: Scenario, *, time_step: float):
    """Add the scenario's vehicle as a MultibodyPlant (with its SceneGraph) to ``builder``.

    Parameters
    ----------
    builder : DiagramBuilder
    scenario : Scenario
        The vehicle (body, units with their hands and mountings, motors) and gravity.
    time_step : float
        0 for a continuous plant, else the discrete plant's period [s].

    Returns
    -------
    RoverPlant, SceneGraph
        The finalised plant's handles and the scene graph.
    """
    check_range("add_rover_plant", "time_step", time_step, 0.0, 0.1)
    vehicle, motor = scenario.vehicle, scenario.vehicle.motor
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    lay = layout(vehicle)
    instance = plant.AddModelInstance("rover")
    inertia = UnitInertia(*(i / lay.body_mass for i in lay.body_inertia))
    body = plant.AddRigidBody("body", instance,
                              SpatialInertia(lay.body_mass, np.zeros(3), inertia))
    floating = plant.AddJoint(QuaternionFloatingJoint("body_floating", plant.world_frame(),
                                                      body.body_frame()))
    plant.RegisterVisualGeometry(body, RigidTransform(), Box(*lay.body_size), "body",
                                 BODY_COLOUR)
    screws, joints, params = {}, {}, {}
    for side, unit in vehicle.units.items():
        params[side] = unit.screw
        inertia = SpatialInertia.SolidCylinderWithMass(lay.screw_mass, lay.screw_radius,
                                                       lay.screw_length, [1.0, 0.0, 0.0])
        screws[side] = plant.AddRigidBody(f"{side}_screw", instance, inertia)
        mount = plant.AddFrame(FixedOffsetFrame(f"{side}_screw_mount", body.body_frame(),
                                                RigidTransform(lay.screw_offsets[side])))
        joints[side] = plant.AddJoint(RevoluteJoint(f"{side}_screw_joint", mount,
                                                    screws[side].body_frame(), [1.0, 0.0, 0.0]))
        actuator = plant.AddJointActuator(f"{side}_screw_motor", joints[side],
                                          motor.torque_limit)
        actuator.set_default_rotor_inertia(motor.rotor_inertia)
        actuator.set_default_gear_ratio(motor.gear_ratio)
        _register_screw_visuals(plant, screws[side], params[side], f"{side}_screw")
    _register_ground(plant, scenario)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, -scenario.gravity])
    plant.Finalize()
    return RoverPlant(plant=plant, layout=lay, body=body, floating_joint=floating,
                      screws=screws, joints=joints, screw_params=params), scene_graph


@dataclass(frozen=True)
class RoverDiagram:
    """The rover diagram and handles to its parts.

    The diagram's input port ``commanded_speeds`` takes the screw speeds (left, right)
    [rad/s] about the joint axes (B's +x); its output ports are ``state`` (the plant state
    ``[q; v]``) and the log ports of :data:`systems.forces.LOG_PORTS`, one value per unit.
    """

    diagram: Diagram
    rover: RoverPlant
    forces: ScrewSoilForces
    motors: Diagram  # screw_motors
    visualizer: MeshcatVisualizer | None
    loggers: dict[str, VectorLogSink]  # "state" and the LOG_PORTS names; empty if not logged
    scenario: Scenario

    @property
    def plant(self) -> MultibodyPlant:
        return self.rover.plant

    @property
    def motor(self) -> Motor:
        return self.scenario.vehicle.motor


def build_rover_diagram(scenario: Scenario | str | None = None, *, powered: bool = True,
                        slices: int = SLICES, excavation: bool = True, time_step: float = 0.0,
                        meshcat: Meshcat | None = None, publish_period: float = 1.0 / 64,
                        log_period: float | None = None) -> RoverDiagram:
    """Plant, soil forces and motors of a scenario in one diagram (docs/simulation.md).

    Parameters
    ----------
    scenario : Scenario, preset name or TOML path, optional
        What is simulated (:func:`rover.scenario.resolve`; default: the prototype preset).
    powered : bool
        False: the motors deliver no torque (free screws).
    slices : int
        Evaluation slices per unit, see :class:`ScrewSoilForces`.
    excavation : bool
        See :class:`ScrewSoilForces`.
    time_step : float
        0 for a continuous plant, else a discrete plant's period [s], in [0, 0.1].
    meshcat : Meshcat, optional
        If given, a MeshcatVisualizer is added with ``publish_period``.
    publish_period : float
        Visualizer period [s], at most 1/60 s so that the spin looks right.
    log_period : float, optional
        If given, the state and the log ports are recorded every ``log_period`` [s] by
        VectorLogSinks (``RoverDiagram.loggers``).
    """
    scenario = resolve(scenario)
    check_range("build_rover_diagram", "publish_period", publish_period, 0.0, 1.0 / 60,
                lo_open=True)
    builder = DiagramBuilder()
    parts, scene_graph = add_rover_plant(builder, scenario, time_step=time_step)
    plant = parts.plant
    forces = add_screw_soil_forces(builder, plant, parts.screws, parts.screw_params,
                                   scenario, slices=slices, excavation=excavation)
    motors = builder.AddSystem(screw_motors(scenario.vehicle.motor, powered,
                                            plant.num_multibody_states(),
                                            parts.speed_indices()))
    builder.Connect(plant.get_state_output_port(), motors.GetInputPort("state"))
    builder.Connect(motors.GetOutputPort("torques"), plant.get_actuation_input_port())
    builder.ExportInput(motors.GetInputPort("commanded_speeds"), "commanded_speeds")
    builder.ExportOutput(plant.get_state_output_port(), "state")
    for name in LOG_PORTS:
        builder.ExportOutput(forces.GetOutputPort(name), name)
    loggers = {}
    if log_period is not None:
        check_range("build_rover_diagram", "log_period", log_period, 0.0, 10.0, lo_open=True)
        loggers["state"] = LogVectorOutput(plant.get_state_output_port(), builder, log_period)
        for name in LOG_PORTS:
            loggers[name] = LogVectorOutput(forces.GetOutputPort(name), builder, log_period)
    visualizer = None
    if meshcat is not None:
        visualizer = MeshcatVisualizer.AddToBuilder(
            builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=publish_period))
    diagram = builder.Build()
    diagram.set_name("screw_rover")
    return RoverDiagram(diagram=diagram, rover=parts, forces=forces, motors=motors,
                        visualizer=visualizer, loggers=loggers, scenario=scenario)
