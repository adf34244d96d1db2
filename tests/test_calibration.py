"""Calibration from measurements (rover/calibration.py, docs/calibration.md).

The soil data is the RS dense set in data/soil-tests/rs-dense: Terramechanics Reference Data
v1.0.0 (D. Negrut, R. Serban, SBEL, University of Wisconsin-Madison), DOI
10.5281/zenodo.24477009, records b68-lpt-023/024/025/027 and b68-ds-fc-1c-n294 ... n3520, from
Bendix Corporation, LM Soil Mechanics Study, AM-68-1 (1968); CC BY 4.0. The traction checks
use bench data made by the model itself with 5 % noise, whose true coefficients are known.
"""

from __future__ import annotations

import json
import math
import shutil
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from cli import main
from rover import calibration as cal
from rover.scenario import from_dict, resolve, to_dict
from rover.traction import balanced_wrench, static_sinkage

DATA = Path(__file__).resolve().parents[1] / "data" / "soil-tests" / "rs-dense"
PLATES = sorted(DATA.glob("plate_*.csv"))
SHEARS = sorted(DATA.glob("shear_*.csv"))


@pytest.fixture(scope="module")
def fitted():
    tests = cal.read_tests(DATA / "tests.csv")
    plates = [cal.read_plate(f, tests) for f in PLATES]
    shears = [cal.read_shear(f, tests) for f in SHEARS]
    return cal.calibrate_soil(plates, shears, name="rs_dense"), plates, shears


def test_shared_data_fit_is_plausible_for_a_dense_granular_soil(fitted):
    result, plates, _ = fitted
    soil, b, s = result.soil, result.bekker, result.shear
    # Plausible ranges for dense granular soils (Wong 2008, Table 2.3: sands n 0.7-1.1,
    # k_phi 1.5e6-5.3e6; dense sand phi 35-50 deg); K of a direct-shear box is mm-scale.
    assert 0.4 <= soil.n <= 1.2
    assert 1e5 <= soil.k_phi <= 1e8 and soil.k_c > 0.0
    assert 35.0 <= soil.phi_deg <= 55.0
    assert 1e-4 <= soil.K <= 5e-3
    assert 700.0 <= soil.density <= 900.0  # 50.6-51.6 pcf beds = 810-827 kg/m^3
    # every parameter has an interval around its value, and the intervals are reported
    for e in (b.n, b.k_c, b.k_phi, s.c, s.phi_deg, s.K):
        assert e.low < e.value < e.high and e.stderr > 0.0
    assert b.n.high - b.n.low < 0.2  # n is well determined, k_c least (one 2 in plate)
    assert (b.k_c.high - b.k_c.low) / b.k_c.value > (b.k_phi.high - b.k_phi.low) / b.k_phi.value
    # residuals: the Bekker curve within 10 % RMS of the peak pressure, the peaks within
    # 10 % of their largest about the Mohr-Coulomb line, J-H within 8 % of each peak
    assert b.residual_rms < 0.10 * b.max_pressure
    assert s.mohr_coulomb_rms < 0.10 * s.peaks[:, 1].max()
    assert s.janosi_rms < 0.08
    # only points before bearing failure: the 4 in plates flatten near 20-25 mm, the 2 in
    # plate peaks at 9.2 mm and drops
    assert {p.name: p.sinkage[b.kept[p.name] - 1] for p in plates} == pytest.approx(
        {"b68-lpt-023": 0.0247, "b68-lpt-024": 0.0226, "b68-lpt-025": 0.0229,
         "b68-lpt-027": 0.0092}, abs=5e-4)
    # the curves peak and drop, so the peak-residual law is fitted and reported
    assert s.peak_drop > 0.2 and s.K_w is not None and 0.5 < s.K_r.value < 1.0
    assert any(w.startswith("c:") for w in result.warnings)  # the curved envelope


def test_fit_does_not_depend_on_file_order(fitted):
    result, plates, shears = fitted
    other = cal.calibrate_soil(plates[::-1], shears[::-1], name="rs_dense").soil
    for key in ("n", "k_c", "k_phi", "c", "phi_deg", "K"):
        assert getattr(other, key) == pytest.approx(getattr(result.soil, key), rel=1e-6)


def test_cohesion_can_be_held(fitted):
    _, plates, shears = fitted
    free = cal.fit_shear(shears)
    held = cal.fit_shear(shears, cohesion=0.0)
    assert held.c.value == 0.0 and held.phi_deg.value > free.phi_deg.value
    assert held.mohr_coulomb_rms > free.mohr_coulomb_rms  # the line through 0 fits worse


def test_command_writes_a_soil_file_that_a_scenario_loads(tmp_path):
    out = tmp_path / "rs.toml"
    assert main(["calibrate", "soil", "--plate", *map(str, PLATES), "--shear",
                 *map(str, SHEARS), "--name", "rs_dense", "--out", str(out)]) == 0
    for suffix in ("plates", "shear", "mohr-coulomb"):
        png = tmp_path / f"rs-{suffix}.png"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    data = to_dict(resolve("prototype"))
    data["soil"] = {"file": str(out)}
    scenario = from_dict(data)
    assert scenario.soil.name == "rs_dense"
    assert "zenodo.24477009" in scenario.soil.source  # the data's citation travels with it


