"""``screw-rover calibrate soil|traction``: parameters from measurements (docs/calibration.md)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cli.args import add_scenario, output_file, print_json

HELP = "fit soil parameters to plate and shear tests, or interaction coefficients to bench data"


def add_arguments(p: argparse.ArgumentParser) -> None:

    sub = p.add_subparsers(dest="target", required=True, parser_class=type(p))
    soil = sub.add_parser(
        "soil", help="Bekker and Mohr-Coulomb / Janosi-Hanamoto parameters from lab tests",
        description="Fit k_c, k_phi, n to plate load-sinkage curves (two or more plate sizes) "
                    "and c, phi, K to direct-shear curves (three or more normal stresses); "
                    "write a soil file that scenarios load (soil.file) and a PNG of each fit.")
    soil.add_argument("--plate", nargs="+", required=True, metavar="FILE",
                      help="plate tests, CSV with columns sinkage_m, load_N")
    soil.add_argument("--shear", nargs="+", required=True, metavar="FILE",
                      help="shear tests, CSV with columns shear_displacement_m, shear_stress_Pa")
    soil.add_argument("--tests", metavar="FILE", help="the tests' index (plate_width_m, "
                      "plate_area_m2, normal_stress_Pa, unit_weight_N_m3 per file; default "
                      "tests.csv beside the first plate file)")
    soil.add_argument("--density", type=float, metavar="KG_M3",
                      help="bulk density [kg/m^3] (default: the plate beds' unit weight / g)")
    soil.add_argument("--cohesion", type=float, metavar="PA",
                      help="hold the cohesion c [Pa] (e.g. 0 for a dry sand) and fit phi alone")
    soil.add_argument("--name", default="calibrated", help="the soil's name")
    soil.add_argument("--source", help="the data's citation (default: from SOURCE.md beside "
                      "the tests' index, else the file names)")
    soil.add_argument("--out", required=True, metavar="SOIL.toml",
                      help="the soil file; the plots go beside it as SOIL-*.png")
    soil.add_argument("--json", action="store_true", help="print the fit as one JSON object")

    trac = sub.add_parser(
        "traction", help="interaction coefficients from single-unit test-bench data",
        description="Fit the interaction coefficients (c1-c4, blade_shear_ratio, bulldozing) "
                    "that the bench data determines to the consistent model at its vertical "
                    "balance; report which it cannot determine; write the scenario with them.")
    trac.add_argument("--bench", required=True, metavar="FILE",
                      help="CSV with columns slip, screw_speed_rad_s, normal_load_N, thrust_N, "
                           "torque_N_m and optionally sinkage_m")
    add_scenario(trac, "the vehicle (its left unit is the bench's), soil and starting values")
    trac.add_argument("--parameters", default=None, metavar="NAME,...",
                      help="the coefficients to fit (default all: c1,c2,c3,c4,"
                           "blade_shear_ratio,bulldozing)")
    trac.add_argument("--out", required=True, metavar="SCENARIO.toml",
                      help="the scenario with the fitted coefficients; the plot goes beside it "
                           "as SCENARIO-bench.png")
    trac.add_argument("--json", action="store_true", help="print the fit as one JSON object")


def data_source(tests: Path) -> str:
    """The citation of a data set: its SOURCE.md's title, dataset and licence lines."""
    source = tests.with_name("SOURCE.md")
    if not source.is_file():
        return ""
    keep = []
    for line in source.read_text(encoding="utf-8").splitlines():
        if line.startswith("# Source:"):
            keep.append(line.removeprefix("# Source:").strip())
        elif line.startswith(("- Dataset:", "- Licence:")):
            keep.append(line.removeprefix("- ").strip())
    return "; ".join(keep)


def run(args: argparse.Namespace) -> int:
    return _soil(args) if args.target == "soil" else _traction(args)


