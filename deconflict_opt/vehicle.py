"""Vehicle parameter sets: speed range, turn dynamics and braking law.

Parameter files live in the project's ``models/`` folder (shipped inside the
package as ``deconflict_opt.models``). Each parameter is a TOML inline table
with its value, its unit and where it comes from::

    [vehicle]
    name = "paper"
    description = "..."

    [parameters]
    max_speed = { value = 12.0, unit = "m/s", source = "..." }

    [autopilot]   # optional: what the closed loop (deconflict_opt.flight.autopilot) needs beyond [parameters]
    thrust_lag = { value = 1.0, unit = "s", source = "..." }

Units are converted to SI on loading; an unknown unit, a missing parameter,
an unknown key or an unphysical value raises :class:`ModelFileError` naming
the file, the field and the value.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, replace
from importlib import resources
from pathlib import Path

from . import _checks
from .errors import InvalidInputError, ModelFileError
from .units import G0, KNOT


@dataclass(frozen=True)
class Braking:
    """Parameters of the braking laws (docs/design.md, braking laws).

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
class Autopilot:
    """Parameters of the flight-control loops (:mod:`deconflict_opt.flight.autopilot`) beyond the vehicle's.

    The turn-rate lag (``Vehicle.turn_lag``) and limit, and the braking plant (``Vehicle.braking``), are
    the vehicle's own: the optimiser and the autopilot read the same numbers.

    Attributes
    ----------
    thrust_lag : float
        Time constant in s of the first-order lag between commanded and actual thrust (or, for a
        multirotor, horizontal force by tilting).
    max_thrust : float
        Largest forward thrust in N; reverse thrust is limited by the braking law to ``mu * v_p**2``.
    max_bank_deg : float or None
        Bank-angle limit in degrees of a vehicle that turns by banking (turn rate ``g tan φ / V``); the
        lag ``Vehicle.turn_lag`` then acts on the bank angle. ``None``: the lag acts on the turn rate.
    design_step : float
        Size in m of the track-offset step (across and along track) the design is checked on.
    planning_margin : float
        Metres added per UAV to ``d_min`` by :func:`deconflict_opt.flight.closed_loop.plan` (the measured drift
        of the closed loop from the optimiser's model, with a safety factor).
    """

    thrust_lag: float
    max_thrust: float
    max_bank_deg: float | None
    design_step: float
    planning_margin: float

    def __post_init__(self) -> None:
        for name in ("thrust_lag", "max_thrust", "design_step"):
            object.__setattr__(self, name, _checks.positive(f"Autopilot.{name}", getattr(self, name)))
        object.__setattr__(self, "planning_margin",
                           _checks.non_negative("Autopilot.planning_margin", self.planning_margin))
        if self.max_bank_deg is not None:
            bank = _checks.positive("Autopilot.max_bank_deg", self.max_bank_deg)
            if bank >= 90.0:
                raise ModelFileError(f"Autopilot.max_bank_deg must be < 90, got {self.max_bank_deg!r}")
            object.__setattr__(self, "max_bank_deg", bank)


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
    autopilot : Autopilot or None
        Flight-control parameters; needed to fly a manoeuvre in closed loop
        (:func:`deconflict_opt.flight.closed_loop.simulate`).
    """

    name: str
    min_speed: float
    max_speed: float
    max_turn_rate_deg_s: float
    turn_lag: float
    braking: Braking | None
    max_accel: float
    autopilot: Autopilot | None = None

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
        if self.autopilot is not None:
            self._check_autopilot()

    def _check_autopilot(self) -> None:
        """The closed loop must be able to fly whatever the optimiser plans for this vehicle."""
        ap = self.autopilot
        if not isinstance(ap, Autopilot):
            raise ModelFileError(f"Vehicle.autopilot must be an Autopilot or None, got {ap!r}")
        if self.braking is None or not math.isfinite(self.max_speed) or not math.isfinite(self.max_accel) \
                or not math.isfinite(self.max_turn_rate_deg_s) or self.turn_lag <= 0.0:
            raise ModelFileError(f"Vehicle.autopilot needs a braking model, finite max_speed, max_accel and "
                                 f"max_turn_rate and turn_lag > 0 (the plant it controls); vehicle {self.name!r}")
        b = self.braking
        needed = b.mu * self.max_speed ** 2 + b.mass * self.max_accel
        if ap.max_thrust < needed:
            raise ModelFileError(
                f"Autopilot.max_thrust ({ap.max_thrust!r} N) cannot hold max_speed {self.max_speed:.6g} m/s while "
                f"accelerating at max_accel: needs >= mu V^2 + m a = {needed:.6g} N")
        if ap.max_bank_deg is not None:
            at_max = math.degrees(G0 * math.tan(math.radians(ap.max_bank_deg)) / self.max_speed)
            if self.max_turn_rate_deg_s > at_max:
                raise ModelFileError(
                    f"Vehicle.max_turn_rate_deg_s ({self.max_turn_rate_deg_s!r}) exceeds the bank-limited turn rate "
                    f"g tan({ap.max_bank_deg:.6g} deg) / max_speed = {at_max:.6g} deg/s at max_speed")

    def with_authority(self, authority: float) -> Vehicle:
        """This vehicle as a planner should see it to leave its flight control a reserve.

        The turn rate, the acceleration and the reverse thrust of active braking (``mu v_p²``) at
        ``authority`` (0 < authority <= 1) of their limits; speed range, lags, mass, drag and autopilot
        unchanged. A plan of this vehicle is flown by the real one with ``1 - authority`` of each limit
        left for the feedback (:func:`deconflict_opt.flight.closed_loop.plan`).
        """
        a = _checks.positive("authority", authority)
        if a > 1.0:
            raise InvalidInputError(f"authority must be in (0, 1], got {authority!r}")
        braking = None if self.braking is None else replace(self.braking, v_p=self.braking.v_p * math.sqrt(a))
        return replace(self, max_turn_rate_deg_s=self.max_turn_rate_deg_s * a, max_accel=self.max_accel * a,
                       braking=braking)

    def can_fly_plans_of(self, planned: Vehicle) -> bool:
        """True when a plan made for ``planned`` asks nothing of this vehicle beyond its limits: the same
        vehicle with turn rate, acceleration and reverse thrust no greater (e.g. ``with_authority``)."""
        if self.braking is None or planned.braking is None:
            return planned == self
        same = (planned.name, planned.min_speed, planned.max_speed, planned.turn_lag, planned.autopilot,
                planned.braking.mass, planned.braking.mu) == (self.name, self.min_speed, self.max_speed,
                                                              self.turn_lag, self.autopilot, self.braking.mass,
                                                              self.braking.mu)
        return (same and planned.max_turn_rate_deg_s <= self.max_turn_rate_deg_s
                and planned.max_accel <= self.max_accel and planned.braking.v_p <= self.braking.v_p)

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


# [autopilot] entries: (units, required?, the Autopilot field)
_AUTOPILOT: dict[str, tuple[dict[str, float], bool, str]] = {
    "thrust_lag": ({"s": 1.0}, True, "thrust_lag"),
    "max_thrust": ({"N": 1.0}, True, "max_thrust"),
    "max_bank": ({"deg": 1.0}, False, "max_bank_deg"),
    "design_step": ({"m": 1.0}, True, "design_step"),
    "planning_margin": ({"m": 1.0}, True, "planning_margin"),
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
    unknown = set(data) - {"vehicle", "parameters", "autopilot"}
    if unknown:
        raise ModelFileError(f"{where}: unknown table(s) {sorted(unknown)}")
    return vehicle_from_tables(where, header, params, data.get("autopilot"))


def vehicle_from_tables(where: str, header: dict, params: dict, autopilot: dict | None = None) -> Vehicle:
    """A vehicle from the tables of a model file (also written inline in encounter files).

    ``where`` prefixes every error message (the file and the table); ``autopilot`` is the optional
    ``[autopilot]`` table.
    """
    values = {key: _parameter(where, key, params.get(key), _UNITS[key][0])
              for key in _UNITS if key in params or _UNITS[key][1]}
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
            braking=braking, max_accel=values["max_accel"], autopilot=_read_autopilot(where, autopilot),
        )
    except (ValueError, TypeError) as exc:
        raise ModelFileError(f"{where}: {exc}") from exc


def _read_autopilot(where: str, table: object) -> Autopilot | None:
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ModelFileError(f"{where}: [autopilot] must be a table, got {table!r}")
    unknown = set(table) - set(_AUTOPILOT)
    if unknown:
        raise ModelFileError(f"{where}: unknown autopilot parameter(s) {sorted(unknown)}")
    fields = {"max_bank_deg": None}
    for key, (units, required, field_name) in _AUTOPILOT.items():
        if key in table or required:
            fields[field_name] = _parameter(where, key, table.get(key), units, "autopilot parameter")
    return Autopilot(**fields)


def _parameter(where: str, key: str, entry: object, units: dict[str, float], kind: str = "parameter") -> float:
    if entry is None:
        raise ModelFileError(f"{where}: missing {kind} {key!r}")
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise ModelFileError(f"{where}: {kind} {key!r} must be {{ value = ..., unit = ..., source = ... }}, got {entry!r}")
    unit = entry["unit"]
    if unit not in units:
        raise ModelFileError(f"{where}: {kind} {key!r} has unit {unit!r}; expected one of {sorted(units)}")
    value = entry["value"]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise ModelFileError(f"{where}: {kind} {key!r} has value {value!r}; expected a number")
    if "source" not in entry:
        raise ModelFileError(f"{where}: {kind} {key!r} must say where it comes from (source = ...)")
    return float(value) * units[unit]
