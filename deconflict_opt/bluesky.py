"""BlueSky scenario files (``.scn``): an encounter read from their ``CRE`` lines, a resolution written as
the commands that fly it.

A scenario file is lines of ``HH:MM:SS.hh>COMMAND args`` (arguments separated by commas or spaces,
``#`` starting a comment, a trailing ``\\`` continuing a line). Read: every ``CRE
acid,type,lat,lon,hdg,alt,spd`` at time 0 is a UAV (all seven fields required; decimal degrees, a true
heading, altitude in ft or ``FLnnn``, speed in knots); every other command is ignored and listed in the
scenario's description; an aircraft created later is an error (an encounter is a state at t = 0).
Written: the ``CRE`` lines, then each UAV's ``HDG`` and ``SPD`` commands: to its evasion course at its
turn onset and speed at its braking onset, back to its programme course and speed at its return time.

Conversions: BlueSky's speed is calibrated airspeed (CAS) in knots; UAVs fly low and slowly, where CAS
and true airspeed differ by under 1 % (0.6 % at 120 m in the standard atmosphere), so CAS is taken as
TAS here both ways, and with no wind as the ground speed the encounter uses. The heading is taken as
the course (no wind). Altitude (ft, 0.3048 m; ``FL`` in hundreds of ft) is taken as height above the
WGS84 ellipsoid: positions go through :class:`deconflict_opt.geography.LocalFrame`, whose origin is
the first aircraft's position unless one is given. A scenario carries no separation: ``d_min`` is given
by the caller (``deconflict solve FILE.scn --d-min 50``).

BlueSky flies its own turn and speed dynamics (its performance model of the aircraft type, ``M600``,
a DJI Matrice 600, by default), not the vehicle model of the plan: the separation it achieves is close
to the planned one, not equal to it. Times are written to the hundredth of a second.
"""

from __future__ import annotations

import math
import os
import re
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from . import _checks
from .encounter import UAV, Encounter
from .errors import InvalidInputError, InvalidTypeError
from .geography import GeoPoint, LocalFrame, check_latitude, check_longitude
from .resolution import Manoeuvre
from .scenario import Scenario
from .summary import COURSE_TOL_DEG, SPEED_TOL
from .units import KNOT
from .vehicle import Vehicle

FOOT = 0.3048
"""One foot in metres."""
DEFAULT_TYPE = "M600"
"""Aircraft type written in ``CRE`` lines: BlueSky's (OpenAP) DJI Matrice 600 multirotor."""
CRE_FIELDS = ("acid", "type", "lat", "lon", "hdg", "alt", "spd")
"""The fields of a ``CRE`` line, in order."""
_MACH_KNOTS = (0.1, 1.0)
"""BlueSky reads a speed strictly between these as a Mach number, not knots."""
_ACID = re.compile(r"[A-Za-z0-9_-]+")


@dataclass(frozen=True)
class ScnLine:
    """One command of a scenario file.

    Attributes
    ----------
    number : int
        Its line number in the file (the first, for a continued line), from 1.
    time : float
        When it runs (s).
    command : str
        Its name, upper case.
    args : tuple of str
        Its arguments (an empty string where two commas meet).
    """

    number: int
    time: float
    command: str
    args: tuple[str, ...]


@dataclass(frozen=True)
class Aircraft:
    """An aircraft of a ``CRE`` line, in SI units.

    Attributes
    ----------
    acid, actype : str
        Callsign and aircraft type.
    position : GeoPoint
        Latitude, longitude and altitude (m).
    course_deg : float
        Heading (deg, true), taken as the course.
    speed : float
        Speed (m/s; the knots of the file, CAS taken as TAS).
    line : int
        Its line number in the file.
    """

    acid: str
    actype: str
    position: GeoPoint
    course_deg: float
    speed: float
    line: int


# ------------------------------------------------------------------ reading

