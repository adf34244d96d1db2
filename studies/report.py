"""A study's report: PNG plots and ``summary.md`` in its output folder.

``monte_carlo``: the probability of success with its Wilson 95 % interval, quantiles and
histograms of every output, and the rank correlation of each parameter with each output.
``sweep``: every output against the parameter ``x``, one line per value of ``group``, each
point the best over the other parameters; the best design per group for the objective
``best`` (``"max COLUMN"`` or ``"min COLUMN"``).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rover.files import write_atomic
from studies.spec import Study, outputs

META = ("task", "status", "error", "worker", "wall_s")


def wilson(successes: int, n: int, z: float = 1.959964) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (95 % by default)."""
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _outputs(study: Study, table) -> list[str]:
    """The numeric outputs to report: ``report.outputs``, or every one the task records."""
    chosen = study.report.get("outputs") or outputs(study.task)
    return [c for c in chosen if c in table.columns and table[c].dtype.kind in "fiu"]


def write_report(study: Study, table, folder: str | Path) -> list[Path]:
    """Write the report of ``table`` (the result table) into ``folder``; returns the paths."""
    import matplotlib

    matplotlib.use("Agg")
    folder = Path(folder)
    ok = table[table["status"] == "ok"] if "status" in table else table
    lines = [f"# {study.name}", "", study.description, "",
             f"Tasks: {len(table)}, completed {len(ok)}, failed {len(table) - len(ok)}. "
             f"Scenario: {study.scenario.name}. Task: {study.task}.", ""]
    if len(table) > len(ok):
        errors = table.loc[table["status"] != "ok", "error"].value_counts().head(5)
        lines += ["Most frequent errors:", ""] + [f"* {n} x {e}" for e, n in errors.items()]
        lines.append("")
    if study.report["kind"] == "monte_carlo":
        paths, more = _monte_carlo(study, table, ok, folder)
    else:
        paths, more = _sweep(study, ok, folder)
    lines += more
    paths.append(write_atomic(folder / "summary.md", "\n".join(lines) + "\n"))
    return paths


