"""``screw-rover sinkage``: the static sinkage of the vehicle against its load
(docs/rigs.md, "sinkage"); :func:`rover.rigs.sinkage_curve`."""

from __future__ import annotations

import argparse

from cli.args import add_scenario, in_chunks, output_file, print_json

HELP = "print the vehicle's static sinkage against its vertical load"


def parse_load(text: str) -> tuple[float, float, int]:
    """``START:STOP:COUNT`` [N] -> (start, stop, count); ValueError naming --load otherwise."""
    import math

    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--load must be START:STOP:COUNT [N], got {text!r}") from None
    if not (math.isfinite(start) and math.isfinite(stop) and 0.0 < start and 0.0 < stop):
        raise ValueError(f"--load START and STOP must be finite loads > 0 N, got {text!r}")
    if not 2 <= count <= 1000:
        raise ValueError(f"--load COUNT must be in [2, 1000], got {count}")
    return start, stop, count


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p, "the vehicle, soil and gravity of the rig")
    p.add_argument("--load", default=None, metavar="START:STOP:COUNT",
                   help="vertical load on the whole vehicle [N], shared equally by the two "
                        "units, START and STOP > 0, COUNT in [2, 1000] (default: a quarter to "
                        "twice the vehicle's weight, 8 loads)")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="also write the curve as a PNG figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def plot(curve, title: str):
    """Figure of the sinkage curve, with the vehicle's own weight marked."""
    from matplotlib.figure import Figure  # no pyplot: no backend is chosen or switched

    fig = Figure(figsize=(6.5, 4.5), layout="constrained")
    ax = fig.subplots()
    ax.plot(curve.load, curve.sinkage * 1e3, marker=".")
    ax.plot([curve.weight], [curve.weight_sinkage * 1e3], "o", color="tab:red",
            label=f"own weight: {curve.weight_sinkage * 1e3:.3g} mm")
    ax.set(xlabel="vertical load on the vehicle [N]", ylabel="static sinkage h [mm]",
           title=title)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left")
    return fig


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from rover.rigs import sinkage_curve
    from rover.scenario import resolve
    from systems.plots import save

    given = None if args.load is None else parse_load(args.load)
    out = None if args.plot is None else output_file("--plot", args.plot, (".png",))
    scenario = resolve(args.scenario)
    weight = scenario.vehicle.mass * scenario.gravity
    start, stop, count = given or (0.25 * weight, 2.0 * weight, 8)
    loads = np.linspace(start, stop, count)
    parts = in_chunks("sinkage", lambda w: sinkage_curve(scenario, w), loads, 20, "loads")
    h = np.concatenate([p.sinkage for p in parts])
    curve = type(parts[0])(load=loads, load_per_unit=0.5 * loads, sinkage=h,
                           weight=parts[0].weight, weight_sinkage=parts[0].weight_sinkage)
    if out is not None:
        save(plot(curve, f"static sinkage: {scenario.name}"), out)
    if args.json:
        print_json(args, {"scenario": scenario.name, "weight": curve.weight,
                          "weight_sinkage": curve.weight_sinkage, "load": loads.tolist(),
                          "load_per_unit": curve.load_per_unit.tolist(),
                          "sinkage": h.tolist()})
        return 0
    print(f"# static sinkage: {scenario.name}, weight {curve.weight:.4g} N sinks "
          f"{curve.weight_sinkage * 1e3:.3f} mm")
    print(f"{'load [N]':<10} {'per unit [N]':>12} {'h [mm]':>8}")
    for row in zip(loads, curve.load_per_unit, h, strict=True):
        print(f"{row[0]:<10.4g} {row[1]:12.4g} {row[2] * 1e3:8.3f}")
    return 0
