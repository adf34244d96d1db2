"""Soil forces on the screws: the consistent traction model as a Drake LeafSystem.

Each screw unit is cut into ``slices`` equal pieces along its axis; every slice is evaluated
by the kernel of :func:`rover.traction.screw_wrench` at its own axis point, so that the soil
carries the rover with a pressure distribution along each unit (pitch and roll stiffness).
One compiled call does the kinematics, the model and the sums for both units' slices
(docs/simulation.md, "Force model").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numba
import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, ValueProducer
from scipy.optimize import root

from rover.params import Screw
from rover.rigid import SIDES, SLICES, slice_offsets
from rover.scenario import Scenario
from rover.terrain import surface
from rover.traction import PRESCRIBED, TRENCH, kernel_constants, wrench_kernel

_SpatialForceOnBody = ExternallyAppliedSpatialForce_[float]  # template looked up once

#: Log output ports, one value per unit (left, right), and what they hold.
LOG_PORTS = {
    "slip": "axial slip s_x of Eq. 3, mean over the slices [-]",
    "slip_angle": "slip angle alpha of Eq. 4, mean over the slices [rad]",
    "sinkage": "largest slice sinkage h below the undisturbed surface, along its normal [m]",
    "mean_sinkage": "sinkage h of the unit's middle, mean over the slices [m]",
    "thrust": "across-blade shear force along the blade normal, sum over the slices [N]",
    "vertical_force": "soil force along the surface normal (vertical on flat ground), sum "
                      "over the slices [N]",
}


@dataclass
class SoilState:
    """Everything one evaluation of the soil model produces, per slice ``(2, S)``."""

    forces: list  # list[ExternallyAppliedSpatialForce_[float]], left slices then right
    F_W: np.ndarray  # (2, S, 3) force on each slice in W [N]
    M_W: np.ndarray  # (2, S, 3) moment on each slice about its axis point, in W [N m]
    slip: np.ndarray  # (2, S)
    slip_angle: np.ndarray  # (2, S)
    sinkage: np.ndarray  # (2, S)
    thrust: np.ndarray  # (2, S)
    fz: np.ndarray  # (2, S)
    v_x: np.ndarray  # (2, S) slice velocity along the axis [m/s]
    v_y: np.ndarray  # (2, S) slice velocity across the axis [m/s]
    trench_target: np.ndarray  # (2, S) steady trench depth c4 s [m]
    travel: np.ndarray  # (2, S) rate at which the slice's soil is replaced as it travels [1/s]
    trench_rate: np.ndarray  # (2, S) de/dt of the trench depth [m/s]
    hold_rate_n: np.ndarray  # (2, S) d/dt of the held shear across the blade [m/s]
    hold_rate_t: np.ndarray  # (2, S) d/dt of the held shear along the blade [m/s]


class ScrewSoilForces(LeafSystem):
    """Soil wrench on both screw units, as spatial forces on the screw bodies.

    Parameters
    ----------
    plant : MultibodyPlant
        The finalised plant holding the screw bodies.
    bodies : mapping
        Side (``"left"``, ``"right"``) to the screw's RigidBody; its body frame has x along
        the screw axis and its origin at the axis middle.
    screws : mapping
        Side to the :class:`Screw` of that unit (its hand included).
    scenario : Scenario
        Gives the soil, the interaction coefficients, gravity and the terrain (the bodies
        and screws are the plant's, built from the same scenario).
    slices : int
        Number of evaluation slices per unit, in [1, 20]; 3 gives pitch stiffness.
    excavation : bool
        The soil bears on the floor of a trench dug by slip (Eq. 27 read as excavation), so
        that the sinkage follows from the vertical balance and grows with slip. The trench
        depth e of each slice is a continuous state: it deepens towards the model's
        ``trench_target`` c4 s with the time constant ``interaction.trench_time`` and is left
        behind (fresh soil arrives) as the slice travels,
        de/dt = max(c4 s - e, 0) / trench_time - e (|v_x| / b + |v_y| / 2r); a still rover
        keeps its trench, so a trench cannot spring back up under a rover that stops
        slipping. In steady driving e = c4 s / (1 + trench_time (|v_x| / b + |v_y| / 2r)).

    The held shear displacements across and along the blade of each slice (docs/model.md,
    "Held shear") are continuous states too, after the trench depths: they follow the
    model's ``hold_rate_n`` and ``hold_rate_t`` and hold a still rover under a static load.

    The soil is plastic with memory (docs/model.md, "Plastic soil with memory"): the depth m
    to which the ground under each slice has been compacted is a discrete state, updated at
    the start of every integrator step and passed to the model as ``compaction``: it takes
    the deepest sinkage, m <- max(m, h), and is forgotten as the slice travels onto virgin
    ground over the step, m - h <- (m - h) exp(-(|v_x| / b + |v_y| / 2r) dt), as the trench
    is; the fresh soil that refills the trench over the step raises the rut with the
    trench's floor (m <- m - e (1 - exp(-(...) dt)) first), so that a refilled trench lifts
    the unit as it did without memory. Within a step m is constant and the model's
    ``max(m, h)`` bears a slice that sinks below it on the virgin curve. (As a discrete
    state it adds nothing to the implicit integrator's Newton iterations; as a continuous
    state it doubled their failures.)

    Notes
    -----
    Input port ``state`` takes the plant's state ``[q; v]``, from which the screws' poses
    and velocities follow (:func:`_screw_kinematics`; the rover's joints as
    :func:`systems.plant.add_rover_plant` builds them, checked). Output ``spatial_forces``
    is a ``list[ExternallyAppliedSpatialForce]`` for the plant's applied spatial force
    input: one per unit (left, right), the sum of its slices' wrenches about the axis
    middle; the vector outputs named in :data:`LOG_PORTS` give one value per unit (left,
    right).

    For slice k of a unit with axis point Q at ``xi_k`` along the screw frame's x (from
    the axis middle), the unit frame U has z along the terrain's upward normal n at the
    surface point below Q, x along the axis projected on the tangent plane, y = z x x (on
    flat ground: x the horizontal projection of the axis, z up). The slice sees the
    velocity of Q in U, the spin of the screw about its axis (the joint speed plus the
    body's angular velocity along the axis, i.e. the screw's inertial angular velocity
    projected on the axis), and the sinkage along the normal ``r - (p_Q - p_surface) . n``
    (``r - z_Q`` on flat ground). Gravity stays vertical in W (the plant applies it); on a
    slope its tangential part is what the soil's shear and bulldozing resist.
    The slices' wrenches about their points Q, moments included, are summed about the axis
    middle and applied to the screw body there, so the moment about the axis loads the
    motor through the joint. One kernel call evaluates every slice: a unit whose hand
    differs from the left unit's is evaluated as the mirror image (y -> -y) of a unit of
    the left's hand, whose wrench is then mirrored back (force y, moment x and z change
    sign).
    """

    def __init__(self, plant: MultibodyPlant, bodies: Mapping[str, RigidBody],
                 screws: Mapping[str, Screw], scenario: Scenario, *,
                 slices: int = SLICES, excavation: bool = True):
        super().__init__()
        if not isinstance(slices, int) or isinstance(slices, bool) or not 1 <= slices <= 20:
            raise ValueError(f"slices must be an integer in [1, 20], got {slices!r}")
        if set(bodies) != set(SIDES) or set(screws) != set(SIDES):
            raise ValueError(f"bodies and screws must have the keys {SIDES}")
        if replace(screws["right"], hand=screws["left"].hand) != screws["left"]:
            raise ValueError("screws must have the same geometry on both sides (hand aside)")
        self._soil, self._inter = scenario.soil, scenario.interaction
        self._gravity, self._excavation = scenario.gravity, excavation
        self._terrain = scenario.terrain
        self._screw = screws[SIDES[0]]
        self._r = self._screw.r
        self._sign = np.array([[-1.0 if screws[s].hand != self._screw.hand else 1.0]
                               for s in SIDES])  # (2, 1)
        self._slices = slices
        # Slice axis points along the screw frame's x, front (+x) first [m].
        self._xi = slice_offsets(self._screw.length, slices)
        self._fraction = 1.0 / slices
        self._params, self._wrench = kernel_constants(self._screw, self._soil, self._inter,
                                                      self._gravity)
        self._mode = TRENCH if excavation else PRESCRIBED
        self._sign_k = self._sign.ravel()
        self._no_h, self._no_n = np.zeros((2, slices)), np.zeros((2, slices, 3))
        self._body_ids = [bodies[s].index() for s in SIDES]

        self._mounting = _mounting(plant, [bodies[s] for s in SIDES])
        self._state = self.DeclareVectorInputPort("state", plant.num_multibody_states())
        inputs = {self._state.ticket()}
        # Continuous states: the trench depths (2 S, with excavation), then the held shear
        # across and along the blade (2 S each) [m].
        self._n_trench = 2 * slices if excavation else 0
        self.DeclareContinuousState(self._n_trench + 4 * slices)
        inputs.add(self.xc_ticket())
        # Compaction per slice, then the time of its last update [m, s].
        self._compaction_index = self.DeclareDiscreteState(2 * slices + 1)
        inputs.add(self.discrete_state_ticket(self._compaction_index))
        self.DeclarePerStepDiscreteUpdateEvent(self._update_compaction)
        self._cache = self.DeclareCacheEntry(
            "soil wrench", ValueProducer(allocate=Value[object],
                                         calc=self._calc_state),
            prerequisites_of_calc=inputs)
        cached = {self._cache.ticket()}
        empty = [_SpatialForceOnBody() for _ in SIDES]
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make(empty),
                                       self._calc_forces, prerequisites_of_calc=cached)
        reducers = {"slip": lambda s: s.slip.mean(axis=1),
                    "slip_angle": lambda s: s.slip_angle.mean(axis=1),
                    "sinkage": lambda s: s.sinkage.max(axis=1),
                    "mean_sinkage": lambda s: s.sinkage.mean(axis=1),
                    "thrust": lambda s: s.thrust.sum(axis=1),
                    "vertical_force": lambda s: s.fz.sum(axis=1)}
        for name, reduce in reducers.items():
            self.DeclareVectorOutputPort(name, 2, self._make_log_calc(reduce),
                                         prerequisites_of_calc=cached)

    @property
    def slices(self) -> int:
        """Number of slices per unit."""
        return self._slices

    def slice_offsets(self) -> np.ndarray:
        """Positions ``xi`` of the slice axis points along the screw frame's x [m]."""
        return self._xi.copy()

    def soil_state(self, context) -> SoilState:
        """The cached evaluation for ``context`` (forces, per-slice logs)."""
        return self._cache.Eval(context)

    def DoCalcTimeDerivatives(self, context, derivatives) -> None:
        st = self._cache.Eval(context)
        rates = (st.hold_rate_n, st.hold_rate_t)
        derivatives.get_mutable_vector().SetFromVector(np.concatenate(
            ((st.trench_rate,) if self._excavation else ()) + rates, axis=None))

    # --- the soil's states: trench depth and compaction per slice, each (2, S) [m] -------

    def _continuous(self, context) -> tuple[np.ndarray | None, np.ndarray]:
        """The trench depths (2, S), None without excavation, and the held shear across
        and along the blade (2, 2, S) [m], from one copy of the continuous state."""
        x = context.get_continuous_state_vector().CopyToVector()
        trench = x[:self._n_trench].reshape(2, self._slices) if self._excavation else None
        return trench, x[self._n_trench:].reshape(2, 2, self._slices)

    def _trench(self, context) -> np.ndarray | None:
        return self._continuous(context)[0]


    def _compaction(self, context) -> np.ndarray:
        return context.get_discrete_state(self._compaction_index).value()[:-1].reshape(
            2, self._slices)

    def _update_compaction(self, context, discrete_state) -> None:
        """Per step: the deepest sinkage so far, forgotten as the slice travels."""
        st = self._cache.Eval(context)
        value = context.get_discrete_state(self._compaction_index).value()
        m, last = value[:-1].reshape(2, self._slices), value[-1]
        dt = max(context.get_time() - last, 0.0)
        h = st.sinkage
        fresh = 1.0 - np.exp(-st.travel * dt)  # share of the soil replaced
        if self._excavation:  # the refilled trench lifts the rut with its floor
            m = m - self._trench(context) * fresh
        above = np.maximum(m - h, 0.0) * (1.0 - fresh)
        out = np.empty_like(value)
        out[:-1] = (h + above).ravel()
        out[-1] = context.get_time()
        discrete_state.get_mutable_vector(self._compaction_index).SetFromVector(out)

    def compaction_depth(self, context) -> np.ndarray:
        """Depth m to which the ground under each slice is compacted ``(2, S)`` [m], as of
        the start of the current step."""
        return self._compaction(context).copy()

    def held_shear(self, context) -> np.ndarray:
        """Held shear displacement across and along the blade of each slice ``(2, 2, S)``
        [m] (docs/model.md, "Held shear")."""
        return self._continuous(context)[1]

    def press_in(self, context) -> None:
        """Compact the ground under every slice to the slice's current sinkage: the rover
        has been set down where it stands (without this, a rover set deeper than its static
        sinkage meets virgin soil, which carries more than its weight, and is pushed up
        until the compaction state catches up)."""
        h = np.maximum(self._cache.Eval(context).sinkage, 0.0)
        self.set_soil_state(context, compaction=np.maximum(
            h, self.compaction_depth(context)))

    def hold(self, context, weight: np.ndarray, normal: np.ndarray) -> bool:
        """Set the held shear with which the soil carries, at rest, the part of each unit's
        ``weight`` (3,) [N, in W] along the surface of upward ``normal`` (3,): the rover
        has been set down on a slope and the soil has taken its load, as :meth:`press_in`
        has it take the normal load. One held shear across and one along the blade per
        unit, the same for its slices, solving the units' force balance in the tangent
        plane (MINPACK's hybrid Powell method, scipy.optimize.root). Returns False, leaving
        the held shear at 0, where the soil cannot hold the load so (the slope is too steep
        for the still rover).
        """
        n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
        e1 = np.cross(n, [0.0, 1.0, 0.0] if abs(n[1]) < 0.9 else [1.0, 0.0, 0.0])
        e1 /= np.linalg.norm(e1)
        basis = np.stack([e1, np.cross(n, e1)])  # (2, 3) tangents
        scale = float(np.linalg.norm(weight))
        need = basis @ np.asarray(weight, dtype=float)  # the soil supplies -need per unit

        def residual(d):  # d (4,): per unit across, along -> tangential imbalance / weight
            self.set_soil_state(context, held=np.broadcast_to(
                d.reshape(2, 2).T[:, :, None], (2, 2, self._slices)))
            forces = self._cache.Eval(context).F_W.sum(axis=1)  # (2, 3)
            return ((forces @ basis.T) + need).ravel() / scale

        solution = root(residual, np.zeros(4), method="hybr", options={"xtol": 1e-12})
        if solution.success and np.abs(residual(solution.x)).max() < 1e-9:
            return True  # (the last call left the solution in the context)
        self.set_soil_state(context, held=0.0)
        return False

    def set_soil_state(self, context, *, trench=None, compaction=None, held=None) -> None:
        """Set the trench depth, the compaction (scalars or (2, S)) and/or the held shear
        across and along the blade ((2, 2, S), or what broadcasts to it) of every slice [m]."""
        if trench is not None and not self._excavation:
            raise ValueError("set_soil_state: this system has no trench (excavation=False)")
        if trench is not None or held is not None:
            x = context.get_mutable_continuous_state_vector()
            value = x.CopyToVector()
            if trench is not None:
                value[:self._n_trench] = np.broadcast_to(trench, (2, self._slices)).ravel()
            if held is not None:
                value[self._n_trench:] = np.broadcast_to(held, (2, 2, self._slices)).ravel()
            x.SetFromVector(value)
        if compaction is not None:
            value = np.append(np.broadcast_to(compaction, (2, self._slices)).ravel(),
                              context.get_time())
            context.SetDiscreteState(self._compaction_index, value)

    def _make_log_calc(self, reduce):
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(reduce(self._cache.Eval(context)))
        return calc

    def _calc_forces(self, context, output) -> None:
        output.set_value(self._cache.Eval(context).forces)

    def _calc_state(self, context, value) -> None:
        a_W, p_WSo, w_WS, v_WSo = _screw_kinematics(self._state.Eval(context), *self._mounting)
        flat = self._terrain.kind == "flat"
        if flat:
            z_s, n = self._no_h, self._no_n
        else:  # the surface below each slice's axis point Q
            p = p_WSo[:, None, :] + a_W[:, None, :] * self._xi[None, :, None]  # (2, S, 3)
            z_s, n = surface(self._terrain, p[..., 0], p[..., 1])
        trench, held = self._continuous(context)
        F_W, M_W, total, fields = _evaluate(
            self._params, self._wrench, self._mode, self._fraction, self._r, self._xi,
            self._sign_k, a_W, p_WSo, w_WS, v_WSo, flat, z_s, n,
            self._no_h if trench is None else trench, self._compaction(context), held,
            self._inter.trench_time)
        forces = []
        for k, body in enumerate(self._body_ids):
            f = _SpatialForceOnBody()
            f.body_index = body
            f.F_Bq_W = SpatialForce(total[k, :3], total[k, 3:])  # about So, the body origin
            forces.append(f)
        value.set_value(SoilState(forces, F_W, M_W, *fields))


