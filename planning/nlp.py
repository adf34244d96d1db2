"""The planning NLP: the problem of :mod:`planning.problem` transcribed by direct collocation
(:mod:`planning.collocation`) and solved by IPOPT in two stages.

Decision variables are scaled (:class:`planning.problem.Scales`); the NLP is built once per
scenario, transcription, grid and limits, and the goal, start and duration are NLP parameters
and bounds, so that successive solves reuse it. A goal that cannot be reached in time does
not raise: the hard solve fails, and a second solve with the goal as a heavily weighted soft
cost returns the closest reachable pose, with ``goal_reached = False``.
"""

from __future__ import annotations

import math
import time

import casadi as cs
import numpy as np

from planning.build import planar_model
from planning.collocation import HermiteSimpson, Trapezoidal
from planning.collocation import transcription as get_transcription
from planning.compiled import ipopt_solver
from planning.dynamics import NU, PlanarRover
from planning.problem import MAX_DURATION, Limits, Scales, Weights, default_duration
from planning.result import PlanResult
from planning.stagewise import SLOT, StageWiseNLP, obstacle_rows, slot_parameters
from rover.obstacles import bounding_circle
from rover.obstacles import obstacles as check_obstacles
from rover.scenario import Scenario

#: The planner's state: pose and screw speeds (x, y, yaw, omega_L, omega_R).
PLAN_STATE = (0, 1, 2, 6, 7)  # indices into planning.dynamics.STATE_NAMES
NZ = len(PLAN_STATE)
T_SCALE = 10.0  # scale of the final time [s]
SUCCESS_WORDS = ("Solve_Succeeded", "Solved_To_Acceptable_Level")
SOLVERS = ("ipopt", "fatrop")
MAX_OBSTACLES = 16  # keep-out slots of a planner, at most
#: Margin [m] for the prototype (scaled with the vehicle's length) between a keep-out circle
#: and the rover's circle in the plan: the tracking tolerance, so that the driven path stays
#: out too (without it the receding-horizon run touched the plan's boundary, 26 um inside).
CLEARANCE_MARGIN = 0.02
#: IPOPT's options (docs/planner.md, "Solve times"), with the free variable of
#: Planner._blocks. IPOPT's inertia correction (Waechter and Biegler 2006, Sec. 3.1)
#: factorizes the KKT matrix unperturbed first at every iteration, unless the matrix was
#: singular in its first iterations (the Hessian "structurally degenerate"); then it starts
#: from a third of the last perturbation, which decays to 1e-20 when none is needed. This
#: Hessian needs a perturbation at most iterations (the sinkage map is far from convex where
#: a screw's speed crosses zero), so the unperturbed attempt was mostly a wasted
#: factorization. A variable that enters nothing has a zero row, so IPOPT classifies the
#: Hessian as degenerate: the library's five plans (N = 80) take 654 factorizations instead
#: of 1018, in 435 iterations instead of 440. A perturbation that falls short is raised
#: 4-fold instead of 8-fold, so that it overshoots less: 336 iterations and 565
#: factorizations. The fixed variables (the start, the final screw speeds, a fixed T) get no
#: bound multipliers: IPOPT would compute them from the objective gradient for CasADi's
#: callback at every iteration (4 % of a solve). A step is refined only if its residual
#: asks for it (min_refinement_steps 0): one MUMPS solve fewer per factorization, 3-7 %
#: faster over the library and random goals.
IPOPT_OPTIONS = {"print_level": 0, "sb": "yes", "max_iter": 1000, "tol": 1e-8,
                 "mu_strategy": "monotone", "perturb_inc_fact": 4.0,
                 "fixed_variable_treatment": "make_parameter_nodual",
                 "min_refinement_steps": 0}


