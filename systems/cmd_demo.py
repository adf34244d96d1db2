"""``screw-rover demo``: the main job. Paper figures, then every open-loop manoeuvre simulated
in Drake and recorded as a self-contained Meshcat HTML file, with an index page."""

from __future__ import annotations

import argparse

HELP = "run the demo: paper figures and Meshcat recordings of the manoeuvres, with an index"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--duration", type=float, default=10.0,
                   help="simulated time per manoeuvre [s] (0, 60]")


def run(args: argparse.Namespace) -> int:
    import html
    import json
    import time
    from pathlib import Path

    from systems.plots import paper_figures
    from systems.recording import record_html
    from systems.simulation import MANOEUVRES

    if not 0.0 < args.duration <= 60.0:
        raise ValueError(f"--duration must be in (0, 60] s, got {args.duration:g}")
    start = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    figures = paper_figures(out / "figures")
    print(f"[figures] {len(figures)} PNG in {out / 'figures'}", flush=True)
    rows = []
    for k, (name, speeds) in enumerate(MANOEUVRES.items(), start=1):
        t0 = time.perf_counter()
        run_ = record_html(speeds, args.duration, out / f"{name}.html")
        summary = run_.summary()
        pose = summary["final_pose"]
        print(f"[{k}/{len(MANOEUVRES)}] {name} {speeds}: x = {pose['x']:+.3f} m, "
              f"y = {pose['y']:+.3f} m, yaw = {pose['yaw_deg']:+.1f} deg "
              f"({time.perf_counter() - t0:.1f} s)", flush=True)
        rows.append((name, speeds, summary))
    (out / "summary.json").write_text(json.dumps({n: s for n, _, s in rows}, indent=1))
    items = "\n".join(
        f"<tr><td><a href='{n}.html'>{n}</a></td><td>{s[0]:g}, {s[1]:g}</td>"
        f"<td>{m['final_pose']['x']:+.3f}</td><td>{m['final_pose']['y']:+.3f}</td>"
        f"<td>{m['final_pose']['yaw_deg']:+.1f}</td>"
        f"<td>{1e3 * max(m['left']['peak_sinkage_m'], m['right']['peak_sinkage_m']):.1f}</td></tr>"
        for n, s, m in rows)
    pictures = "\n".join(f"<p><img src='figures/{p.name}' width='900'></p>" for p in figures)
    (out / "index.html").write_text(
        "<!doctype html><meta charset='utf-8'><title>Screw drive rover demo</title>"
        "<h1>Screw drive rover: demo</h1>"
        f"<p>{html.escape(str(args.duration))} s per manoeuvre, prototype rover on the "
        "paper's soil. Each link opens a Meshcat recording (works offline).</p>"
        "<table border='1' cellpadding='4'><tr><th>manoeuvre</th><th>speeds L, R [rad/s]"
        "</th><th>x [m]</th><th>y [m]</th><th>yaw [deg]</th><th>peak sinkage [mm]</th></tr>"
        f"{items}</table><h2>The paper's figures, both variants</h2>{pictures}",
        encoding="utf-8")
    print(f"wrote {out / 'index.html'} in {time.perf_counter() - start:.1f} s")
    return 0
