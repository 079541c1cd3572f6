"""Vehicle parameter sets: speed range, turn dynamics and braking law.

Parameter files live in the project's ``models/`` folder (shipped inside the
package as ``deconflict_opt.models``). Each parameter is a TOML inline table
with its value, its unit and where it comes from::

    [vehicle]
    name = "paper"
    description = "..."

    [parameters]
    max_speed = { value = 12.0, unit = "m/s", source = "..." }

Units are converted to SI on loading; an unknown unit, a missing parameter,
an unknown key or an unphysical value raises :class:`ModelFileError` naming
the file, the field and the value.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from . import _checks
from .errors import ModelFileError
from .units import KNOT


@dataclass(frozen=True)
class Braking:
    """Parameters of the braking laws (DESIGN §3).

    Attributes
    ----------
    mass : float
        Vehicle mass in kg.
    mu : float
        Quadratic drag coefficient in kg/m: drag force ``mu * V**2``.
    v_p : float
        Reverse-thrust parameter in m/s: active braking adds ``mu * v_p**2``.
    """

    mass: float
    mu: float
    v_p: float

    def __post_init__(self) -> None:
        for name in ("mass", "mu", "v_p"):
            object.__setattr__(self, name, _checks.positive(f"Braking.{name}", getattr(self, name)))


@dataclass(frozen=True)
class Vehicle:
    """What a UAV can do.

    Attributes
    ----------
    name : str
        Identifier (the model file's stem for loaded vehicles).
    min_speed, max_speed : float
        Speed range in m/s (``max_speed`` may be ``inf`` for an ideal vehicle).
    max_turn_rate_deg_s : float
        Turn-rate limit in deg/s; ``inf`` turns instantly.
    turn_lag : float
        Time constant in s of the first-order lag between commanded and actual
        turn rate; 0 for none.
    braking : Braking or None
        Braking-law parameters; ``None`` means speed changes are instantaneous.
    max_accel : float
        Acceleration limit in m/s^2 when regaining programme speed; ``inf`` for
        instantaneous.
    """

    name: str
    min_speed: float
    max_speed: float
    max_turn_rate_deg_s: float
    turn_lag: float
    braking: Braking | None
    max_accel: float

    def __post_init__(self) -> None:
        _checks.text("Vehicle.name", self.name)
        lo = _checks.non_negative("Vehicle.min_speed", self.min_speed)
        hi = _checks.positive_or_inf("Vehicle.max_speed", self.max_speed)
        if hi <= lo:
            raise ModelFileError(f"Vehicle.max_speed ({hi!r}) must exceed Vehicle.min_speed ({lo!r})")
        object.__setattr__(self, "min_speed", lo)
        object.__setattr__(self, "max_speed", hi)
        object.__setattr__(self, "max_turn_rate_deg_s",
                           _checks.positive_or_inf("Vehicle.max_turn_rate_deg_s", self.max_turn_rate_deg_s))
        object.__setattr__(self, "turn_lag", _checks.non_negative("Vehicle.turn_lag", self.turn_lag))
        object.__setattr__(self, "max_accel", _checks.positive_or_inf("Vehicle.max_accel", self.max_accel))
        if self.braking is not None and not isinstance(self.braking, Braking):
            raise ModelFileError(f"Vehicle.braking must be a Braking or None, got {self.braking!r}")

    @property
    def is_ideal(self) -> bool:
        """True when turns and speed changes are instantaneous."""
        return (self.max_turn_rate_deg_s == math.inf and self.turn_lag == 0.0
                and self.braking is None and self.max_accel == math.inf)

    @classmethod
    def ideal(cls, min_speed: float = 0.0, max_speed: float = math.inf) -> Vehicle:
        """A vehicle that turns and changes speed instantly (the analytic method's assumption)."""
        return cls("ideal", min_speed, max_speed, math.inf, 0.0, None, math.inf)

    @classmethod
    def load(cls, name: str) -> Vehicle:
        """Load a shipped model by name (a file ``models/<name>.toml``)."""
        _checks.text("vehicle name", name)
        folder = resources.files("deconflict_opt.models")
        path = folder / f"{name}.toml"
        if not path.is_file():
            raise ModelFileError(f"unknown vehicle name {name!r}; available: {', '.join(available_models())}")
        return cls.from_toml(path)

    @classmethod
    def from_toml(cls, path: str | Path) -> Vehicle:
        """Read a vehicle model file (format in the module docstring)."""
        if isinstance(path, (str, os.PathLike)):
            path = Path(path)
        elif not hasattr(path, "read_text"):
            raise ModelFileError(f"model file path must be a str or path, got {path!r}")
        return _read_model(path)


def available_models() -> tuple[str, ...]:
    """Names accepted by :meth:`Vehicle.load`."""
    folder = resources.files("deconflict_opt.models")
    return tuple(sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml")))


# ------------------------------------------------------------- model files

# parameter -> (accepted units with their factor to the SI unit stored, required?)
_SPEED = {"m/s": 1.0, "kn": KNOT, "km/h": 1.0 / 3.6}
_UNITS: dict[str, tuple[dict[str, float], bool]] = {
    "min_speed": (_SPEED, True),
    "max_speed": (_SPEED, True),
    "max_turn_rate": ({"deg/s": 1.0, "rad/s": 180.0 / math.pi}, True),
    "turn_lag": ({"s": 1.0}, True),
    "max_accel": ({"m/s^2": 1.0}, True),
    "mass": ({"kg": 1.0}, False),
    "mu": ({"kg/m": 1.0}, False),
    "v_p": (_SPEED, False),
}


def _read_model(path) -> Vehicle:
    where = str(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelFileError(f"{where}: cannot read model file: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{where}: malformed TOML: {exc}") from exc
    header, params = data.get("vehicle"), data.get("parameters")
    if not isinstance(header, dict) or not isinstance(params, dict):
        raise ModelFileError(f"{where}: needs a [vehicle] table and a [parameters] table")
    return vehicle_from_tables(where, header, params)


def vehicle_from_tables(where: str, header: dict, params: dict) -> Vehicle:
    """A vehicle from the two tables of a model file (also written inline in encounter files).

    ``where`` prefixes every error message (the file and the table).
    """
    values = {key: _parameter(where, key, params.get(key)) for key in _UNITS if key in params or _UNITS[key][1]}
    unknown = set(params) - set(_UNITS)
    if unknown:
        raise ModelFileError(f"{where}: unknown parameter(s) {sorted(unknown)}")
    braking_keys = ("mass", "mu", "v_p")
    present = [k for k in braking_keys if k in values]
    if present and len(present) != 3:
        raise ModelFileError(f"{where}: braking needs all of mass, mu, v_p; got only {present}")
    try:
        braking = Braking(*(values[k] for k in braking_keys)) if present else None
        return Vehicle(
            name=_checks.text("vehicle.name", header.get("name")),
            min_speed=values["min_speed"], max_speed=values["max_speed"],
            max_turn_rate_deg_s=values["max_turn_rate"], turn_lag=values["turn_lag"],
            braking=braking, max_accel=values["max_accel"],
        )
    except (ValueError, TypeError) as exc:
        raise ModelFileError(f"{where}: {exc}") from exc


def _parameter(where: str, key: str, entry: object) -> float:
    if entry is None:
        raise ModelFileError(f"{where}: missing parameter {key!r}")
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise ModelFileError(f"{where}: parameter {key!r} must be {{ value = ..., unit = ..., source = ... }}, got {entry!r}")
    units, _ = _UNITS[key]
    unit = entry["unit"]
    if unit not in units:
        raise ModelFileError(f"{where}: parameter {key!r} has unit {unit!r}; expected one of {sorted(units)}")
    value = entry["value"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ModelFileError(f"{where}: parameter {key!r} has value {value!r}; expected a number")
    if "source" not in entry:
        raise ModelFileError(f"{where}: parameter {key!r} must say where it comes from (source = ...)")
    return float(value) * units[unit]
