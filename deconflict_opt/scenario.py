"""Encounter files: an :class:`~deconflict_opt.encounter.Encounter` (and its objective weights and
limits) written in TOML.

Schema (every key optional unless marked *required*; unknown keys are errors)::

    [encounter]
    name = "fig7"                          # defaults to the file's stem
    description = "the paper's Figure 7"
    d_min = { value = 1, unit = "NM" }     # required: the permitted distance
    vehicle = "ideal"                      # default vehicle of every UAV (default "ideal")

    [[uav]]                                # at least two
    name = "UAV1"                          # required, unique
    x = { value = 0, unit = "m" }          # position: x and y ...
    y = 0.0                                # (a bare number is in SI units: m, m/s)
    course_deg = 45                        # required, clockwise from north
    speed = { value = 15, unit = "kn" }    # required

    [[uav]]
    name = "UAV2"
    bearing_deg = 90                       # ... or bearing and distance from another UAV
    distance = { value = 3, unit = "NM" }
    from = "UAV1"                          # an earlier UAV (default: the first)
    course_deg = 315
    speed = { value = 20, unit = "kn" }
    vehicle = "paper"                      # a shipped model (deconflict_opt.available_models()), "ideal",
                                           # or a table { name, parameters } as in a model file
    can_turn = true
    can_change_speed = true
    cooperative = true                     # false: flies its programme (neither turns nor changes speed)
    responsibility = 1.0                   # who manoeuvres more (Weights.responsibility)

    [[sector]]                             # a course sector forbidden to one UAV
    uav = "UAV1"
    from_deg = 90
    to_deg = 180

    [[zone]]                               # a static circular keep-out zone
    name = "tower"
    x = { value = 2, unit = "km" }
    y = 0
    radius = { value = 300, unit = "m" }

    [weights]                              # Weights: course, speed, speed_scale, time
    [limits]                               # Limits: max_course_change_deg, min/max_speed_factor

Lengths take ``m``, ``km``, ``NM`` / ``nmi`` / ``mi`` (the paper's miles are nautical miles:
``mi`` is 1852 m here, as the command line prints it); speeds ``m/s``, ``km/h``, ``kn``; both are
converted to SI through :mod:`deconflict_opt.units`. Every error is an
:class:`~deconflict_opt.errors.InvalidInputError` naming the file, the field and the value.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path

from . import _checks
from .encounter import UAV, CourseSector, Encounter, KeepOutZone, unit_vector
from .errors import InvalidInputError, InvalidTypeError
from .options import Limits, Weights
from .units import KNOT, NMI
from .vehicle import Vehicle, available_models, vehicle_from_tables

LENGTH_UNITS: Mapping[str, float] = {"m": 1.0, "km": 1000.0, "NM": NMI, "nmi": NMI, "mi": NMI}
SPEED_UNITS: Mapping[str, float] = {"m/s": 1.0, "km/h": 1.0 / 3.6, "kn": KNOT}

_TOP = {"encounter", "uav", "sector", "zone", "weights", "limits"}
_ENCOUNTER = {"name", "description", "d_min", "vehicle"}
_UAV = {"name", "x", "y", "bearing_deg", "distance", "from", "course_deg", "speed", "vehicle", "can_turn",
        "can_change_speed", "cooperative", "responsibility"}
_SECTOR = {"uav", "from_deg", "to_deg"}
_ZONE = {"name", "x", "y", "radius"}
_WEIGHTS = {f.name for f in fields(Weights)} - {"responsibility"}  # per UAV, in [[uav]]
_LIMITS = {f.name for f in fields(Limits)}


@dataclass(frozen=True)
class Scenario:
    """The content of an encounter file.

    Attributes
    ----------
    name, description : str
    encounter : Encounter
    weights : Weights
        With each UAV's responsibility.
    limits : Limits
    """

    name: str
    description: str
    encounter: Encounter
    weights: Weights = field(default_factory=Weights)
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        _checks.text("Scenario.name", self.name)
        if not isinstance(self.description, str):
            raise InvalidTypeError(f"Scenario.description must be a string, got {self.description!r}")
        for name, kind in (("encounter", Encounter), ("weights", Weights), ("limits", Limits)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidTypeError(f"Scenario.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")


class _File:
    """Error reporting for one file: every message starts with the file and names the field."""

    def __init__(self, where: str) -> None:
        self.where = where

    def error(self, path: str, message: str) -> InvalidInputError:
        return InvalidInputError(f"{self.where}: {path}: {message}")

    def table(self, path: str, value: object, allowed: set[str], required: tuple[str, ...] = ()) -> dict:
        if not isinstance(value, dict):
            raise self.error(path, f"must be a table, got {value!r}")
        unknown = sorted(set(value) - allowed)
        if unknown:
            raise self.error(path, f"unknown key(s) {unknown}; allowed: {sorted(allowed)}")
        missing = [k for k in required if k not in value]
        if missing:
            raise self.error(path, f"missing required key(s) {missing}")
        return value

    def tables(self, path: str, value: object, allowed: set[str], required: tuple[str, ...]) -> list[dict]:
        if not isinstance(value, list):
            raise self.error(path, f"must be an array of tables ([[{path}]]), got {value!r}")
        return [self.table(f"{path}[{i}]", v, allowed, required) for i, v in enumerate(value)]

    def number(self, path: str, value: object) -> float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            try:
                return _checks.real(path, value)
            except InvalidInputError:  # NaN, inf, or an int beyond the floats (TOML's are unbounded here)
                pass
        raise self.error(path, f"must be a finite number, got {_checks.shown(value)}")

    def quantity(self, path: str, value: object, units: Mapping[str, float]) -> float:
        """A bare number (SI) or ``{ value = ..., unit = ... }``."""
        if not isinstance(value, dict):
            return self.number(path, value)
        self.table(path, value, {"value", "unit"}, ("value", "unit"))
        if value["unit"] not in units:
            raise self.error(f"{path}.unit", f"unknown unit {value['unit']!r}; expected one of {list(units)}")
        return self.number(f"{path}.value", value["value"]) * units[value["unit"]]

    def build(self, path: str, make, *args, written: str = "", **kwargs):
        """Construct a library object, prefixing its own validation error with the file and field (and
        ``written``: the values as the file gives them, where the error shows them converted to SI)."""
        try:
            return make(*args, **kwargs)
        except (ValueError, TypeError) as exc:
            raise self.error(path, f"{exc}{written and f' (in the file: {written})'}") from exc


def load_scenario(path: str | os.PathLike) -> Scenario:
    """Read an encounter file (schema in the module docstring)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidTypeError(f"encounter file path must be a str or path, got {path!r}")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read encounter file: {exc}") from exc
    return parse_scenario(text, str(path), default_name=path.stem)


