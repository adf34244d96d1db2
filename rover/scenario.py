"""One typed description of what is simulated and planned: vehicle, soil, interaction, gravity,
terrain (docs/scenarios.md, the schema).

A :class:`Scenario` is read from TOML (:func:`load`) and written back (:func:`dump`); the
shipped presets live in the top-level ``scenarios/`` folder and are found by name
(:func:`resolve`: a preset name or a file path). Every value of a loaded scenario records
where it came from (:attr:`Scenario.sources`): the file, a soil preset or soil file, or the
documented default. Bad files raise ``ValueError`` with one line naming the key and its
allowed range.

The soil's bulk density, not its unit weight, is a soil property: the unit weight that the
bulldozing term uses is density x gravity, so one soil serves on the Earth and the Moon.
"""

from __future__ import annotations

import hashlib
import json
import re
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from functools import lru_cache
from importlib import metadata
from pathlib import Path

from rover.files import write_atomic
from rover.obstacles import is_circle
from rover.obstacles import obstacles as check_obstacles
from rover.params import (
    SOILS,
    Interaction,
    Motor,
    Soil,
    Unit,
    Vehicle,
    check_range,
)
from rover.terrain import KEYS as TERRAIN_KEYS
from rover.terrain import TERRAINS, Terrain  # noqa: F401 - part of the scenario's schema

PRESET_DIR = Path(__file__).resolve().parents[1] / "scenarios"
DEFAULT = "prototype"  #: the preset used when no scenario is named


@dataclass(frozen=True)
class Scenario:
    """A vehicle on a soil under a gravity, on a terrain.

    Equality and :meth:`physical_key` ignore the names, the description and the sources,
    so that renaming a scenario keeps its caches.
    """

    name: str
    vehicle: Vehicle
    soil: Soil
    interaction: Interaction
    gravity: float  # [m/s^2]
    terrain: Terrain = Terrain()
    description: str = ""
    sources: dict = field(default_factory=dict, compare=False, repr=False)
    #: Keep-out regions in the world plane (rover.obstacles: circles (x [m], y [m],
    #: radius [m]) and convex polygons ((x, y), ...) [m]), for the planner and the
    #: receding-horizon controller; not part of the physical key (no cache depends on them).
    obstacles: tuple = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "gravity",
                           check_range("Scenario", "gravity", self.gravity, 0.0, 100.0,
                                       lo_open=True))
        object.__setattr__(self, "obstacles",
                           check_obstacles(self.obstacles, "Scenario.obstacles"))

    @property
    def weight_per_unit(self) -> float:
        """Nominal vertical load on each unit, half the vehicle's weight [N]."""
        return 0.5 * self.vehicle.mass * self.gravity

    def physical(self) -> dict:
        """The physical content: every value that changes what is simulated (no names)."""
        data = to_dict(self)
        for key in ("name", "description"):
            data.pop(key, None)
        data["vehicle"].pop("name")
        data["soil"].pop("name")
        data["soil"].pop("source")
        data.pop("obstacles", None)
        data["terrain"] = self.terrain.physical()
        return data

    def physical_key(self) -> str:
        """Hash of :meth:`physical`, the package version and the model's code: the key of
        every cache built for this scenario (a new release or a change to the model's code
        rebuilds them; a renamed scenario does not)."""
        text = json.dumps(self.physical(), sort_keys=True) + package_version() + model_code()
        return hashlib.sha256(text.encode()).hexdigest()[:16]


#: The modules whose code decides what the planner's cached model of a scenario holds
#: (the steady maps are solved on planning/dynamics.py's equations, the slope's gravity
#: among them).
MODEL_MODULES = ("rover/params.py", "rover/geometry.py", "rover/traction.py",
                 "planning/surrogate.py", "planning/fit_surrogate.py", "planning/steady.py",
                 "planning/dynamics.py")


