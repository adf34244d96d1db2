"""Parameter validation: a ValueError naming the field and its allowed range."""

import json
import math
import subprocess
import sys
from dataclasses import asdict

import numpy as np
import pytest

from rover.params import (
    SOILS,
    Interaction,
    Motor,
    Screw,
    Soil,
    Unit,
    Vehicle,
    check_range,
    soil,
)
from rover.scenario import resolve

PROTOTYPE = resolve("prototype").vehicle


def _vehicle_kwargs():
    v = PROTOTYPE
    return {"name": v.name, "body_mass": v.body_mass, "body_size": v.body_size,
            "body_inertia": v.body_inertia, "left": v.left, "right": v.right, "motor": v.motor}


@pytest.mark.parametrize(("cls", "kwargs", "field"), [
    (Screw, {"r1": 0.0}, "r1"),
    (Screw, {"r2": -0.01}, "r2"),
    (Screw, {"eta_deg": 90.0}, "eta_deg"),
    (Screw, {"eta_deg": math.nan}, "eta_deg"),
    (Screw, {"n_turns": 0}, "n_turns"),
    (Interaction, {"c3": 1.5}, "c3"),
    (Interaction, {"c4": -0.01}, "c4"),
    (Interaction, {"v_eps": 0.0}, "v_eps"),
    (Unit, {"mass": -1.0}, "mass"),
    (Unit, {"core_radius": 0.0}, "core_radius"),
    (Unit, {"blade_angle_deg": 90.0}, "blade_angle_deg"),
    (Motor, {"max_speed": 0.0}, "max_speed"),
    (Motor, {"torque_limit": math.nan}, "torque_limit"),
    (Motor, {"rotor_inertia": -1e-6}, "rotor_inertia"),
    (Vehicle, {"body_mass": -1.0}, "body_mass"),
    (Vehicle, {"body_size": (0.3, 0.0, 0.1)}, r"body_size\[1\]"),
])
def test_out_of_range_field_is_named_with_its_range(cls, kwargs, field):
    base = {Unit: lambda: asdict(PROTOTYPE.left), Motor: lambda: asdict(PROTOTYPE.motor),
            Vehicle: _vehicle_kwargs}.get(cls, dict)()
    with pytest.raises(ValueError, match=rf"^{cls.__name__}\.{field} must be in [\[(].*, got"):
        cls(**{**base, **kwargs})


def test_check_range_accepts_numpy_scalars_and_refuses_bool():
    assert check_range("Owner", "x", np.float32(0.5), 0.0, 1.0) == 0.5
    assert check_range("Owner", "x", np.int64(1), 0.0, 1.0) == 1.0
    assert isinstance(check_range("Owner", "x", np.float64(0.25), 0.0, 1.0), float)
    with pytest.raises(ValueError, match=r"^Owner\.x must be in \[0, 1\], got True$"):
        check_range("Owner", "x", True, 0.0, 1.0)
    with pytest.raises(ValueError, match=r"^Owner\.x must be in \(0, 1\), got 1\.0$"):
        check_range("Owner", "x", 1.0, 0.0, 1.0, lo_open=True, hi_open=True)


def test_vehicle_units_must_mirror_each_other():
    from dataclasses import replace
    with pytest.raises(ValueError, match=r"Vehicle\.right must be the mirror image"):
        Vehicle(**{**_vehicle_kwargs(), "right": replace(PROTOTYPE.right, mass=0.7)})
    with pytest.raises(ValueError, match=r"Vehicle\.right must be the mirror image"):
        Vehicle(**{**_vehicle_kwargs(), "right": replace(PROTOTYPE.right, hand="dextral")})
    assert PROTOTYPE.mass == pytest.approx(6.4)  # Section 2.2


def test_soil_validation_and_presets():
    with pytest.raises(ValueError, match=r"Soil\.phi_deg must be in \(0, 60\]"):
        Soil(n=1, k_c=0, k_phi=1e5, c=0, phi_deg=0, K=0.01)
    with pytest.raises(ValueError, match="hand"):
        Screw(hand="left")
    with pytest.raises(ValueError, match="soil must be one of"):
        soil("mud")
    assert len(SOILS) >= 5
    for preset in SOILS.values():
        assert preset.source  # every preset cites its source


def test_mirrored_screw_swaps_hand():
    assert Screw().mirrored().hand == "sinistral"
    assert Screw().mirrored().mirrored() == Screw()


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "cli", *args], capture_output=True,
                          text=True, timeout=60)


def test_traction_cli_json_has_equal_length_arrays():
    out = run_cli("traction", "--slip", "0:0.9:7", "--json")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert {len(data[k]) for k in ("slip", "Fx", "Fy", "sinkage")} == {7}
    assert data["sinkage"][0] == pytest.approx(0.01)  # h0, Eq. 27
    assert data["Fx"][-1] > data["Fx"][0]


@pytest.mark.parametrize("args", [
    ("--blade-angle-deg", "95"), ("--slip", "0:1"), ("--slip", "0:3:5"), ("--soil", "mud"),
    ("--c3", "x"), ("--variant", "exact"), ("--c4", "0.2"),
])
def test_traction_cli_bad_input_exits_2_with_one_line(args):
    out = run_cli("traction", *args)
    assert out.returncode == 2
    assert len(out.stderr.strip().splitlines()) == 1
    assert "Traceback" not in out.stderr


def test_multi_start_screw_and_soil_density():
    with pytest.raises(ValueError, match=r"^Screw\.starts must be an integer in \[1, 16\]"):
        Screw(starts=0)
    with pytest.raises(ValueError, match=r"^Screw\.starts must be an integer"):
        Screw(starts=True)
    two = Screw(starts=2)
    assert two.pitch == Screw().pitch and two.blade_spacing == pytest.approx(two.pitch / 2)
    with pytest.raises(ValueError, match=r"^Soil\.density must be in \(0, "):
        Soil(n=1, k_c=0, k_phi=1e5, c=0, phi_deg=30, K=0.01, density=0.0)
    assert SOILS["paper"].density == 1600.0  # the bulldozing unit weight is density x gravity