def load_encounter(path: str | os.PathLike) -> Encounter:
    """The :class:`Encounter` of an encounter file."""
    return load_scenario(path).encounter


def parse_scenario(text: str, where: str = "<string>", default_name: str = "encounter") -> Scenario:
    """Parse the TOML text of an encounter file; ``where`` names it in errors."""
    f = _File(where)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"{where}: malformed TOML: {exc}") from exc
    f.table("(top level)", data, _TOP, ("encounter", "uav"))
    head = f.table("encounter", data["encounter"], _ENCOUNTER, ("d_min",))
    d_min = f.quantity("encounter.d_min", head["d_min"], LENGTH_UNITS)
    default_vehicle = _vehicle(f, "encounter.vehicle", head.get("vehicle", "ideal"))
    uavs: list[UAV] = []
    responsibility: dict[str, float] = {}
    for i, entry in enumerate(f.tables("uav", data["uav"], _UAV, ("name", "course_deg", "speed"))):
        uav = _uav(f, f"uav[{i}]", entry, uavs, default_vehicle)
        uavs.append(uav)
        if "responsibility" in entry:
            responsibility[uav.name] = f.build(f"uav[{i}].responsibility", _checks.positive, "responsibility",
                                               entry["responsibility"])
    hazards: list[CourseSector | KeepOutZone] = []
    for i, s in enumerate(f.tables("sector", data.get("sector", []), _SECTOR, tuple(_SECTOR))):
        hazards.append(f.build(f"sector[{i}]", CourseSector, s["uav"], s["from_deg"], s["to_deg"]))
    for i, z in enumerate(f.tables("zone", data.get("zone", []), _ZONE, tuple(_ZONE))):
        x, y, r = (f.quantity(f"zone[{i}].{k}", z[k], LENGTH_UNITS) for k in ("x", "y", "radius"))
        hazards.append(f.build(f"zone[{i}]", KeepOutZone, z["name"], x, y, r))
    weights = f.table("weights", data.get("weights", {}), _WEIGHTS)
    limits = f.table("limits", data.get("limits", {}), _LIMITS)
    return Scenario(
        name=f.build("encounter.name", _checks.text, "encounter.name", head.get("name", default_name)),
        description=f.build("encounter.description", _text_or_empty, head.get("description", "")),
        encounter=f.build("encounter", Encounter, tuple(uavs), d_min, tuple(hazards)),
        weights=f.build("weights", Weights, responsibility=responsibility, **weights),
        limits=f.build("limits", Limits, **limits))


