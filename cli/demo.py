"""``screw-rover demo``: the main job. The paper's figures, then every library manoeuvre
planned, tracked in closed loop in the Drake rover and recorded (Meshcat HTML and PNG plots),
with an index page that links them."""

from __future__ import annotations

import argparse

from cli.args import add_scenario

HELP = "run the demo: paper figures, the manoeuvre library planned and tracked, recordings"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--only", default="", metavar="NAME[,NAME]",
                   help="run only these manoeuvres: the library's (straight, sideways, "
                        "diagonal, turn, pose; default all of them) and 'obstacle' (around "
                        "a keep-out circle with the receding-horizon controller)")
    add_scenario(p)


def run(args: argparse.Namespace) -> int:
    import json
    import multiprocessing
    import os
    import signal
    import sys
    import time

    from cli.args import Terminated, interrupted_status, output_dir, sigterm_raises
    from planning.build import planar_model
    from planning.library import MANOEUVRES
    from rover.files import write_atomic
    from rover.scenario import resolve

    scenario = resolve(args.scenario)

    choices = {**MANOEUVRES, OBSTACLE: (None, OBSTACLE_DURATION)}
    # The obstacle manoeuvre is asked for by name: in the default run it would take the demo
    # past its minute (the receding-horizon controller replans at 5 Hz for 40 s).
    names = [n for n in args.only.split(",") if n] or list(MANOEUVRES)
    unknown = [n for n in names if n not in choices]
    if unknown:
        raise ValueError(f"--only must name manoeuvres of {', '.join(choices)}, "
                         f"got {', '.join(unknown)}")
    start = time.perf_counter()
    out = output_dir("--out", args.out)
    # One process per core: each plans, tracks and records whole manoeuvres (spawned, not
    # forked: Drake's Meshcat runs threads). Longest first, so that the cores finish together;
    # the paper's figures last.
    order = sorted(names, key=lambda n: -choices[n][1])
    planar_model(scenario)  # fitted once here, read from the disk cache by the workers
    workers = max(1, min(len(names) + 1, os.cpu_count() or 1))
    jobs = [("manoeuvre", name, str(out), scenario) for name in order]
    jobs.append(("figures", str(out / "figures")))
    rows, figures, k = {}, [], 0
    # The workers start with Ctrl-C ignored (inherited through exec, and kept so by Python),
    # so that a Ctrl-C to the process group reaches the parent only, which stops them.
    default = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        pool = multiprocessing.get_context("spawn").Pool(workers, initializer=_worker_start)
    finally:
        signal.signal(signal.SIGINT, default)
    try:
        with sigterm_raises():
            for kind, name, m, seconds in pool.imap_unordered(_job, jobs):
                if kind == "figures":
                    figures = m
                    print(f"[figures] {len(figures)} PNG in {out / 'figures'}", flush=True)
                    continue
                rows[name] = m
                k += 1
                print(f"[{k}/{len(names)}] {name}: plan {m['plan_status']}, final error "
                      f"{1e3 * m['final_position_error_m']:.1f} mm, "
                      f"{m['final_heading_error_deg']:.2f} deg, RMS path error "
                      f"{1e3 * m['rms_path_error_m']:.1f} mm ({seconds:.1f} s)", flush=True)
    except (KeyboardInterrupt, Terminated) as stop:
        pool.terminate()  # SIGTERM to the workers, which exit through their cleanup
        pool.join()
        print(f"screw-rover demo: interrupted; {k} of {len(names)} manoeuvres written to "
              f"{out}, no index (rerun to complete)", file=sys.stderr)
        return interrupted_status(stop)
    pool.close()
    pool.join()
    rows = {n: rows[n] for n in names}
    write_atomic(out / "summary.json", json.dumps(rows, indent=1))
    table = "\n".join(
        f"<tr><td><a href='{n}.html'>{n}</a></td><td>{m['goal']['x']:g}, {m['goal']['y']:g}, "
        f"{m['goal']['yaw_deg']:g}</td><td>{1e3 * m['final_position_error_m']:.1f}</td>"
        f"<td>{m['final_heading_error_deg']:.2f}</td><td>{1e3 * m['rms_path_error_m']:.1f}</td>"
        f"<td>{1e3 * max(m['left']['peak_sinkage_m'], m['right']['peak_sinkage_m']):.1f}</td>"
        f"</tr><tr><td colspan='6'><img src='{n}.png' width='1000'></td></tr>"
        for n, m in rows.items())
    from systems.plots import CAPTIONS, PAPER_FIGURES

    captions = {name: CAPTIONS[key] for key, name in PAPER_FIGURES.items()}
    pictures = "\n".join(f"<figure><img src='figures/{p.name}'><figcaption>"
                         f"{captions.get(p.name, '')}</figcaption></figure>" for p in figures)
    write_atomic(out / "index.html",
        "<!doctype html><meta charset='utf-8'><title>Screw drive rover demo</title>"
        f"<h1>Screw drive rover: demo</h1><p>Scenario <b>{scenario.name}</b>: "
        f"{scenario.description}. Each manoeuvre is planned for the scenario, "
        "then tracked in closed loop by the Drake rover. The links open Meshcat recordings "
        "(offline): planned path cyan, driven path magenta, ruts brown, goal yellow. The "
        "obstacle manoeuvre is tracked by the receding-horizon controller, which replans "
        "around the keep-out circle (grey) at 5 Hz.</p>"
        "<table border='1' cellpadding='4'>"
        "<tr><th>manoeuvre</th><th>goal x [m], y [m], yaw [deg]</th><th>final error [mm]</th>"
        "<th>heading error [deg]</th><th>RMS path error [mm]</th><th>peak sinkage [mm]</th>"
        f"</tr>{table}</table><h2>The paper's figures, both model variants</h2>{pictures}")
    print(f"wrote {out / 'index.html'} in {time.perf_counter() - start:.1f} s "
          f"({workers} processes)")
    return 0


