"""The planning NLP written stage by stage, for FATROP (Vanroye et al., IROS 2023).

FATROP solves optimal control problems of the form

    min  sum_k l_k(s_k, v_k)
    s.t. s_{k+1} = F_k(s_k, v_k)   (k = 0 .. N-1, the first rows of stage k)
         g_k(s_k, v_k) in [lo, hi] (the path rows of stage k, after its dynamics)
         bounds on s_k, v_k,

with a Riccati recursion over the stages in place of a sparse factorisation of the whole KKT
matrix. CasADi's interface detects the stages from the Jacobian's sparsity
(``structure_detection = "auto"``): the decision vector is ordered s_0, v_0, s_1, v_1, ...,
s_N, each stage's constraints are its gap-closing rows ``s_{k+1} - F_k(s_k, v_k)`` (identity
in s_{k+1}) followed by its path rows.

The planner's trapezoidal transcription (:mod:`planning.collocation`) is implicit: the
defect of interval k involves the state derivative at knot k + 1. It becomes explicit on a
lifted state: with the controls (screw accelerations) at the knots and the quasi-steady map
V(omega) = (v_x, v_y, yaw rate, RMS slip sinkage left, right) as part of the state,

    s_k = (x, y, yaw, omega_L, omega_R, omega_dot_L, omega_dot_R, V(omega_k)) (12 entries),
    v_k = omega_{k+1} (the next knot's screw speeds, 2 entries),

the trapezoidal equations solve for s_{k+1} in closed form:

    omega_dot_{k+1} = 2 (omega_{k+1} - omega_k) / h - omega_dot_k,
    V_{k+1} = V(omega_{k+1}),
    yaw_{k+1} = yaw_k + h/2 (r_k + r_{k+1}),
    (x, y)_{k+1} = (x, y)_k + h/2 (R(yaw_k) (v_x, v_y)_k + R(yaw_{k+1}) (v_x, v_y)_{k+1}).

Every trajectory of this NLP is one of :class:`planning.nlp.Planner`'s trapezoidal NLP and
back (the same knots, the same defects, the same trapezoid-rule costs): it is the same
discrete problem, with one map evaluation per stage, the running cost quadratic in the
state and the velocity limits linear in it. The final time is a parameter (fixed-time
problems only), and the goal is a bound on the last state (or, for the fallback, a soft
cost as in :mod:`planning.nlp`).

FATROP 1.1.8 (CasADi 3.8) stops at iteration 0 with an infinite primal infeasibility when
no stage has path rows; the velocity limits are therefore path rows (linear in the state),
not bounds.
"""

from __future__ import annotations

import math

import casadi as cs
import numpy as np

from planning.compiled import compiled_solver
from rover.obstacles import MAX_VERTICES, half_planes, is_circle

NS = 12  # lifted state: pose, screw speeds, screw accelerations, map outputs
NV = 2  # control: the next knot's screw speeds
RMS_SCALE = 0.01  # scale of the RMS slip sinkage states [m]
#: FATROP's options: the tolerance of IPOPT's acceptable level (1e-6), since FATROP has no
#: acceptable level and no restoration phase: at 1e-8 its line search can fail a few
#: iterations short of a KKT point it has all but reached (return flag 1; seen on one
#: machine for the 16-knot square of tests/test_obstacles.py, 29 iterations, 1e-7 m from
#: the goal); the rest FATROP's defaults.
FATROP_OPTIONS = {"print_level": 0, "tol": 1e-6, "max_iter": 1000}
SLOT = 4 + 6 * MAX_VERTICES  # parameters of a keep-out slot (slot_parameters)
SHARPNESS = 2000.0  # the clearance's smooth maximum, kappa [1/m] at length 1 m
FAR = 1e6  # an unused slot's or term's distance [m]