class Planner:
    """The planning NLP for one transcription, grid and set of limits, built once.

    Parameters
    ----------
    model : PlanarRover
        The planar model of the scenario (:func:`planning.build.planar_model`).
    transcription : {"trapezoidal", "hermite-simpson"}
    nodes : int
        Number of collocation intervals N, in [4, 1000].
    limits, weights : Limits, Weights, optional
        Default: the vehicle's (:meth:`Limits.for_vehicle`, :meth:`Weights.for_vehicle`).
    free_time : bool
        If true the final time is a variable in [duration / 4, 4 duration] (the duration
        given to :meth:`solve` is the initial guess) with the time cost ``weights.time``.
    ipopt : dict, optional
        Extra options of the solver (``{"max_iter": 500}``).
    solver : {"ipopt", "fatrop"}
        IPOPT on the NLP below, or FATROP on the same trapezoidal problem written stage by
        stage (:mod:`planning.stagewise`; trapezoidal, fixed final time only).
    tracking : bool
        Add the reference-tracking cost of :meth:`solve` (``reference``): the weight times
        the time integral of the squared pose error (yaw weighed by ``yaw_length``) against
        reference poses at the knots (trapezoidal only; for the receding-horizon
        controller, :mod:`systems.mpc`). Off, the NLP is the planner's as documented.
    obstacles : int
        Number of keep-out slots, in [0, 16]; the regions themselves (circles or convex
        polygons, :mod:`rover.obstacles`) are given to :meth:`solve`. The rover's reference
        point keeps ``clearance`` [m] (default: the radius of the circle around the body and
        its screws, :func:`rover_radius`, plus :data:`CLEARANCE_MARGIN`) from each region
        at every knot, grown there by half the distance travelled in an interval at the
        knot's speed, so that the path between knots stays out too (docs/planner.md,
        "Keep-out regions").
    """

    def __init__(self, model: PlanarRover, transcription: str = "trapezoidal",
                 nodes: int = 80, limits: Limits | None = None, weights: Weights | None = None,
                 *, free_time: bool = False, ipopt: dict | None = None,
                 solver: str = "ipopt", obstacles: int = 0, clearance: float | None = None,
                 tracking: bool = False):
        if not (isinstance(nodes, int) and 4 <= nodes <= 1000):
            raise ValueError(f"nodes must be an integer in [4, 1000], got {nodes!r}")
        if solver not in SOLVERS:
            raise ValueError(f"solver must be one of {', '.join(SOLVERS)}, got {solver!r}")
        if not (isinstance(obstacles, int) and 0 <= obstacles <= MAX_OBSTACLES):
            raise ValueError(f"obstacles must be an integer in [0, {MAX_OBSTACLES}], got "
                             f"{obstacles!r}")
        if solver == "fatrop" and (free_time or transcription != "trapezoidal"):
            raise ValueError("solver 'fatrop' takes the trapezoidal transcription and a fixed "
                             f"final time, got {transcription!r} and free_time={free_time}")
        if solver == "fatrop" and model.slope is not None:
            raise ValueError("solver 'fatrop' plans on level ground only (its stages take the "
                             "velocity from the screw speeds alone); use 'ipopt' on a slope")
        if tracking and transcription != "trapezoidal":
            raise ValueError(f"tracking takes the trapezoidal transcription, got "
                             f"{transcription!r}")
        self.solver = solver
        self.n_obstacles = obstacles
        self.tracking = bool(tracking)
        vehicle = model.scenario.vehicle
        self.clearance = (rover_radius(vehicle) + CLEARANCE_MARGIN * vehicle.length_scale
                          if clearance is None else float(clearance))
        if not 0.0 <= self.clearance <= 100.0:
            raise ValueError(f"clearance must be in [0, 100] m, got {clearance!r}")
        self.model = model
        vehicle = model.scenario.vehicle
        self.scheme: Trapezoidal | HermiteSimpson = get_transcription(transcription)
        self.nodes = nodes
        self.limits = limits or Limits.for_vehicle(vehicle)
        self.weights = weights or Weights.for_vehicle(vehicle)
        self.scales = Scales.for_vehicle(vehicle)
        self.free_time = free_time
        self.steady = self.model.steady_map()
        env = self.model.surrogate.coefficients.envelope
        half = max(abs(p[1]) for p in self.model.offsets.values())
        if (self.limits.v_x + half * self.limits.yaw_rate > env.v_x
                or self.limits.v_y > env.v_y or self.limits.omega > env.omega):
            raise ValueError(
                f"limits must keep the units in the surrogate envelope: v_x + {half:g} m * "
                f"yaw_rate <= {env.v_x:g} m/s, v_y <= {env.v_y:g} m/s, omega <= "
                f"{env.omega:g} rad/s; got v_x = {self.limits.v_x:g}, yaw_rate = "
                f"{self.limits.yaw_rate:g}, v_y = {self.limits.v_y:g}, omega = "
                f"{self.limits.omega:g}")
        s = self.scales  # x, y [m], yaw [rad], screw speeds [rad/s]
        self._state_scale = np.array([s.length, s.length, 1.0, s.omega, s.omega])
        if solver == "fatrop":
            self._stages = StageWiseNLP(self, obstacles, self.clearance, ipopt or {})
        else:
            self._build(ipopt or {})

    # --- NLP --------------------------------------------------------------------------

    def _blocks(self) -> list[tuple[str, int, int]]:
        """Decision blocks (name, rows, columns) in the order of the decision vector.

        The last, ``free``, is a variable that enters nothing (see :meth:`_build`)."""
        N = self.nodes
        out = [("Z", NZ, N + 1), ("U", NU, N + 1)]
        if self.scheme.has_midpoints:
            out += [("Zm", NZ, N), ("Um", NU, N)]
        return out + [("T", 1, 1), ("free", 1, 1)]

    def _scale(self, name: str) -> np.ndarray:
        """Column of scales of a block (the NLP sees value / scale)."""
        return {"Z": self._state_scale, "U": np.full(NU, self.limits.omega_dot),
                "T": np.array([T_SCALE]), "free": np.ones(1)}[name.rstrip("m")][:, None]

    def _pack(self, blocks: dict[str, np.ndarray]) -> np.ndarray:
        """Scaled decision vector from unscaled blocks (column-major, as ``casadi.vec``)."""
        return np.concatenate([(np.asarray(blocks[n], float).reshape(r, c) / self._scale(n))
                               .ravel("F") for n, r, c in self._blocks()])

    def _unpack(self, w: np.ndarray) -> dict[str, np.ndarray]:
        out, i = {}, 0
        for n, r, c in self._blocks():
            out[n] = w[i:i + r * c].reshape((r, c), order="F") * self._scale(n)
            i += r * c
        return out

    def _evaluate(self, Z, U):
        """State derivatives (NZ, K), the units' RMS slip sinkage (2, K) and the body
        velocities (3, K) of a block of K columns, from the quasi-steady map."""
        M = self.steady.function.map(Z.shape[1])(Z[3:5, :])
        if self.model.slope is not None:  # docs/planner.md, "On a slope"
            vel = self.model.quasi_steady_symbolic(Z[3:5, :], Z[2, :], M)
            rates = self.model.pose_rates(Z[2, :], vel[0, :], vel[1, :], vel[2, :])
            return cs.vertcat(*rates, U[0, :], U[1, :]), M[3:5, :], vel
        v_x, v_y = M[0, :], M[1, :]
        c, s = cs.cos(Z[2, :]), cs.sin(Z[2, :])
        zdot = cs.vertcat(c * v_x - s * v_y, s * v_x + c * v_y, M[2, :], U[0, :], U[1, :])
        return zdot, M[3:5, :], M[0:3, :]

    def _build(self, extra: dict) -> None:
        N, scheme = self.nodes, self.scheme
        sym = {n: cs.MX.sym(n, r, c) for n, r, c in self._blocks()}
        w = cs.vertcat(*[cs.vec(sym[n]) for n, _, _ in self._blocks()])
        v = {n: sym[n] * self._scale(n) for n in sym}
        goal, w_goal = cs.MX.sym("goal", 3), cs.MX.sym("w_goal")
        obs = cs.MX.sym("obstacles", SLOT * self.n_obstacles)
        w_ref, ref = cs.MX.sym("w_ref", int(self.tracking)), cs.MX.sym("ref", 3, N + 1)
        T = v["T"]
        h = T / N
        F, rms, vel = self._evaluate(v["Z"], v["U"])
        vels = [vel]
        ss = cs.sum1(rms**2)
        if scheme.has_midpoints:
            Fm, rmsm, velm = self._evaluate(v["Zm"], v["Um"])
            vels.append(velm)
            defects = scheme.defects(v["Z"], F, h, v["Zm"], Fm)
            sink = scheme.integral(ss, h, cs.sum1(rmsm**2))
            effort = scheme.integral(cs.sum1(v["U"] ** 2), h, cs.sum1(v["Um"] ** 2))
            spin = scheme.integral(cs.sum1(v["Z"][3:5, :] ** 2), h,
                                   cs.sum1(v["Zm"][3:5, :] ** 2))
        else:
            defects = scheme.defects(v["Z"], F, h)
            sink = scheme.integral(ss, h)
            effort = scheme.integral(cs.sum1(v["U"] ** 2), h)
            spin = scheme.integral(cs.sum1(v["Z"][3:5, :] ** 2), h)
        # A velocity bound the map cannot reach is left out: a B-spline stays within the
        # range of its control points.
        lim = self.limits
        v_max = np.array([lim.v_x, lim.v_y, lim.yaw_rate])
        reach = np.abs(self.steady.control[..., 0:3]).max(axis=(0, 1))
        rows = [i for i in range(3) if reach[i] > v_max[i] or self.model.slope is not None]
        g_dyn = cs.vertcat(*[cs.vec(d / self._state_scale[:, None]) for d in defects])
        g_vel = cs.vertcat(*[cs.vec(a[rows, :] / v_max[rows][:, None]) for a in vels])
        err = v["Z"][0:3, N] - goal
        miss = err[0] ** 2 + err[1] ** 2 + (self.scales.yaw_length * err[2]) ** 2
        cost = (sink + self.weights.effort * effort + self.weights.speed * spin
                + self.weights.time * T)
        objective = self.scales.cost * (cost + w_goal * miss)
        extra_p = [obs]
        if self.tracking:
            e = v["Z"][0:3, :] - ref
            track = scheme.integral(e[0, :] ** 2 + e[1, :] ** 2
                                    + (self.scales.yaw_length * e[2, :]) ** 2, h)
            objective += self.scales.cost * w_ref * track
            extra_p += [w_ref, cs.vec(ref)]
        g_obs = cs.DM.zeros(0, 1)
        if self.n_obstacles:  # at the knots after the start
            xy, o = cs.MX.sym("xy", 2), cs.MX.sym("o", SLOT * self.n_obstacles)
            vxy, hs = cs.MX.sym("v", 2), cs.MX.sym("h")
            clear = cs.Function("clearance", [xy, o, vxy, hs], [obstacle_rows(
                xy[0], xy[1], vxy[0], vxy[1], hs, o, self.clearance, self.scales.length)])
            g_obs = cs.vec(clear.map(N)(v["Z"][:2, 1:], obs, vel[0:2, 1:], h))
        g = cs.vertcat(g_dyn, g_vel, g_obs, err)
        opts = {"print_time": False, "ipopt": {**IPOPT_OPTIONS, **extra}}
        self._solver = ipopt_solver("planner", {"x": w, "f": objective, "g": g,
                                                "p": cs.vertcat(goal, w_goal, *extra_p)},
                                    opts,
                                    compile=self.model.compile, sources=self.steady.sources)
        self._costs = cs.Function("costs", [w], [cost, sink])
        self._n_eq = int(g_dyn.shape[0])
        self._n_vel = int(g_vel.shape[0])
        self._n_obs = int(g_obs.shape[0])
        self._nw = int(w.shape[0])

    # --- solving ----------------------------------------------------------------------

    def solve(self, goal: tuple[float, float, float], duration: float,
              start: tuple[float, float, float] = (0.0, 0.0, 0.0), *,
              initial_guess: PlanResult | None = None, start_speeds=(0.0, 0.0),
              obstacles=(), reference=None, reference_weight: float = 1.0,
              check: bool = True) -> PlanResult:
        """Plan from ``start`` to ``goal`` at rest in ``duration`` seconds.

        Parameters
        ----------
        goal, start : (float, float, float)
            Poses (x [m], y [m], yaw [rad]) of the body frame in the world.
        duration : float
            Final time T [s], in (0, 3600]; the initial guess of T for free-time problems.
        initial_guess : PlanResult, optional
            A plan to warm-start from, on any grid and transcription (it is resampled);
            default: the kinematic guess of :meth:`kinematic_guess`.
        start_speeds : (float, float)
            Screw speeds at the start (left, right) [rad/s], within the limit (default at
            rest; the receding-horizon controller starts from the measured speeds).
        obstacles : sequence of keep-out regions
            Circles (x [m], y [m], radius [m]) or convex polygons ((x, y), ...) [m]
            (:mod:`rover.obstacles`), at most the planner's ``obstacles`` slots.
        reference : array_like (N + 1, 3), optional
            Poses (x [m], y [m], yaw [rad]) to track at the knots, for a planner built with
            ``tracking``; ``reference_weight`` [-] weighs their squared error's time
            integral [m^2 s] against the sinkage integral's.
        check : bool
            Re-integrate the plan's screw speeds in the planar dynamics
            (:meth:`PlanarRover.simulate`, 0.1-0.9 s) and count the goal as reached only if
            that motion ends within :attr:`Scales.reach_tolerance` of it too (default; the
            receding-horizon controller, which replans every 0.2 s, skips it).

        Returns
        -------
        PlanResult
            ``goal_reached`` tells whether the goal was met, in the quasi-steady map and
            (with ``check``) re-integrated; ``message`` says by how much it is missed. An
            unreachable goal gives the plan to the closest pose the soft-goal solve found
            (never an exception).
        """
        goal, start = _pose("goal", goal), _pose("start", start)
        if not (isinstance(duration, (int, float)) and math.isfinite(duration)
                and 0.0 < duration <= MAX_DURATION):
            raise ValueError(f"duration must be in (0, {MAX_DURATION:g}] s, got {duration!r}")
        speeds = np.asarray(start_speeds, dtype=float)
        if speeds.shape != (2,) or not np.all(np.abs(speeds) <= self.limits.omega):
            raise ValueError(f"start_speeds must be two speeds within +-{self.limits.omega:g} "
                             f"rad/s, got {start_speeds!r}")
        obs = self._obstacle_parameters(obstacles)
        if self.tracking:
            ref = (np.zeros((self.nodes + 1, 3)) if reference is None
                   else np.asarray(reference, dtype=float))
            if ref.shape != (self.nodes + 1, 3) or not np.all(np.isfinite(ref)):
                raise ValueError(f"reference must be {self.nodes + 1} finite poses (N + 1, 3), "
                                 f"got shape {ref.shape}")
            weight = 0.0 if reference is None else float(reference_weight)
            if not 0.0 <= weight <= 1e6:
                raise ValueError(f"reference_weight must be in [0, 1e6], got "
                                 f"{reference_weight!r}")
            obs = np.concatenate([obs, [weight], ref.T.ravel("F")])
        elif reference is not None:
            raise ValueError("reference needs a planner built with tracking=True")
        guess = initial_guess or self.kinematic_guess(goal, duration, start, obstacles)
        blocks = self._resample(guess, duration)
        blocks["Z"][:, 0] = np.concatenate([start, speeds])
        tic = time.perf_counter()
        attempts, result = [], None
        if self._within_bounds(goal - start, duration):
            sol, stats = self._run(blocks, start, speeds, goal, duration, obs, hard=True)
            attempts.append(stats)
            result = self._result(sol, stats, goal, start, duration)
        if result is None or not result.goal_reached:
            why = (f"hard goal: {attempts[0]['return_status']}" if attempts else
                   "beyond the speed limits")
            hard_tried = bool(attempts)
            result = self._closest(blocks, result, start, speeds, goal, duration, obs,
                                   obstacles, attempts, thorough=check)
            result.goal_reached = False
            miss, turn = pose_error(result.final_pose, goal)
            tol = self.scales.reach_tolerance
            if check and hard_tried and result.success and miss <= tol[0] and turn <= tol[1]:
                # The soft solve came within reach (IPOPT can call a reachable goal locally
                # infeasible from the kinematic guess: turns of 135-145 deg in 20 s): the
                # hard goal again, from the soft plan (0.1 s).
                again = self._resample(result, duration)
                again["Z"][:, 0] = np.concatenate([start, speeds])
                sol, stats = self._run(again, start, speeds, goal, duration, obs, hard=True)
                attempts.append(stats)
                retry = self._result(sol, stats, goal, start, duration)
                result = retry if retry.goal_reached else result
        if result.goal_reached:
            result.message = "goal reached"
        else:
            x, y, yaw = result.final_pose
            result.message = (f"goal unreachable in {result.duration:.4g} s ({why}); closest "
                              f"pose x = {x:.4f} m, y = {y:.4f} m, yaw = "
                              f"{math.degrees(yaw):.2f} deg")
        if check and result.success:
            self._check(result, goal)
        result.stats = {
            "iterations": int(sum(a["iter_count"] for a in attempts)),
            "solve_time": float(sum(a["solve_time"] for a in attempts)),
            "wall_time": time.perf_counter() - tic,
            "attempts": [{"status": a["return_status"], "iterations": int(a["iter_count"]),
                          "solve_time": float(a["solve_time"])} for a in attempts],
            "nodes": self.nodes, "variables": self._nw if self.solver == "ipopt"
            else self._stages.nw, "solver": self.solver,
        }
        return result

    def _closest(self, blocks, hard, start, speeds, goal, duration, obs, obstacles, attempts,
                 *, thorough: bool) -> PlanResult:
        """The plan to the closest pose to an unreachable ``goal``: the soft-goal solve, the
        closest of three if ``thorough``.

        The soft-goal problem has local optima (a turn to 180 deg in 20 s ended at 133.9 deg
        from one start and at 143.1 from another), so it is solved from the guess, from the
        hard solve's last iterate (``hard``) and from a guess to the half-way pose, and the
        end closest by the soft goal's measure (:meth:`_miss`) kept. That end trades the
        miss against the sinkage and speed costs: it is within 2 % (by that measure) of the
        closest pose hard-goal plans reach (tests/test_planner.py).
        """
        starts = [blocks]
        if thorough:
            starts += [self._resample(hard, duration) if hard else None,
                       self._resample(self.kinematic_guess(0.5 * (start + goal), duration,
                                                           start, obstacles), duration)]
        best = trial = None
        for b in (b for b in starts if b is not None):
            b["Z"][:, 0] = np.concatenate([start, speeds])
            sol, stats = self._run(b, start, speeds, goal, duration, obs, hard=False)
            attempts.append(stats)
            trial = self._result(sol, stats, goal, start, duration)
            if trial.success and (best is None or self._miss(trial, goal)
                                  < self._miss(best, goal)):
                best = trial
        return best or trial

    def _miss(self, result: PlanResult, goal: np.ndarray) -> float:
        """The soft goal's measure of how far ``result`` ends from ``goal`` [m^2]."""
        distance, turn = pose_error(result.final_pose, goal)
        return distance**2 + (self.scales.yaw_length * turn) ** 2

    def _check(self, result: PlanResult, goal: np.ndarray) -> None:
        """Re-integrate ``result`` in the planar dynamics; set its ``reintegrated_pose`` and,
        if that misses the goal by more than the reach tolerance, ``goal_reached`` False and
        a message that says by how much."""
        end = self.model.simulate(result.t, result.x[:, 6:8], x0=result.x[0])[-1, :3]
        result.reintegrated_pose = tuple(float(v) for v in end)
        miss, turn = pose_error(end, goal)
        tol = self.scales.reach_tolerance
        off = (f"re-integrated in the planar dynamics it ends {1e3 * miss:.1f} mm and "
               f"{math.degrees(turn):.2f} deg from the goal")
        if not result.goal_reached:
            result.message += f"; {off}"
        elif miss <= tol[0] and turn <= tol[1]:
            result.message = f"goal reached ({off})"
        else:
            result.goal_reached = False
            result.message = (f"goal missed: reached in the quasi-steady map, but {off} "
                              f"(tolerance {1e3 * tol[0]:.0f} mm, {math.degrees(tol[1]):.0f} "
                              "deg)")

    def _obstacle_parameters(self, obstacles) -> np.ndarray:
        """The NLP's obstacle parameters: the regions' slots, then unused slots."""
        regions = check_obstacles(obstacles)
        if len(regions) > self.n_obstacles:
            raise ValueError(f"obstacles must be at most {self.n_obstacles} regions (the "
                             f"planner's slots), got {len(regions)}")
        slots = list(regions) + [None] * (self.n_obstacles - len(regions))
        return np.concatenate([slot_parameters(o, self.scales.length) for o in slots]
                              + [np.zeros(0)])

    def _within_bounds(self, move: np.ndarray, duration: float) -> bool:
        """False if the move is out of reach even at the velocity bounds all the way.

        A necessary condition only (a goal inside it may still be unreachable): the path
        length at most duration * |(v_x, v_y)|_max, the turn at most duration * yaw_rate.
        """
        lim = self.limits
        T = 4 * duration if self.free_time else duration
        return bool(np.hypot(move[0], move[1]) <= T * math.hypot(lim.v_x, lim.v_y)
                    and abs(move[2]) <= T * lim.yaw_rate)

    def _run(self, blocks, start, speeds, goal, duration, obs, *, hard: bool):
        """One solve: the goal as constraints (``hard``) or as the soft cost."""
        w_goal = 0.0 if hard else self.weights.goal
        if self.solver == "fatrop":
            nlp = self._stages
            lbw, ubw = nlp.bounds(start, speeds, goal, hard)
            x0 = np.clip(nlp.pack(blocks["Z"], blocks["U"]), lbw, ubw)
            args = {"lbg": nlp.lbg, "ubg": nlp.ubg,
                    "p": np.concatenate([goal, [w_goal, duration], obs])}
            solver = nlp.solver
        else:
            lbw, ubw = self._bounds(start, duration, speeds)
            x0 = np.clip(self._pack(blocks), lbw, ubw)
            n_g = self._n_eq + self._n_vel + self._n_obs
            lbg = np.concatenate([np.zeros(self._n_eq), -np.ones(self._n_vel),
                                  np.zeros(self._n_obs), np.zeros(3)])
            ubg = np.concatenate([np.zeros(self._n_eq), np.ones(self._n_vel),
                                  np.full(self._n_obs, np.inf), np.zeros(3)])
            if not hard:
                lbg[n_g:], ubg[n_g:] = -np.inf, np.inf
            args = {"lbg": lbg, "ubg": ubg, "p": np.concatenate([goal, [w_goal], obs])}
            solver = self._solver
        tic = time.perf_counter()
        sol = solver(x0=x0, lbx=lbw, ubx=ubw, **args)
        stats = dict(solver.stats())
        stats["solve_time"] = time.perf_counter() - tic
        if self.solver == "fatrop":
            stats["return_status"] = ("Solve_Succeeded" if stats["success"] else
                                      f"fatrop return flag {stats['return_status']}")
        return sol, stats

    def _result(self, sol, stats, goal, start, duration) -> PlanResult:
        w = np.array(sol["x"]).ravel()
        if self.solver == "fatrop":
            b = dict(zip(("Z", "U"), self._stages.unpack(w), strict=True))
            T = float(duration)
            cost, sink = (float(v) for v in self._stages.costs(w, T))
        else:
            b = self._unpack(w)
            cost, sink = (float(v) for v in self._costs(w))
            T = float(b["T"][0, 0])
        final = tuple(float(v) for v in b["Z"][0:3, -1])
        distance, turn = pose_error(final, goal)
        ok = stats["return_status"] in SUCCESS_WORDS
        tol = self.scales.goal_tolerance
        reached = bool(ok and distance <= tol[0] and turn <= tol[1])
        mid = self.scheme.has_midpoints
        return PlanResult(
            success=bool(ok), status=str(stats["return_status"]), goal_reached=reached,
            goal=tuple(float(v) for v in goal), start=tuple(float(v) for v in start),
            final_pose=final, duration=T, transcription=self.scheme.name,
            t=np.linspace(0.0, T, self.nodes + 1), x=self.planar_states(b["Z"]).T, u=b["U"].T,
            x_mid=self.planar_states(b["Zm"]).T if mid else None,
            u_mid=b["Um"].T if mid else None,
            cost=cost, sinkage_cost=sink, limits=self.limits, weights=self.weights,
            scenario_key=self.model.scenario.physical_key())

    def planar_states(self, Z: np.ndarray) -> np.ndarray:
        """Planar states (8, K) of :data:`planning.dynamics.STATE_NAMES` from planner states
        (NZ, K): the body velocities from the quasi-steady map."""
        X = np.zeros((8, Z.shape[1]))
        X[list(PLAN_STATE)] = Z
        X[3:6] = self.model.quasi_steady(Z[3], Z[4], Z[2])
        return X

    def _bounds(self, start: np.ndarray, duration: float, speeds=(0.0, 0.0)):
        """Bounds of the scaled decision vector: limits, the start (pose and screw speeds),
        at rest at the goal, time."""
        N, lim = self.nodes, self.limits
        big = np.array([np.inf, np.inf, np.inf, lim.omega, lim.omega])[:, None]
        hi = {"Z": np.repeat(big, N + 1, axis=1), "U": np.full((NU, N + 1), lim.omega_dot),
              "Zm": np.repeat(big, N, axis=1), "Um": np.full((NU, N), lim.omega_dot)}
        lo = {k: -v for k, v in hi.items()}
        lo["Z"][:, 0] = hi["Z"][:, 0] = np.concatenate([start, speeds])
        lo["Z"][3:, N] = hi["Z"][3:, N] = 0.0  # at rest at the goal
        lo["free"], hi["free"] = np.full((1, 1), -np.inf), np.full((1, 1), np.inf)
        lo["T"], hi["T"] = ((duration / 4, 4 * duration) if self.free_time
                            else (duration, duration))
        return self._pack(lo), self._pack(hi)

    def _resample(self, plan: PlanResult, duration: float) -> dict[str, np.ndarray]:
        """Blocks of a guess from a plan on any grid: planner states and controls
        interpolated in normalised time."""
        N = self.nodes
        s_src = plan.t / plan.t[-1]
        T = plan.duration if self.free_time else duration

        def at(s):
            Z = np.stack([np.interp(s, s_src, plan.x[:, i]) for i in PLAN_STATE])
            U = np.stack([np.interp(s, s_src, row) for row in plan.u.T])
            return Z, U

        out = dict(zip(("Z", "U"), at(np.linspace(0.0, 1.0, N + 1)), strict=True))
        if self.scheme.has_midpoints:
            out.update(zip(("Zm", "Um"), at((np.arange(N) + 0.5) / N), strict=True))
        out["T"] = np.array([[T]])
        out["free"] = np.zeros((1, 1))
        return out

    def kinematic_guess(self, goal, duration: float,
                        start=(0.0, 0.0, 0.0), obstacles=(), samples: int = 201) -> PlanResult:
        """A guess that moves the pose along a minimum-jerk straight line in (x, y, yaw),
        bent sideways around the bounding circle of each keep-out region it would cross (by
        a half sine wave in the path parameter), with the screw speeds at which neither unit
        slips across its blades."""
        goal, start = _pose("goal", goal), _pose("start", start)
        T = float(duration)
        s = np.linspace(0.0, 1.0, samples)
        p = 10 * s**3 - 15 * s**4 + 6 * s**5
        dp = (30 * s**2 - 60 * s**3 + 30 * s**4) / T
        d = goal - start
        pose = start[:, None] + d[:, None] * p
        rate = d[:, None] * dp
        span = float(np.hypot(d[0], d[1]))
        for cx, cy, r in map(bounding_circle, check_obstacles(obstacles)):
            if span < 1e-9:
                break
            along = d[:2] / span
            normal = np.array([-along[1], along[0]])
            rel = np.array([cx, cy]) - start[:2]
            s_c = float(np.clip(rel @ along / span, 0.0, 1.0))
            side = float(rel @ normal)
            need = r + self.clearance + 0.05 * self.scales.length
            if abs(side) >= need or s_c in (0.0, 1.0):
                continue
            amplitude = (need - abs(side)) * (-1.0 if side >= 0 else 1.0) / math.sin(
                math.pi * s_c)
            bump, dbump = np.sin(math.pi * p), math.pi * np.cos(math.pi * p) * dp
            pose[:2] += amplitude * normal[:, None] * bump
            rate[:2] += amplitude * normal[:, None] * dbump
        v_x, v_y, yaw_rate = self.model.body_velocity(pose[2], *rate)
        lim = self.limits
        speeds = np.clip(np.stack(self.model.ideal_screw_speeds(v_x, v_y, yaw_rate)),
                         -lim.omega, lim.omega)
        t = s * T
        X = np.vstack([pose, v_x, v_y, yaw_rate, speeds]).T
        U = np.clip(np.gradient(speeds, t, axis=1), -lim.omega_dot, lim.omega_dot).T
        return PlanResult(success=False, status="guess", goal_reached=False,
                          goal=tuple(goal), start=tuple(start), final_pose=tuple(goal),
                          duration=T, transcription="guess", t=t, x=X, u=U, x_mid=None,
                          u_mid=None, cost=float("nan"), sinkage_cost=float("nan"),
                          limits=lim, weights=self.weights)


