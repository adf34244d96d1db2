"""Study files: a scenario, the parameters to vary, the task, the report (docs/studies.md).

:func:`load` reads and validates a study file completely, so that a bad one fails before any
task starts, with one line naming the key; :meth:`Study.tasks` expands it into the tasks'
parameter values (a grid, or random samples from a seeded generator: the same file gives the
same tasks); :func:`apply` makes the scenario of one task.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from rover.params import SOILS
from rover.scenario import Scenario, from_dict, resolve, to_dict

TASKS = ("open_loop", "closed_loop", "calibration")
DISTRIBUTIONS = ("uniform", "normal", "lognormal")
REPORTS = ("monte_carlo", "sweep")
#: Keys that are not a scenario value: ``soil.preset`` (a soil preset's name, applied before
#: the other soil keys), ``unit.<key>`` (both units, which are mirror images) and
#: ``unit.outer_radius`` (core radius + blade height, applied last by moving the core radius).
SPECIAL = ("soil.preset", "unit.outer_radius")
MAX_TASKS = 1_000_000
#: The numeric columns each task kind records (open_loop: per mode, as ``<mode>_<name>``).
OPEN_LOOP_OUTPUTS = ("speed_x_m_s", "speed_y_m_s", "yaw_rate_deg_s", "mean_abs_slip",
                     "peak_sinkage_m", "energy_J", "cost_of_transport")
CLOSED_LOOP_OUTPUTS = ("final_position_error_m", "final_heading_error_deg", "rms_path_error_m",
                       "peak_sinkage_m", "energy_J", "corrections")


def outputs(task: dict) -> list[str]:
    """The numeric result columns of a task (calibration: per fitted coefficient)."""
    if task["kind"] == "open_loop":
        return [f"{m.replace('-', '_')}_{o}" for m in task["modes"] for o in OPEN_LOOP_OUTPUTS]
    if task["kind"] == "closed_loop":
        return list(CLOSED_LOOP_OUTPUTS)
    return [f"{p}_{o}" for p in task["fit"] for o in ("fitted", "error")]


def _fail(message: str):
    raise ValueError(message)


@dataclass(frozen=True)
class Parameter:
    """One varied parameter: grid values, or a distribution."""

    key: str
    values: tuple = ()  # grid
    distribution: str = ""  # random: uniform (low, high), normal (mean, std),
    #                         lognormal (median, sigma of the log)
    a: float = math.nan
    b: float = math.nan

    def sample(self, rng: np.random.Generator, n: int) -> np.ndarray:
        if self.distribution == "uniform":
            return rng.uniform(self.a, self.b, n)
        if self.distribution == "normal":
            return rng.normal(self.a, self.b, n)
        return self.a * np.exp(self.b * rng.standard_normal(n))


@dataclass(frozen=True)
class Study:
    """A validated study file."""

    name: str
    scenario: Scenario
    task: dict  # kind and its options, defaults filled in
    method: str  # "grid" or "random"
    parameters: tuple[Parameter, ...]
    samples: int = 0
    seed: int = 0
    report: dict = field(default_factory=dict)
    description: str = ""
    source: str = ""  # the file

    def tasks(self) -> list[dict]:
        """Each task's parameter values ``{key: value}``, in task order."""
        keys = [p.key for p in self.parameters]
        if self.method == "grid":
            return [dict(zip(keys, combo, strict=True))
                    for combo in itertools.product(*(p.values for p in self.parameters))]
        rng = np.random.default_rng(self.seed)
        columns = [p.sample(rng, self.samples) for p in self.parameters]
        return [{k: float(c[i]) for k, c in zip(keys, columns, strict=True)}
                for i in range(self.samples)]

    def digest(self) -> str:
        """A hash of what the study computes (to refuse resuming another study's results)."""
        content = {"scenario": to_dict(self.scenario), "task": self.task, "method": self.method,
                   "parameters": [vars(p) for p in self.parameters], "samples": self.samples,
                   "seed": self.seed}
        return hashlib.sha256(json.dumps(content, sort_keys=True, default=str).encode()
                              ).hexdigest()[:16]