#: The demo's obstacle manoeuvre (prototype's lengths, scaled with the vehicle): the straight
#: metre with a keep-out circle of 0.15 m radius half-way, planned around it and tracked by
#: the receding-horizon controller, which replans around it at 5 Hz.
OBSTACLE = "obstacle"
OBSTACLE_DURATION = 60.0  # [s]
OBSTACLE_CIRCLE = (0.5, 0.0, 0.15)  # x [m], y [m], radius [m]


def _worker_start() -> None:
    """In each worker: SIGTERM (the parent's terminate) removes a file being written and
    exits at once (Ctrl-C is the parent's to handle)."""
    import signal

    from cli import quiet_drake
    from rover.files import exit_now

    signal.signal(signal.SIGTERM, lambda signum, frame: exit_now(143))
    quiet_drake()


def _job(job: tuple) -> tuple:
    """A demo job in a worker: ``(kind, name, result, seconds)``."""
    if job[0] == "figures":
        from pathlib import Path

        from systems.plots import paper_figures

        return "figures", "", paper_figures(Path(job[1])), 0.0
    return ("manoeuvre", *_manoeuvre(*job[1:]))


def _manoeuvre(name: str, out: str, scenario) -> tuple[str, dict, float]:
    """Plan, track and record one library manoeuvre into ``out``; its metrics and time."""
    import math
    import time
    from pathlib import Path

    from pydrake.geometry import Meshcat

    from planning.library import MANOEUVRES, plan_manoeuvre
    from systems.closed_loop import run_closed_loop
    from systems.plots import closed_loop_figure
    from systems.recording import write_closed_loop_recording

    t0 = time.perf_counter()
    meshcat = Meshcat()
    if name == OBSTACLE:
        from planning.library import manoeuvre
        from planning.nlp import planner

        lam = scenario.vehicle.length_scale
        goal, duration = manoeuvre("straight", scenario.vehicle)
        circle = (lam * OBSTACLE_CIRCLE[0], lam * OBSTACLE_CIRCLE[1], lam * OBSTACLE_CIRCLE[2])
        plan = planner(scenario, obstacles=1).solve(
            goal, duration * OBSTACLE_DURATION / MANOEUVRES["straight"][1], obstacles=[circle])
        result = run_closed_loop(plan, scenario=scenario, meshcat=meshcat, controller="mpc",
                                 obstacles=[circle])
    else:
        plan = plan_manoeuvre(name, scenario)
        result = run_closed_loop(plan, scenario=scenario, meshcat=meshcat)
    folder = Path(out)
    title = (f"{name}: goal {plan.goal[0]:g} m, {plan.goal[1]:g} m, "
             f"{math.degrees(plan.goal[2]):g} deg ({scenario.name})")
    write_closed_loop_recording(meshcat, folder / f"{name}.html", result, scenario, title)
    closed_loop_figure(result, folder / f"{name}.png", title, scenario)
    return name, result.metrics(), time.perf_counter() - t0