def rover_radius(vehicle) -> float:
    """Radius [m] of the circle about the body frame's origin that holds the body and the
    screws in the plane: the clearance a keep-out circle needs from the planned path."""
    half_length = max(0.5 * vehicle.body_size[0],
                      max(0.5 * u.screw.length + abs(u.mounting[0])
                          for u in (vehicle.left, vehicle.right)))
    half_width = max(abs(u.mounting[1]) + u.screw.r for u in (vehicle.left, vehicle.right))
    return float(math.hypot(half_length, half_width))


def pose_error(pose, goal) -> tuple[float, float]:
    """Distance [m] and absolute yaw difference [rad], wrapped to [0, pi], of a pose
    (x [m], y [m], yaw [rad]) from the goal."""
    return (math.hypot(pose[0] - goal[0], pose[1] - goal[1]),
            abs(math.remainder(pose[2] - goal[2], 2 * math.pi)))


def _pose(name: str, pose) -> np.ndarray:
    try:
        arr = np.asarray(pose, dtype=float)
    except (TypeError, ValueError):
        arr = np.empty(0)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be three finite numbers (x [m], y [m], yaw [rad]), "
                         f"got {pose!r}")
    return arr



_PLANNERS: dict[tuple, Planner] = {}


def planner(scenario: Scenario | str | None = None, nodes: int = 80,
            transcription: str = "trapezoidal", limits: Limits | None = None,
            weights: Weights | None = None, free_time: bool = False, *,
            solver: str = "ipopt", obstacles: int = 0, tracking: bool = False) -> Planner:
    """The planner of a scenario (a Scenario, preset name or path; default the prototype),
    built once per physical content and options in a process and reused."""
    model = planar_model(scenario)
    key = (model.scenario.physical_key(), nodes, transcription, limits, weights, free_time,
           solver, obstacles, tracking)
    if key not in _PLANNERS:
        _PLANNERS[key] = Planner(model, nodes=nodes, transcription=transcription,
                                 limits=limits, weights=weights, free_time=free_time,
                                 solver=solver, obstacles=obstacles, tracking=tracking)
    return _PLANNERS[key]