def _mounting(plant: MultibodyPlant, bodies: list[RigidBody]) -> tuple:
    """Where :func:`_screw_kinematics` finds the screws in the plant state ``[q; v]``: the
    index of the main body's quaternion and of its angular velocity, the indices of the
    screw joints' speeds (2,), and the axis middles in the main body's frame (2, 3) [m].

    The rover of :func:`systems.plant.add_rover_plant`: each screw turns on a revolute
    joint about its own x axis, which is the x axis of a mount fixed without rotation to a
    main body on a quaternion floating joint. Anything else is a ValueError.
    """
    joints = {plant.get_joint(i).child_body().index(): plant.get_joint(i)
              for i in plant.GetJointIndices()}
    speeds, offsets, parents = [], [], set()
    for body in bodies:
        joint = joints.get(body.index())
        mount = None if joint is None else joint.frame_on_parent().GetFixedPoseInBodyFrame()
        if joint is None or joint.type_name() != "revolute" \
                or not np.array_equal(joint.revolute_axis(), [1.0, 0.0, 0.0]) \
                or not joint.frame_on_child().is_body_frame() \
                or not np.array_equal(mount.rotation().matrix(), np.eye(3)):
            raise ValueError(f"ScrewSoilForces: {body.name()} must turn on a revolute joint "
                             "about its x axis, mounted without rotation")
        speeds.append(plant.num_positions() + joint.velocity_start())
        offsets.append(mount.translation())
        parents.add(joint.parent_body().index())
    floating = joints.get(parents.pop()) if len(parents) == 1 else None
    if floating is None or floating.type_name() != "quaternion_floating" \
            or not floating.frame_on_parent().body().index() == plant.world_body().index():
        raise ValueError("ScrewSoilForces: both screws must be mounted on one body on a "
                         "quaternion floating joint")
    return (floating.position_start(), plant.num_positions() + floating.velocity_start(),
            np.array(speeds), np.array(offsets))


