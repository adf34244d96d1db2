"""Scenarios: the TOML round trip, bad files, the cache key, and the pipeline on other presets."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import pytest

import planning.build
from planning.build import planar_model
from planning.library import MANOEUVRES, manoeuvre, plan_manoeuvre
from rover import scenario as sc
from systems.closed_loop import run_closed_loop
from systems.simulation import mode_speeds, simulate


@pytest.mark.parametrize("name", sc.presets())
def test_round_trip_write_read_equal(name, tmp_path):
    original = sc.resolve(name)
    sc.dump(original, tmp_path / "s.toml")
    again = sc.load(tmp_path / "s.toml")
    assert again == original
    assert again.physical_key() == original.physical_key()


def test_presets_are_the_ones_the_issue_names():
    proto, lunar, large = (sc.resolve(n) for n in ("prototype", "lunar", "large"))
    assert sc.resolve(None) == proto
    assert proto.vehicle.mass == pytest.approx(6.4)  # Section 2.2
    assert proto.soil.name == "paper" and proto.gravity == pytest.approx(9.81)
    assert lunar.soil.name == "lunar_nominal" and lunar.gravity == pytest.approx(1.62)
    assert large.vehicle.mass >= 100 * proto.vehicle.mass
    assert large.vehicle.left.screw.r >= 8 * proto.vehicle.left.screw.r
    assert large.soil.name == "dry_sand"


def test_sources_name_the_file_the_soil_preset_and_defaults():
    lunar = sc.resolve("lunar")
    assert lunar.sources["vehicle.left.core_radius"].endswith("lunar.toml")
    assert lunar.sources["soil.k_phi"] == "soil preset 'lunar_nominal'"
    assert lunar.sources["interaction.c1"].startswith("default")


def test_soil_file_and_overrides(tmp_path):
    (tmp_path / "my_soil.toml").write_text(
        '[soil]\nn = 1.0\nk_c = 1000.0\nk_phi = 9e5\nc = 200.0\nphi_deg = 33.0\nK = 0.015\n'
        'density = 1500.0\nname = "mine"\nsource = "a plate test"\n')
    text = (sc.PRESET_DIR / "prototype.toml").read_text()
    text = text.replace('preset = "paper"  # Section 5.1', 'file = "my_soil.toml"\nc = 300.0')
    (tmp_path / "s.toml").write_text(text)
    s = sc.load(tmp_path / "s.toml")
    assert s.soil.k_phi == 9e5 and s.soil.c == 300.0 and s.soil.name == "mine"
    assert s.sources["soil.k_phi"].startswith("soil file")
    assert s.sources["soil.c"].endswith("s.toml")


def test_physical_key_ignores_names_and_follows_physics():
    proto = sc.resolve("prototype")
    renamed = dataclasses.replace(proto, name="other", description="same rover",
                                  vehicle=dataclasses.replace(proto.vehicle, name="x"))
    assert renamed.physical_key() == proto.physical_key()
    assert sc.with_soil(proto, k_phi=proto.soil.k_phi * 1.01).physical_key() \
        != proto.physical_key()
    assert dataclasses.replace(proto, gravity=9.8).physical_key() != proto.physical_key()


class _Fitted(Exception):
    pass


def test_planner_cache_reused_by_name_change_rebuilt_by_physics_change(monkeypatch):
    proto = sc.resolve("prototype")
    planar_model(proto)  # in the disk cache from here on

    def no_fit(*args, **kwargs):
        raise _Fitted

    monkeypatch.setattr(planning.build, "fit", no_fit)
    monkeypatch.setattr(planning.build, "_MODELS", {})  # a fresh process: disk cache only
    renamed = dataclasses.replace(proto, name="renamed")
    model = planar_model(renamed, progress=None)  # read from disk: no fit
    assert model.surrogate.coefficients.soil == proto.soil
    with pytest.raises(_Fitted):
        planar_model(sc.with_soil(proto, k_phi=0.9 * proto.soil.k_phi), progress=None)


def test_surrogate_fidelity_is_stored_and_within_three_percent():
    for name in ("prototype", "lunar"):
        fidelity = planar_model(name).surrogate.coefficients.fidelity
        assert fidelity["max_force_error_fraction"] <= 0.03
        assert fidelity["samples"] >= 1000


def _bad(tmp_path, old, new):
    text = (sc.PRESET_DIR / "prototype.toml").read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


@pytest.mark.parametrize(("case", "expect"), [
    (("gravity = 9.81", "gravity = = 9.81"), "malformed TOML"),
    (("hand = \"dextral\"", "hand = \"dextral\"\nradius = 1.0"),
     "unknown key 'vehicle.left.radius'"),
    (("mass = 0.6  #", "#"), "missing key 'vehicle.left.mass'"),
    (("body_mass = 5.2", "body_mass = \"heavy\""), r"vehicle.body_mass must be in \(0, 1e\+07\]"),
    (("max_speed = 6.0", "max_speed = -6.0"), r"vehicle.motor.max_speed must be in \(0, 1000\]"),
    (("preset = \"paper\"", "preset = \"mud\""), "soil.preset must be one of"),
    (("gravity = 9.81", "gravity = 0.0"), r"gravity must be in \(0, 100\]"),
])
def test_bad_scenario_file_one_line_naming_the_key_exit_2(tmp_path, case, expect):
    path = _bad(tmp_path, *case)
    out = subprocess.run([sys.executable, "-m", "cli", "scenario", "show", path],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in out.stderr
    assert __import__("re").search(expect, lines[0]), lines[0]


@pytest.mark.parametrize("arg", ["no_such_preset", "/nonexistent/s.toml"])
def test_unknown_preset_and_missing_file_exit_2(arg):
    out = subprocess.run([sys.executable, "-m", "cli", "simulate", "--mode", "co-rotate",
                          "--scenario", arg], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert ("preset" in out.stderr) or ("no such file" in out.stderr)


def test_scenario_show_json_has_every_value_with_its_source():
    out = subprocess.run([sys.executable, "-m", "cli", "scenario", "show", "large", "--json"],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)["values"]
    assert data["vehicle.left.blade_height"] == {"value": 0.1,
                                                 "source": str(sc.PRESET_DIR / "large.toml")}
    assert data["derived.total_mass"]["value"] == pytest.approx(700.0)


def test_mirror_image_units_are_required():
    proto = sc.resolve("prototype")
    v = proto.vehicle
    with pytest.raises(ValueError, match="mirror image"):
        dataclasses.replace(v, right=dataclasses.replace(v.right, core_radius=0.03))
    with pytest.raises(ValueError, match="mirror image"):
        dataclasses.replace(v, right=dataclasses.replace(v.right, hand="dextral"))


def test_limits_and_library_follow_the_vehicle_size():
    from planning.problem import Limits
    proto, large = sc.resolve("prototype").vehicle, sc.resolve("large").vehicle
    lp, ll = Limits.for_vehicle(proto), Limits.for_vehicle(large)
    assert lp.omega == 6.0 and lp.v_x == pytest.approx(0.06, rel=0.01)
    assert ll.omega == 3.0 and ll.v_x > 3 * lp.v_x  # not held to the prototype's 0.06 m/s
    goal, duration = manoeuvre("straight", large)
    assert goal[0] == pytest.approx(8.0) and duration == pytest.approx(80.0, rel=0.01)
    assert manoeuvre("straight", proto) == MANOEUVRES["straight"]


def test_large_vehicle_open_loop_behaviours():
    large = sc.resolve("large")
    fwd = simulate(mode_speeds("counter-rotate", large), 10.0, scenario=large)
    side = simulate(mode_speeds("co-rotate", large), 10.0, scenario=large)
    x, y, yaw = fwd.final_pose()
    assert 0.8 < x < 1.2 and abs(y) < 0.01 and abs(yaw) < 1.0  # 0.116 m/s ideal
    x, y, yaw = side.final_pose()
    assert y < -3.0 and abs(x) < 0.1 and abs(yaw) < 2.0  # rolls towards -y
    assert not fwd.events and not side.events


@pytest.mark.parametrize(("scenario", "name"), [("lunar", n) for n in MANOEUVRES] + [
    pytest.param("large", n, marks=pytest.mark.slow) for n in MANOEUVRES])
def test_library_tracked_on_other_scenarios(scenario, name):
    """Planned and tracked on the Moon and by the large vehicle: within 2 % of the planned
    path (or of the body length, for the turn in place, whose path is short) and 2 deg; on
    the prototype's body (lunar) also within 2 cm."""
    plan = plan_manoeuvre(name, scenario)
    assert plan.goal_reached
    m = run_closed_loop(plan, scenario=scenario).metrics()
    vehicle = sc.resolve(scenario).vehicle
    tolerance = 0.02 * max(plan.path_length(), vehicle.body_size[0])
    if vehicle.length_scale == 1.0:
        tolerance = min(tolerance, 0.02)
    assert m["final_position_error_m"] <= tolerance, m
    assert m["final_heading_error_deg"] <= 2.0, m
    assert not m["events"]


def test_world_mismatch_is_explicit():
    plan = plan_manoeuvre("straight", "lunar")
    with pytest.raises(ValueError, match="plan must be made for the scenario"):
        run_closed_loop(plan, scenario="prototype")
    soft = sc.with_soil(sc.resolve("lunar"), k_phi=0.75 * sc.resolve("lunar").soil.k_phi)
    m = run_closed_loop(plan, scenario="lunar", world=soft).metrics()
    assert m["final_position_error_m"] <= 0.02 and m["final_heading_error_deg"] <= 2.0
    assert math.isfinite(m["rms_path_error_m"])