def _text_or_empty(value: object) -> str:
    if not isinstance(value, str):
        raise InvalidTypeError(f"must be a string, got {value!r}")
    return value


def _vehicle(f: _File, path: str, value: object) -> Vehicle:
    if value == "ideal":
        return Vehicle.ideal()
    if isinstance(value, str):
        if value not in available_models():
            raise f.error(path, f"unknown vehicle {value!r}; expected 'ideal', one of {list(available_models())} "
                                f"or a table {{ name, parameters }}")
        return Vehicle.load(value)
    table = f.table(path, value, {"name", "description", "parameters"}, ("name", "parameters"))
    if not isinstance(table["parameters"], dict):
        raise f.error(f"{path}.parameters", f"must be a table, got {table['parameters']!r}")
    # vehicle_from_tables checks the parameters as in a model file, its messages already prefixed
    return vehicle_from_tables(f"{f.where}: {path}", table, table["parameters"])


def _position(f: _File, path: str, entry: dict, earlier: list[UAV]) -> tuple[float, float]:
    cartesian, polar = {"x", "y"} & set(entry), {"bearing_deg", "distance", "from"} & set(entry)
    if cartesian and polar:
        raise f.error(path, f"give x and y, or bearing_deg and distance, not both (got {sorted(cartesian | polar)})")
    if cartesian:
        if cartesian != {"x", "y"}:
            raise f.error(path, f"needs both x and y, got only {sorted(cartesian)}")
        return f.quantity(f"{path}.x", entry["x"], LENGTH_UNITS), f.quantity(f"{path}.y", entry["y"], LENGTH_UNITS)
    if not {"bearing_deg", "distance"} <= polar:
        raise f.error(path, "needs a position: x and y, or bearing_deg and distance (from an earlier UAV)")
    if not earlier:
        raise f.error(path, "the first UAV needs x and y (bearing_deg and distance are from an earlier UAV)")
    names = [u.name for u in earlier]
    ref_name = entry.get("from", names[0])
    if ref_name not in names:
        raise f.error(f"{path}.from", f"no earlier UAV named {ref_name!r}; have {names}")
    ref = earlier[names.index(ref_name)]
    bearing = f.number(f"{path}.bearing_deg", entry["bearing_deg"])
    distance = f.quantity(f"{path}.distance", entry["distance"], LENGTH_UNITS)
    if distance < 0.0:
        raise f.error(f"{path}.distance", f"must be >= 0, got {entry['distance']!r}")
    bx, by = unit_vector(math.radians(bearing))
    return ref.x + distance * float(bx), ref.y + distance * float(by)


def _uav(f: _File, path: str, entry: dict, earlier: list[UAV], default_vehicle: Vehicle) -> UAV:
    # checked here, not by UAV(...) below: its errors are reported against the whole entry (with its speed)
    name = f.build(f"{path}.name", _checks.text, "UAV.name", entry["name"])
    x, y = _position(f, path, entry, earlier)
    vehicle = _vehicle(f, f"{path}.vehicle", entry["vehicle"]) if "vehicle" in entry else default_vehicle
    flags = {}
    for key in ("can_turn", "can_change_speed", "cooperative"):
        if key in entry:
            flags[key] = f.build(f"{path}.{key}", _checks.boolean, key, entry[key])
    if flags.get("cooperative") is False:
        given = [k for k in ("can_turn", "can_change_speed") if flags.get(k)]
        if given:
            raise f.error(path, f"cooperative = false contradicts {given[0]} = true")
        flags.update(can_turn=False, can_change_speed=False)
    return f.build(path, UAV, name, x, y, f.number(f"{path}.course_deg", entry["course_deg"]),
                   f.quantity(f"{path}.speed", entry["speed"], SPEED_UNITS), vehicle,
                   can_turn=flags.get("can_turn", True), can_change_speed=flags.get("can_change_speed", True),
                   written=f"speed = {entry['speed']!r}")


