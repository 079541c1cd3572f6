"""The situations the library analyses, as validated, frozen data.

Frame: local tangent plane, ``x`` east, ``y`` north, metres. Courses and
bearings clockwise from true north in degrees at the API; values outside
``[0, 360)`` are normalised on construction (``-10`` becomes ``350``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import _checks
from .angles import ArcSet, arcs_union, wrap_deg
from .errors import InvalidInputError, InvalidTypeError
from .vehicle import Vehicle


def unit_vector(course_rad):
    """Unit vector ``(east, north)`` of a course or bearing in radians."""
    return np.sin(course_rad), np.cos(course_rad)


def _two_names(names: object) -> None:
    """Refuse anything but two distinct non-empty strings (the names of a pair's UAVs)."""
    if not isinstance(names, Sequence) or isinstance(names, str):
        raise InvalidTypeError(f"names must be a pair of strings, got {names!r}")
    if len(names) != 2:
        raise InvalidInputError(f"names must be two distinct non-empty strings, got {len(names)}: {names!r}")
    for i, name in enumerate(names):
        _checks.text(f"names[{i}]", name)
    if names[0] == names[1]:
        raise InvalidInputError(f"names must be two distinct non-empty strings, got the duplicate {names!r}")


@dataclass(frozen=True)
class Pair:
    """Two UAVs in the paper's relative form.

    Attributes
    ----------
    bearing_deg : float
        Bearing from UAV 1 to UAV 2: ``p2 - p1 = distance * (sin α, cos α)``.
    distance : float
        Current distance in m (>= 0).
    course1_deg, speed1, course2_deg, speed2 : float
        Courses in degrees, speeds in m/s (>= 0).
    d_min : float
        Permitted distance of closest approach in m (> 0).
    """

    bearing_deg: float
    distance: float
    course1_deg: float
    speed1: float
    course2_deg: float
    speed2: float
    d_min: float

    def __post_init__(self) -> None:
        for name in ("bearing_deg", "course1_deg", "course2_deg"):
            object.__setattr__(self, name, wrap_deg(_checks.real(f"Pair.{name}", getattr(self, name))))
        for name in ("distance", "speed1", "speed2"):
            object.__setattr__(self, name, _checks.non_negative(f"Pair.{name}", getattr(self, name)))
        object.__setattr__(self, "d_min", _checks.positive("Pair.d_min", self.d_min))

    @property
    def separation_lost(self) -> bool:
        """True when the UAVs are already within ``d_min`` (no manoeuvre can undo it)."""
        return self.distance <= self.d_min

    def swapped(self) -> Pair:
        """The same situation with UAVs 1 and 2 exchanged."""
        return Pair(self.bearing_deg + 180.0, self.distance, self.course2_deg, self.speed2,
                    self.course1_deg, self.speed1, self.d_min)

    def with_motion(self, course1_deg=None, speed1=None, course2_deg=None, speed2=None) -> Pair:
        """The same geometry with some courses/speeds replaced (a candidate manoeuvre)."""
        return Pair(self.bearing_deg, self.distance,
                    self.course1_deg if course1_deg is None else course1_deg,
                    self.speed1 if speed1 is None else speed1,
                    self.course2_deg if course2_deg is None else course2_deg,
                    self.speed2 if speed2 is None else speed2, self.d_min)

    def relative_state(self) -> tuple[float, float, float, float]:
        """``(rx, ry, ux, uy)``: position and velocity of UAV 2 relative to UAV 1."""
        bx, by = unit_vector(math.radians(self.bearing_deg))
        e1x, e1y = unit_vector(math.radians(self.course1_deg))
        e2x, e2y = unit_vector(math.radians(self.course2_deg))
        return (float(self.distance * bx), float(self.distance * by),
                float(self.speed2 * e2x - self.speed1 * e1x), float(self.speed2 * e2y - self.speed1 * e1y))


@dataclass(frozen=True)
class UAV:
    """One UAV at t = 0.

    Attributes
    ----------
    name : str
        Unique within its encounter.
    x, y : float
        Position in m (east, north).
    course_deg, speed : float
        Programme course in degrees and speed in m/s (within the vehicle's range).
    vehicle : Vehicle
        What it can do.
    can_turn, can_change_speed : bool
        Which manoeuvres it may perform.
    """

    name: str
    x: float
    y: float
    course_deg: float
    speed: float
    vehicle: Vehicle
    can_turn: bool = True
    can_change_speed: bool = True

    def __post_init__(self) -> None:
        _checks.text("UAV.name", self.name)
        where = f"UAV {self.name!r}"
        object.__setattr__(self, "x", _checks.real(f"{where}: x", self.x))
        object.__setattr__(self, "y", _checks.real(f"{where}: y", self.y))
        object.__setattr__(self, "course_deg", wrap_deg(_checks.real(f"{where}: course_deg", self.course_deg)))
        speed = _checks.non_negative(f"{where}: speed", self.speed)
        if not isinstance(self.vehicle, Vehicle):
            raise InvalidTypeError(f"{where}: vehicle must be a Vehicle, got {self.vehicle!r}")
        if not self.vehicle.min_speed <= speed <= self.vehicle.max_speed:
            raise InvalidInputError(
                f"{where}: speed {speed!r} m/s is outside the range of vehicle {self.vehicle.name!r} "
                f"[{self.vehicle.min_speed}, {self.vehicle.max_speed}] m/s")
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "can_turn", _checks.boolean(f"{where}: can_turn", self.can_turn))
        object.__setattr__(self, "can_change_speed", _checks.boolean(f"{where}: can_change_speed", self.can_change_speed))

    @property
    def velocity(self) -> tuple[float, float]:
        ex, ey = unit_vector(math.radians(self.course_deg))
        return self.speed * float(ex), self.speed * float(ey)


