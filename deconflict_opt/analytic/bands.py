"""Conflict bands (as in DAIDALUS): the courses or speeds of one UAV that lead to
``D_min < d_min`` while the other UAV holds its course and speed.

Both are exact and closed form: along a course each cone margin is a sinusoid,
along a speed it is linear (see :mod:`.cone`), so the band is the intersection
of the two sets where the margins are positive.
"""

from __future__ import annotations

import math

from ..angles import FULL_CIRCLE, ArcSet, arcs_intersection, arcs_length
from ..encounter import Pair
from ..errors import InvalidInputError
from .cone import SIDES, SIGN, CollisionCone

SLIVER_DEG = 1e-9
"""Arcs narrower than this are rounding slivers where both boundaries meet (equal speeds, K1 = K2)."""


def _as_first(pair: Pair, uav: int) -> Pair:
    """The pair ordered so that the UAV of interest is UAV 1."""
    if not isinstance(pair, Pair):
        raise InvalidInputError(f"pair must be a Pair, got {pair!r}")
    if uav not in (1, 2):
        raise InvalidInputError(f"uav must be 1 or 2, got {uav!r}")
    return pair if uav == 1 else pair.swapped()


def _sine_above(sign: float, level: float, shift: float) -> ArcSet:
    """Arc of angles ``x`` (deg) with ``sign * sin(x - shift) > sign * level``."""
    if sign < 0.0:  # sin(x) < level  <=>  sin(x + π) > -level
        return _sine_above(1.0, -level, shift + math.pi)
    if level >= 1.0:
        return ()
    if level < -1.0:
        return FULL_CIRCLE
    lo = math.asin(level)
    return ((math.degrees(shift + lo), math.degrees(shift + math.pi - lo)),)


def course_bands(pair: Pair, uav: int = 1) -> ArcSet:
    """Courses of ``uav`` (1 or 2) that are dangerous while the other UAV holds.

    Returns
    -------
    tuple of (lo_deg, hi_deg)
        Canonical arcs (see :mod:`deconflict_opt.angles`); an arc with
        ``lo > hi`` wraps through north. When separation is already lost every
        course is in the band (:data:`~deconflict_opt.angles.FULL_CIRCLE`).
    """
    p = _as_first(pair, uav)
    if p.separation_lost:
        return FULL_CIRCLE
    cone = CollisionCone.of(p)
    k2 = math.radians(p.course2_deg)
    if p.speed1 == 0.0:  # the course of a stationary UAV changes nothing
        danger = bool(cone.dangerous(0.0, 0.0, k2, p.speed2))
        return FULL_CIRCLE if danger else ()
    arcs = []
    for side in SIDES:
        g = cone.gamma(side)
        level = p.speed2 * math.sin(k2 - g) / p.speed1
        arcs.append(_sine_above(SIGN[side], level, g))
    return tuple(arc for arc in arcs_intersection(*arcs) if arcs_length((arc,)) > SLIVER_DEG)


def speed_bands(pair: Pair, uav: int = 1, speed_range: tuple[float, float] = (0.0, math.inf)
                ) -> tuple[tuple[float, float], ...]:
    """Speeds of ``uav`` (1 or 2), within ``speed_range``, that are dangerous while the other holds.

    Returns
    -------
    tuple of (lo, hi)
        At most one interval (the cone is convex); ``hi`` may be ``inf``.
        Empty when no speed of that UAV is dangerous.
    """
    p = _as_first(pair, uav)
    lo, hi = (float(x) for x in speed_range)
    if not (0.0 <= lo < hi) or math.isnan(hi):
        raise InvalidInputError(f"speed_range must satisfy 0 <= lo < hi, got {speed_range!r}")
    if p.separation_lost:
        return ((lo, hi),)
    cone = CollisionCone.of(p)
    k1, k2 = math.radians(p.course1_deg), math.radians(p.course2_deg)
    for side in SIDES:  # margin = slope * V1 - offset > 0
        g = cone.gamma(side)
        slope, offset = SIGN[side] * math.sin(k1 - g), SIGN[side] * p.speed2 * math.sin(k2 - g)
        if slope > 0.0:
            lo = max(lo, offset / slope)
        elif slope < 0.0:
            hi = min(hi, offset / slope)
        elif offset >= 0.0:
            return ()
    return ((lo, hi),) if lo < hi else ()