def _monte_carlo(study: Study, table, ok, folder: Path):
    import matplotlib.pyplot as plt

    lines = []
    if "success" in ok:
        s, n = int(ok["success"].sum()), len(table)  # a failed task is no success
        low, high = wilson(s, n)
        lines += [f"**P(success) = {s / n:.3f}** ({s} of {n}; 95 % interval "
                  f"[{low:.3f}, {high:.3f}], Wilson), success: ending within "
                  f"{study.task.get('tolerance_m', 0) * 100:g} cm and "
                  f"{study.task.get('tolerance_deg', 0):g} deg of the goal.", ""]
    outputs = [c for c in _outputs(study, ok) if c != "success"]
    lines += ["| output | 5 % | median | 95 % | max |", "| --- | ---: | ---: | ---: | ---: |"]
    for c in outputs:
        q = np.quantile(ok[c], [0.05, 0.5, 0.95, 1.0]) if len(ok) else [math.nan] * 4
        lines.append(f"| {c} | " + " | ".join(f"{v:.4g}" for v in q) + " |")
    keys = [p.key for p in study.parameters]
    if len(ok) > 2:
        corr = ok[keys + outputs].rank().corr().loc[keys, outputs]
        lines += ["", "Rank correlation of each parameter with each output:", "",
                  "| parameter | " + " | ".join(outputs) + " |",
                  "| --- |" + " ---: |" * len(outputs)]
        lines += [f"| {k} | " + " | ".join(f"{corr.loc[k, c]:+.2f}" for c in outputs) + " |"
                  for k in keys]
    cols = 2
    rows = max(1, math.ceil(len(outputs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(9, 3.2 * rows), squeeze=False)
    for ax, c in zip(axes.flat, outputs, strict=False):
        ax.hist(ok[c], bins=20, color="tab:blue", alpha=0.8)
        ax.set(xlabel=c, ylabel="tasks")
        if c == "final_position_error_m" and "tolerance_m" in study.task:
            ax.axvline(study.task["tolerance_m"], color="k", ls="--", label="tolerance")
            ax.legend(fontsize=7)
        if c == "final_heading_error_deg" and "tolerance_deg" in study.task:
            ax.axvline(study.task["tolerance_deg"], color="k", ls="--", label="tolerance")
            ax.legend(fontsize=7)
    for ax in list(axes.flat)[len(outputs):]:
        ax.set_visible(False)
    fig.suptitle(f"{study.name}: {len(ok)} runs", fontsize=9)
    return [_save(fig, folder / "distributions.png")], lines


#: The speed modes whose commands are symmetric, and the yaw rate [deg/s] above which such a
#: run has broken its symmetry (a symmetric run yaws by rounding only, ~1e-7 deg/s): such a
#: design is left out of the best and the plots, as a sunk one is (docs/studies.md).
SYMMETRIC_MODES = ("counter_rotate", "counter_rotate_back", "co_rotate")
YAW_LIMIT_DEG_S = 1.0


def _sweep(study: Study, ok, folder: Path):
    import matplotlib.pyplot as plt

    report = study.report
    keys = [p.key for p in study.parameters]
    x = report.get("x", keys[0])
    group = report.get("group")
    outputs = _outputs(study, ok)
    sense, objective = (report.get("best") or f"max {outputs[0]}").split()
    better = (lambda s: s.idxmax()) if sense == "max" else (lambda s: s.idxmin())
    events = [c for c in ok.columns if c.endswith("events")]
    sunk = ok[events].apply(lambda r: any("sunk" in str(v) for v in r), axis=1) if events \
        else ok["task"] < 0
    yaws = [f"{m}_yaw_rate_deg_s" for m in SYMMETRIC_MODES if f"{m}_yaw_rate_deg_s" in ok]
    yawed = ((ok[yaws].abs() > YAW_LIMIT_DEG_S).any(axis=1) & ~sunk) if yaws \
        else ok["task"] < 0
    lines = []
    for mask, what in ((sunk, "sank (a unit at its radius, the run stopped)"),
                       (yawed, f"yawed in a symmetric run (above {YAW_LIMIT_DEG_S:g} deg/s: "
                               "the run broke its symmetry)")):
        if mask.any():
            counts = ok[mask].groupby([group, x] if group else [x]).size()
            lines += [f"{int(mask.sum())} designs {what} and are left out of the best and "
                      "the plots: " + ", ".join(f"{k} ({n})" for k, n in counts.items())
                      + ".", ""]
    ok = ok[~sunk & ~yawed]
    groups = sorted(ok[group].unique()) if group else [None]
    others = [k for k in keys if k != group]
    lines += [f"Best design per {group or 'study'} ({sense} {objective}):", "",
             "| " + " | ".join([group or "", *others, objective]) + " |",
             "|" + " --- |" * (len(others) + 2)]
    for g in groups:
        sub = ok if g is None else ok[ok[group] == g]
        if not len(sub):
            continue
        row = sub.loc[better(sub[objective])]
        lines.append(f"| {g if g is not None else ''} | "
                     + " | ".join(f"{row[k]:g}" if isinstance(row[k], float) else str(row[k])
                                  for k in others) + f" | {row[objective]:.4g} |")
    lines += ["", f"Best {x} per {group or 'study'}, the other parameters at their best "
              f"for each {x}:", ""]
    paths = []
    cols = 2
    rows = max(1, math.ceil(len(outputs) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(10, 3.2 * rows), squeeze=False)
    for g in groups:
        sub = ok if g is None else ok[ok[group] == g]
        if not len(sub):
            continue
        at_best = sub.loc[sub.groupby(x)[objective].apply(better).to_numpy()]
        lines.append(f"* {g}: {x} = {at_best.loc[better(at_best[objective]), x]:g} "
                     f"({objective} = " + ", ".join(f"{v:.4g} at {k:g}" for k, v in
                                                    zip(at_best[x], at_best[objective],
                                                        strict=True)) + ")")
        for ax, c in zip(axes.flat, outputs, strict=False):
            ax.plot(at_best[x], at_best[c], "o-", label=str(g) if g is not None else None)
            ax.set(xlabel=x, ylabel=c)
    for ax in list(axes.flat)[len(outputs):]:
        ax.set_visible(False)
    if group:
        axes.flat[0].legend(fontsize=7, title=group, title_fontsize=7)
    fig.suptitle(f"{study.name}: each point the design best in {objective} at that {x}",
                 fontsize=9)
    paths.append(_save(fig, folder / "sweep.png"))
    return paths, lines


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout(rect=(0, 0, 1, 0.96))
    try:
        return write_atomic(path, lambda f: fig.savefig(f, format="png", dpi=100))
    finally:
        plt.close(fig)