@numba.njit(cache=True)
def _screw_kinematics(x, iq, iv, speeds, p_BM):
    """Screw axes, axis middles, angular velocities and axis-middle velocities in W, (2, 3)
    each, from the plant state ``x = [q; v]`` (:func:`_mounting` gives the other arguments).

    The floating joint's q starts with the quaternion (w, x, y, z), then the position of B;
    its v is [w_WB; v_WB], both in W. Its rotation is the quaternion's, scaled by 2 / |q|^2
    as Drake's is (exact for a quaternion off unit length). Each screw frame S is its
    mount turned about the mount's x, so a_W = R_WB x, p_WSo = p_WB + R_WB p_BM,
    w_WS = w_WB + theta_dot a_W and v_WSo = v_WB + w_WB x (R_WB p_BM).
    """
    qw, qx, qy, qz = x[iq], x[iq + 1], x[iq + 2], x[iq + 3]
    s = 2.0 / (qw * qw + qx * qx + qy * qy + qz * qz)
    R = np.array([[1.0 - s * (qy * qy + qz * qz), s * (qx * qy - qz * qw),
                   s * (qx * qz + qy * qw)],
                  [s * (qx * qy + qz * qw), 1.0 - s * (qx * qx + qz * qz),
                   s * (qy * qz - qx * qw)],
                  [s * (qx * qz - qy * qw), s * (qy * qz + qx * qw),
                   1.0 - s * (qx * qx + qy * qy)]])
    p_WB, w_WB, v_WB = x[iq + 4:iq + 7], x[iv:iv + 3], x[iv + 3:iv + 6]
    a_W, p_WSo, w_WS, v_WSo = (np.empty((2, 3)), np.empty((2, 3)), np.empty((2, 3)),
                               np.empty((2, 3)))
    for k in range(2):
        arm = R @ p_BM[k]
        a_W[k] = R[:, 0]
        p_WSo[k] = p_WB + arm
        w_WS[k] = w_WB + x[speeds[k]] * R[:, 0]
        v_WSo[k] = v_WB + np.array([w_WB[1] * arm[2] - w_WB[2] * arm[1],
                                    w_WB[2] * arm[0] - w_WB[0] * arm[2],
                                    w_WB[0] * arm[1] - w_WB[1] * arm[0]])
    return a_W, p_WSo, w_WS, v_WSo


