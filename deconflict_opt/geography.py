"""WGS84 positions and the local east-north frame an encounter is solved in.

An :class:`~deconflict_opt.encounter.Encounter` lives in a local tangent plane (``x`` east, ``y``
north, metres). A :class:`LocalFrame` ties that plane to the Earth: its origin is a WGS84 point
(:class:`GeoPoint`) and the conversions are pymap3d's ``geodetic2enu`` and ``enu2geodetic`` on the
WGS84 ellipsoid. The encounter is flat, so the *up* component is dropped going to the plane; going
back, a point is placed at a given altitude (by default the origin's), which fixes that component.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymap3d

from . import _checks
from .errors import InvalidInputError, InvalidTypeError

ALTITUDE_TOL = 1e-9
"""How close (m) :meth:`LocalFrame.to_geodetic` brings a point's altitude to the one asked for."""
_MAX_STEPS = 20


def check_latitude(field: str, value: object) -> float:
    """A latitude in degrees, finite and within [-90, 90], or an error naming ``field`` and the value."""
    lat = _checks.real(field, value)
    if not -90.0 <= lat <= 90.0:
        raise InvalidInputError(f"{field} must be within [-90, 90] degrees, got {_checks.shown(value)}")
    return lat


def check_longitude(field: str, value: object) -> float:
    """A longitude in degrees, finite and within [-180, 180], or an error naming ``field`` and the value."""
    lon = _checks.real(field, value)
    if not -180.0 <= lon <= 180.0:
        raise InvalidInputError(f"{field} must be within [-180, 180] degrees, got {_checks.shown(value)}")
    return lon


@dataclass(frozen=True)
class GeoPoint:
    """A WGS84 position.

    Attributes
    ----------
    lat_deg : float
        Geodetic latitude in degrees, within [-90, 90].
    lon_deg : float
        Longitude in degrees, within [-180, 180].
    alt_m : float
        Height above the WGS84 ellipsoid in metres (default 0).
    """

    lat_deg: float
    lon_deg: float
    alt_m: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "lat_deg", check_latitude("GeoPoint.lat_deg", self.lat_deg))
        object.__setattr__(self, "lon_deg", check_longitude("GeoPoint.lon_deg", self.lon_deg))
        object.__setattr__(self, "alt_m", _checks.real("GeoPoint.alt_m", self.alt_m))


@dataclass(frozen=True)
class EastNorth:
    """A position in a local frame: metres east and north of its origin."""

    east: float
    north: float


@dataclass(frozen=True)
class LocalFrame:
    """The local east-north plane tangent to the WGS84 ellipsoid at ``origin``.

    Attributes
    ----------
    origin : GeoPoint
        Where ``(east, north) = (0, 0)``; its altitude is the plane's default altitude.
    """

    origin: GeoPoint

    def __post_init__(self) -> None:
        if not isinstance(self.origin, GeoPoint):
            raise InvalidTypeError(f"LocalFrame.origin must be a GeoPoint, got {self.origin!r}")

    def to_local(self, point: GeoPoint) -> EastNorth:
        """The east and north (m) of a WGS84 point (``geodetic2enu``; the up component is dropped).

        Parameters
        ----------
        point : GeoPoint

        Returns
        -------
        EastNorth
        """
        if not isinstance(point, GeoPoint):
            raise InvalidTypeError(f"point must be a GeoPoint, got {point!r}")
        o = self.origin
        east, north, _ = pymap3d.geodetic2enu(point.lat_deg, point.lon_deg, point.alt_m,
                                              o.lat_deg, o.lon_deg, o.alt_m)
        return EastNorth(float(east), float(north))

    def to_geodetic(self, east: float, north: float, alt_m: float | None = None) -> GeoPoint:
        """The WGS84 point at altitude ``alt_m`` whose east and north are given: the inverse of :meth:`to_local`.

        Parameters
        ----------
        east, north : float
            Metres from the origin.
        alt_m : float, optional
            Height above the ellipsoid (m); the origin's by default.

        Returns
        -------
        GeoPoint
            Found by ``enu2geodetic`` with the up component that gives that altitude (a few fixed-point
            steps: the height changes with ``up`` at a rate near 1 within a local frame).
        """
        e, n = _checks.real("east", east), _checks.real("north", north)
        alt = self.origin.alt_m if alt_m is None else _checks.real("alt_m", alt_m)
        o, up = self.origin, 0.0
        for _ in range(_MAX_STEPS):
            lat, lon, h = (float(v) for v in pymap3d.enu2geodetic(e, n, up, o.lat_deg, o.lon_deg, o.alt_m))
            if abs(h - alt) <= ALTITUDE_TOL:
                return GeoPoint(lat, (lon + 180.0) % 360.0 - 180.0, alt)
            up -= h - alt
        raise InvalidInputError(f"east {e!r} m, north {n!r} m is too far from the origin "
                                f"({o.lat_deg}°, {o.lon_deg}°) for a local frame")

    def distance(self, a: GeoPoint, b: GeoPoint) -> float:
        """The horizontal distance (m) between two WGS84 points in this frame."""
        pa, pb = self.to_local(a), self.to_local(b)
        return math.hypot(pb.east - pa.east, pb.north - pa.north)