@lru_cache(maxsize=1)
def model_code() -> str:
    """SHA-256 of the code of :data:`MODEL_MODULES`, so that an edited model never meets a
    cache built by the code before the edit."""
    root = Path(__file__).resolve().parent.parent
    digest = hashlib.sha256()
    for name in MODEL_MODULES:
        digest.update((root / name).read_bytes())
    return digest.hexdigest()


def package_version() -> str:
    """The installed package's version."""
    try:
        return metadata.version("screw-rover")
    except metadata.PackageNotFoundError:  # run from a source tree that is not installed
        return "0+unknown"


# --- TOML ----------------------------------------------------------------------------------

#: Soil parameters of a scenario or soil file (Soil's fields, density instead of unit weight).
SOIL_KEYS = tuple(f.name for f in fields(Soil))
UNIT_KEYS = tuple(f.name for f in fields(Unit))
MOTOR_KEYS = tuple(f.name for f in fields(Motor))
VEHICLE_KEYS = ("name", "body_mass", "body_size", "body_inertia", "left", "right", "motor")
TOP_KEYS = ("name", "description", "gravity", "vehicle", "soil", "interaction", "terrain",
            "obstacles")


def to_dict(scenario: Scenario) -> dict:
    """The scenario as the nested dict of its TOML file (every value written out)."""
    v = scenario.vehicle
    vehicle = {"name": v.name, "body_mass": v.body_mass, "body_size": list(v.body_size),
               "body_inertia": list(v.body_inertia), "motor": asdict(v.motor)}
    for side, unit in v.units.items():
        vehicle[side] = dict(asdict(unit), mounting=list(unit.mounting))
    out = {"name": scenario.name, "description": scenario.description,
           "gravity": scenario.gravity, "vehicle": vehicle, "soil": asdict(scenario.soil),
           "interaction": asdict(scenario.interaction), "terrain": scenario.terrain.to_dict()}
    if scenario.obstacles:
        out["obstacles"] = [list(o) if is_circle(o) else [list(v) for v in o]
                            for o in scenario.obstacles]
    return out


def dump(scenario: Scenario, path: str | Path) -> None:
    """Write ``scenario`` as a TOML file that :func:`load` reads back equal."""
    import tomli_w

    write_atomic(path, tomli_w.dumps(to_dict(scenario)))


def load(path: str | Path) -> Scenario:
    """Read a scenario file; ``ValueError`` (one line, naming the key) if it is bad."""
    path = Path(path)
    where = f"scenario {path}"
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{where}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise ValueError(f"{where}: cannot read: {err}") from None
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{where}: malformed TOML: {err}") from None
    try:
        return from_dict(data, base=path.parent, origin=str(path))
    except ValueError as err:
        raise ValueError(f"{where}: {err}") from None


def resolve(name_or_path: str | Path | Scenario | None = None) -> Scenario:
    """A scenario from a preset name, a TOML path, or itself; None gives :data:`DEFAULT`."""
    if isinstance(name_or_path, Scenario):
        return name_or_path
    text = str(DEFAULT if name_or_path is None else name_or_path)
    if text in presets():
        return load(PRESET_DIR / f"{text}.toml")
    if text.endswith(".toml") or "/" in text or Path(text).exists():
        return load(text)
    raise ValueError(f"scenario must be a preset ({', '.join(presets())}) or a .toml file, "
                     f"got {text!r}")


def presets() -> list[str]:
    """Names of the shipped scenario presets."""
    return sorted(p.stem for p in PRESET_DIR.glob("*.toml"))