@dataclass(frozen=True)
class CourseSector:
    """A navigational hazard: courses from ``from_deg`` clockwise to ``to_deg`` are forbidden to ``uav``.

    Both ends are normalised to ``[0, 360)``, except that a sector of a full turn or more
    (``to_deg - from_deg >= 360`` as given) is kept as ``to_deg = from_deg + 360``: every course.
    """

    uav: str
    from_deg: float
    to_deg: float

    def __post_init__(self) -> None:
        _checks.text("CourseSector.uav", self.uav)
        lo = _checks.real("CourseSector.from_deg", self.from_deg)
        hi = _checks.real("CourseSector.to_deg", self.to_deg)
        object.__setattr__(self, "from_deg", wrap_deg(lo))
        object.__setattr__(self, "to_deg", self.from_deg + 360.0 if hi - lo >= 360.0 else wrap_deg(hi))


@dataclass(frozen=True)
class KeepOutZone:
    """A static circular keep-out zone: no UAV may come closer than ``radius`` (m) to ``(x, y)``."""

    name: str
    x: float
    y: float
    radius: float

    def __post_init__(self) -> None:
        _checks.text("KeepOutZone.name", self.name)
        for field_name in ("x", "y"):
            object.__setattr__(self, field_name, _checks.real(f"KeepOutZone.{field_name}", getattr(self, field_name)))
        object.__setattr__(self, "radius", _checks.positive("KeepOutZone.radius", self.radius))