def test_calibrated_soil_on_the_prototype(fitted):
    """The prototype on the dense scoria: it sinks far less than on the paper's soil and
    pulls more; its 1 N m motors cannot turn its screws against the load torque."""
    soil = fitted[0].soil
    paper = resolve("prototype")
    rs = replace(paper, soil=soil)
    screw, load = paper.vehicle.left.screw, paper.weight_per_unit
    h_paper = static_sinkage(screw, paper.soil, paper.interaction, load)
    h_rs = static_sinkage(screw, soil, paper.interaction, load)
    assert 0.0 < h_rs < 0.1 * h_paper  # 0.27 mm against 8.7 mm

    def pull(sc):  # drawbar pull of the two units over the weight, slip 0.2, 6 rad/s
        v = screw.pitch * 6.0 / (2 * math.pi) * (1 - 0.2)
        w = balanced_wrench(screw, sc.soil, sc.interaction, load, sc.gravity, v, 0.0, 6.0)
        return float(w.fx) / load, float(-w.mx)

    (dp_paper, _), (dp_rs, torque_rs) = pull(paper), pull(rs)
    assert 0.1 < dp_paper < dp_rs
    assert torque_rs > paper.vehicle.motor.torque_limit  # hence the stronger motor below


@pytest.mark.slow
def test_closed_loop_straight_on_the_calibrated_soil(fitted):
    from planning.library import plan_manoeuvre
    from systems.closed_loop import run_closed_loop

    paper = resolve("prototype")
    motor = replace(paper.vehicle.motor, torque_limit=3.0)  # 1 N m stalls on this soil
    scenario = replace(paper, name="prototype_rs_dense", soil=fitted[0].soil,
                       vehicle=replace(paper.vehicle, motor=motor))
    result = run_closed_loop(plan_manoeuvre("straight", scenario=scenario), scenario=scenario)
    m = result.metrics()
    assert m["final_position_error_m"] <= 0.02, m
    assert m["final_heading_error_deg"] <= 2.0, m


# --- bad data: a clear error naming what cannot be identified --------------------------------


def _copy(tmp_path, files):
    for f in (*files, DATA / "tests.csv"):
        shutil.copy(f, tmp_path / f.name)
    return [tmp_path / f.name for f in files]


def test_one_plate_size_cannot_separate_k_c_and_k_phi(fitted):
    _, plates, _ = fitted
    with pytest.raises(ValueError, match="k_c and k_phi are not separable"):
        cal.fit_bekker([p for p in plates if p.width > 0.03])


def test_fewer_than_three_normal_stresses(fitted):
    with pytest.raises(ValueError, match="c and phi_deg need shear tests at three"):
        cal.fit_shear(fitted[2][:2])


@pytest.mark.parametrize("edit, message", [
    (lambda rows: [rows[0], *(f"{float(z) * 1e3},{w}" for z, w in
                              (r.split(",") for r in rows[1:]))], "millimetres"),
    (lambda rows: ["depth,load_N", *rows[1:]], "missing column"),
    (lambda rows: [rows[0], rows[1], "-0.002,400", *rows[3:]], "row 3, column sinkage_m"),
    (lambda rows: [rows[0], rows[1], "nan,400", *rows[3:]], "finite"),
    (lambda rows: [rows[0], *(f"{r.split(',')[0]},{1000 - i}" for i, r in
                              enumerate(rows[1:]))], "never rises"),
])
def test_bad_plate_files_are_refused_by_name(tmp_path, edit, message):
    (path,) = _copy(tmp_path, PLATES[:1])
    path.write_text("\n".join(edit(path.read_text().splitlines())) + "\n")
    tests = cal.read_tests(tmp_path / "tests.csv")
    with pytest.raises(ValueError, match=message):
        cal.read_plate(path, tests)


def test_shear_stress_in_kilopascals_is_refused(tmp_path):
    (path,) = _copy(tmp_path, SHEARS[:1])
    rows = path.read_text().splitlines()
    path.write_text("\n".join([rows[0], *(f"{j},{float(t) / 1e3}" for j, t in
                                          (r.split(",") for r in rows[1:]))]) + "\n")
    with pytest.raises(ValueError, match="Pa \\(not kPa\\)"):
        cal.read_shear(path, cal.read_tests(tmp_path / "tests.csv"))


