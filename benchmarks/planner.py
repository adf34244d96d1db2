"""Planner benchmark: solve times and iterations for the manoeuvre library, and a peer.

Both solvers of :class:`planning.nlp.Planner` run on the same problems in one run (``--solvers
ipopt fatrop``): IPOPT on the planner's NLP, FATROP on the same trapezoidal problem written
stage by stage (:mod:`planning.stagewise`). Their optima are compared twice: as found from
the same cold start, and each solver warm-started from the other's plan (the same discrete
problem has the same KKT points: a solver started at the other's optimum stays there).

For N = 40/80/160 collocation intervals it plans every manoeuvre of
:data:`planning.library.MANOEUVRES` from the kinematic guess (cold) and, for N > 40, from
the N = 40 plan (warm, the coarse-to-fine use), and reports IPOPT's iterations and the wall
time of the solve (median of ``--repeat`` runs; the NLP is built once per grid, before),
and per solver and grid the median time per iteration split into the solver's own work and
the NLP functions' evaluations (:func:`per_iteration`), with the machine's load average at
the start and the end (timings on a shared machine are only comparable within one run).

The peer is the same NLP written with pydrake: a MathematicalProgram with the same scaled
decision variables (planner states, controls, Hermite-Simpson midpoints), the same bounds,
defects, velocity and goal constraints, the same objective and initial guess, the
quasi-steady map evaluated through the same spline (its value and Jacobian from the CasADi
function, carried into AutoDiffXd here), solved by pydrake.solvers.IpoptSolver with the
planner's IPOPT options (planning.nlp.IPOPT_OPTIONS, max_iter 3000). Drake gives IPOPT
gradients but no Hessian, so the peer runs IPOPT with its
limited-memory quasi-Newton Hessian.

Run ``python benchmarks/planner.py`` (``--help`` for the options); it prints a Markdown
table and, with ``--json FILE``, writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import pydrake.math
from pydrake.autodiffutils import AutoDiffXd

from planning.build import planar_model
from planning.dynamics import NU
from planning.library import MANOEUVRES, manoeuvre
from planning.nlp import IPOPT_OPTIONS, NZ, Planner
from rover.scenario import resolve


def casadi_runs(nodes: list[int], transcription: str, repeat: int, scenario,
                solver: str = "ipopt") -> list[dict]:
    """Cold (and warm for N > 40) solves of the library on each grid."""
    rows, coarse = [], {}
    model = planar_model(scenario)
    for n in nodes:
        tic = time.perf_counter()
        planner = Planner(model, transcription=transcription, nodes=n, solver=solver)
        build = time.perf_counter() - tic
        for name in MANOEUVRES:
            goal, duration = manoeuvre(name, scenario.vehicle)
            runs = [planner.solve(goal, duration) for _ in range(repeat)]
            plan = runs[-1]
            row = {"solver": solver, "nodes": n, "manoeuvre": name, "build_time": build,
                   **per_iteration(planner, plan),
                   "worst_solve_time": max(r.stats["solve_time"] for r in runs),
                   "cost": plan.cost, "plan": plan,
                   "iterations": plan.stats["iterations"],
                   "solve_time": statistics.median(r.stats["solve_time"] for r in runs),
                   "goal_reached": plan.goal_reached, "status": plan.status,
                   "sinkage_cost": plan.sinkage_cost}
            if name in coarse:
                warm = [planner.solve(goal, duration, initial_guess=coarse[name])
                        for _ in range(repeat)]
                row["warm_iterations"] = warm[-1].stats["iterations"]
                row["warm_solve_time"] = statistics.median(r.stats["solve_time"]
                                                           for r in warm)
            else:
                coarse[name] = plan
            rows.append(row)
            print(f"  {solver:6s} N={n:4d} {name:9s} {row['iterations']:5d} it "
                  f"{row['solve_time']:8.3f} s  {plan.status}", flush=True)
    return rows


def per_iteration(planner: Planner, plan) -> dict:
    """The last solver call of ``plan`` (its last attempt) per iteration [s]: the solver's
    own work (its linear algebra and steps: the call's wall time less the NLP functions')
    and the NLP functions' evaluations (CasADi's ``t_wall_nlp_*``); for FATROP also its own
    search-direction time (the Riccati factorizations and solves, ``compute_sd_time``)."""
    solver = planner._stages.solver if planner.solver == "fatrop" else planner._solver
    stats = solver.stats()
    last = plan.stats["attempts"][-1]
    its = max(last["iterations"], 1)
    functions = sum(v for k, v in stats.items() if k.startswith("t_wall_nlp"))
    out = {"own_per_iteration": (last["solve_time"] - functions) / its,
           "functions_per_iteration": functions / its}
    if planner.solver == "fatrop":
        out["search_direction_per_iteration"] = stats["fatrop"]["compute_sd_time"] / its
    return out


def cross_check(rows: list[dict], scenario) -> list[dict]:
    """Each solver warm-started from the other's plan (same grid and manoeuvre): the
    objective it ends at, against the plan it started from."""
    out = []
    model = planar_model(scenario)
    for r in (r for r in rows if r["solver"] == "fatrop"):
        other = next(o for o in rows if o["solver"] == "ipopt" and o["nodes"] == r["nodes"]
                     and o["manoeuvre"] == r["manoeuvre"])
        goal, duration = manoeuvre(r["manoeuvre"], scenario.vehicle)
        ipopt = Planner(model, nodes=r["nodes"])
        fatrop = Planner(model, nodes=r["nodes"], solver="fatrop")
        from_f = ipopt.solve(goal, duration, initial_guess=r["plan"])
        from_i = fatrop.solve(goal, duration, initial_guess=other["plan"])
        out.append({"nodes": r["nodes"], "manoeuvre": r["manoeuvre"],
                    "fatrop_cost": r["cost"], "ipopt_cost": other["cost"],
                    "ipopt_from_fatrop": from_f.cost, "fatrop_from_ipopt": from_i.cost})
    return out


def drake_solve(planner: Planner, goal, duration: float, time_limit: float) -> dict:
    """The planner's NLP as a pydrake MathematicalProgram, solved by IpoptSolver.

    The same scaled decision variables, bounds, defects, velocity and goal constraints,
    objective and initial guess; the quasi-steady map is the same spline (:func:`_map`).
    IPOPT stops after
    ``time_limit`` CPU seconds (then the ratio is a lower bound); the iteration count is read
    from IPOPT's output file.
    """
    from pydrake.solvers import IpoptSolver, MathematicalProgram, SolverOptions

    steady, scheme, N = planner.steady, planner.scheme, planner.nodes
    mid = scheme.has_midpoints
    prog = MathematicalProgram()
    # The final time is fixed, a constant here; the planner's free variable, which enters
    # nothing, only steers IPOPT's inertia correction with an exact Hessian. Both come after
    # the other blocks, so the peer's variables are a prefix of the planner's.
    order = [n for n, _, _ in planner._blocks() if n not in ("T", "free")]
    blocks = {n: prog.NewContinuousVariables(r, c, n) for n, r, c in planner._blocks()
              if n in order}
    flat = np.concatenate([blocks[n].ravel("F") for n in order])
    lbw, ubw = (b[:flat.size] for b in planner._bounds(np.zeros(3), duration))
    goal = np.asarray(goal, dtype=float)
    k_goal = NZ * N  # Z[0:3, N] in the column-major Z block
    sz, su = planner._state_scale, np.full(NU, planner.limits.omega_dot)
    cost_scale = planner.scales.cost
    lbw[k_goal:k_goal + 3] = ubw[k_goal:k_goal + 3] = goal / sz[:3]
    prog.AddBoundingBoxConstraint(lbw, ubw, flat)
    map_fn = steady.function
    map_jac = map_fn.jacobian()
    lim = planner.limits
    v_max = np.array([lim.v_x, lim.v_y, lim.yaw_rate])
    h = duration / N
    size = NZ + NU

    def point(y):
        """Planner-state derivative and map outputs at one point of scaled (z, u)."""
        z, u = y[:NZ] * sz, y[NZ:] * su
        out = _map(map_fn, map_jac, z[3], z[4])
        c, s = pydrake.math.cos(z[2]), pydrake.math.sin(z[2])
        zdot = np.array([c * out[0] - s * out[1], s * out[0] + c * out[1], out[2], u[0], u[1]])
        return zdot, out

    def defect(y):
        f = [point(y[i * size:(i + 1) * size])[0] for i in range(len(y) // size)]
        z0, z1 = y[:NZ] * sz, y[-size:-size + NZ] * sz
        if not mid:
            return (z1 - z0 - 0.5 * h * (f[0] + f[1])) / sz
        zm = y[size:size + NZ] * sz
        interp = zm - 0.5 * (z0 + z1) - h / 8 * (f[0] - f[2])
        simpson = z1 - z0 - h / 6 * (f[0] + 4 * f[1] + f[2])
        return np.concatenate([interp / sz, simpson / sz])

    def velocity(y):
        return point(y)[1][0:3] / v_max

    def sinkage(weight):
        def cost(y):
            out = point(y)[1]
            return cost_scale * weight * (out[3] ** 2 + out[4] ** 2)
        return cost

    def point_vars(name_z, name_u, k):
        return np.concatenate([blocks[name_z][:, k], blocks[name_u][:, k]])

    points = [("Z", "U", k, h / 2 if k in (0, N) else h) for k in range(N + 1)]
    if mid:
        points = [("Z", "U", k, h / 6 if k in (0, N) else h / 3) for k in range(N + 1)]
        points += [("Zm", "Um", k, 4 * h / 6) for k in range(N)]
    for name_z, name_u, k, weight in points:
        y = point_vars(name_z, name_u, k)
        prog.AddConstraint(velocity, -np.ones(3), np.ones(3), y)
        prog.AddCost(sinkage(weight), y)
        prog.AddQuadraticCost(2 * cost_scale * planner.weights.effort * weight
                              * np.diag(su**2), np.zeros(NU), blocks[name_u][:, k])
        prog.AddQuadraticCost(2 * cost_scale * planner.weights.speed * weight
                              * np.diag(sz[3:5] ** 2), np.zeros(2), blocks[name_z][3:5, k])
    rows = NZ * (2 if mid else 1)
    for k in range(N):
        parts = [point_vars("Z", "U", k)]
        if mid:
            parts.append(point_vars("Zm", "Um", k))
        parts.append(point_vars("Z", "U", k + 1))
        prog.AddConstraint(defect, np.zeros(rows), np.zeros(rows), np.concatenate(parts))
    guess = planner._pack(planner._resample(planner.kinematic_guess(goal, duration),
                                            duration))[:flat.size]
    prog.SetInitialGuess(flat, np.clip(guess, lbw, ubw))
    options = SolverOptions()
    with tempfile.TemporaryDirectory() as folder:
        log = Path(folder) / "ipopt.out"
        for key, value in dict(IPOPT_OPTIONS, max_iter=3000, max_cpu_time=time_limit,
                               output_file=str(log), file_print_level=3).items():
            options.SetOption(IpoptSolver.id(), key, value)
        tic = time.perf_counter()
        result = IpoptSolver().Solve(prog, None, options)
        wall = time.perf_counter() - tic
        found = re.search(r"Number of Iterations\.*:\s*(\d+)", log.read_text())
    z_end = result.GetSolution(blocks["Z"][:, N]) * sz
    return {"solve_time": wall, "success": result.is_success(),
            "status": result.get_solver_details().ConvertStatusToString(),
            "final_pose": z_end[:3].tolist(),
            "iterations": int(found.group(1)) if found else None}


def _map(function, jacobian, wl, wr) -> np.ndarray:
    """The steady map's outputs at two AutoDiffXd speeds, through the CasADi function's value
    and Jacobian (chain rule onto the speeds' derivatives)."""
    w = np.array([wl.value(), wr.value()])
    value = np.array(function(w)).ravel()
    jac = np.array(jacobian(w, value))
    grads = np.vstack([wl.derivatives(), wr.derivatives()])
    return np.array([AutoDiffXd(v, row @ grads)
                     for v, row in zip(value, jac, strict=True)])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--nodes", type=int, nargs="+", default=[40, 80, 160])
    parser.add_argument("--transcription", default="trapezoidal",
                        choices=("trapezoidal", "hermite-simpson"))
    parser.add_argument("--repeat", type=int, default=5, help="solves per median")
    parser.add_argument("--peer-nodes", type=int, nargs="*", default=[40])
    parser.add_argument("--peer-manoeuvres", nargs="*", default=["straight", "sideways"])
    parser.add_argument("--peer-time-limit", type=float, default=900.0,
                        help="IPOPT CPU-time limit of a peer solve [s]")
    parser.add_argument("--solvers", nargs="+", default=["ipopt", "fatrop"],
                        choices=("ipopt", "fatrop"))
    parser.add_argument("--json", help="write the numbers to this file")
    parser.add_argument("--scenario", default="prototype", help="preset or scenario file")
    args = parser.parse_args(argv)
    checks = [(args.repeat >= 1, f"--repeat must be >= 1, got {args.repeat}"),
              (set(args.peer_nodes) <= set(args.nodes),
               f"--peer-nodes must be among --nodes {args.nodes}, got {args.peer_nodes}"),
              (set(args.peer_manoeuvres) <= set(MANOEUVRES),
               f"--peer-manoeuvres must be among {', '.join(MANOEUVRES)}, got "
               f"{args.peer_manoeuvres}")]
    for ok, message in checks:
        if not ok:
            parser.exit(2, f"planner.py: {message}\n")
    try:
        scenario = resolve(args.scenario)
    except ValueError as err:
        parser.exit(2, f"planner.py: {err}\n")

    print(f"load average {os.getloadavg()[0]:.2f}; CasADi + {' and '.join(args.solvers)} "
          f"({args.transcription}, exact Hessian, compiled functions):")
    rows = [r for solver in args.solvers
            for r in casadi_runs(args.nodes, args.transcription, args.repeat, scenario, solver)]
    peers = []
    for n in args.peer_nodes:
        planner = Planner(planar_model(scenario), transcription=args.transcription, nodes=n)
        for name in args.peer_manoeuvres:
            goal, duration = manoeuvre(name, scenario.vehicle)
            peer = drake_solve(planner, goal, duration, args.peer_time_limit)
            ours = next(r for r in rows if r["nodes"] == n and r["manoeuvre"] == name
                        and r["solver"] == args.solvers[0])
            peer.update(nodes=n, manoeuvre=name, ratio=peer["solve_time"] / ours["solve_time"])
            peers.append(peer)
            print(f"  pydrake N={n:4d} {name:9s} {peer['iterations']} it "
                  f"{peer['solve_time']:8.2f} s  {peer['status']}  ratio {peer['ratio']:.0f}",
                  flush=True)

    print("\n| solver | manoeuvre | N | iterations | solve [s] | worst [s] | warm it. | "
          "warm [s] | goal | sinkage [mm^2 s] | objective [mm^2 s] |")
    print("| --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: |")
    for r in rows:
        warm = (f"{r['warm_iterations']} | {r['warm_solve_time']:.3f}"
                if "warm_iterations" in r else "– | –")
        print(f"| {r['solver']} | {r['manoeuvre']} | {r['nodes']} | {r['iterations']} | "
              f"{r['solve_time']:.3f} | {r['worst_solve_time']:.3f} | {warm} | "
              f"{'yes' if r['goal_reached'] else 'no'} | {1e6 * r['sinkage_cost']:.1f} | "
              f"{1e6 * r['cost']:.1f} |")
    medians = {}
    for solver in args.solvers:
        for n in args.nodes:
            mine = [r for r in rows if r["nodes"] == n and r["solver"] == solver]
            medians[solver, n] = statistics.median(r["solve_time"] for r in mine)
            print(f"\n{solver} N = {n}: median solve {medians[solver, n]:.3f} s, worst "
                  f"{max(r['worst_solve_time'] for r in mine):.3f} s, build "
                  f"{mine[0]['build_time']:.1f} s, goal reached "
                  f"{sum(r['goal_reached'] for r in mine)}/{len(mine)}")
            split = {k: 1e3 * statistics.median(r[f"{k}_per_iteration"] for r in mine)
                     for k in ("own", "functions", "search_direction")
                     if f"{k}_per_iteration" in mine[0]}
            print(f"  median iterations {statistics.median(r['iterations'] for r in mine):g}; "
                  "per iteration [ms]: " + ", ".join(f"{k.replace('_', ' ')} {v:.2f}"
                                                     for k, v in split.items()))
    if {"ipopt", "fatrop"} <= set(args.solvers):
        for n in args.nodes:
            ratio = medians["ipopt", n] / medians["fatrop", n]
            print(f"N = {n}: IPOPT / FATROP median {ratio:.2f}")
        checks = cross_check(rows, scenario)
        print("\n| manoeuvre | N | FATROP [mm^2 s] | IPOPT | difference | IPOPT from FATROP's "
              "| FATROP from IPOPT's |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for c in checks:
            diff = (c["fatrop_cost"] - c["ipopt_cost"]) / c["ipopt_cost"]
            print(f"| {c['manoeuvre']} | {c['nodes']} | {1e6 * c['fatrop_cost']:.1f} | "
                  f"{1e6 * c['ipopt_cost']:.1f} | {100 * diff:+.1f} % | "
                  f"{1e6 * c['ipopt_from_fatrop']:.1f} | {1e6 * c['fatrop_from_ipopt']:.1f} |")
    if peers:
        print("\n| peer (pydrake + IPOPT, L-BFGS) | N | iterations | solve [s] | status | "
              "ratio |")
        print("| --- | ---: | ---: | ---: | --- | ---: |")
        for p in peers:
            print(f"| {p['manoeuvre']} | {p['nodes']} | {p['iterations']} | "
                  f"{p['solve_time']:.1f} | {p['status']} | {p['ratio']:.0f}x |")
    print(f"\nload average {os.getloadavg()[0]:.2f} at the end")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"casadi": [{k: v for k, v in r.items() if k != "plan"} for r in rows],
                       "pydrake": peers}, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