# ------------------------------------------------------------------ writing

def to_toml(scenario: Scenario) -> str:
    """The TOML text of a scenario, in SI units (bare numbers), that :func:`parse_scenario` reads back
    to an equal scenario (floats are written with ``repr``: exact)."""
    if not isinstance(scenario, Scenario):
        raise InvalidTypeError(f"scenario must be a Scenario, got {scenario!r}")
    enc = scenario.encounter
    lines = ["# deconflict encounter file (schema: deconflict_opt.scenario); SI units: m, m/s", "",
             "[encounter]", f"name = {_toml(scenario.name)}"]
    if scenario.description:
        lines.append(f"description = {_toml(scenario.description)}")
    lines.append(f"d_min = {_toml(enc.d_min)}")
    for u in enc.uavs:
        lines += ["", "[[uav]]", f"name = {_toml(u.name)}", f"x = {_toml(u.x)}", f"y = {_toml(u.y)}",
                  f"course_deg = {_toml(u.course_deg)}", f"speed = {_toml(u.speed)}",
                  f"vehicle = {_vehicle_toml(u.vehicle)}"]
        lines += [f"{k} = false" for k in ("can_turn", "can_change_speed") if not getattr(u, k)]
        if u.name in scenario.weights.responsibility:
            lines.append(f"responsibility = {_toml(scenario.weights.responsibility[u.name])}")
    for h in enc.hazards:
        if isinstance(h, CourseSector):
            lines += ["", "[[sector]]", f"uav = {_toml(h.uav)}", f"from_deg = {_toml(h.from_deg)}",
                      f"to_deg = {_toml(h.to_deg)}"]
        else:
            lines += ["", "[[zone]]", f"name = {_toml(h.name)}", f"x = {_toml(h.x)}", f"y = {_toml(h.y)}",
                      f"radius = {_toml(h.radius)}"]
    for title, obj, keys in (("weights", scenario.weights, _WEIGHTS), ("limits", scenario.limits, _LIMITS)):
        default = type(obj)()
        changed = [k for k in sorted(keys) if getattr(obj, k) != getattr(default, k)]
        if changed:
            lines += ["", f"[{title}]"] + [f"{k} = {_toml(getattr(obj, k))}" for k in changed]
    return "\n".join(lines) + "\n"


def dump(scenario: Scenario, path: str | os.PathLike) -> None:
    """Write :func:`to_toml` of a scenario to a file."""
    Path(path).write_text(to_toml(scenario), encoding="utf-8")


def _vehicle_toml(v: Vehicle) -> str:
    if v == Vehicle.ideal():
        return '"ideal"'
    if v.name in available_models() and v == Vehicle.load(v.name):
        return _toml(v.name)
    params = {"min_speed": (v.min_speed, "m/s"), "max_speed": (v.max_speed, "m/s"),
              "max_turn_rate": (v.max_turn_rate_deg_s, "deg/s"), "turn_lag": (v.turn_lag, "s"),
              "max_accel": (v.max_accel, "m/s^2")}
    if v.braking is not None:
        params.update(mass=(v.braking.mass, "kg"), mu=(v.braking.mu, "kg/m"), v_p=(v.braking.v_p, "m/s"))
    body = ", ".join(f"{k} = {{ value = {_toml(x)}, unit = {_toml(unit)}, source = \"written by to_toml\" }}"
                     for k, (x, unit) in params.items())
    return f"{{ name = {_toml(v.name)}, parameters = {{ {body} }} }}"


def _toml(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (int, float)):
        x = float(value)
        return "inf" if x == math.inf else "-inf" if x == -math.inf else repr(x)
    raise InvalidTypeError(f"cannot write {value!r} to TOML")