def obstacle_rows(x, y, v_x, v_y, h, obstacles, margin: float, length: float):
    """Clearance rows of a knot at (x, y) moving at (v_x, v_y) [m/s], one per keep-out
    slot (docs/planner.md, "Keep-out regions"): (clearance - ``margin`` - h |v| / 2) /
    ``length``, >= 0 outside the region grown by the margin and by half the interval
    ``h``'s travel (every point between two knots is within that of one of them).

    A slot's ``SLOT`` parameters (:func:`slot_parameters`) are a circle (x, y, radius) [m],
    ``2 MAX_VERTICES`` half-planes (n_x, n_y, b) and an offset [m]; its clearance is the
    smooth maximum (log-sum-exp, sharpness ``SHARPNESS / length``) of the circle's and the
    half-planes' signed distances, less the offset. The distance from the circle's centre
    is smoothed by 1e-6 m so that its derivative exists there."""
    kappa = SHARPNESS / length
    grown = margin + 0.5 * h * cs.sqrt(v_x**2 + v_y**2 + 1e-12)
    rows = []
    for j in range(obstacles.shape[0] // SLOT):
        q = obstacles[j * SLOT:(j + 1) * SLOT]
        terms = [cs.sqrt((x - q[0]) ** 2 + (y - q[1]) ** 2 + 1e-12) - q[2]]
        terms += [q[3 + 3 * i] * x + q[4 + 3 * i] * y - q[5 + 3 * i]
                  for i in range(2 * MAX_VERTICES)]
        z = cs.vertcat(*terms)
        top = cs.mmax(z)
        smooth = top + cs.log(cs.sum1(cs.exp(kappa * (z - top)))) / kappa
        rows.append((smooth - q[SLOT - 1] - grown) / length)
    return cs.vertcat(*rows)


def slot_parameters(o, length: float) -> np.ndarray:
    """The ``SLOT`` parameters of a keep-out region (rover.obstacles), or of an unused
    slot (``None``: a unit circle ``FAR`` away). Unused terms sit ``FAR`` inside.

    A polygon's half-planes are its edges' and its vertices' (rover.obstacles.half_planes),
    its circle unused; its offset is the smooth maximum's largest excess over the true
    maximum, ln(2 n) / kappa for n vertices (at most 1.4 mm at length 1 m), so that the row
    never admits a point the largest half-plane distance would not. A circle's is 0 (its
    one term is exact)."""
    q = np.zeros(SLOT)
    q[3::3][:2 * MAX_VERTICES] = 1.0  # unused half-planes: x - FAR <= 0 everywhere
    q[5::3][:2 * MAX_VERTICES] = FAR
    if o is None:
        q[0:3] = FAR, FAR, 1.0
    elif is_circle(o):
        q[0:3] = o
    else:
        normals, offsets = half_planes(o)
        q[0:3] = 0.0, 0.0, FAR
        m = len(offsets)
        q[3:3 + 3 * m:3], q[4:4 + 3 * m:3], q[5:5 + 3 * m:3] = *normals.T, offsets
        q[SLOT - 1] = math.log(m) * length / SHARPNESS
    return q


class StageWiseNLP:
    """The trapezoidal planning NLP in FATROP's stage layout (module docstring).

    Built by :class:`planning.nlp.Planner` (``solver="fatrop"``) from its map, limits,
    weights, scales and grid; ``obstacles`` is the number of keep-out circle slots.
    """

    def __init__(self, planner, obstacles: int, margin: float, extra: dict):
        self.p = planner
        N = planner.nodes
        lim = planner.limits
        self.v_max = np.array([lim.v_x, lim.v_y, lim.yaw_rate])
        reach = np.abs(planner.steady.control[..., 0:3]).max(axis=(0, 1))
        self.rows = [i for i in range(3) if reach[i] > self.v_max[i]]
        self.scale = np.concatenate([planner._state_scale, np.full(2, lim.omega_dot),
                                     self.v_max, [RMS_SCALE, RMS_SCALE]])
        self.n_obstacles = obstacles
        self.nw = (N + 1) * NS + N * NV
        stride = NS + NV
        self.i_s = np.array([[k * stride + i for k in range(N + 1)] for i in range(NS)])
        self.i_v = np.array([[k * stride + NS + i for k in range(N)] for i in range(NV)])
        self._build(margin, extra)

    def _stage_functions(self, margin: float):
        p, lim, sc = self.p, self.p.limits, self.scale
        s, v, h = cs.MX.sym("s", NS), cs.MX.sym("v", NV), cs.MX.sym("h")
        obs = cs.MX.sym("obstacles", SLOT * self.n_obstacles)
        S = s * sc
        w_next = v * lim.omega
        M = p.steady.function(w_next)
        u_next = 2.0 * (w_next - S[3:5]) / h - S[5:7]
        yaw_next = S[2] + 0.5 * h * (S[9] + M[2])

        def world(yaw, vx, vy):
            return cs.vertcat(cs.cos(yaw) * vx - cs.sin(yaw) * vy,
                              cs.sin(yaw) * vx + cs.cos(yaw) * vy)

        xy_next = S[0:2] + 0.5 * h * (world(S[2], S[7], S[8]) + world(yaw_next, M[0], M[1]))
        dynamics = cs.Function("stage_dynamics", [s, v, h],
                               [cs.vertcat(xy_next, yaw_next, w_next, u_next, M) / sc])
        W = p.weights
        running = (S[10] ** 2 + S[11] ** 2 + W.effort * cs.sumsqr(S[5:7])
                   + W.speed * cs.sumsqr(S[3:5]))
        rows = [s[7 + i] for i in self.rows]
        if self.n_obstacles:
            rows.append(obstacle_rows(S[0], S[1], S[7], S[8], h, obs, margin,
                                      p.scales.length))
        path = cs.Function("stage_path", [s, obs, h], [cs.vertcat(*rows)])
        ref, w_ref = cs.MX.sym("ref", 3), cs.MX.sym("w_ref")
        e = S[0:3] - ref
        track = cs.Function("stage_tracking", [s, ref, w_ref], [w_ref * (
            e[0] ** 2 + e[1] ** 2 + (p.scales.yaw_length * e[2]) ** 2)])
        return dynamics, path, cs.Function("stage_cost", [s], [running]), track

    def _build(self, margin: float, extra: dict) -> None:
        p, N = self.p, self.p.nodes
        dynamics, path, running, track = self._stage_functions(margin)
        # The decision vector s_0, v_0, ..., s_{N-1}, v_{N-1}, s_N from two symbols, without
        # an index node: the stages' columns (s_k; v_k) and the last state.
        stages, last = cs.MX.sym("stages", NS + NV, N), cs.MX.sym("last", NS)
        w = cs.vertcat(cs.vec(stages), last)
        S = cs.horzcat(stages[:NS, :], last)
        V = stages[NS:, :]
        goal, w_goal, T = cs.MX.sym("goal", 3), cs.MX.sym("w_goal"), cs.MX.sym("T")
        obs = cs.MX.sym("obstacles", SLOT * self.n_obstacles)
        h = T / N
        F = dynamics.map(N)(S[:, :N], V, h)
        G = path.map(N + 1)(S, cs.repmat(obs, 1, N + 1), cs.repmat(h, 1, N + 1))
        L = running.map(N + 1)(S)
        quad = np.ones(N + 1)
        quad[[0, N]] = 0.5
        L_all = h * L
        cost = cs.mtimes(L_all, quad)
        sink = h * cs.mtimes((S[10, :] * RMS_SCALE) ** 2 + (S[11, :] * RMS_SCALE) ** 2, quad)
        err = S[0:3, N] * self.scale[0:3] - goal
        miss = err[0] ** 2 + err[1] ** 2 + (p.scales.yaw_length * err[2]) ** 2
        objective = p.scales.cost * (cost + w_goal * miss)
        extra_p = [obs]
        if p.tracking:
            w_ref, ref = cs.MX.sym("w_ref"), cs.MX.sym("ref", 3, N + 1)
            objective += p.scales.cost * cs.mtimes(
                h * track.map(N + 1)(S, ref, cs.repmat(w_ref, 1, N + 1)), quad)
            extra_p += [w_ref, cs.vec(ref)]
        n_path = G.shape[0]
        # Stage k's rows, its gap-closing equations then its path rows, as column k.
        g = cs.vertcat(cs.vec(cs.vertcat(S[:, 1:] - F, G[:, :N])), G[:, N])
        equality, lo, hi = [], [], []
        path_lo = [-1.0] * len(self.rows) + [0.0] * self.n_obstacles
        path_hi = [1.0] * len(self.rows) + [np.inf] * self.n_obstacles
        for k in range(N + 1):
            if k < N:
                equality += [True] * NS
                lo += [0.0] * NS
                hi += [0.0] * NS
            equality += [False] * n_path
            # The start is given: its clearance rows are left free, as in planning.nlp (a
            # replan may start inside the margin grown by its speed)
            lo += path_lo if k else path_lo[:len(self.rows)] + [-np.inf] * self.n_obstacles
            hi += path_hi
        self.lbg, self.ubg = np.array(lo), np.array(hi)
        opts = {"structure_detection": "auto", "equality": equality, "print_time": False,
                "fatrop": {**FATROP_OPTIONS, **extra}}
        name = f"planner_fatrop_{N}_{self.n_obstacles}{'_tracking' if p.tracking else ''}"
        self.solver = compiled_solver(name, "fatrop", {
            "x": w, "f": objective, "g": g, "p": cs.vertcat(goal, w_goal, T, *extra_p)}, opts,
            compile=p.model.compile, sources=p.steady.sources)
        self.costs = cs.Function("costs", [w, T], [cost, sink])

    # --- layout -----------------------------------------------------------------------

    def pack(self, Z: np.ndarray, U: np.ndarray) -> np.ndarray:
        """Scaled decision vector from planner states Z (5, N + 1) and controls U (2, N + 1)."""
        M = self.p.steady.evaluate(np.clip(Z[3], -self.p.steady.limit, self.p.steady.limit),
                                   np.clip(Z[4], -self.p.steady.limit, self.p.steady.limit))
        S = np.vstack([Z, U, M]) / self.scale[:, None]
        w = np.empty(self.nw)
        w[self.i_s.ravel("F")] = S.ravel("F")
        w[self.i_v.ravel("F")] = (Z[3:5, 1:] / self.p.limits.omega).ravel("F")
        return w

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planner states (5, N + 1) and controls (2, N + 1) of a scaled decision vector."""
        S = w[self.i_s] * self.scale[:, None]
        return S[0:5], S[5:7]

    def bounds(self, start, start_speeds, goal, hard_goal: bool):
        """Bounds of the decision vector: limits, the start (pose, screw speeds and their
        map outputs), at rest at the end, the goal pose if ``hard_goal``."""
        N, lim = self.p.nodes, self.p.limits
        big = np.concatenate([[np.inf] * 3, [lim.omega] * 2, [lim.omega_dot] * 2,
                              [np.inf] * 5])
        lo, hi = np.tile(-big[:, None], N + 1), np.tile(big[:, None], N + 1)
        w0 = np.asarray(start_speeds, dtype=float)
        lo[0:5, 0] = hi[0:5, 0] = np.concatenate([start, w0])
        lo[7:, 0] = hi[7:, 0] = self.p.steady.evaluate(w0[0], w0[1])
        lo[3:5, N] = hi[3:5, N] = 0.0
        if hard_goal:
            lo[0:3, N] = hi[0:3, N] = goal
        lbw, ubw = np.empty(self.nw), np.empty(self.nw)
        for out, src in ((lbw, lo), (ubw, hi)):
            out[self.i_s.ravel("F")] = (src / self.scale[:, None]).ravel("F")
        lbw[self.i_v.ravel("F")], ubw[self.i_v.ravel("F")] = -1.0, 1.0
        return lbw, ubw