@numba.njit(cache=True)
def _evaluate(params, wrench, mode, fraction, r, xi, sign, a_W, p_WSo, w_WS, v_WSo, flat,
              z_s, normal, trench, compaction, held, trench_time):
    """The soil wrench on every slice of both units and its sum about each axis middle.

    ``a_W``, ``p_WSo``, ``w_WS`` and ``v_WSo`` (2, 3) are the screw axes, axis middles,
    angular velocities and axis-middle velocities in W (:func:`_screw_kinematics`);
    ``sign`` (2,) the mirror of each unit (y -> -y for the hand other than the left's).
    On flat ground (``flat``) U has z up and x the axis's horizontal projection; on other
    terrain ``z_s`` (2, S) and ``normal`` (2, S, 3) are the surface's height and upward
    normal n below each slice's axis point Q, U has z = n and x the axis projected on the
    tangent plane (any tangent for an axis along n), and the sinkage is
    r - (z_Q - z_s) n_z. ``trench`` and ``compaction`` are the soil's states (2, S),
    ``held`` the held shear across and along the blade (2, 2, S), in the kernel's frame
    (the mirror image's for the mirrored unit).

    Returns the force and moment on each slice about its axis point in W (2, S, 3) each,
    the wrench [M; F] on each unit about its axis middle (2, 6), and the per-slice fields
    of :class:`SoilState` after its forces, F_W and M_W, in their order (12, 2, S).
    The trench deepens towards its target and is refilled as the slice travels:
    de/dt = max(c4 s - e, 0) / trench_time - e travel, travel = |v_x| / b + |v_y| / 2r.
    """
    S = xi.size
    states = np.empty((9, 2 * S))
    U = np.zeros((2, S, 3, 3))
    fields = np.empty((12, 2, S))
    v_x, v_y, h_out = fields[5], fields[6], fields[2]
    for k in range(2):
        a, p, w, v = a_W[k], p_WSo[k], w_WS[k], v_WSo[k]
        wxa = np.array([w[1] * a[2] - w[2] * a[1], w[2] * a[0] - w[0] * a[2],
                        w[0] * a[1] - w[1] * a[0]])
        spin = w[0] * a[0] + w[1] * a[1] + w[2] * a[2]  # inertial spin about the axis
        c, s = 1.0, 0.0
        if flat:  # U: x the horizontal projection of the axis (c, s, 0), z up
            horizontal = math.hypot(a[0], a[1])
            if horizontal >= 1e-9:  # else the axis is vertical: any horizontal x will do
                c, s = a[0] / horizontal, a[1] / horizontal
        for j in range(S):
            if flat:
                U[k, j, 0, 0], U[k, j, 0, 1] = c, s
                U[k, j, 1, 0], U[k, j, 1, 1] = -s, c
                U[k, j, 2, 2] = 1.0
                h_out[k, j] = r - (p[2] + a[2] * xi[j])
            else:
                nv = normal[k, j]
                an = a[0] * nv[0] + a[1] * nv[1] + a[2] * nv[2]
                t = a - an * nv
                norm = math.sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2])
                if norm < 1e-9:  # the axis along n: n x (0, 1, 0) = (-n_z, 0, n_x)
                    t = np.array([-nv[2], 0.0, nv[0]])
                    norm = math.sqrt(t[0] * t[0] + t[2] * t[2])
                ux = t / norm
                U[k, j, 0] = ux
                U[k, j, 1, 0] = nv[1] * ux[2] - nv[2] * ux[1]  # y = n x x
                U[k, j, 1, 1] = nv[2] * ux[0] - nv[0] * ux[2]
                U[k, j, 1, 2] = nv[0] * ux[1] - nv[1] * ux[0]
                U[k, j, 2] = nv
                h_out[k, j] = r - (p[2] + a[2] * xi[j] - z_s[k, j]) * nv[2]
            vq = v + xi[j] * wxa  # velocity of the slice's axis point Q
            u = U[k, j]
            v_x[k, j] = u[0, 0] * vq[0] + u[0, 1] * vq[1] + u[0, 2] * vq[2]
            v_y[k, j] = u[1, 0] * vq[0] + u[1, 1] * vq[1] + u[1, 2] * vq[2]
            n = k * S + j
            states[0, n] = v_x[k, j]
            states[1, n] = sign[k] * v_y[k, j]
            states[2, n] = u[2, 0] * vq[0] + u[2, 1] * vq[1] + u[2, 2] * vq[2]
            states[3, n] = sign[k] * spin
            states[4, n] = h_out[k, j]
            states[5, n] = trench[k, j]
            states[6, n] = compaction[k, j]
            states[7, n], states[8, n] = held[0, k, j], held[1, k, j]
    out = wrench_kernel(params, wrench, states, mode, fraction)
    F_W, M_W = np.empty((2, S, 3)), np.empty((2, S, 3))
    total = np.zeros((2, 6))
    for k in range(2):
        a = a_W[k]
        for j in range(S):
            row, u = out[k * S + j], U[k, j]
            f = (row[0], sign[k] * row[1], row[2])  # back from the mirror image, in U
            m = (sign[k] * row[3], row[4], sign[k] * row[5])
            for i in range(3):
                F_W[k, j, i] = f[0] * u[0, i] + f[1] * u[1, i] + f[2] * u[2, i]
                M_W[k, j, i] = m[0] * u[0, i] + m[1] * u[1, i] + m[2] * u[2, i]
            arm = xi[j] * a  # Q from the axis middle, in W
            F, M = F_W[k, j], M_W[k, j]
            total[k, 0] += M[0] + arm[1] * F[2] - arm[2] * F[1]
            total[k, 1] += M[1] + arm[2] * F[0] - arm[0] * F[2]
            total[k, 2] += M[2] + arm[0] * F[1] - arm[1] * F[0]
            total[k, 3] += F[0]
            total[k, 4] += F[1]
            total[k, 5] += F[2]
            fields[0, k, j], fields[1, k, j] = row[8], sign[k] * row[9]
            fields[3, k, j], fields[4, k, j], fields[7, k, j] = row[6], row[2], row[15]
            fields[8, k, j] = abs(v_x[k, j]) / params.length + abs(v_y[k, j]) / (2.0 * r)
            e = trench[k, j]
            fields[9, k, j] = max(row[15] - e, 0.0) / trench_time - e * fields[8, k, j]
            fields[10, k, j], fields[11, k, j] = row[16], row[17]
    return F_W, M_W, total, fields


def add_screw_soil_forces(builder: DiagramBuilder, plant: MultibodyPlant,
                          bodies: Mapping[str, RigidBody], screws: Mapping[str, Screw],
                          scenario: Scenario, *, slices: int = SLICES,
                          excavation: bool = True) -> ScrewSoilForces:
    """Add a :class:`ScrewSoilForces` to ``builder`` and wire it to ``plant``'s ports."""
    forces = builder.AddSystem(ScrewSoilForces(plant, bodies, screws, scenario,
                                               slices=slices, excavation=excavation))
    forces.set_name("screw_soil_forces")
    builder.Connect(plant.get_state_output_port(), forces.GetInputPort("state"))
    builder.Connect(forces.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())
    return forces
