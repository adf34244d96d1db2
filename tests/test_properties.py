"""Property-based checks of the public functions (hypothesis): for any input, either a
result that is finite and within physical bounds, or a ValueError naming the argument;
never another exception, a NaN or a silent clamp."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rover.params import PAPER_INTERACTION, PAPER_SCREW, PAPER_SOIL, Interaction, Screw
from rover.scenario import from_dict, resolve, to_dict
from rover.traction import paper_traction, screw_wrench, static_sinkage, traction_curve

SETTINGS = settings(max_examples=150, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
#: Any number a caller might pass: floats of every size and sign, NaN, inf, numpy scalars,
#: integers, and the bools that must be refused.
ANY_NUMBER = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3).map(np.float32), st.floats(-1e3, 1e3).map(np.float64),
    st.integers(-10**6, 10**6), st.integers(-100, 100).map(np.int64), st.booleans())
SMALL = st.floats(-2.0, 2.0, allow_nan=False)


def _value_error_or(fn, *args, **kwargs):
    try:
        return fn(*args, **kwargs)
    except ValueError as err:
        assert str(err), "a ValueError must say what is wrong"
        return None


@SETTINGS
@given(field=st.sampled_from(["r1", "r2", "n_turns", "eta_deg"]), value=ANY_NUMBER)
def test_screw_takes_numbers_and_refuses_the_rest(field, value):
    screw = _value_error_or(replace, PAPER_SCREW, **{field: value})
    if isinstance(value, (bool, np.bool_)):
        assert screw is None
    if screw is not None:
        assert math.isfinite(getattr(screw, field)) and screw.r > screw.r1 >= 1e-4


@SETTINGS
@given(field=st.sampled_from(["n", "k_c", "k_phi", "c", "phi_deg", "K", "density"]),
       value=ANY_NUMBER)
def test_soil_takes_numbers_and_refuses_the_rest(field, value):
    soil = _value_error_or(replace, PAPER_SOIL, **{field: value})
    if soil is not None:
        assert isinstance(getattr(soil, field), float) and math.isfinite(getattr(soil, field))
        assert not isinstance(value, (bool, np.bool_))


@SETTINGS
@given(v_x=SMALL, v_y=SMALL, v_z=SMALL, omega=st.floats(-20, 20),
       sinkage=st.floats(-0.05, 0.1), fraction=st.floats(-0.5, 1.5),
       poison=st.sampled_from([None, "v_x", "omega", "sinkage"]),
       bad=st.sampled_from([math.nan, math.inf, -math.inf]))
def test_screw_wrench_is_finite_and_physical_or_refuses(v_x, v_y, v_z, omega, sinkage,
                                                        fraction, poison, bad):
    state = dict(v_x=v_x, v_y=v_y, v_z=v_z, omega=omega, sinkage=sinkage)
    if poison:
        state[poison] = bad
    w = _value_error_or(screw_wrench, PAPER_SCREW, PAPER_SOIL, PAPER_INTERACTION, **state,
                        length_fraction=fraction)
    if poison or not 0.0 < fraction <= 1.0:
        assert w is None, (poison, fraction)
        return
    assert w is not None
    for name in ("fx", "fy", "fz", "mx", "my", "mz", "contact_area", "slip"):
        assert np.all(np.isfinite(getattr(w, name))), name
    # the soil pushes; it can pull a rising screw by its cohesion's shear at most. (Sunk
    # beyond its radius, the arc reaches over the axis and the soil there presses down:
    # h = 0.098 m, r = 0.05 m gives f_z = -9.9 N against the cohesion's -8.9 N.)
    if sinkage <= PAPER_SCREW.r:
        assert np.all(w.fz >= -PAPER_SOIL.c * w.contact_area - 1e-9)
    assert np.all(w.contact_area >= 0.0)
    assert np.all(np.abs(w.slip) <= 1.0)
    if sinkage <= 0.0:
        assert np.all(w.fz == 0.0) and np.all(w.contact_area == 0.0)  # airborne


@SETTINGS
@given(slip=st.lists(st.floats(-1.5, 1.5), min_size=1, max_size=5),
       omega=st.one_of(st.floats(-10, 10), st.just(0.0), st.just(math.nan)),
       variant=st.sampled_from(["paper", "consistent"]))
def test_traction_curve_is_finite_or_refuses(slip, omega, variant):
    inter = replace(PAPER_INTERACTION, c4=0.01)
    curve = _value_error_or(traction_curve, variant, PAPER_SCREW, PAPER_SOIL, inter, slip,
                            omega=omega)
    if not abs(omega) >= 1e-6 or not all(-1 <= s <= 1 for s in slip):
        assert curve is None, (slip, omega)
        return
    assert curve is not None
    for name in ("Fx", "Fy", "sinkage"):
        assert np.all(np.isfinite(getattr(curve, name)))


@SETTINGS
@given(load=st.one_of(st.floats(-10, 1e5), st.just(math.nan)),
       r1=st.floats(1e-4, 0.1), r2=st.floats(1e-4, 0.1), n=st.floats(0.1, 3.0),
       k_phi=st.floats(1.0, 1e8))
def test_static_sinkage_within_the_radius_or_refuses(load, r1, r2, n, k_phi):
    screw = Screw(r1=r1, r2=r2)
    soil = replace(PAPER_SOIL, n=n, k_phi=k_phi)
    h = _value_error_or(static_sinkage, screw, soil, PAPER_INTERACTION, load)
    if not load > 0.0:
        assert h is None
    if h is not None:
        assert 0.0 < h <= screw.r


@SETTINGS
@given(r1=st.floats(1e-4, 10.0), r2=st.floats(1e-4, 10.0), eta=st.floats(1e-3, 89.999),
       turns=st.floats(1e-3, 1000.0), starts=st.integers(1, 16),
       c3=st.floats(0.0, 1.0), K=st.floats(1e-9, 1.0))
def test_tiny_and_huge_legal_parameters_give_finite_wrenches(r1, r2, eta, turns, starts,
                                                             c3, K):
    screw = Screw(r1=r1, r2=r2, eta_deg=eta, n_turns=turns, starts=starts)
    soil = replace(PAPER_SOIL, K=K)
    inter = Interaction(c3=c3)
    w = _value_error_or(screw_wrench, screw, soil, inter, 0.01, 0.0, 0.0, 2.0, 0.5 * screw.r)
    if w is not None:
        assert np.all(np.isfinite(w.fx)) and np.all(np.isfinite(w.fz))
    p = _value_error_or(paper_traction, screw, soil, inter, [0.0, 0.5])
    if p is not None:
        assert np.all(np.isfinite(p.Fx))


@SETTINGS
@given(path=st.sampled_from([("gravity",), ("vehicle", "body_mass"), ("soil", "k_phi"),
                             ("vehicle", "left", "blade_height"), ("vehicle", "motor", "gain"),
                             ("interaction", "c1"), ("vehicle", "body_size")]),
       value=st.one_of(ANY_NUMBER, st.text(max_size=3), st.lists(st.floats(), max_size=4)))
def test_scenario_values_are_checked(path, value):
    data = to_dict(resolve("prototype"))
    table = data
    for key in path[:-1]:
        table = table[key]
    table[path[-1]] = value
    if path[1:2] == ("left",):
        data["vehicle"]["right"][path[-1]] = value  # keep the mirror image
    scenario = _value_error_or(from_dict, data)
    if scenario is not None:
        assert scenario.vehicle.mass > 0 and math.isfinite(scenario.gravity)


@pytest.mark.parametrize("content", [b"", b"{", b"PK\x03\x04garbage", b'{"t": [0, 1]}',
                                     b'{"success": true}', b"\x00" * 64])
@pytest.mark.parametrize("suffix", [".json", ".npz"])
def test_damaged_plan_files_are_refused_on_load(tmp_path, content, suffix):
    from planning.result import PlanResult

    path = tmp_path / f"plan{suffix}"
    path.write_bytes(content)
    with pytest.raises(ValueError, match="plan file"):
        PlanResult.load(path)
