"""Soil forces on the screws: the consistent traction model as a Drake LeafSystem.

Each screw unit is cut into ``slices`` equal pieces along its axis; every slice is evaluated
with :func:`rover.traction.screw_wrench` at its own axis point, so that the soil carries the
rover with a pressure distribution along each unit (pitch and roll stiffness), and the two
units' slices go through one vectorised call (docs/simulation.md, "Force model").
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from pydrake.common.value import AbstractValue, Value
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce_, MultibodyPlant
from pydrake.multibody.tree import RigidBody
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem, ValueProducer

from rover.params import Screw
from rover.rigid import SIDES, SLICES, slice_offsets
from rover.scenario import Scenario
from rover.terrain import surface
from rover.traction import screw_wrench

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
    Input ports ``body_poses`` and ``body_spatial_velocities`` take the plant's outputs of
    the same names. Output ``spatial_forces`` is a ``list[ExternallyAppliedSpatialForce]``
    of length ``2 * slices`` (left slices first, front to back) for the plant's applied
    spatial force input; the vector outputs named in :data:`LOG_PORTS` give one value per
    unit (left, right).

    For slice k of a unit with axis point Q at ``xi_k`` along the screw frame's x (from
    the axis middle), the unit frame U has z along the terrain's upward normal n at the
    surface point below Q, x along the axis projected on the tangent plane, y = z x x (on
    flat ground: x the horizontal projection of the axis, z up). The slice sees the
    velocity of Q in U, the spin of the screw about its axis (the joint speed plus the
    body's angular velocity along the axis, i.e. the screw's inertial angular velocity
    projected on the axis), and the sinkage along the normal ``r - (p_Q - p_surface) . n``
    (``r - z_Q`` on flat ground, computed by the flat code path as before). Gravity stays
    vertical in W (the plant applies it); on a slope its tangential part is what the
    soil's shear and bulldozing resist.
    The wrench about Q, moment included, is applied to the screw body at Q, so the moment
    about the axis loads the motor through the joint. One :func:`screw_wrench` call
    evaluates every slice: a unit whose hand differs from the left unit's is evaluated as
    the mirror image (y -> -y) of a unit of the left's hand, whose wrench is then mirrored
    back (force y, moment x and z change sign).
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
        self._p_SoQ_S = [np.array([x, 0.0, 0.0]) for x in self._xi]
        self._body_ids = [bodies[s].index() for s in SIDES]
        self._list_ids = [int(i) for i in self._body_ids]

        self._poses = self.DeclareAbstractInputPort(
            "body_poses", plant.get_body_poses_output_port().Allocate())
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities",
            plant.get_body_spatial_velocities_output_port().Allocate())
        inputs = {self._poses.ticket(), self._velocities.ticket()}
        if excavation:
            self.DeclareContinuousState(2 * slices)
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
        empty = [_SpatialForceOnBody() for _ in range(2 * slices)]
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
        e = self._trench(context)
        derivatives.get_mutable_vector().SetFromVector(
            self._trench_rate(st, e, self._travel(st)).ravel())

    # --- the soil's states: trench depth and compaction per slice, each (2, S) [m] -------

    def _travel(self, st: SoilState) -> np.ndarray:
        """Rate at which a slice's soil is replaced by fresh soil as it travels [1/s]."""
        return np.abs(st.v_x) / self._screw.length + np.abs(st.v_y) / (2 * self._r)

    def _trench(self, context) -> np.ndarray | None:
        if not self._excavation:
            return None
        return context.get_continuous_state_vector().CopyToVector().reshape(2, self._slices)

    def _compaction(self, context) -> np.ndarray:
        return context.get_discrete_state(self._compaction_index).value()[:-1].reshape(
            2, self._slices)

    def _trench_rate(self, st: SoilState, e: np.ndarray, travel: np.ndarray) -> np.ndarray:
        """de/dt: deepening towards the target, refilled as the slice travels."""
        return np.maximum(st.trench_target - e, 0.0) / self._inter.trench_time - e * travel

    def _update_compaction(self, context, discrete_state) -> None:
        """Per step: the deepest sinkage so far, forgotten as the slice travels."""
        st = self._cache.Eval(context)
        value = context.get_discrete_state(self._compaction_index).value()
        m, last = value[:-1].reshape(2, self._slices), value[-1]
        dt = max(context.get_time() - last, 0.0)
        h = st.sinkage
        fresh = 1.0 - np.exp(-self._travel(st) * dt)  # share of the soil replaced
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

    def press_in(self, context) -> None:
        """Compact the ground under every slice to the slice's current sinkage: the rover
        has been set down where it stands (without this, a rover set deeper than its static
        sinkage meets virgin soil, which carries more than its weight, and is pushed up
        until the compaction state catches up)."""
        h = np.maximum(self._cache.Eval(context).sinkage, 0.0)
        self.set_soil_state(context, compaction=np.maximum(
            h, self.compaction_depth(context)))

    def set_soil_state(self, context, *, trench=None, compaction=None) -> None:
        """Set the trench depth and/or the compaction of every slice (scalars or (2, S))."""
        if trench is not None:
            if not self._excavation:
                raise ValueError("set_soil_state: this system has no trench (excavation=False)")
            context.get_mutable_continuous_state_vector().SetFromVector(
                np.broadcast_to(trench, (2, self._slices)).ravel())
        if compaction is not None:
            value = np.append(np.broadcast_to(compaction, (2, self._slices)).ravel(),
                              context.get_time())
            context.SetDiscreteState(self._compaction_index, value)

    def _make_log_calc(self, reduce):
        def calc(context, output: BasicVector) -> None:
            output.SetFromVector(reduce(self._cache.Eval(context)))
        return calc

    def _flat_kinematics(self, a_W, p_WSo, v_WSo, wxa):
        """Slice velocities in U, sinkage and U's heading (c, s) on flat ground (z = 0)."""
        xi = self._xi
        # Unit frame U: x the horizontal projection of the axis (c, s, 0), z up.
        horizontal = np.hypot(a_W[:, 0], a_W[:, 1])
        upright = horizontal < 1e-9  # axis vertical: any horizontal x will do
        c = np.where(upright, 1.0, a_W[:, 0] / np.where(upright, 1.0, horizontal))
        s = np.where(upright, 0.0, a_W[:, 1] / np.where(upright, 1.0, horizontal))
        along = (c * v_WSo[:, 0] + s * v_WSo[:, 1])[:, None]
        across = (c * v_WSo[:, 1] - s * v_WSo[:, 0])[:, None]
        v_x = along + (c * wxa[:, 0] + s * wxa[:, 1])[:, None] * xi
        v_y = across + (c * wxa[:, 1] - s * wxa[:, 0])[:, None] * xi
        v_z = v_WSo[:, 2:3] + wxa[:, 2:3] * xi
        h = self._r - (p_WSo[:, 2:3] + a_W[:, 2:3] * xi)
        return v_x, v_y, v_z, h, c, s

    def _terrain_kinematics(self, a_W, p_WSo, v_WSo, wxa):
        """Slice velocities in U, sinkage along the normal, and U's axes (X, Y, Z), each the
        three W components of that axis, ``(2, S)`` arrays, on the scenario's terrain."""
        xi = self._xi
        p = [p_WSo[:, i:i + 1] + a_W[:, i:i + 1] * xi for i in range(3)]  # Q, (2, S) each
        v = [v_WSo[:, i:i + 1] + wxa[:, i:i + 1] * xi for i in range(3)]
        z_s, n = surface(self._terrain, p[0], p[1])
        nx, ny, nz = n[..., 0], n[..., 1], n[..., 2]
        # x: the axis projected on the tangent plane (a vertical axis: any tangent will do).
        a = [a_W[:, i:i + 1] for i in range(3)]
        an = a[0] * nx + a[1] * ny + a[2] * nz
        tx, ty, tz = a[0] - an * nx, a[1] - an * ny, a[2] - an * nz
        norm = np.sqrt(tx * tx + ty * ty + tz * tz)
        if np.any(norm < 1e-9):  # then n x (0, 1, 0) = (-nz, 0, nx)
            along_n = norm < 1e-9
            tx, ty, tz = (np.where(along_n, -nz, tx), np.where(along_n, 0.0, ty),
                          np.where(along_n, nx, tz))
            norm = np.sqrt(tx * tx + ty * ty + tz * tz)
        X = (tx / norm, ty / norm, tz / norm)
        Y = (ny * X[2] - nz * X[1], nz * X[0] - nx * X[2], nx * X[1] - ny * X[0])  # n x X
        Z = (nx, ny, nz)
        v_x = v[0] * X[0] + v[1] * X[1] + v[2] * X[2]
        v_y = v[0] * Y[0] + v[1] * Y[1] + v[2] * Y[2]
        v_z = v[0] * Z[0] + v[1] * Z[1] + v[2] * Z[2]
        h = self._r - (p[2] - z_s) * nz
        return v_x, v_y, v_z, h, (X, Y, Z)

    def _calc_forces(self, context, output) -> None:
        output.set_value(self._cache.Eval(context).forces)

    def _calc_state(self, context, value) -> None:
        poses = self._poses.Eval(context)
        velocities = self._velocities.Eval(context)
        X = np.array([poses[i].GetAsMatrix34() for i in self._list_ids])  # (2, 3, 4)
        V = np.array([velocities[i].get_coeffs() for i in self._list_ids])  # (2, 6)
        a_W, p_WSo = X[:, :, 0], X[:, :, 3]  # screw axis and axis middle in W
        w_WS, v_WSo = V[:, :3], V[:, 3:]
        # Slice point Q = So + xi a_W moves with v_WSo + xi (w_WS x a_W).
        wxa = w_WS[:, [1, 2, 0]] * a_W[:, [2, 0, 1]] - w_WS[:, [2, 0, 1]] * a_W[:, [1, 2, 0]]
        spin = np.sum(w_WS * a_W, axis=1)  # inertial spin about the axis (2,)

        if self._terrain.kind == "flat":
            v_x, v_y, v_z, h, c, s = self._flat_kinematics(a_W, p_WSo, v_WSo, wxa)
        else:
            v_x, v_y, v_z, h, U = self._terrain_kinematics(a_W, p_WSo, v_WSo, wxa)
        sign = self._sign  # mirror y -> -y for the unit of the other hand
        w = screw_wrench(self._screw, self._soil, self._inter, v_x, sign * v_y, v_z,
                         sign * spin[:, None], h, excavation=False,
                         trench=self._trench(context), compaction=self._compaction(context),
                         length_fraction=self._fraction,
                         gravity=self._gravity)
        fy, mx, mz = sign * w.fy, sign * w.mx, sign * w.mz
        F_W = np.empty(h.shape + (3,))  # (2, S, 3)
        M_W = np.empty(h.shape + (3,))
        if self._terrain.kind == "flat":
            c, s = c[:, None], s[:, None]
            F_W[..., 0], F_W[..., 1], F_W[..., 2] = c * w.fx - s * fy, s * w.fx + c * fy, w.fz
            M_W[..., 0], M_W[..., 1], M_W[..., 2] = c * mx - s * w.my, s * mx + c * w.my, mz
        else:  # back from U (its axes X, Y, Z in W) to W
            X, Y, Z = U
            for i in range(3):
                F_W[..., i] = X[i] * w.fx + Y[i] * fy + Z[i] * w.fz
                M_W[..., i] = X[i] * mx + Y[i] * w.my + Z[i] * mz
        forces = []
        for k, body in enumerate(self._body_ids):
            for j, p_BoBq_B in enumerate(self._p_SoQ_S):
                f = _SpatialForceOnBody()
                f.body_index = body
                f.p_BoBq_B = p_BoBq_B
                f.F_Bq_W = SpatialForce(M_W[k, j], F_W[k, j])
                forces.append(f)
        value.set_value(SoilState(forces=forces, F_W=F_W, M_W=M_W, slip=w.slip,
                                  slip_angle=sign * w.slip_angle, sinkage=h,
                                  thrust=w.thrust, fz=w.fz, v_x=v_x, v_y=v_y,
                                  trench_target=w.trench_target))


def add_screw_soil_forces(builder: DiagramBuilder, plant: MultibodyPlant,
                          bodies: Mapping[str, RigidBody], screws: Mapping[str, Screw],
                          scenario: Scenario, *, slices: int = SLICES,
                          excavation: bool = True) -> ScrewSoilForces:
    """Add a :class:`ScrewSoilForces` to ``builder`` and wire it to ``plant``'s ports."""
    forces = builder.AddSystem(ScrewSoilForces(plant, bodies, screws, scenario,
                                               slices=slices, excavation=excavation))
    forces.set_name("screw_soil_forces")
    builder.Connect(plant.get_body_poses_output_port(), forces.get_input_port(0))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), forces.get_input_port(1))
    builder.Connect(forces.GetOutputPort("spatial_forces"),
                    plant.get_applied_spatial_force_input_port())
    return forces
