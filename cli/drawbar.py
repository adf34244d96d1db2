"""``screw-rover drawbar``: the vehicle's steady drawbar pull, torque, sinkage and tractive
efficiency against slip, driving straight (docs/rigs.md, "drawbar").

The slip is held by a speed constraint, v = v_ideal (1 - s); each unit at vertical balance
under half the weight (:func:`rover.rigs.drawbar_curve`).
"""

from __future__ import annotations

import argparse

from cli.args import add_scenario, in_chunks, output_file, print_json

HELP = ("print the vehicle's steady drawbar pull, motor torque, sinkage and tractive "
        "efficiency against slip (straight driving, slip held by the speed)")

CHUNK = 50  # slips evaluated per batch, between progress lines


def parse_slip(text: str) -> tuple[float, float, int]:
    """``START:STOP:COUNT`` -> (start, stop, count); ValueError naming --slip otherwise."""
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ValueError(f"--slip must be START:STOP:COUNT, got {text!r}") from None
    if not (0.0 <= start <= 1.0 and 0.0 <= stop <= 1.0):
        raise ValueError(f"--slip START and STOP must be in [0, 1] (driving), got {text!r}")
    if not 2 <= count <= 10_000:
        raise ValueError(f"--slip COUNT must be in [2, 10000], got {count}")
    return start, stop, count


def check_omega(value: float) -> float:
    """--omega in (0, 100] rad/s."""
    import math

    if not (math.isfinite(value) and 0.0 < value <= 100.0):
        raise ValueError(f"--omega must be a screw speed in (0, 100] rad/s, got {value}")
    return value


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_scenario(p, "the vehicle, soil and gravity of the rig")
    p.add_argument("--slip", default="0:1:11", metavar="START:STOP:COUNT",
                   help="slip sweep, START and STOP in [0, 1], COUNT in [2, 10000] "
                        "(default 0:1:11)")
    p.add_argument("--omega", type=float, default=3.0,
                   help="screw speed [rad/s], in (0, 100]; the units counter-rotate "
                        "(default 3)")
    p.add_argument("--plot", default=None, metavar="FILE.png",
                   help="also write the curves as a PNG figure")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def plot(curve, title: str):
    """Figure of the drawbar curve: pull / weight, torque, sinkage and efficiency."""
    from matplotlib.figure import Figure  # no pyplot: no backend is chosen or switched

    fig = Figure(figsize=(9, 6.5), layout="constrained")
    axes = fig.subplots(2, 2, sharex=True)
    s = curve.slip
    rows = ((axes[0, 0], curve.pull_ratio, "drawbar pull / weight [-]"),
            (axes[0, 1], curve.torque, "motor torque per unit [N m]"),
            (axes[1, 0], curve.sinkage * 1e3, "sinkage h [mm]"),
            (axes[1, 1], curve.efficiency, "tractive efficiency [-]"))
    for ax, y, label in rows:
        ax.plot(s, y, marker=".", label="blade tips" if ax is axes[1, 0] else None)
        ax.set(ylabel=label)
        ax.grid(True, alpha=0.3)
    axes[0, 0].axhspan(0.2, 0.55, color="tab:green", alpha=0.12,
                       label="screw vehicles on sand, s <= 0.4 (Villacres et al. 2023)")
    axes[0, 0].axhline(0.0, color="k", lw=0.6)
    axes[0, 0].legend(loc="lower right", fontsize="small")
    axes[1, 0].plot(s, curve.bearing_sinkage * 1e3, ls="--", label="below the trench floor")
    axes[1, 0].legend(loc="upper left", fontsize="small")
    for ax in axes[1]:
        ax.set(xlabel="slip s [-]")
    fig.suptitle(title)
    return fig


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from rover.rigs import drawbar_curve
    from rover.scenario import resolve
    from systems.plots import save

    start, stop, count = parse_slip(args.slip)
    omega = check_omega(args.omega)
    out = None if args.plot is None else output_file("--plot", args.plot, (".png",))
    scenario = resolve(args.scenario)
    slip = np.linspace(start, stop, count)
    parts = in_chunks("drawbar", lambda s: drawbar_curve(scenario, s, omega), slip, CHUNK,
                      "slips")
    fields = ("slip", "speed", "pull", "pull_ratio", "thrust", "bulldozing", "blade_drag",
              "torque", "power", "efficiency", "sinkage", "bearing_sinkage")
    table = {f: np.concatenate([getattr(p, f) for p in parts]) for f in fields}
    first = parts[0]
    if out is not None:
        curve = type(first)(**table, weight=first.weight, omega=first.omega,
                            v_ideal=first.v_ideal)
        save(plot(curve, f"drawbar rig: {scenario.name}, omega = {omega:g} rad/s, "
                         f"weight {first.weight:.4g} N"), out)
    if args.json:
        print_json(args, {"scenario": scenario.name, "weight": first.weight, "omega": omega,
                          "v_ideal": first.v_ideal,
                          **{f: table[f].tolist() for f in fields}})
        return 0
    print(f"# drawbar rig: {scenario.name}, weight {first.weight:.4g} N, omega = {omega:g} "
          f"rad/s, v_ideal = {first.v_ideal * 1e3:.4g} mm/s (slip held by the speed)")
    print(f"{'slip':<6} {'v [mm/s]':>9} {'pull [N]':>10} {'pull/W':>7} {'torque [N m]':>12} "
          f"{'h [mm]':>7} {'efficiency':>10}")
    for i in range(count):
        print(f"{table['slip'][i]:<6.3f} {table['speed'][i] * 1e3:9.3f} "
              f"{table['pull'][i]:10.4g} {table['pull_ratio'][i]:7.3f} "
              f"{table['torque'][i]:12.4g} {table['sinkage'][i] * 1e3:7.2f} "
              f"{table['efficiency'][i]:10.3f}")
    return 0
