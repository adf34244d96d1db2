"""The planner's model of a scenario, built on demand and kept in the disk cache.

:func:`planar_model` gives the :class:`planning.dynamics.PlanarRover` of a scenario: the
traction surrogate fitted to the full model (:func:`planning.fit_surrogate.fit`, checked
against it on fresh states: the largest force error, at most 3 % of the peak force, is
printed and stored with the fit) and its quasi-steady response
(:class:`planning.steady.SteadyMap`). Both are written to the disk cache of
:mod:`planning.compiled` under :meth:`rover.scenario.Scenario.physical_key` (the scenario's
physical content and the package version), so a second process, or a renamed copy of the
scenario, reads them back in milliseconds; within a process the model is built once per
physical content.
"""

from __future__ import annotations

import sys
import time
import warnings
from collections.abc import Callable
from dataclasses import replace

import numpy as np

from planning.compiled import cache_store, cache_verified
from planning.dynamics import PlanarRover
from planning.fit_surrogate import fit
from planning.steady import HEADINGS, SteadyMap
from planning.surrogate import Coefficients, Surrogate
from rover.files import cache_dir
from rover.scenario import Scenario, resolve
from rover.terrain import Terrain

_MODELS: dict[str, PlanarRover] = {}


def _stderr(line: str) -> None:
    print(f"[planner] {line}", file=sys.stderr, flush=True)


def planar_model(scenario: Scenario | str | None = None, *,
                 progress: Callable[[str], None] | None = _stderr) -> PlanarRover:
    """The planar model of ``scenario`` (a Scenario, preset name or path; default the
    prototype), fitted and tabulated on first use, then read from the disk cache.

    ``progress`` receives a line per build step (default: printed to stderr; None is
    silent); reading the cache prints nothing.
    """
    scenario = resolve(scenario)
    key = scenario.physical_key()
    if key in _MODELS:
        return _MODELS[key]
    if scenario.terrain.kind == "slope" and scenario.terrain.slope_deg > 0.0:
        # The surrogate and the steady map are the level ground's (the units' load is the
        # nominal weight share on any terrain); the slope adds gravity and its compliance
        # (planning.dynamics, docs/planner.md "On a slope").
        level = planar_model(replace(scenario, terrain=Terrain()), progress=progress)
        model = PlanarRover(scenario, level.surrogate, level.steady_map(),
                            compile=level.compile)
        file = cache_dir() / f"slope-{key}.npy"
        try:
            if not cache_verified(file):
                raise FileNotFoundError(file)
            model._gravity_map = SteadyMap(limit=scenario.vehicle.motor.max_speed,
                                           control=np.load(file, allow_pickle=False))
        except (OSError, ValueError):
            say = progress or (lambda _: None)
            tic = time.perf_counter()
            say(f"tabulating the steady response on the slope at {HEADINGS} headings")
            control = model.gravity_map().control
            cache_store(file, lambda f: np.save(f, control),
                        f"scenario {scenario.name!r}, physical key {key}")
            say(f"slope map of scenario {scenario.name!r} ready in "
                f"{time.perf_counter() - tic:.1f} s")
        _MODELS[key] = model
        return model
    say = progress or (lambda _: None)
    folder = cache_dir()
    coef_file = folder / f"surrogate-{key}.json"
    steady_file = folder / f"steady-{key}.npy"
    origin = f"scenario {scenario.name!r}, physical key {key}"
    tic = time.perf_counter()
    try:
        if not cache_verified(coef_file):
            raise FileNotFoundError(coef_file)
        coef = Coefficients.from_json(coef_file)
    except (OSError, ValueError, KeyError, TypeError):
        say(f"fitting the traction surrogate for scenario {scenario.name!r}")
        coef = fit(scenario, progress=say)
        error = coef.fidelity["max_force_error_fraction"]
        if error > coef.fidelity["tolerance"]:
            warnings.warn(f"scenario {scenario.name!r}: the surrogate's largest force error "
                          f"is {100 * error:.1f} % of the peak force, above the "
                          f"{100 * coef.fidelity['tolerance']:g} % tolerance", RuntimeWarning,
                          stacklevel=2)
        cache_store(coef_file, lambda f: f.write(coef.to_json_text().encode()), origin)
    try:
        if not cache_verified(steady_file):
            raise FileNotFoundError(steady_file)
        steady = SteadyMap(limit=scenario.vehicle.motor.max_speed,
                           control=np.load(steady_file, allow_pickle=False))
    except (OSError, ValueError):
        steady = None
    model = PlanarRover(scenario, Surrogate(coef), steady)
    if steady is None:
        say("tabulating the quasi-steady response")
        control = model.steady_map().control  # tabulated by the model
        cache_store(steady_file, lambda f: np.save(f, control), origin)
    if time.perf_counter() - tic > 0.5:
        say(f"model of scenario {scenario.name!r} ready in {time.perf_counter() - tic:.1f} s "
            f"(cached in {folder})")
    _MODELS[key] = model
    return model