def _soil(args: argparse.Namespace) -> int:
    import tomli_w

    from rover import calibration as cal
    from rover.files import write_atomic

    out = output_file("--out", args.out, (".toml",))
    tests_path = Path(args.tests) if args.tests else Path(args.plate[0]).with_name("tests.csv")
    tests = cal.read_tests(tests_path)
    plates = [cal.read_plate(f, tests) for f in args.plate]
    shears = [cal.read_shear(f, tests) for f in args.shear]
    names = ", ".join(Path(f).name for f in (*args.plate, *args.shear))
    source = args.source or data_source(tests_path) or f"calibrated from {names}"
    result = cal.calibrate_soil(plates, shears, density=args.density, cohesion=args.cohesion,
                                name=args.name, source=source)
    from systems.plots import soil_fit_figures

    content = cal.soil_file(result)
    content["calibration"]["data"] = names
    write_atomic(out, tomli_w.dumps(content))
    plots = soil_fit_figures(result, plates, shears, out.with_suffix(""))
    for warning in result.warnings:
        print(f"warning: {warning}", file=sys.stderr)
    if args.json:
        print_json(args, content | {"plots": [str(p) for p in plots]})
        return 0
    b, s = result.bekker, result.shear
    print(f"# soil {args.name!r} from {len(plates)} plate and {len(shears)} shear tests "
          f"-> {out}")
    print(f"{'parameter':<10} {'value':>12} {'95 % interval':>27}")
    for name, e in (("n", b.n), ("k_c", b.k_c), ("k_phi", b.k_phi), ("c", s.c),
                    ("phi_deg", s.phi_deg), ("K", s.K)):
        print(f"{name:<10} {e.value:12.4g}   [{e.low:11.4g}, {e.high:11.4g}]")
    print(f"density    {result.soil.density:12.4g}")
    print(f"Bekker residual RMS {b.residual_rms:.4g} Pa (largest {b.residual_max:.4g} Pa, "
          f"pressures up to {b.max_pressure:.4g} Pa); Mohr-Coulomb RMS "
          f"{s.mohr_coulomb_rms:.4g} Pa; Janosi-Hanamoto RMS {s.janosi_rms:.3f} of the peak")
    if s.K_w is not None:
        print(f"peak-residual (Wong): K_w = {s.K_w.value:.4g} m, K_r = {s.K_r.value:.3f} "
              f"(the curves drop by up to {100 * s.peak_drop:.0f} % after the peak)")
    print("plots: " + ", ".join(str(p) for p in plots))
    return 0


def _traction(args: argparse.Namespace) -> int:
    from dataclasses import replace

    from rover import calibration as cal
    from rover.scenario import dump, resolve

    out = output_file("--out", args.out, (".toml",))
    scenario = resolve(args.scenario)
    bench = cal.read_bench(args.bench)
    names = (tuple(args.parameters.split(",")) if args.parameters
             else tuple(cal.TRACTION_PARAMETERS))
    screw = scenario.vehicle.left.screw
    result = cal.calibrate_traction(bench, screw, scenario.soil, scenario.interaction,
                                    scenario.gravity, names)
    fitted = replace(scenario, name=f"{scenario.name}_calibrated", interaction=result.interaction,
                     description=f"{scenario.name} with interaction coefficients "
                                 f"{', '.join(result.estimates) or 'none'} fitted to "
                                 f"{Path(args.bench).name}")
    thrust, torque, sinkage = cal.bench_response(screw, scenario.soil, result.interaction,
                                                 scenario.gravity, bench.slip, bench.omega,
                                                 bench.load)
    measured = {"thrust [N]": bench.thrust, "torque [N m]": bench.torque}
    model = {"thrust [N]": thrust, "torque [N m]": torque}
    if bench.sinkage is not None:
        measured["sinkage [m]"], model["sinkage [m]"] = bench.sinkage, sinkage
    from systems.plots import traction_fit_figure

    plot = out.with_name(out.stem + "-bench.png")
    dump(fitted, out)
    traction_fit_figure(bench, measured, model, plot)
    report = result.report()
    if args.json:
        print_json(args, report | {"scenario": str(out), "plot": str(plot)})
        return 0
    print(f"# interaction of {scenario.name!r} from {result.rows} bench rows -> {out}")
    print(f"{'parameter':<18} {'value':>10} {'95 % interval':>25}")
    for name, e in result.estimates.items():
        print(f"{name:<18} {e.value:10.4g}   [{e.low:10.4g}, {e.high:10.4g}]")
    for name, why in result.undetermined.items():
        print(f"{name:<18} not determined: {why}")
    print("residual RMS: " + ", ".join(f"{k} {100 * v:.2f} %"
                                       for k, v in result.residual_rms.items()))
    print(f"plot: {plot}")
    return 0