@dataclass(frozen=True)
class Encounter:
    """N >= 2 UAVs, the permitted distance and the hazards of the manoeuvring area."""

    uavs: tuple[UAV, ...]
    d_min: float
    hazards: tuple[CourseSector | KeepOutZone, ...] = field(default=())

    def __post_init__(self) -> None:
        if not isinstance(self.uavs, Sequence) or isinstance(self.uavs, str):
            raise InvalidTypeError(f"Encounter.uavs must be a sequence of UAV, got {self.uavs!r}")
        uavs = tuple(self.uavs)
        if len(uavs) < 2:
            raise InvalidInputError(f"Encounter.uavs needs at least 2 UAVs, got {len(uavs)}")
        for i, u in enumerate(uavs):
            if not isinstance(u, UAV):
                raise InvalidTypeError(f"Encounter.uavs[{i}] must be a UAV, got {u!r}")
        names = [u.name for u in uavs]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            raise InvalidInputError(f"Encounter.uavs: duplicate UAV names {duplicates}")
        object.__setattr__(self, "uavs", uavs)
        object.__setattr__(self, "d_min", _checks.positive("Encounter.d_min", self.d_min))
        if not isinstance(self.hazards, Sequence) or isinstance(self.hazards, str):
            raise InvalidTypeError(f"Encounter.hazards must be a sequence of CourseSector or KeepOutZone, "
                                   f"got {self.hazards!r}")
        hazards = tuple(self.hazards)
        for i, h in enumerate(hazards):
            if not isinstance(h, (CourseSector, KeepOutZone)):
                raise InvalidTypeError(f"Encounter.hazards[{i}] must be a CourseSector or KeepOutZone, got {h!r}")
            if isinstance(h, CourseSector) and h.uav not in names:
                raise InvalidInputError(f"Encounter.hazards[{i}].uav: no UAV named {h.uav!r}")
        object.__setattr__(self, "hazards", hazards)

    @cached_property
    def names(self) -> tuple[str, ...]:
        """The UAVs' names, in order."""
        return tuple(u.name for u in self.uavs)

    def index(self, uav: int | str) -> int:
        """Position of a UAV given by index or name."""
        names = self.names
        if isinstance(uav, str):
            if uav not in names:
                raise InvalidInputError(f"no UAV named {uav!r}; have {list(names)}")
            return names.index(uav)
        if isinstance(uav, bool) or not isinstance(uav, int) or not -len(names) <= uav < len(names):
            raise InvalidInputError(f"UAV index {uav!r} out of range for {len(names)} UAVs")
        return uav % len(names)

    def pair(self, first: int | str = 0, second: int | str = 1) -> Pair:
        """The relative form of two of the UAVs."""
        a, b = self.uavs[self.index(first)], self.uavs[self.index(second)]
        dx, dy = b.x - a.x, b.y - a.y
        return Pair(math.degrees(math.atan2(dx, dy)), math.hypot(dx, dy),
                    a.course_deg, a.speed, b.course_deg, b.speed, self.d_min)

    def forbidden_courses(self, uav: int | str) -> ArcSet:
        """The union of the course sectors forbidden to a UAV."""
        name = self.uavs[self.index(uav)].name
        return arcs_union([(h.from_deg, h.to_deg) for h in self.hazards if isinstance(h, CourseSector)
                           and h.uav == name])

    @property
    def zones(self) -> tuple[KeepOutZone, ...]:
        """The keep-out zones among the hazards."""
        return tuple(h for h in self.hazards if isinstance(h, KeepOutZone))

    def zone_pair(self, uav: int | str, zone: KeepOutZone) -> Pair:
        """A UAV and a zone in the paper's relative form: the zone is a motionless UAV 2, d_min its radius."""
        u = self.uavs[self.index(uav)]
        dx, dy = zone.x - u.x, zone.y - u.y
        return Pair(math.degrees(math.atan2(dx, dy)), math.hypot(dx, dy), u.course_deg, u.speed, 0.0, 0.0,
                    zone.radius)

    def states(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Arrays ``x, y, vx, vy`` of all UAVs (for vectorised detection)."""
        x = np.array([u.x for u in self.uavs])
        y = np.array([u.y for u in self.uavs])
        v = np.array([u.velocity for u in self.uavs])
        return x, y, v[:, 0], v[:, 1]

    @classmethod
    def from_pair(cls, pair: Pair, vehicle: Vehicle, names: tuple[str, str] = ("UAV1", "UAV2"),
                  hazards: tuple[CourseSector | KeepOutZone, ...] = ()) -> Encounter:
        """UAV 1 at the origin, UAV 2 at the pair's bearing and distance; ``names`` two distinct non-empty strings."""
        if not isinstance(pair, Pair):
            raise InvalidTypeError(f"pair must be a Pair, got {pair!r}")
        _two_names(names)
        bx, by = unit_vector(math.radians(pair.bearing_deg))
        return cls((UAV(names[0], 0.0, 0.0, pair.course1_deg, pair.speed1, vehicle),
                    UAV(names[1], pair.distance * float(bx), pair.distance * float(by),
                        pair.course2_deg, pair.speed2, vehicle)), pair.d_min, hazards)