def load(path: str | Path) -> Study:
    """Read and validate a study file; ``ValueError`` with one line naming the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (FileNotFoundError, IsADirectoryError):
        raise ValueError(f"{path}: no such study file") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as err:
        raise ValueError(f"{path}: malformed TOML: {err}") from None
    try:
        return _study(data, path)
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def _keys(table: dict, allowed: tuple, where: str) -> None:
    for key in table:
        if key not in allowed:
            _fail(f"unknown key '{where}{key}' (allowed: {', '.join(allowed)})")


def _study(data: dict, path: Path) -> Study:
    _keys(data, ("name", "description", "scenario", "task", "sampling", "parameters",
                 "report"), "")
    for key in ("name", "scenario", "task", "sampling", "parameters"):
        if key not in data:
            _fail(f"missing key '{key}' (docs/studies.md)")
    target = data["scenario"]
    local = path.parent / str(target)
    scenario = resolve(str(local) if str(target).endswith(".toml") else target)
    task = _task(data["task"], scenario)
    sampling = data["sampling"]
    _keys(sampling, ("method", "samples", "seed"), "sampling.")
    method = sampling.get("method")
    if method not in ("grid", "random"):
        _fail(f"sampling.method must be 'grid' or 'random', got {method!r}")
    samples, seed = sampling.get("samples", 0), sampling.get("seed", 0)
    if method == "random":
        if not isinstance(samples, int) or not 1 <= samples <= MAX_TASKS:
            _fail(f"sampling.samples must be an integer in [1, {MAX_TASKS}], got {samples!r}")
        if not isinstance(seed, int) or seed < 0:
            _fail(f"sampling.seed must be an integer >= 0, got {seed!r}")
    elif "samples" in sampling:
        _fail("sampling.samples is for method = 'random'; a grid has one task per point")
    table = data["parameters"]
    if not isinstance(table, dict) or not table:
        _fail("parameters must name at least one parameter")
    nominal = _flat(to_dict(scenario))
    parameters = tuple(_parameter(k, v, method, nominal) for k, v in table.items())
    if method == "grid" and math.prod(len(p.values) for p in parameters) > MAX_TASKS:
        _fail(f"the grid has more than {MAX_TASKS} points")
    report = data.get("report", {"kind": "monte_carlo" if method == "random" else "sweep"})
    _keys(report, ("kind", "x", "group", "best", "outputs"), "report.")
    if report.get("kind") not in REPORTS:
        _fail(f"report.kind must be one of {', '.join(REPORTS)}, got {report.get('kind')!r}")
    keys = [p.key for p in parameters]
    for k in ("x", "group"):
        if k in report and report[k] not in keys:
            _fail(f"report.{k} must be one of the parameters ({', '.join(keys)}), "
                  f"got {report[k]!r}")
    known = outputs(task)
    for column in report.get("outputs", []):
        if column not in known:
            _fail(f"report.outputs: unknown column {column!r} (this task records "
                  f"{', '.join(known)})")
    if "best" in report:
        sense, _, column = str(report["best"]).partition(" ")
        if sense not in ("max", "min") or column not in known:
            _fail(f"report.best must be 'max COLUMN' or 'min COLUMN' with a column of "
                  f"{', '.join(known)}, got {report['best']!r}")
    return Study(name=str(data["name"]), scenario=scenario, task=task, method=method,
                 parameters=parameters, samples=samples if method == "random" else 0,
                 seed=seed, report=report, description=str(data.get("description", "")),
                 source=str(path))


def _task(table: dict, scenario: Scenario) -> dict:
    from planning.library import MANOEUVRES
    from systems.simulation import MAX_DURATION, SPEED_MODES

    kind = table.get("kind")
    if kind == "open_loop":
        _keys(table, ("kind", "modes", "duration"), "task.")
        modes = table.get("modes", ["counter-rotate"])
        if not isinstance(modes, list) or not modes or any(m not in SPEED_MODES for m in modes):
            _fail(f"task.modes must be a list of speed modes ({', '.join(SPEED_MODES)}), "
                  f"got {modes!r}")
        duration = table.get("duration", 20.0)
        if isinstance(duration, bool) or not isinstance(duration, (int, float)) \
                or not 0.0 < duration <= MAX_DURATION:
            _fail(f"task.duration must be a number in (0, {MAX_DURATION:g}] s, got "
                  f"{duration!r}")
        return {"kind": kind, "modes": modes, "duration": float(duration)}
    if kind == "closed_loop":
        _keys(table, ("kind", "manoeuvre", "tolerance_m", "tolerance_deg"), "task.")
        name = table.get("manoeuvre")
        if name not in MANOEUVRES:
            _fail(f"task.manoeuvre must be one of {', '.join(MANOEUVRES)}, got {name!r}")
        out = {"kind": kind, "manoeuvre": name}
        for key, default in (("tolerance_m", 0.02), ("tolerance_deg", 2.0)):
            value = table.get(key, default)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or value <= 0:
                _fail(f"task.{key} must be a number > 0, got {value!r}")
            out[key] = float(value)
        return out
    if kind == "calibration":
        from rover.calibration import TRACTION_PARAMETERS

        _keys(table, ("kind", "noise", "slips", "speeds", "loads", "fit"), "task.")
        out = {"kind": kind, "noise": table.get("noise", 0.05),
               "slips": table.get("slips", [0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.8]),
               "speeds": table.get("speeds", [1 / 3, 1.0]),
               "loads": table.get("loads", [0.7, 1.0, 1.3]),
               "fit": table.get("fit", list(TRACTION_PARAMETERS))}
        if isinstance(out["noise"], bool) or not isinstance(out["noise"], (int, float)) \
                or not 0.0 <= out["noise"] <= 0.5:
            _fail(f"task.noise must be a fraction in [0, 0.5], got {out['noise']!r}")
        for key, lo, hi in (("slips", 0.0, 0.99), ("speeds", 0.0, 1.0), ("loads", 0.0, 10.0)):
            v = out[key]
            if not isinstance(v, list) or not v or any(
                    isinstance(x, bool) or not isinstance(x, (int, float)) or not lo < x <= hi
                    for x in v):
                _fail(f"task.{key} must be a non-empty list of numbers in ({lo:g}, {hi:g}], "
                      f"got {v!r}")
        if not isinstance(out["fit"], list) or not out["fit"] \
                or any(p not in TRACTION_PARAMETERS for p in out["fit"]):
            _fail(f"task.fit must list coefficients among {', '.join(TRACTION_PARAMETERS)}, "
                  f"got {out['fit']!r}")
        return out
    _fail(f"task.kind must be one of {', '.join(TASKS)}, got {kind!r}")


def _flat(data: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in data.items():
        if isinstance(v, dict):
            out |= _flat(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = v
    return out


def _nominal(key: str, nominal: dict):
    if key.startswith("unit."):
        name = key.removeprefix("unit.")
        if name == "outer_radius":
            return nominal["vehicle.left.core_radius"] + nominal["vehicle.left.blade_height"]
        return nominal.get(f"vehicle.left.{name}")
    return nominal.get(key)


def _parameter(key: str, spec, method: str, nominal: dict) -> Parameter:
    where = f"parameters.'{key}'"
    base = _nominal(key, nominal) if key != "soil.preset" else "preset"
    if base is None or key in ("name", "description") or key.endswith(".name") \
            or key.endswith(".hand") or key.endswith(".source"):
        _fail(f"{where}: unknown parameter (a scenario key such as soil.k_phi, "
              "interaction.c4, unit.blade_angle_deg, unit.outer_radius or soil.preset)")
    if not isinstance(spec, dict):
        _fail(f"{where} must be a table")
    if method == "grid":
        _keys(spec, ("values", "low", "high", "count"), f"{where}.")
        if "values" in spec:
            values = spec["values"]
            if not isinstance(values, list) or not values:
                _fail(f"{where}.values must be a non-empty list")
        else:
            low, high, count = spec.get("low"), spec.get("high"), spec.get("count")
            if not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                       for v in (low, high)) or not isinstance(count, int) or count < 1 \
                    or low > high or (count > 1 and low == high):
                _fail(f"{where}: give values = [...] or low <= high and count >= 1, got "
                      f"{spec!r} (an empty range)")
            values = np.linspace(low, high, count).tolist()
        if key == "soil.preset":
            for v in values:
                if v not in SOILS:
                    _fail(f"{where}: soil preset must be one of {', '.join(SOILS)}, got {v!r}")
        elif any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in values):
            _fail(f"{where}.values must be numbers, got {values!r}")
        return Parameter(key, tuple(values))
    if key == "soil.preset":
        _fail(f"{where}: a preset can only be a grid parameter")
    _keys(spec, ("distribution", "low", "high", "relative", "mean", "std", "median",
                 "sigma"), f"{where}.")
    dist = spec.get("distribution")
    if dist not in DISTRIBUTIONS:
        _fail(f"{where}.distribution must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
    rel = spec.get("relative")
    if rel is not None and (not isinstance(rel, (int, float)) or not 0.0 < rel < 1.0):
        _fail(f"{where}.relative must be a fraction in (0, 1), got {rel!r}")
    if dist == "uniform":
        a, b = ((base * (1 - rel), base * (1 + rel)) if rel is not None
                else (spec.get("low"), spec.get("high")))
    elif dist == "normal":
        a = spec.get("mean", base)
        b = base * rel if rel is not None else spec.get("std")
    else:
        a, b = spec.get("median", base), spec.get("sigma", rel)
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
               for v in (a, b)):
        _fail(f"{where}: the {dist} distribution needs "
              + {"uniform": "low and high (or relative)", "normal": "std (or relative)",
                 "lognormal": "sigma (or relative)"}[dist] + f", got {spec!r}")
    if (dist == "uniform" and not a < b) or (dist != "uniform" and not b > 0.0) \
            or (dist == "lognormal" and not a > 0.0):
        _fail(f"{where}: an empty range ({dist} with {a!r}, {b!r})")
    return Parameter(key, distribution=dist, a=float(a), b=float(b))


def apply(scenario: Scenario, values: dict) -> Scenario:
    """The scenario with one task's parameter values (``ValueError`` if it is not valid)."""
    data = to_dict(scenario)
    order = sorted(values, key=lambda k: (k != "soil.preset", k == "unit.outer_radius"))
    for key in order:
        value = values[key]
        if key == "soil.preset":
            data["soil"] = {k: v for k, v in vars(SOILS[value]).items()}
        elif key == "unit.outer_radius":
            for side in ("left", "right"):
                unit = data["vehicle"][side]
                unit["core_radius"] = value - unit["blade_height"]
        elif key.startswith("unit."):
            for side in ("left", "right"):
                data["vehicle"][side][key.removeprefix("unit.")] = value
        else:
            *path, last = key.split(".")
            table = data
            for part in path:
                table = table[part]
            table[last] = value
    data["name"] = f"{scenario.name}-task"
    return from_dict(data)
