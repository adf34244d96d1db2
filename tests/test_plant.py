"""The Drake rover: plant layout, the soil-force system with fixed inputs, the motors."""

from dataclasses import asdict, replace

import numpy as np
import pytest
from conftest import fixed_inputs
from pydrake.geometry import Role
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.systems.framework import DiagramBuilder

import systems.forces as forces_module
from rover.params import PAPER_INTERACTION, PAPER_SOIL, PROTOTYPE_SCREW, Interaction, Motor
from rover.rigid import SIDES, layout
from rover.scenario import resolve
from rover.traction import screw_wrench
from systems.forces import LOG_PORTS, ScrewSoilForces
from systems.plant import (
    add_rover_plant,
    build_rover_diagram,
    helix_points,
    screw_motors,
)
from systems.simulation import Integration, body_height, rest_sinkage, simulate

S = 3  # slices per unit
PROTOTYPE = resolve("prototype")  # the prototype on the Section 5.1 soil, on Earth
VEHICLE = PROTOTYPE.vehicle
MOTOR = VEHICLE.motor
LAYOUT = layout(VEHICLE)


def test_prototype_scenario_is_the_prototype_on_the_section_5_1_soil():
    """The prototype's screws on the Section 5.1 soil, with the presets' coefficients: the
    paper's Section 5 setting but for c3 = 0.5 (the middle of 0.2-0.8) instead of 0.2."""
    assert VEHICLE.left.screw == PROTOTYPE_SCREW
    assert VEHICLE.right.screw == PROTOTYPE_SCREW.mirrored()
    assert PROTOTYPE.soil == PAPER_SOIL and PROTOTYPE.interaction == Interaction()
    assert PROTOTYPE.interaction == replace(PAPER_INTERACTION, c3=0.5)


@pytest.fixture(scope="module")
def rover():
    builder = DiagramBuilder()
    parts, scene_graph = add_rover_plant(builder, PROTOTYPE, time_step=0.0)
    return parts, scene_graph


@pytest.fixture(scope="module")
def forces(rover):
    parts, _ = rover
    system = ScrewSoilForces(parts.plant, parts.screws, parts.screw_params, PROTOTYPE,
                             slices=S, excavation=True)
    return parts, system


def resting_pose(sinkage=0.0087, yaw=0.0):
    z = LAYOUT.screw_radius - sinkage - LAYOUT.screw_offsets["left"][2]
    return RigidTransform(RollPitchYaw(0.0, 0.0, yaw), [0.0, 0.0, z])


# --- plant ---------------------------------------------------------------------------------

def test_masses_and_yaw_inertia_come_from_the_shared_layout(rover):
    parts, _ = rover
    plant = parts.plant
    ctx = plant.CreateDefaultContext()
    bodies = [parts.body.index()] + [parts.screws[s].index() for s in SIDES]
    assert plant.CalcTotalMass(ctx) == pytest.approx(VEHICLE.mass, rel=1e-12)
    M = plant.CalcSpatialInertia(ctx, parts.body.body_frame(), bodies)
    assert M.CalcRotationalInertia().get_moments()[2] == pytest.approx(LAYOUT.yaw_inertia(),
                                                                       rel=1e-9)
    # the main body alone carries the vehicle's principal moments
    body = parts.body.CalcSpatialInertiaInBodyFrame(ctx)
    np.testing.assert_allclose(body.CalcRotationalInertia().get_moments(),
                               LAYOUT.body_inertia, rtol=1e-9)
    assert LAYOUT.body_inertia == VEHICLE.body_inertia


def test_joints_turn_about_body_x_and_carry_the_layout_hands(rover):
    parts, _ = rover
    for side in SIDES:
        joint = parts.joints[side]
        np.testing.assert_array_equal(joint.revolute_axis(), [1.0, 0.0, 0.0])
        assert joint.parent_body().index() == parts.body.index()
        X_BJ = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        np.testing.assert_allclose(X_BJ.translation(), LAYOUT.screw_offsets[side])
        assert parts.screw_params[side].hand == LAYOUT.screw_hands[side]
    assert parts.plant.num_actuators() == 2
    assert parts.plant.num_velocities() == 8  # 6 floating + 2 screws


def test_no_contact_geometry_and_helical_blades_are_drawn(rover):
    parts, scene_graph = rover
    inspector = scene_graph.model_inspector()
    assert inspector.NumGeometriesWithRole(Role.kProximity) == 0
    blades = [g for g in inspector.GetAllGeometryIds()
              if "_blade_" in inspector.GetName(g)]
    assert len(blades) == 2 * int(24 * PROTOTYPE_SCREW.n_turns)


