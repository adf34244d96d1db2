"""The rover's quasi-steady response: body velocity and slip sinkage as functions of the
two screw speeds, tabulated from :class:`planning.dynamics.PlanarRover` and smoothed by a
bicubic B-spline (numpy, and C for CasADi).

The soil damps the body velocity within 0.3-21 ms (docs/planner.md, "Quasi-steady
planning"), two to four orders of magnitude faster than the screw speeds change
(|omega_dot| <= 2 rad/s^2, plans of 20-45 s). On the slow time scale the velocity is
therefore the steady solution of the planar Newton-Euler equations at the current screw
speeds, the reduced model of singular perturbation theory (Tikhonov's theorem; Kokotovic,
Khalil and O'Reilly, *Singular Perturbation Methods in Control*, 1986, ch. 1):

    0 = F(v, omega)   ->   v = V(omega_left, omega_right),

and the slip sinkage is that of the steady motion. :func:`steady_states` solves
F(v, omega) = 0 for a batch of screw speeds; :class:`SteadyMap` tabulates it on a square
grid (:func:`grid`, its nodes close together near standstill) and represents each output as
the bicubic B-spline that interpolates the table; the NLP evaluates it, with its
derivatives, in C (``planning/steady_map.c``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import casadi as cs
import numpy as np

from planning.compiled import shared_library

#: The outputs of the map, in order: body velocity in B [m/s, m/s, rad/s] and each unit's
#: root mean square slip sinkage over its slices [m] (left, right).
OUTPUTS = ("v_x", "v_y", "yaw_rate", "slip_sinkage_rms_left", "slip_sinkage_rms_right")
POINTS = 49  # nodes per screw speed
#: The grid's clustering c (:func:`grid`): with 49 nodes on [-6, 6] rad/s they are 0.18 rad/s
#: apart at standstill, 0.19 at 1 rad/s and 0.41 at 6 rad/s (docs/planner.md, "The steady
#: map's grid").
WARP = 1.5
C_SOURCE = Path(__file__).with_name("steady_map.c")
_RESIDUAL_WEIGHTS = np.array([1.0, 1.0, 0.1])[:, None]  # [m/s^2], [m/s^2], [rad/s^2]


def steady_states(model, omega_left, omega_right, tol: float = 1e-10,
                  neighbours: np.ndarray | None = None, yaw: float = 0.0) -> np.ndarray:
    """Steady body velocities (3, n) (v_x, v_y, yaw rate) at screw speeds (n,) [rad/s]
    (and heading ``yaw`` [rad], which matters on a slope only).

    Pseudo-transient continuation (Kelley and Keyes, SIAM J. Numer. Anal. 35, 1998): from
    rest, linearly implicit Euler steps ``(I / dt - J) dv = F(v)`` with a finite-difference
    Jacobian J and a step dt per state that triples while the weighted residual falls and is
    cut by four when it does not, so that it becomes Newton's method near the solution. Each
    step is held within a tenth of the vehicle's speed scales (its ideal axial speed, its
    rolling speed r omega_max and their yaw rate over the half-track, in proportion to the
    state's faster screw, at least a twentieth of the top speed): a longer step can leave
    the range where the soil forces vary (the slips saturate) and stall there. A state whose
    dt falls below 1e-8 s (its residual rises along its own transient) waits, if
    ``neighbours`` (n, m) names states near it (indices, -1 for none;
    :meth:`SteadyMap.tabulate` gives the grid's 8 neighbours), until one of them has
    converged, and starts again from that solution with dt = 1e-3 s: there the continuation
    is close to Newton's method (60 % of the large preset's states stall from rest; waiting
    saves 55 % of its map's model evaluations). A state that stalls again, or has nothing
    left to wait for, continues by switched evolution relaxation: every step taken, or half
    of it where that leaves the smaller residual (which breaks the two-cycles a full step
    falls into across a kink of the forces), dt times the ratio of the old to the new
    residual (the large preset needs this, for 8 % of its states). The model is called once
    for the Jacobians of all the moving states and once for their trial steps: on a few
    states its cost is mostly per call. ``RuntimeError`` if a state has not converged to
    ``tol`` after 600 steps.
    """
    wl = np.asarray(omega_left, dtype=float).ravel()
    wr = np.asarray(omega_right, dtype=float).ravel()
    vehicle = model.scenario.vehicle
    half = max(abs(p[1]) for p in model.offsets.values())
    top = vehicle.motor.max_speed
    speed = np.maximum(np.maximum(np.abs(wl), np.abs(wr)), 0.05 * top) / top
    scale = np.array([vehicle.axial_speed, model.tip_radius * top,
                      vehicle.axial_speed / half])[:, None] * speed  # (3, n)

    def accel(v, k):
        z = np.zeros(k.size)
        return np.asarray(model.rhs([z, z, z + yaw, v[0], v[1], v[2], wl[k], wr[k]],
                                    np.zeros((2, k.size)))[3:6])

    def norm(f):
        return np.sqrt(np.sum((f * _RESIDUAL_WEIGHTS) ** 2, axis=0))

    v = np.zeros((3, wl.size))
    every = np.arange(wl.size)
    f = accel(v, every)
    res = norm(f)
    dt = np.full(wl.size, 1e-3)
    relaxed = np.zeros(wl.size, dtype=bool)  # states on switched evolution relaxation
    waiting = np.zeros(wl.size, dtype=bool)  # stalled, for a neighbour's solution
    restarted = np.zeros(wl.size, dtype=bool)  # have waited (stall again: relaxation)
    for _ in range(600):
        if waiting.any():
            w = every[waiting]
            near = neighbours[w]
            done = (near >= 0) & (res[near] < tol)
            go = done.any(axis=1)
            if go.any():  # from the first converged neighbour
                source = near[go, np.argmax(done[go], axis=1)]
                w = w[go]
                v[:, w] = v[:, source]
                f[:, w] = accel(v[:, w], w)
                res[w], dt[w], waiting[w] = norm(f[:, w]), 1e-3, False
            elif np.all((res < tol) | waiting):  # nothing left to wait for
                relaxed[w], dt[w], waiting[w] = True, 1e-3, False
        k = every[(res >= tol) & ~waiting]  # the states still moving
        if k.size == 0:
            if not waiting.any():
                return v
            continue
        vk, fk, n = v[:, k], f[:, k], k.size
        shifted = np.hstack([vk + 1e-8 * np.eye(3)[:, j, None] for j in range(3)])
        jac = ((accel(shifted, np.tile(k, 3)) - np.tile(fk, 3)) / 1e-8).reshape(3, 3, n)
        step = np.linalg.solve(np.eye(3) / dt[k, None, None] - jac.transpose(2, 0, 1),
                               fk.T[..., None])[..., 0].T
        step /= np.maximum(1.0, np.max(np.abs(step) / scale[:, k], axis=0) / 0.1)
        ser = relaxed[k]
        trial = accel(np.hstack([vk + step, vk[:, ser] + 0.5 * step[:, ser]]),
                      np.concatenate([k, k[ser]]))
        f_new = trial[:, :n]
        res_new = norm(f_new)
        if ser.any():  # half the step where that leaves a smaller residual
            f_half = np.zeros_like(f_new)
            f_half[:, ser] = trial[:, n:]
            res_half = norm(f_half)
            halved = ser & ~(res_new <= res_half)
            step[:, halved] *= 0.5
            f_new[:, halved], res_new[halved] = f_half[:, halved], res_half[halved]
        ok = np.isfinite(res_new) & (ser | (res_new < res[k]))
        ratio = np.clip(res[k] / np.maximum(res_new, 1e-300), 0.25, 3.0)
        dt[k] = np.where(ser, np.where(ok, np.clip(dt[k] * ratio, 1e-6, 1e8), 0.25 * dt[k]),
                         np.where(ok, np.minimum(3.0 * dt[k], 1e8), 0.25 * dt[k]))
        stalled = k[~ser & (dt[k] < 1e-8)]
        if neighbours is not None:
            wait = stalled[~restarted[stalled]]
            waiting[wait] = restarted[wait] = True
            stalled = stalled[~waiting[stalled]]
        relaxed[stalled], dt[stalled] = True, 1e-3
        k, step, f_new, res_new = k[ok], step[:, ok], f_new[:, ok], res_new[ok]
        v[:, k] += step
        f[:, k] = f_new
        res[k] = res_new
    bad = int(np.argmax(res))
    raise RuntimeError(f"steady state not found at omega = ({wl[bad]:g}, {wr[bad]:g}) rad/s "
                       f"(residual {res[bad]:.3g})")


def grid(limit: float, points: int = POINTS) -> np.ndarray:
    """The nodes (points,) of the map on ``[-limit, limit]`` [rad/s]: omega_i = a sinh(c
    (2 i / (points - 1) - 1)), a = limit / sinh(c), c = :data:`WARP`, uniform in the grid
    coordinate s = i (:meth:`SteadyMap.coordinate`). Their spacing grows as sqrt(a^2 +
    omega^2): close together near standstill, where a screw's blade sweeps under the
    regularisation's knee (8 mm/s, 0.15-0.3 rad/s) and the map bends sharply, and in
    proportion to the speed well above a, where the map is nearly homogeneous of degree one
    in the speeds (the soil is rate-independent above the knee)."""
    return limit * np.sinh(WARP * np.linspace(-1.0, 1.0, points)) / np.sinh(WARP)


def grid_neighbours(points: int) -> np.ndarray:
    """Indices (points^2, 8) of the 8 neighbours of each node of a square grid flattened
    row by row (those sharing an edge first), -1 off the grid."""
    index = np.pad(np.arange(points * points).reshape(points, points), 1, constant_values=-1)
    return np.stack([index[1 + a:points + 1 + a, 1 + b:points + 1 + b].ravel()
                     for a, b in ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1),
                                  (1, -1), (1, 1))], axis=1)


#: Headings of :func:`gravity_map`'s table: the in-plane angles beta_j = 2 pi j / H of the
#: uphill line from B's x axis, and the trigonometric terms (per velocity component)
#: 1, cos beta, sin beta, ..., cos (H/2) beta.
HEADINGS = 8


def heading_basis(cos_beta, sin_beta, headings: int = HEADINGS) -> list:
    """The trigonometric terms [1, cos b, sin b, cos 2b, sin 2b, ..., cos (H/2) b] from
    cos b and sin b (numpy or CasADi), by the angle-addition recurrence."""
    out, c, s = [1.0 + 0.0 * cos_beta], cos_beta, sin_beta
    for k in range(1, headings // 2 + 1):
        out += [c] if k == headings // 2 else [c, s]
        c, s = c * cos_beta - s * sin_beta, s * cos_beta + c * sin_beta
    return out


def gravity_map(model, steady: SteadyMap, headings: int = HEADINGS) -> SteadyMap:
    """The change of the steady velocity by the slope's gravity, as a function of the screw
    speeds and the heading on the slope, on ``steady``'s grid (docs/planner.md, "On a
    slope", Eq. S4).

    At each grid node and each of ``headings`` in-plane angles beta_j of B's x axis from
    the uphill line, the exact steady state of ``model`` (which carries the gravity) is
    solved (:func:`steady_states`) and the level map's value subtracted; the H values at a
    node are replaced by their trigonometric interpolant in beta (discrete Fourier
    coefficients, :func:`heading_basis`), and each coefficient is splined over the screw
    speeds like the map. Outputs: for v_x, v_y and the yaw rate in turn, the H
    coefficients."""
    points = steady.control.shape[0] - 2
    nodes = grid(steady.limit, points)
    wl, wr = (a.ravel() for a in np.meshgrid(nodes, nodes, indexing="ij"))
    level = steady.evaluate(wl, wr)[0:3]
    theta, psi = model.slope
    beta = 2 * np.pi * np.arange(headings) / headings
    delta = np.stack([steady_states(model, wl, wr, yaw=psi + np.arctan2(
        np.sin(b), np.cos(theta) * np.cos(b)), neighbours=grid_neighbours(points)) - level
        for b in beta])  # (H, 3, n)
    basis = np.array(heading_basis(np.cos(beta), np.sin(beta), headings))  # (H terms, H)
    coef = np.linalg.solve(basis.T, delta.reshape(headings, -1)).reshape(headings, 3, -1)
    data = coef.transpose(2, 1, 0).reshape(points, points, 3 * headings)
    return SteadyMap.from_nodes(steady.limit, data)


@dataclass(frozen=True)
class SteadyMap:
    """The quasi-steady response on the square ``[-limit, limit]^2`` of screw speeds.

    Each output is the interpolating bicubic B-spline of values tabulated on the grid
    (:func:`grid`) of ``points`` x ``points`` screw speeds, uniform in the grid coordinate
    (:meth:`coordinate`), with zero second derivative across the edges (natural ends).
    ``control`` holds its control points (points + 2, points + 2, len(OUTPUTS)); control
    point (i, j) belongs to the node (i - 1, j - 1).
    """

    limit: float  # largest |screw speed| of the table [rad/s]
    control: np.ndarray  # (points + 2, points + 2, 5), see OUTPUTS

    @classmethod
    def tabulate(cls, model, limit: float, points: int = POINTS) -> SteadyMap:
        """Solve the steady states of ``model`` at the nodes and build the map."""
        nodes = grid(limit, points)
        wl, wr = (a.ravel() for a in np.meshgrid(nodes, nodes, indexing="ij"))
        v = steady_states(model, wl, wr, neighbours=grid_neighbours(points))
        units = model.units([np.zeros_like(wl)] * 3 + [v[0], v[1], v[2], wl, wr])
        rms = np.sqrt(np.stack(units.slip_sinkage_sq))
        data = np.vstack([v, rms]).T.reshape(points, points, len(OUTPUTS))
        return cls.from_nodes(limit, data)

    @classmethod
    def from_nodes(cls, limit: float, data: np.ndarray) -> SteadyMap:
        """The map whose outputs interpolate ``data`` (points, points, outputs), values at
        the nodes of :func:`grid` on ``[-limit, limit]^2`` (left speed first)."""
        points = data.shape[0]
        # (c_{i-1} + 4 c_i + c_{i+1}) / 6 = f_i at the nodes, c_{-1} - 2 c_0 + c_1 = 0 at
        # both ends, in each direction.
        a = np.zeros((points + 2, points + 2))
        for i in range(points):
            a[i + 1, i:i + 3] = (1 / 6, 4 / 6, 1 / 6)
        a[0, 0:3] = a[-1, -3:] = (1.0, -2.0, 1.0)
        inv = np.linalg.inv(a)
        control = np.einsum("ia,abk,jb->ijk", inv, np.pad(data, ((1, 1), (1, 1), (0, 0))), inv)
        return cls(limit=float(limit), control=control)

    @property
    def scale(self) -> float:
        """The grid's speed scale a = limit / sinh(c) [rad/s] (:func:`grid`)."""
        return self.limit / np.sinh(WARP)

    def coordinate(self, omega):
        """The grid coordinate s of screw speeds ``omega`` (numpy or CasADi): the nodes are
        at s = 0, 1, ..., points - 1; s = (points - 1) / 2 (1 + asinh(omega / a) / c)."""
        half = (self.control.shape[0] - 3) / 2
        asinh = np.arcsinh if isinstance(omega, np.ndarray) else cs.asinh
        return half * (1.0 + asinh(omega / self.scale) / WARP)

    def evaluate(self, omega_left, omega_right) -> np.ndarray:
        """The outputs (5, ...) at screw speeds of any shape [rad/s].

        ``ValueError`` if a speed is outside ``[-limit, limit]``.
        """
        (il, bl), (ir, br) = (self._basis(name, np.asarray(w)) for name, w in
                              (("omega_left", omega_left), ("omega_right", omega_right)))
        out = 0.0
        for a in range(4):
            for b in range(4):
                out = out + np.asarray(bl[a] * br[b])[..., None] * self.control[il + a, ir + b]
        return np.moveaxis(np.asarray(out), -1, 0)

    def _basis(self, name: str, w: np.ndarray):
        """Cell index i and the uniform cubic B-spline weights of the control points
        i .. i + 3 at w (de Boor 1978, ch. IX)."""
        value = w.astype(float)
        if not np.all(np.abs(value) <= self.limit * (1 + 1e-6)):  # IPOPT relaxes bounds
            raise ValueError(f"{name} must be within [-{self.limit:g}, {self.limit:g}] rad/s, "
                             f"got {value[np.abs(value) > self.limit].ravel()[0]!r}")
        s = self.coordinate(value)
        i = np.clip(np.floor(s).astype(int), 0, self.control.shape[0] - 4)
        u = s - i
        return i, ((1 - u) ** 3 / 6, (3 * u**3 - 6 * u**2 + 4) / 6,
                   (-3 * u**3 + 3 * u**2 + 3 * u + 1) / 6, u**3 / 6)

    @cached_property
    def function(self) -> cs.Function:
        """``casadi.Function`` omega[2] -> outputs[5]: the spline as the C external of
        ``planning/steady_map.c`` (:attr:`c_source`), whose first and second derivatives
        are written out, compiled once into the disk cache of :mod:`planning.compiled`;
        where no library can be built (no gcc), :meth:`bspline`, the same spline."""
        if self.control.shape[2] != len(OUTPUTS):  # the C code is written for OUTPUTS
            return self.bspline()
        lib = shared_library("steady_map", [self.c_source])
        return self.bspline() if lib is None else cs.external("steady_map", str(lib))

    @property
    def sources(self) -> list[bytes]:
        """The C code that compiled code calling :attr:`function` must be built with: the
        external's (:attr:`c_source`), or none for CasADi's spline."""
        return ([self.c_source] if self.control.shape[2] == len(OUTPUTS)
                and self.function.class_name() == "External" else [])

    @cached_property
    def c_source(self) -> bytes:
        """The C code of :attr:`function`'s external: ``planning/steady_map.c`` after the
        table of control points (every value exact, as ``repr`` writes it)."""
        n, _, m = self.control.shape
        rows = ",\n".join(", ".join(repr(float(v)) for v in point)
                           for point in self.control.reshape(-1, m))
        return (f"/* planning.steady.SteadyMap.c_source */\n#define NC {n}\n#define NO {m}\n"
                f"#define SCALE {float(self.scale)!r}\n#define WARP {WARP!r}\n"
                f"static const double CP[{self.control.size}] = {{\n{rows}}};\n"
                + C_SOURCE.read_text()).encode()

    def bspline(self) -> cs.Function:
        """The spline as CasADi's ``Function.bspline`` (differentiable to any order by
        CasADi, code-generated with the NLP); the planner solves about 15 % slower with it
        than with :attr:`function` (docs/planner.md, "The steady map in C")."""
        n = self.control.shape[0]
        knots = list(np.arange(n + 4) - 3.0)  # in the grid coordinate
        coefficients = self.control.transpose(1, 0, 2).ravel()  # output, then left fastest
        spline = cs.Function.bspline("steady_map_s", [knots, knots], coefficients.tolist(),
                                     [3, 3], self.control.shape[2],
                                     {"lookup_mode": ["exact", "exact"]})
        omega = cs.MX.sym("omega", 2)
        return cs.Function("steady_map", [omega], [spline(self.coordinate(omega))])