def from_dict(data: dict, *, base: Path = Path("."), origin: str = "<dict>") -> Scenario:
    """Build a scenario from the nested dict of a TOML file (see :func:`load`)."""
    sources: dict[str, str] = {}
    _keys(data, TOP_KEYS, "", required=("name", "gravity", "vehicle", "soil"))
    vehicle = _table(data, "vehicle")
    _keys(vehicle, VEHICLE_KEYS, "vehicle.", required=VEHICLE_KEYS)
    units = {}
    for side in ("left", "right"):
        unit = _table(vehicle, side, "vehicle.")
        _keys(unit, UNIT_KEYS, f"vehicle.{side}.", required=UNIT_KEYS)
        units[side] = _build(Unit, unit, f"vehicle.{side}.")
    motor = _table(vehicle, "motor", "vehicle.")
    _keys(motor, MOTOR_KEYS, "vehicle.motor.", required=MOTOR_KEYS)
    built = _build(Vehicle, {**{k: vehicle[k] for k in ("name", "body_mass", "body_size",
                                                          "body_inertia")},
                             "left": units["left"], "right": units["right"],
                             "motor": _build(Motor, motor, "vehicle.motor.")}, "vehicle.")
    for key in _leaves({"vehicle": vehicle}):
        sources[key] = origin
    soil, soil_sources = _soil(_table(data, "soil"), base, origin)
    sources.update(soil_sources)
    inter = data.get("interaction", {})
    if not isinstance(inter, dict):
        raise ValueError(f"interaction must be a table, got {inter!r}")
    _keys(inter, tuple(f.name for f in fields(Interaction)), "interaction.")
    interaction = _build(Interaction, inter, "interaction.")
    for f in fields(Interaction):
        sources[f"interaction.{f.name}"] = (origin if f.name in inter else
                                            "default (docs/scenarios.md)")
    terrain = data.get("terrain", {})
    if not isinstance(terrain, dict):
        raise ValueError(f"terrain must be a table, got {terrain!r}")
    kind = terrain.get("kind", "flat")
    kind = kind if isinstance(kind, str) else ""
    _keys(terrain, ("kind", *TERRAIN_KEYS.get(kind, ())), "terrain.")
    if isinstance(terrain.get("file"), str):  # relative to the scenario file
        file = Path(terrain["file"])
        terrain = {**terrain, "file": str(file if file.is_absolute() else base / file)}
    sources["terrain.kind"] = origin if "kind" in terrain else "default (flat)"
    for key in TERRAIN_KEYS.get(kind, ()):
        sources[f"terrain.{key}"] = origin if key in terrain else "default (docs/scenarios.md)"
    for key in ("name", "description", "gravity"):
        sources[key] = origin if key in data else "default"
    for key in ("name", "description"):
        if not isinstance(data.get(key, ""), str):
            raise ValueError(f"{key} must be a string, got {data[key]!r}")
    return _build(Scenario, {"name": data["name"], "description": data.get("description", ""),
                             "vehicle": built, "soil": soil, "interaction": interaction,
                             "gravity": data["gravity"],
                             "terrain": _build(Terrain, terrain, "terrain."),
                             "obstacles": _obstacles(data.get("obstacles", [])),
                             "sources": sources}, "")


def _obstacles(value) -> tuple:
    """The ``obstacles`` array of a scenario file: circles ``[x, y, radius]`` and convex
    polygons ``[[x, y], ...]`` (metres)."""
    if not isinstance(value, list):
        raise ValueError(f"obstacles must be an array of circles [x, y, radius] and polygons "
                         f"[[x, y], ...] (m), got {value!r}")
    return check_obstacles(value)