def scn_lines(text: str, where: str = "<string>") -> tuple[ScnLine, ...]:
    """The commands of a scenario file's text, checked: every line not blank nor a comment must be
    ``HH:MM:SS.hh>COMMAND args``; errors name ``where``, the line number and what is wrong."""
    out, pending, first = [], "", 0
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line and not pending:
            continue
        if not pending:
            first = number
        line = pending + line
        if line.endswith("\\"):
            pending = line[:-1].strip() + " "
            continue
        pending = ""
        out.append(_scn_line(line, first, where))
    if pending:
        raise InvalidInputError(f"{where}: line {first}: the file ends inside a continued line ('\\')")
    return tuple(out)


def _scn_line(line: str, number: int, where: str) -> ScnLine:
    stamp, sep, rest = line.partition(">")
    if not sep:
        raise InvalidInputError(f"{where}: line {number}: expected 'HH:MM:SS.hh>COMMAND args', got {line!r}")
    time = _timestamp(stamp.strip(), f"{where}: line {number}: timestamp")
    tokens = re.split(r"\s*,\s*|\s+", rest.strip())
    if not tokens[0]:
        raise InvalidInputError(f"{where}: line {number}: no command after '>' in {line!r}")
    return ScnLine(number, time, tokens[0].upper(), tuple(tokens[1:]))


def _timestamp(text: str, field: str) -> float:
    parts = text.split(":")
    try:
        if len(parts) != 3:
            raise ValueError
        hours, minutes, seconds = int(parts[0]), int(parts[1]), float(parts[2])
    except ValueError:
        raise InvalidInputError(f"{field}: expected HH:MM:SS.hh, got {text!r}") from None
    if hours < 0 or not 0 <= minutes < 60 or not (math.isfinite(seconds) and 0.0 <= seconds < 60.0):
        raise InvalidInputError(f"{field}: expected HH:MM:SS.hh with minutes and seconds below 60, got {text!r}")
    return 3600.0 * hours + 60.0 * minutes + seconds


def cre_aircraft(line: ScnLine, where: str = "<string>") -> Aircraft:
    """The aircraft of a ``CRE`` line; errors name ``where``, the line number and the field."""
    prefix = f"{where}: line {line.number}: CRE"
    if len(line.args) != len(CRE_FIELDS):
        raise InvalidInputError(f"{prefix} needs the {len(CRE_FIELDS)} fields {','.join(CRE_FIELDS)}, got "
                                f"{len(line.args)}: {', '.join(line.args) or 'none'}")
    value = dict(zip(CRE_FIELDS, line.args))
    for name, text in value.items():
        if not text:
            raise InvalidInputError(f"{prefix} {name}: empty (every field is required here)")
    if not _ACID.fullmatch(value["acid"]):
        raise InvalidInputError(f"{prefix} acid: letters, digits, '_' and '-' only, got {value['acid']!r}")
    lat = _field(prefix, "lat", value["lat"], lambda t: check_latitude("lat", _decimal(t, "decimal degrees")))
    lon = _field(prefix, "lon", value["lon"], lambda t: check_longitude("lon", _decimal(t, "decimal degrees")))
    course = _field(prefix, "hdg", value["hdg"], _heading)
    alt = _field(prefix, "alt", value["alt"], _altitude)
    speed = _field(prefix, "spd", value["spd"], _speed)
    return Aircraft(value["acid"], value["type"], GeoPoint(lat, lon, alt), course, speed, line.number)


def _field(prefix: str, name: str, text: str, parse) -> float:
    try:
        return parse(text)
    except (ValueError, TypeError) as exc:
        raise InvalidInputError(f"{prefix} {name}: {exc}") from None