def plan(goal: tuple[float, float, float], duration: float | None = None, *,
         scenario: Scenario | str | None = None,
         start: tuple[float, float, float] = (0.0, 0.0, 0.0), nodes: int = 80,
         transcription: str = "trapezoidal", limits: Limits | None = None,
         weights: Weights | None = None, free_time: bool = False,
         initial_guess: PlanResult | None = None, solver: str = "ipopt",
         obstacles=()) -> PlanResult:
    """Plan the screw speeds that take the rover from ``start`` to ``goal``, both at rest.

    Parameters
    ----------
    goal, start : (float, float, float)
        Poses (x [m], y [m], yaw [rad]) of the body frame in the world.
    duration : float, optional
        Final time [s]; by default :func:`planning.problem.default_duration` of the move.
    scenario : Scenario, preset name or TOML path, optional
        What is planned for (default: the prototype preset).
    nodes, transcription, limits, weights, free_time
        See :class:`Planner`; planners are built once per combination (:func:`planner`).
    initial_guess : PlanResult, optional
        Warm start (any grid).
    solver : {"ipopt", "fatrop"}
        See :class:`Planner`.
    obstacles : sequence of (x [m], y [m], radius [m])
        Keep-out circles (a planner with that many slots is built).

    Returns
    -------
    PlanResult
        With ``goal_reached`` False and the closest pose if the goal is out of reach.
    """
    goal_arr, start_arr = _pose("goal", goal), _pose("start", start)
    obstacles = list(obstacles)
    nlp = planner(scenario, nodes, transcription, limits, weights, free_time, solver=solver,
                  obstacles=len(obstacles))
    if duration is None:
        duration = default_duration(goal_arr - start_arr, nlp.model.scenario.vehicle,
                                    start_arr[2])
    return nlp.solve(goal_arr, duration, start_arr, initial_guess=initial_guess,
                     obstacles=obstacles)