def _soil(table: dict, base: Path, origin: str) -> tuple[Soil, dict]:
    """The soil of a ``[soil]`` table: a preset or a soil file, with overrides, or every
    parameter; and the source of each value."""
    _keys(table, ("preset", "file", *SOIL_KEYS), "soil.")
    if "preset" in table and "file" in table:
        raise ValueError("soil must give one of preset or file, not both")
    values: dict = {}
    sources: dict[str, str] = {}
    if "preset" in table:
        name = table["preset"]
        if name not in SOILS:
            raise ValueError(f"soil.preset must be one of {', '.join(SOILS)}, got {name!r}")
        values = asdict(SOILS[name])
        sources = {f"soil.{k}": f"soil preset {name!r}" for k in values}
    elif "file" in table:
        file = Path(table["file"])
        file = file if file.is_absolute() else base / file
        values = read_soil_file(file)
        sources = {f"soil.{k}": f"soil file {file}" for k in values}
    overrides = {k: v for k, v in table.items() if k not in ("preset", "file")}
    values.update(overrides)
    sources.update({f"soil.{k}": origin for k in overrides})
    required = tuple(f.name for f in fields(Soil) if f.name not in ("name", "source"))
    missing = [k for k in required if k not in values]
    if missing:
        raise ValueError(f"missing key 'soil.{missing[0]}' (give soil.preset, soil.file or "
                         f"every soil parameter: {', '.join(required)})")
    values.setdefault("name", "custom")
    values.setdefault("source", origin)
    return _build(Soil, values, "soil."), sources


def read_soil_file(path: Path) -> dict:
    """The ``[soil]`` table of a soil file (what ``screw-rover calibrate soil`` writes)."""
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"soil.file: no such file {str(path)!r}") from None
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"soil.file {str(path)!r}: malformed TOML: {err}") from None
    table = data.get("soil")
    if not isinstance(table, dict):
        raise ValueError(f"soil.file {str(path)!r} must have a [soil] table")
    _keys(table, SOIL_KEYS, "soil.")
    return dict(table)


def _table(data: dict, key: str, prefix: str = "") -> dict:
    value = data[key]
    if not isinstance(value, dict):
        raise ValueError(f"{prefix}{key} must be a table, got {value!r}")
    return value


def _keys(table: dict, allowed: tuple, prefix: str, required: tuple = ()) -> None:
    """Unknown and missing keys of a table, named with their full dotted path."""
    for key in table:
        if key not in allowed:
            raise ValueError(f"unknown key '{prefix}{key}' (allowed: {', '.join(allowed)})")
    for key in required:
        if key not in table:
            raise ValueError(f"missing key '{prefix}{key}' (docs/scenarios.md)")


_OWNER = re.compile(r"^(Soil|Interaction|Motor|Unit|Vehicle|Scenario|Terrain)\.")


def _build(cls, values: dict, prefix: str):
    """``cls(**values)`` with a validation error renamed to the file's dotted key."""
    try:
        return cls(**values)
    except ValueError as err:
        raise ValueError(_OWNER.sub(prefix, str(err))) from None
    except TypeError as err:  # a wrong type the dataclass cannot take (e.g. a table)
        raise ValueError(f"{prefix.rstrip('.') or 'scenario'}: {err}") from None


def _leaves(data: dict, prefix: str = "") -> list[str]:
    out = []
    for key, value in data.items():
        if isinstance(value, dict):
            out += _leaves(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}")
    return out


def described(scenario: Scenario) -> list[tuple[str, object, str]]:
    """(dotted key, value, source) of every value, for ``screw-rover scenario show``."""
    rows = []
    flat = {}

    def walk(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict):
                walk(v, f"{prefix}{k}.")
            else:
                flat[f"{prefix}{k}"] = v
    walk(to_dict(scenario))
    for key, value in flat.items():
        rows.append((key, value, scenario.sources.get(key, "derived")))
    screw = scenario.vehicle.left.screw
    for key, value in (("derived.total_mass", scenario.vehicle.mass),
                       ("derived.tip_radius", screw.r), ("derived.lead", screw.pitch),
                       ("derived.length", screw.length),
                       ("derived.weight_per_unit", scenario.weight_per_unit),
                       ("derived.soil_unit_weight", scenario.soil.density * scenario.gravity),
                       ("derived.ideal_axial_speed", scenario.vehicle.axial_speed)):
        rows.append((key, value, "derived"))
    return rows


def with_soil(scenario: Scenario, **changes) -> Scenario:
    """The scenario on a soil with some parameters changed (a mismatch or a study)."""
    return replace(scenario, soil=replace(scenario.soil, **changes))