def _decimal(text: str, what: str) -> float:
    try:
        x = float(text)
    except ValueError:
        raise ValueError(f"expected {what}, got {text!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"must be finite, got {text!r}")
    return x


def _heading(text: str) -> float:
    """A true heading in degrees (``T`` suffix allowed); magnetic (``M``) needs a declination model."""
    if text.upper().endswith("M"):
        raise ValueError(f"magnetic headings are not read (no declination model), got {text!r}; give it true")
    return _decimal(text[:-1] if text.upper().endswith("T") else text, "a heading in degrees")


def _altitude(text: str) -> float:
    """Altitude in m from ft, or ``FLnnn`` (hundreds of ft)."""
    if text.upper().startswith("FL"):
        return 100.0 * _decimal(text[2:], "FL and a number") * FOOT
    return _decimal(text, "an altitude in ft or FLnnn") * FOOT


def _speed(text: str) -> float:
    """Speed in m/s from knots; Mach numbers (``M.5``, or a bare number in (0.1, 1)) are refused."""
    knots = _decimal(text, "a speed in knots") if "M" not in text.upper() else math.nan
    if math.isnan(knots) or _MACH_KNOTS[0] < knots < _MACH_KNOTS[1]:
        raise ValueError(f"Mach numbers are not read (BlueSky reads {text!r} as Mach); give knots")
    if knots < 0.0:
        raise ValueError(f"must be >= 0 kn, got {text!r}")
    return knots * KNOT


def parse_scn(text: str, d_min: float, where: str = "<string>", name: str = "scenario",
              vehicle: Vehicle | None = None, origin: GeoPoint | None = None) -> Scenario:
    """A scenario file's aircraft created at time 0 as an encounter.

    Parameters
    ----------
    text : str
        The file's text.
    d_min : float
        The permitted distance (m): a scenario carries none.
    where, name : str
        The file, in error messages, and the scenario's name.
    vehicle : Vehicle, optional
        Every UAV's (default: ideal).
    origin : GeoPoint, optional
        The local frame's origin (default: the first aircraft's position).

    Returns
    -------
    Scenario
        With its ``frame``; its description lists the commands ignored.
    """
    d_min = _checks.positive("d_min", d_min)
    vehicle = Vehicle.ideal() if vehicle is None else vehicle
    lines = scn_lines(text, where)
    aircraft = _created(lines, where)
    frame = LocalFrame(aircraft[0].position if origin is None else origin)
    uavs = tuple(_uav(a, frame, vehicle, where) for a in aircraft)
    ignored = Counter(line.command for line in lines if line.command not in ("CRE", "CREATE"))
    note = f"; ignored: {', '.join(f'{c} ×{k}' for c, k in sorted(ignored.items()))}" if ignored else ""
    description = f"BlueSky scenario: {len(uavs)} aircraft from CRE lines (CAS taken as TAS){note}"
    try:
        encounter = Encounter(uavs, d_min)
    except (ValueError, TypeError) as exc:
        raise InvalidInputError(f"{where}: {exc}") from exc
    return Scenario(name, description, encounter, frame=frame)


def _created(lines: Sequence[ScnLine], where: str) -> list[Aircraft]:
    """The aircraft of the ``CRE`` lines: at time 0, unique callsigns (BlueSky ignores their case), two or more."""
    aircraft, seen = [], {}
    for line in lines:
        if line.command not in ("CRE", "CREATE"):
            continue
        a = cre_aircraft(line, where)
        if line.time != 0.0:
            raise InvalidInputError(f"{where}: line {line.number}: CRE {a.acid} at {format_time(line.time)}: an "
                                    "encounter is the aircraft created at time 0")
        if a.acid.upper() in seen:
            raise InvalidInputError(f"{where}: line {line.number}: CRE acid: {a.acid!r} was created on line "
                                    f"{seen[a.acid.upper()]} already")
        seen[a.acid.upper()] = line.number
        aircraft.append(a)
    if len(aircraft) < 2:
        raise InvalidInputError(f"{where}: an encounter needs at least 2 aircraft (CRE lines at time 0), "
                                f"got {len(aircraft)}")
    return aircraft


def _uav(a: Aircraft, frame: LocalFrame, vehicle: Vehicle, where: str) -> UAV:
    local = frame.to_local(a.position)
    try:
        return UAV(a.acid, local.east, local.north, a.course_deg, a.speed, vehicle)
    except (ValueError, TypeError) as exc:
        raise InvalidInputError(f"{where}: line {a.line}: CRE {a.acid}: {exc}") from exc


def load_scn(path: str | os.PathLike, d_min: float, vehicle: Vehicle | None = None,
             origin: GeoPoint | None = None) -> Scenario:
    """Read a BlueSky scenario file as an encounter (:func:`parse_scn`; named after the file's stem)."""
    if not isinstance(path, (str, os.PathLike)):
        raise InvalidTypeError(f"scenario file path must be a str or path, got {path!r}")
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read BlueSky scenario file: {exc}") from exc
    return parse_scn(text, d_min, str(path), path.stem, vehicle, origin)


# ------------------------------------------------------------------ writing

@dataclass(frozen=True)
class TimedCommand:
    """A scenario file's command: what (``HDG UAV1,48.6``) and when (s)."""

    time: float
    text: str

    def line(self) -> str:
        """The command as a scenario file's line."""
        return f"{format_time(self.time)}>{self.text}"


def format_time(t: float) -> str:
    """``HH:MM:SS.hh`` of a time in seconds (to the hundredth)."""
    hundredths = round(_checks.non_negative("time", t) * 100.0)
    seconds, cs = divmod(hundredths, 100)
    minutes, s = divmod(seconds, 60)
    h, m = divmod(minutes, 60)
    return f"{h:02d}:{m:02d}:{s:02d}.{cs:02d}"


def _number(x: float, decimals: int) -> str:
    """Fixed-point text without trailing zeros (BlueSky's heading parser takes no exponent)."""
    text = f"{x:.{decimals}f}".rstrip("0").rstrip(".")
    return "0" if text in ("", "-0") else text


def _knots(speed: float, who: str) -> str:
    knots = speed / KNOT
    if _MACH_KNOTS[0] < round(knots, 10) < _MACH_KNOTS[1]:
        raise InvalidInputError(f"{who}: speed {knots:.6g} kn lies in (0.1, 1) kn, which BlueSky reads as a "
                                "Mach number: not writable")
    return _number(knots, 10)


def _check_names(encounter: Encounter) -> None:
    """Callsigns BlueSky can take: no separators, unique whatever their case."""
    upper: dict[str, str] = {}
    for name in encounter.names:
        if not _ACID.fullmatch(name):
            raise InvalidInputError(f"UAV {name!r}: a BlueSky callsign takes letters, digits, '_' and '-' only")
        if name.upper() in upper:
            raise InvalidInputError(f"UAVs {upper[name.upper()]!r} and {name!r}: the same BlueSky callsign "
                                    "(BlueSky ignores case)")
        upper[name.upper()] = name


def creation_commands(encounter: Encounter, frame: LocalFrame, aircraft_type: str = DEFAULT_TYPE) -> list[TimedCommand]:
    """The ``CRE`` commands of an encounter's UAVs at time 0, each at the frame origin's altitude."""
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    _check_names(encounter)
    _checks.text("aircraft_type", aircraft_type)
    if not _ACID.fullmatch(aircraft_type):
        raise InvalidInputError(f"aircraft_type: letters, digits, '_' and '-' only, got {aircraft_type!r}")
    alt_ft = _number(frame.origin.alt_m / FOOT, 6)
    out = []
    for u in encounter.uavs:
        p = frame.to_geodetic(u.x, u.y)
        out.append(TimedCommand(0.0, f"CRE {u.name},{aircraft_type},{_number(p.lat_deg, 13)},{_number(p.lon_deg, 13)},"
                                     f"{_number(u.course_deg, 10)},{alt_ft},{_knots(u.speed, u.name)}"))
    return out


def manoeuvre_commands(encounter: Encounter, manoeuvres: Sequence[Manoeuvre]) -> list[TimedCommand]:
    """Each UAV's ``HDG`` (course changed by more than :data:`~deconflict_opt.summary.COURSE_TOL_DEG`) and
    ``SPD`` (speed changed by more than :data:`~deconflict_opt.summary.SPEED_TOL`) commands: the evasion
    at its turn and braking onsets, the programme again at its return time (when finite); by time."""
    if len(manoeuvres) != len(encounter.uavs):
        raise InvalidInputError(f"manoeuvres: one per UAV ({len(encounter.uavs)}), got {len(manoeuvres)}")
    out = []
    for u, m in zip(encounter.uavs, manoeuvres):
        if not isinstance(m, Manoeuvre) or m.uav != u.name:
            raise InvalidInputError(f"manoeuvres: expected the Manoeuvre of {u.name!r}, got {m!r}")
        back = math.isfinite(m.return_time)
        if abs(m.course_change_deg) > COURSE_TOL_DEG:
            out.append(TimedCommand(m.turn_onset, f"HDG {u.name},{_number(m.course_deg, 10)}"))
            if back:
                out.append(TimedCommand(m.return_time, f"HDG {u.name},{_number(u.course_deg, 10)}"))
        if abs(m.speed - u.speed) > SPEED_TOL:
            out.append(TimedCommand(m.brake_onset, f"SPD {u.name},{_knots(m.speed, u.name)}"))
            if back:
                out.append(TimedCommand(m.return_time, f"SPD {u.name},{_knots(u.speed, u.name)}"))
    return sorted(out, key=lambda c: c.time)


def to_scn(encounter: Encounter, frame: LocalFrame, manoeuvres: Sequence[Manoeuvre] | None = None,
           title: str = "", aircraft_type: str = DEFAULT_TYPE) -> str:
    """A BlueSky scenario that creates the encounter's UAVs and, given their manoeuvres, flies them.

    Parameters
    ----------
    encounter : Encounter
    frame : LocalFrame
        Where the encounter's plane lies (every UAV at its origin's altitude).
    manoeuvres : sequence of Manoeuvre, optional
        One per UAV, in the encounter's order (a :class:`~deconflict_opt.resolution.Resolution`'s);
        none: only the ``CRE`` lines.
    title : str
        A comment at the top.
    aircraft_type : str
        BlueSky's aircraft type of every UAV (its performance model).

    Returns
    -------
    str
        The file's text, read back by :func:`parse_scn` to the same positions, courses and speeds.
    """
    if not isinstance(frame, LocalFrame):
        raise InvalidTypeError(f"frame must be a LocalFrame, got {frame!r}")
    o = frame.origin
    head = [f"# {title or 'deconflict_opt encounter'} (BlueSky scenario written by deconflict_opt.bluesky)",
            f"# local frame origin: {_number(o.lat_deg, 9)}, {_number(o.lon_deg, 9)} (WGS84), {_number(o.alt_m, 3)} m",
            "# speeds in knots, CAS taken as TAS; headings true; every UAV at the origin's altitude",
            f"00:00:00.00>PAN {_number(o.lat_deg, 9)},{_number(o.lon_deg, 9)}"]
    commands = creation_commands(encounter, frame, aircraft_type)
    if manoeuvres is not None:
        commands += manoeuvre_commands(encounter, manoeuvres)
    return "\n".join(head + [c.line() for c in commands]) + "\n"


def write_scn(path: str | os.PathLike, encounter: Encounter, frame: LocalFrame,
              manoeuvres: Sequence[Manoeuvre] | None = None, title: str = "",
              aircraft_type: str = DEFAULT_TYPE) -> Path:
    """Write :func:`to_scn` to a file; returns its path."""
    path = Path(path)
    text = to_scn(encounter, frame, manoeuvres, title, aircraft_type)
    try:
        path.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InvalidInputError(f"{path}: cannot write the BlueSky scenario: {exc.strerror or exc}") from None
    return path
