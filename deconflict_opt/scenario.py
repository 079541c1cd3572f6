"""Encounter files: an :class:`~deconflict_opt.encounter.Encounter` (and its objective weights and
limits) written in TOML.

Schema (every key optional unless marked *required*; unknown keys are errors)::

    [encounter]
    name = "fig7"                          # defaults to the file's stem
    description = "the paper's Figure 7"
    d_min = { value = 1, unit = "NM" }     # required: the permitted distance
    vehicle = "ideal"                      # default vehicle of every UAV (default "ideal")

    [origin]                               # where x = y = 0 on the Earth (WGS84; see below)
    lat_deg = 52.0
    lon_deg = 4.36
    alt_m = 120                            # height above the ellipsoid of the encounter's plane (default 0)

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
    course_deg = 315                       # ... or lat_deg and lon_deg (WGS84 degrees), as in [[zone]]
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
    lat_deg = 52.001                       # or x and y
    lon_deg = 4.38
    radius = { value = 300, unit = "m" }

    [weights]                              # Weights: course, speed, speed_scale, time
    [limits]                               # Limits: max_course_change_deg, min/max_speed_factor

Geography: a position given as ``lat_deg`` and ``lon_deg`` (one form per entry: x and y, bearing and
distance, or latitude and longitude) is converted to the encounter's east-north plane by
:class:`deconflict_opt.geography.LocalFrame` (pymap3d, WGS84). Its origin is the ``[origin]`` table, or
without one the first UAV's position, which must then be given as ``lat_deg`` and ``lon_deg``; every
point is taken at the origin's altitude. With geography, the scenario's ``frame`` reports latitudes and
longitudes back (the CLI's output, BlueSky export; docs/geography_and_bluesky.md).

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
from .geography import GeoPoint, LocalFrame, check_latitude, check_longitude
from .options import Limits, Weights
from .units import KNOT, NMI
from .vehicle import Vehicle, available_models, vehicle_from_tables

LENGTH_UNITS: Mapping[str, float] = {"m": 1.0, "km": 1000.0, "NM": NMI, "nmi": NMI, "mi": NMI}
SPEED_UNITS: Mapping[str, float] = {"m/s": 1.0, "km/h": 1.0 / 3.6, "kn": KNOT}

_TOP = {"encounter", "origin", "uav", "sector", "zone", "weights", "limits"}
_ORIGIN = {"lat_deg", "lon_deg", "alt_m"}
_GEOGRAPHIC = ("lat_deg", "lon_deg")
_ENCOUNTER = {"name", "description", "d_min", "vehicle"}
_UAV = {"name", "x", "y", "lat_deg", "lon_deg", "bearing_deg", "distance", "from", "course_deg", "speed", "vehicle", "can_turn",
        "can_change_speed", "cooperative", "responsibility"}
_SECTOR = {"uav", "from_deg", "to_deg"}
_ZONE = {"name", "x", "y", "lat_deg", "lon_deg", "radius"}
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
    frame : LocalFrame or None
        Where the encounter's plane lies on the Earth, when the file gives geography (None: it does not).
    """

    name: str
    description: str
    encounter: Encounter
    weights: Weights = field(default_factory=Weights)
    limits: Limits = field(default_factory=Limits)
    frame: LocalFrame | None = None

    def __post_init__(self) -> None:
        _checks.text("Scenario.name", self.name)
        if not isinstance(self.description, str):
            raise InvalidTypeError(f"Scenario.description must be a string, got {self.description!r}")
        for name, kind in (("encounter", Encounter), ("weights", Weights), ("limits", Limits)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidTypeError(f"Scenario.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        if self.frame is not None and not isinstance(self.frame, LocalFrame):
            raise InvalidTypeError(f"Scenario.frame must be a LocalFrame or None, got {self.frame!r}")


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
    entries = f.tables("uav", data["uav"], _UAV, ("name", "course_deg", "speed"))
    zones = f.tables("zone", data.get("zone", []), _ZONE, ("name", "radius"))
    frame = _frame(f, data, entries, zones)
    uavs: list[UAV] = []
    responsibility: dict[str, float] = {}
    for i, entry in enumerate(entries):
        uav = _uav(f, f"uav[{i}]", entry, uavs, default_vehicle, frame)
        uavs.append(uav)
        if "responsibility" in entry:
            responsibility[uav.name] = f.build(f"uav[{i}].responsibility", _checks.positive, "responsibility",
                                               entry["responsibility"])
    hazards: list[CourseSector | KeepOutZone] = []
    for i, s in enumerate(f.tables("sector", data.get("sector", []), _SECTOR, tuple(_SECTOR))):
        hazards.append(f.build(f"sector[{i}]", CourseSector, s["uav"], s["from_deg"], s["to_deg"]))
    for i, z in enumerate(zones):
        x, y = _point(f, f"zone[{i}]", z, frame)
        r = f.quantity(f"zone[{i}].radius", z["radius"], LENGTH_UNITS)
        hazards.append(f.build(f"zone[{i}]", KeepOutZone, z["name"], x, y, r))
    weights = f.table("weights", data.get("weights", {}), _WEIGHTS)
    limits = f.table("limits", data.get("limits", {}), _LIMITS)
    return Scenario(
        name=f.build("encounter.name", _checks.text, "encounter.name", head.get("name", default_name)),
        description=f.build("encounter.description", _text_or_empty, head.get("description", "")),
        encounter=f.build("encounter", Encounter, tuple(uavs), d_min, tuple(hazards)),
        weights=f.build("weights", Weights, responsibility=responsibility, **weights),
        limits=f.build("limits", Limits, **limits), frame=frame)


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


_FORMS = {"x and y": ("x", "y"), "lat_deg and lon_deg": _GEOGRAPHIC,
          "bearing_deg and distance": ("bearing_deg", "distance", "from")}


def _form(f: _File, path: str, entry: dict, forms: tuple[str, ...]) -> str:
    """Which of ``forms`` (keys of ``_FORMS``) places an entry: exactly one, complete (``from`` optional)."""
    given = {name: sorted(set(_FORMS[name]) & set(entry)) for name in forms}
    used = [name for name in forms if given[name]]
    if len(used) > 1:
        keys = sorted(k for name in used for k in given[name])
        raise f.error(path, f"give {', or '.join(forms)}, not several (got {keys})")
    if not used:
        raise f.error(path, f"needs a position: {', or '.join(forms)}")
    missing = [k for k in _FORMS[used[0]] if k not in entry and k != "from"]
    if missing:
        raise f.error(path, f"needs {used[0]}, got only {given[used[0]]}")
    return used[0]


def _geopoint(f: _File, path: str, table: dict, alt_m: float) -> GeoPoint:
    lat = f.build(f"{path}.lat_deg", check_latitude, "lat_deg", table["lat_deg"])
    lon = f.build(f"{path}.lon_deg", check_longitude, "lon_deg", table["lon_deg"])
    return GeoPoint(lat, lon, alt_m)


def _frame(f: _File, data: dict, uavs: list[dict], zones: list[dict]) -> LocalFrame | None:
    """The ``[origin]`` table's frame; else, when any entry gives latitude and longitude, the first UAV's
    position's (None: the file has no geography)."""
    if "origin" in data:
        table = f.table("origin", data["origin"], _ORIGIN, _GEOGRAPHIC)
        alt = f.number("origin.alt_m", table["alt_m"]) if "alt_m" in table else 0.0
        return LocalFrame(_geopoint(f, "origin", table, alt))
    geographic = [f"{kind}[{i}]" for kind, entries in (("uav", uavs), ("zone", zones))
                  for i, entry in enumerate(entries) if set(_GEOGRAPHIC) & set(entry)]
    if not geographic:
        return None
    if _form(f, "uav[0]", uavs[0], tuple(_FORMS)) != "lat_deg and lon_deg":
        raise f.error(geographic[0], "lat_deg and lon_deg need an [origin] table, or the first UAV placed by "
                                     "lat_deg and lon_deg (the default origin)")
    return LocalFrame(_geopoint(f, "uav[0]", uavs[0], 0.0))


def _point(f: _File, path: str, entry: dict, frame: LocalFrame | None) -> tuple[float, float]:
    """The position of a zone (or a UAV) given as x and y, or latitude and longitude."""
    if _form(f, path, entry, ("x and y", "lat_deg and lon_deg")) == "x and y":
        return f.quantity(f"{path}.x", entry["x"], LENGTH_UNITS), f.quantity(f"{path}.y", entry["y"], LENGTH_UNITS)
    assert frame is not None  # (_frame made one for every file with geography)
    local = frame.to_local(_geopoint(f, path, entry, frame.origin.alt_m))
    return local.east, local.north


def _position(f: _File, path: str, entry: dict, earlier: list[UAV], frame: LocalFrame | None) -> tuple[float, float]:
    if _form(f, path, entry, tuple(_FORMS)) != "bearing_deg and distance":
        return _point(f, path, entry, frame)
    if not earlier:
        raise f.error(path, "the first UAV needs x and y, or lat_deg and lon_deg (bearing_deg and distance are from an earlier UAV)")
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


def _uav(f: _File, path: str, entry: dict, earlier: list[UAV], default_vehicle: Vehicle,
         frame: LocalFrame | None) -> UAV:
    # checked here, not by UAV(...) below: its errors are reported against the whole entry (with its speed)
    name = f.build(f"{path}.name", _checks.text, "UAV.name", entry["name"])
    x, y = _position(f, path, entry, earlier, frame)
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
    if scenario.frame is not None:
        o = scenario.frame.origin
        lines += ["", "[origin]", f"lat_deg = {_toml(o.lat_deg)}", f"lon_deg = {_toml(o.lon_deg)}",
                  f"alt_m = {_toml(o.alt_m)}"]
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