@pytest.mark.parametrize("hand, sign", [("dextral", 1.0), ("sinistral", -1.0)])
def test_helix_has_the_hand_and_pitch_of_the_screw(hand, sign):
    screw = replace(PROTOTYPE_SCREW, hand=hand)
    pts = helix_points(screw, 0.03, 97)  # 4 turns, 24 points per turn
    np.testing.assert_allclose(pts[24, 0] - pts[0, 0], sign * screw.pitch)  # one turn
    # Turning about +x (y -> z) advances along +x for the right-handed (dextral) helix.
    d = np.diff(pts, axis=0)
    turn = pts[:-1, 1] * d[:, 2] - pts[:-1, 2] * d[:, 1]
    assert np.all(np.sign(turn * d[:, 0]) == sign)
    assert np.ptp(pts[:, 0]) == pytest.approx(screw.length)


# --- ScrewSoilForces, fixed inputs --------------------------------------------------------

def test_force_list_has_one_force_per_unit_the_sum_of_its_slices(forces):
    """One applied force per screw body, at its origin (the axis middle): the slices'
    forces, and their moments about their own points shifted to the middle."""
    parts, system = forces
    X_WB = RigidTransform(RollPitchYaw(0.02, -0.03, 0.4), resting_pose().translation())
    ctx = fixed_inputs(parts, system, X_WB, np.array([0.0, 0.0, 0.05, 0.02, 0.01, 0.0]),
                       (2.0, -1.0))
    out = system.GetOutputPort("spatial_forces").Eval(ctx)
    assert [f.body_index for f in out] == [parts.screws[s].index() for s in SIDES]
    xi = system.slice_offsets()
    assert xi[0] > xi[1] > xi[2]  # front first
    np.testing.assert_allclose(np.diff(xi), -PROTOTYPE_SCREW.length / S)
    st = system.soil_state(ctx)
    pc = parts.plant.CreateDefaultContext()
    parts.floating_joint.SetPose(pc, X_WB)
    for k, (f, side) in enumerate(zip(out, SIDES, strict=True)):
        np.testing.assert_array_equal(f.p_BoBq_B, np.zeros(3))
        a = parts.plant.EvalBodyPoseInWorld(pc, parts.screws[side]).rotation().matrix()[:, 0]
        moment = st.M_W[k].sum(axis=0) + sum(np.cross(x * a, F)
                                             for x, F in zip(xi, st.F_W[k], strict=True))
        np.testing.assert_allclose(f.F_Bq_W.translational(), st.F_W[k].sum(axis=0),
                                   rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(f.F_Bq_W.rotational(), moment, rtol=1e-12, atol=1e-12)
    weight = VEHICLE.mass * PROTOTYPE.gravity
    fz = sum(f.F_Bq_W.translational()[2] for f in out)
    assert 0.1 * weight < fz < 10 * weight  # resting in the soil: of the order of the weight


def test_screw_kinematics_from_the_state_are_the_plants(forces):
    """The force system reads the screws' poses and velocities off the plant state; they
    equal the plant's own, at random states whose quaternion is off unit length (as an
    integrator leaves it)."""
    parts, system = forces
    plant = parts.plant
    pc = plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    mounting = forces_module._mounting(plant, [parts.screws[s] for s in SIDES])
    for _ in range(20):
        x = rng.normal(size=plant.num_multibody_states())
        x[:4] *= rng.uniform(0.9, 1.1) / np.linalg.norm(x[:4])
        plant.SetPositionsAndVelocities(pc, x)
        a_W, p_WSo, w_WS, v_WSo = forces_module._screw_kinematics(x, *mounting)
        for k, side in enumerate(SIDES):
            X_WS = plant.EvalBodyPoseInWorld(pc, parts.screws[side])
            V_WS = plant.EvalBodySpatialVelocityInWorld(pc, parts.screws[side])
            np.testing.assert_allclose(a_W[k], X_WS.rotation().matrix()[:, 0], atol=1e-14)
            np.testing.assert_allclose(p_WSo[k], X_WS.translation(), atol=1e-14)
            np.testing.assert_allclose(w_WS[k], V_WS.rotational(), atol=1e-13)
            np.testing.assert_allclose(v_WSo[k], V_WS.translational(), atol=1e-13)


def test_lifted_rover_gets_exactly_zero_force(forces):
    parts, system = forces
    ctx = fixed_inputs(parts, system, resting_pose(sinkage=-0.01),
                       np.array([0.1, 0.2, 0.3, 0.05, -0.02, 0.01]), (3.0, -3.0))
    for f in system.GetOutputPort("spatial_forces").Eval(ctx):
        np.testing.assert_array_equal(f.F_Bq_W.get_coeffs(), np.zeros(6))
    np.testing.assert_array_equal(system.GetOutputPort("vertical_force").Eval(ctx), [0, 0])


def test_static_balance_carries_the_weight(forces):
    parts, system = forces
    rd = build_rover_diagram()
    h = rest_sinkage(rd)
    assert body_height(rd, h) == pytest.approx(resting_pose(h).translation()[2])
    ctx = fixed_inputs(parts, system, resting_pose(h), np.zeros(6), (0.0, 0.0))
    fz = system.GetOutputPort("vertical_force").Eval(ctx)
    np.testing.assert_allclose(fz, 0.5 * VEHICLE.mass * PROTOTYPE.gravity,
                               rtol=1e-6)
    np.testing.assert_allclose(system.GetOutputPort("sinkage").Eval(ctx), [h, h], rtol=1e-9)


def test_slices_match_direct_calls_with_each_units_own_hand(forces):
    """The one-call mirror trick equals evaluating the sinistral unit with its own screw."""
    parts, system = forces
    X_WB = RigidTransform(RollPitchYaw(0.01, -0.02, 0.3), resting_pose().translation())
    V_WB = np.array([0.02, -0.03, 0.1, 0.02, 0.01, -0.004])
    ctx = fixed_inputs(parts, system, X_WB, V_WB, (2.0, -1.0))
    trench = 0.002  # a trench dug earlier, the system's continuous state [m]
    system.set_soil_state(ctx, trench=trench)
    state = system.soil_state(ctx)
    plant = parts.plant
    pc = plant.CreateDefaultContext()
    parts.floating_joint.SetPose(pc, X_WB)
    parts.floating_joint.set_angular_velocity(pc, V_WB[:3])
    parts.floating_joint.set_translational_velocity(pc, V_WB[3:])
    for side, w in zip(SIDES, (2.0, -1.0), strict=True):
        parts.joints[side].set_angular_rate(pc, w)
    for k, side in enumerate(SIDES):
        body = parts.screws[side]
        X_WS = plant.EvalBodyPoseInWorld(pc, body)
        V_WS = plant.EvalBodySpatialVelocityInWorld(pc, body)
        a = X_WS.rotation().matrix()[:, 0]
        x_U = np.array([a[0], a[1], 0.0]) / np.hypot(a[0], a[1])
        R_WU = np.column_stack([x_U, [-x_U[1], x_U[0], 0.0], [0.0, 0.0, 1.0]])
        for j, xi in enumerate(system.slice_offsets()):
            p_SoQ_W = a * xi
            v_WQ = V_WS.Shift(p_SoQ_W).translational()
            v_U = R_WU.T @ v_WQ
            h = PROTOTYPE_SCREW.r - (X_WS.translation() + p_SoQ_W)[2]
            w = screw_wrench(parts.screw_params[side], PAPER_SOIL, PROTOTYPE.interaction, *v_U,
                             V_WS.rotational() @ a, h, trench=trench, length_fraction=1 / S)
            np.testing.assert_allclose(state.F_W[k, j], R_WU @ [w.fx, w.fy, w.fz],
                                       rtol=1e-9, atol=1e-9)
            np.testing.assert_allclose(state.M_W[k, j], R_WU @ [w.mx, w.my, w.mz],
                                       rtol=1e-9, atol=1e-11)


def test_mirrored_units_get_mirrored_forces(forces):
    """Mirror y -> -y: the left (dextral) unit's state becomes the right (sinistral) unit's;
    forces keep x, z and flip y; moments (pseudo-vectors) flip x and z."""
    parts, system = forces
    V_WB = np.array([0.0, 0.0, 0.0, 0.02, 0.0, -0.001])  # in the plane of symmetry
    ctx = fixed_inputs(parts, system, resting_pose(0.012), V_WB, (2.5, -2.5))
    st = system.soil_state(ctx)
    flip_f, flip_m = np.array([1.0, -1.0, 1.0]), np.array([-1.0, 1.0, -1.0])
    np.testing.assert_allclose(st.F_W[1], st.F_W[0] * flip_f, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(st.M_W[1], st.M_W[0] * flip_m, rtol=1e-12, atol=1e-12)
    assert abs(st.F_W[0, :, 1].sum()) > 0.1  # a lateral pull to cancel, not a trivial zero
    for name in ("slip", "sinkage", "thrust", "vertical_force"):
        value = system.GetOutputPort(name).Eval(ctx)
        assert value[0] == pytest.approx(value[1], rel=1e-12, abs=1e-15), name
    assert set(LOG_PORTS) <= {system.get_output_port(i).get_name()
                              for i in range(system.num_output_ports())}


def test_force_system_validates_its_arguments(rover):
    parts, _ = rover
    with pytest.raises(ValueError, match="slices"):
        ScrewSoilForces(parts.plant, parts.screws, parts.screw_params, PROTOTYPE,
                        slices=0, excavation=True)
    with pytest.raises(ValueError, match="keys"):
        ScrewSoilForces(parts.plant, {"left": parts.screws["left"]}, parts.screw_params,
                        PROTOTYPE, excavation=True)


# --- motors --------------------------------------------------------------------------------

def motor_torque(motor, powered, command, speeds):
    system = screw_motors(motor, powered, 4, [2, 3])
    ctx = system.CreateDefaultContext()
    system.GetInputPort("commanded_speeds").FixValue(ctx, command)
    system.GetInputPort("state").FixValue(ctx, [0.0, 0.0, *speeds])
    return system.GetOutputPort("torques").Eval(ctx)


def test_motor_is_a_current_limited_speed_controller():
    m = MOTOR
    np.testing.assert_allclose(motor_torque(m, True, [3.0, -3.0], [2.9, -3.0]),
                               [m.gain * 0.1, 0.0])
    np.testing.assert_allclose(motor_torque(m, True, [6.0, -6.0], [0.0, 0.0]),
                               [m.torque_limit, -m.torque_limit])
    # Commands beyond max_speed are clipped: at max_speed there is no torque.
    np.testing.assert_allclose(motor_torque(m, True, [9.0, -9.0], [6.0, -6.0]), [0.0, 0.0])
    np.testing.assert_array_equal(motor_torque(m, False, [3.0, 3.0], [0.0, 0.0]), [0, 0])


def test_motor_diagram_is_the_motor_law():
    """The Drake primitives give Motor.torque's law at random commands and speeds, inside
    and beyond both limits."""
    rng = np.random.default_rng(7)
    system = screw_motors(MOTOR, True, 4, [2, 3])
    ctx = system.CreateDefaultContext()
    for _ in range(200):
        command, speeds = rng.uniform(-9.0, 9.0, 2), rng.uniform(-9.0, 9.0, 2)
        system.GetInputPort("commanded_speeds").FixValue(ctx, command)
        system.GetInputPort("state").FixValue(ctx, [0.0, 0.0, *speeds])
        np.testing.assert_allclose(system.GetOutputPort("torques").Eval(ctx),
                                   MOTOR.torque(command, speeds), rtol=1e-12, atol=1e-12)


def test_torque_limit_covers_the_soil_load_with_margin():
    """The limit is ~2x the largest soil torque of a unit at the nominal load: full slip,
    sinkage from the vertical balance (excavation on), at the largest speed."""
    screw = PROTOTYPE_SCREW
    load = PROTOTYPE.weight_per_unit
    hs = np.linspace(0.0005, screw.r - 1e-4, 400)
    torques = []
    for slip in np.linspace(0.0, 0.95, 20):
        v_x = screw.pitch * MOTOR.max_speed / (2 * np.pi) * (1 - slip)
        w = screw_wrench(screw, PAPER_SOIL, PROTOTYPE.interaction, v_x, 0.0, 0.0,
                         MOTOR.max_speed, hs)
        i = np.searchsorted(w.fz, load)
        torques.append(-w.mx[i])
    assert 1.5 * max(torques) <= MOTOR.torque_limit <= 4.0 * max(torques)


@pytest.mark.parametrize("kwargs, name", [
    (dict(max_speed=0.0), "max_speed"), (dict(torque_limit=-1.0), "torque_limit"),
    (dict(gain=float("nan")), "gain"), (dict(gear_ratio=0.0), "gear_ratio"),
])
def test_motor_validates_its_fields(kwargs, name):
    with pytest.raises(ValueError, match=f"Motor.{name}"):
        Motor(**{**asdict(MOTOR), **kwargs})


def test_builder_and_simulation_reject_bad_values():
    with pytest.raises(ValueError, match="publish_period"):
        build_rover_diagram(publish_period=0.1)
    with pytest.raises(ValueError, match="time_step"):
        build_rover_diagram(time_step=-1.0)
    with pytest.raises(ValueError, match="Integration.scheme"):
        Integration(scheme="euler_forward")
    with pytest.raises(ValueError, match="duration"):
        simulate((0.0, 0.0), 0.0)
    with pytest.raises(ValueError, match="max_speed"):
        simulate((7.0, 0.0), 1.0)
    with pytest.raises(ValueError, match="speeds"):
        simulate((1.0, float("inf")), 1.0)
