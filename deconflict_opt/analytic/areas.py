"""The paper's dangerous areas: membership on grids, and boundary curves for plotting.

* ``S_D`` — dangerous courses ``(K1, K2)`` at fixed speeds (eq. 9-15, Figs 3-7);
* dangerous speeds ``(V1, V2)`` at fixed courses, bounded by the lines ``V1 = k V2``
  (eq. 16-18, Fig. 8);
* ``Ω_KV`` — dangerous (course of 1, speed of 2) (eq. 28-30, 60-65, Fig. 10).

Membership is exact (cone margins, see :mod:`.cone`); when separation is
already lost every point is dangerous.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..encounter import Pair
from ..angles import wrap_pm180_deg
from .cone import SIDES, CollisionCone
from .nearest import MARGIN_RTOL, _course_curve


def _membership(pair: Pair, k1_deg, v1, k2_deg, v2):
    if pair.separation_lost:
        return np.ones(np.broadcast(k1_deg, v1, k2_deg, v2).shape, dtype=bool)
    return CollisionCone.of(pair).dangerous(np.radians(k1_deg), v1, np.radians(k2_deg), v2)


def dangerous_courses(pair: Pair, course1_deg, course2_deg):
    """Whether each ``(K1, K2)`` (broadcast arrays, deg) is in ``S_D`` at the pair's speeds."""
    return _membership(pair, course1_deg, pair.speed1, course2_deg, pair.speed2)


def dangerous_speeds(pair: Pair, speed1, speed2):
    """Whether each ``(V1, V2)`` (broadcast arrays, m/s) is dangerous at the pair's courses."""
    return _membership(pair, pair.course1_deg, speed1, pair.course2_deg, speed2)


def dangerous_course_speed(pair: Pair, course1_deg, speed2):
    """Whether each ``(K1, V2)`` is in ``Ω_KV`` (UAV 1's speed and UAV 2's course held)."""
    return _membership(pair, course1_deg, pair.speed1, pair.course2_deg, speed2)


@dataclass(frozen=True)
class BoundaryCurve:
    """One continuous piece of an area's boundary, in plot units (degrees, m/s)."""

    side: int
    x: np.ndarray
    y: np.ndarray


def _segments(side: int, x, y, keep, jump: float = math.inf) -> list[BoundaryCurve]:
    """Runs of kept samples, also split where the curve wraps (a step larger than ``jump``)."""
    idx = np.flatnonzero(keep)
    wraps = (np.abs(np.diff(x[idx])) > jump) | (np.abs(np.diff(y[idx])) > jump)
    runs = np.split(idx, np.flatnonzero((np.diff(idx) > 1) | wraps) + 1)
    return [BoundaryCurve(side, x[run], y[run]) for run in runs if run.size > 1]


def course_area_boundary(pair: Pair, samples: int = 1441) -> tuple[BoundaryCurve, ...]:
    """Boundary of ``S_D`` in the ``(K1, K2)`` plane (x = K1, y = K2, degrees in [0, 360)).

    Only the approaching parts of the curves ``V1 sin(K1-γ) = V2 sin(K2-γ)`` bound the area;
    they are selected by the cone's other margin, not by which arcsin branch produced them.
    """
    cone = CollisionCone.of(pair)
    v1, v2 = pair.speed1, pair.speed2
    swap = v2 > v1
    q = (v1 / v2 if swap else (v2 / v1 if v1 > 0 else 0.0))
    t = np.linspace(0.0, 2.0 * math.pi, samples)
    curves = []
    for side in SIDES:
        g = cone.gamma(side)
        other = 2 if side == 1 else 1
        for sigma, kappa in ((1.0, 0.0), (-1.0, math.pi)):
            y = _course_curve(t, g, q, sigma, kappa)[0]
            k1, k2 = (t, y) if swap else (y, t)
            # the other margin is strictly positive on the approaching part; at zero relative
            # velocity (equal speeds, K1 = K2) both vanish and the point bounds nothing
            on = cone.margin(other, k1, v1, k2, v2) > MARGIN_RTOL * (v1 + v2)
            x_deg, y_deg = np.mod(np.degrees(k1), 360.0), np.mod(np.degrees(k2), 360.0)
            curves += _segments(side, x_deg, y_deg, on, 180.0)
    return tuple(curves)


def course_speed_boundary(pair: Pair, samples: int = 1441, max_speed2: float | None = None
                          ) -> tuple[BoundaryCurve, ...]:
    """Boundary of ``Ω_KV`` (x = K1 in degrees, y = V2 in m/s), eq. (30) with one γ throughout."""
    cone = CollisionCone.of(pair)
    k2 = math.radians(pair.course2_deg)
    top = max_speed2 if max_speed2 is not None else 2.0 * max(pair.speed1, pair.speed2)
    k1 = np.linspace(0.0, 2.0 * math.pi, samples)
    curves = []
    for side in SIDES:
        g = cone.gamma(side)
        sin2 = math.sin(k2 - g)
        if abs(sin2) < 1e-12:
            continue
        v2 = pair.speed1 * np.sin(k1 - g) / sin2
        other = 2 if side == 1 else 1
        keep = (v2 >= 0.0) & (v2 <= top) & (cone.margin(other, k1, pair.speed1, k2, v2) > 0.0)
        curves += _segments(side, np.degrees(k1), v2, keep)
    return tuple(curves)


@dataclass(frozen=True)
class SpeedArea:
    """The area of dangerous speeds at fixed courses: the wedge between ``V1 = k V2`` lines (eq. 16-18).

    Attributes
    ----------
    k : dict
        ``{side: k}`` with ``k = sin(K2 - γ) / sin(K1 - γ)`` (``inf`` where ``sin(K1 - γ) = 0``).
    k_upper, k_lower : float
        The paper's ``k*`` and ``k_*`` (larger and smaller).
    bounded : bool
        The paper's condition (18): ``0 < k_* < k* < ∞``, i.e. the wedge lies strictly inside the
        quadrant and changing either speed alone can leave it.
    reason : str
        Why the condition fails, in words.
    """

    k: dict
    k_upper: float
    k_lower: float
    bounded: bool
    reason: str


def speed_area(pair: Pair) -> SpeedArea:
    """Lines bounding the area of dangerous speeds, and the paper's existence condition (18)."""
    cone = CollisionCone.of(pair)
    k1, k2 = math.radians(pair.course1_deg), math.radians(pair.course2_deg)
    k = {}
    for side in SIDES:
        g = cone.gamma(side)
        den = math.sin(k1 - g)
        k[side] = math.sin(k2 - g) / den if den != 0.0 else math.inf
    upper, lower = max(k.values()), min(k.values())
    dk = abs(wrap_pm180_deg(pair.course1_deg - pair.course2_deg))
    if dk == 0.0:
        reason = "parallel courses: speeds change only the sign of the relative course"
    elif dk == 180.0:
        reason = "counter-courses: the relative course does not depend on the speeds"
    elif not (0.0 < lower and upper < math.inf):
        reason = "a boundary line leaves the quadrant: the wedge touches a speed axis"
    else:
        reason = ""
    return SpeedArea(k, upper, lower, reason == "" and upper > lower, reason)
