"""Settings that cannot lie: integrator settings outside the range measured accurate for
this model are warned about with the reason, and a run whose integration blows up says so
instead of reporting a physical event (benchmarks/integration_range.py)."""

from __future__ import annotations

import warnings

import pytest

from systems.simulation import InaccurateIntegration, Integration, simulate


@pytest.mark.parametrize("setting, name", [
    (dict(time_step=0.01), "time_step"),
    (dict(scheme="semi_explicit_euler", error_control=False, max_step=0.25), "max_step"),
    (dict(scheme="runge_kutta3", accuracy=0.1), "accuracy"),
    (dict(scheme="radau1", error_control=False, max_step=1.0), "max_step"),
])
def test_inaccurate_settings_are_warned_about_by_name(setting, name):
    with pytest.warns(InaccurateIntegration, match=f"Integration.{name} = .* is inaccurate"):
        Integration(**setting)


@pytest.mark.parametrize("setting", [
    dict(), dict(scheme="radau3", accuracy=1.0), dict(time_step=1e-3),
    dict(scheme="runge_kutta3", accuracy=1e-3),
    dict(scheme="semi_explicit_euler", error_control=False, max_step=1e-3),
])
def test_accurate_settings_pass_silently(setting):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Integration(**setting)


def test_a_blown_up_integration_is_reported_as_diverged_not_sunk():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", InaccurateIntegration)
        coarse = Integration(scheme="semi_explicit_euler", error_control=False, max_step=0.25)
    run = simulate((3.0, -3.0), 5.0, integration=coarse, log_period=0.25)
    kinds = [e.kind for e in run.events]
    assert kinds and kinds[-1] in ("diverged", "non_finite"), kinds
    assert "sunk" not in kinds, kinds