def test_command_line_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "soil.toml"
    plates = [str(p) for p in PLATES if "027" not in p.name]  # the 4 in plates only
    code = main(["calibrate", "soil", "--plate", *plates, "--tests", str(DATA / "tests.csv"),
                 "--shear", *map(str, SHEARS), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "k_c and k_phi" in err and len(err.strip().splitlines()) == 1
    assert not any(tmp_path.iterdir())
    code = main(["calibrate", "soil", "--plate", *map(str, PLATES), "--shear",
                 *map(str, SHEARS), "--out", str(tmp_path / "missing" / "soil.toml")])
    assert code == 2 and "no such folder" in capsys.readouterr().err


# --- traction ----------------------------------------------------------------------------------

TRUE = resolve("prototype").interaction
START = replace(TRUE, c1=0.3, c2=0.25, c3=0.3, c4=0.02, blade_shear_ratio=0.4, bulldozing=1.5)
SLIPS = np.linspace(0.05, 0.8, 8)


def _bench(seed, slip=SLIPS, **kw):
    sc = resolve("prototype")
    load = sc.weight_per_unit
    args = dict(omega=[2.0, 6.0], load=[0.7 * load, load, 1.3 * load]) | kw
    return cal.synthetic_bench(sc.vehicle.left.screw, sc.soil, TRUE, sc.gravity, slip,
                               noise=0.05, seed=seed, **args)


def _calibrate(bench):
    sc = resolve("prototype")
    return cal.calibrate_traction(bench, sc.vehicle.left.screw, sc.soil, START, sc.gravity)


def test_traction_recovers_the_coefficients_and_predicts_held_out_slips():
    """One noise draw: every estimate within 3 standard errors of the truth. (Six 95 %
    intervals all hold the truth of one draw in 0.95^6 = 74 % of draws, 15 of 20 seeds
    measured, so that is not checked on one draw; seed 0 has blade_shear_ratio 0.623 +-
    0.010 against 0.6, 2.3 standard errors. The intervals' coverage is checked over 20
    seeds below; over them the errors are unbiased, mean -0.05 to 0.17 standard errors.)"""
    held_out = np.array([0.3, 0.6])
    result = _calibrate(_bench(0, slip=np.setdiff1d(np.round(SLIPS, 6), [0.3, 0.6])))
    assert not result.undetermined
    for name, e in result.estimates.items():
        assert abs(e.value - getattr(TRUE, name)) <= 3.0 * e.stderr, (name, e)
    assert all(0.03 < r < 0.07 for r in result.residual_rms.values())  # the 5 % noise
    sc = resolve("prototype")
    truth = cal.bench_response(sc.vehicle.left.screw, sc.soil, TRUE, sc.gravity, held_out,
                               [6.0, 6.0], [sc.weight_per_unit] * 2)
    predicted = cal.bench_response(sc.vehicle.left.screw, sc.soil, result.interaction,
                                   sc.gravity, held_out, [6.0, 6.0], [sc.weight_per_unit] * 2)
    for t, p in zip(truth, predicted, strict=True):
        assert np.all(np.abs(p - t) <= 0.05 * np.abs(t)), (t, p)


@pytest.mark.parametrize("bench, blind", [
    # One slip: theta_m = (c1 + c2 s) theta_f makes c1 and c2 one number (at every screw
    # speed the same blade slip, 0.3, the regularisation being exact there); which of the
    # two is dropped first is the noise's choice (seed 1: c1 at 2.6 times its range, then
    # c2; with the former biased regularisation c2 at 1.56, then c1).
    (dict(slip=[0.3]), ("c1", "c2")),
    (dict(sinkage=False), ("c4",)),  # the trench is seen in the sinkage only
])
def test_traction_reports_what_the_data_cannot_see(bench, blind):
    result = _calibrate(_bench(1, **bench))
    first = next(iter(result.undetermined))  # the first dropped
    assert first in blind, result.undetermined
    assert getattr(result.interaction, first) == getattr(START, first)  # held, not fitted


@pytest.mark.slow
def test_traction_intervals_cover_the_truth_over_20_seeds():
    inside = dict.fromkeys(cal.TRACTION_PARAMETERS, 0)
    for seed in range(20):
        result = _calibrate(_bench(seed))
        assert not result.undetermined
        for name, e in result.estimates.items():
            inside[name] += e.low <= getattr(TRUE, name) <= e.high
    assert min(inside.values()) >= 18, inside


def test_traction_command_writes_the_fitted_scenario(tmp_path, capsys):
    bench = _bench(2)
    path = tmp_path / "bench.csv"
    rows = np.column_stack([bench.slip, bench.omega, bench.load, bench.thrust, bench.torque,
                            bench.sinkage])
    np.savetxt(path, rows, delimiter=",", header=",".join((*cal.BENCH_COLUMNS, "sinkage_m")),
               comments="")
    out = tmp_path / "fitted.toml"
    assert main(["calibrate", "traction", "--bench", str(path), "--out", str(out),
                 "--parameters", "c1,c2,c4,blade_shear_ratio", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert set(report["determined"]) == {"c1", "c2", "c4", "blade_shear_ratio"}
    fitted = resolve(str(out))
    assert fitted.interaction.c4 == pytest.approx(report["determined"]["c4"]["value"])
    assert (tmp_path / "fitted-bench.png").stat().st_size > 0
    assert main(["calibrate", "traction", "--bench", str(path), "--out", str(out),
                 "--parameters", "c9"]) == 2
