"""Angle conventions and arithmetic on the circle — the one place that owns them.

Courses and bearings are measured clockwise from true north. At the public API
they are in degrees (names end in ``_deg``) and normalised to ``[0, 360)``;
inside the library they are radians. Every difference of angles is wrapped to
``(-180, 180]``.

A set of angles is a tuple of *arcs* ``(lo_deg, hi_deg)``: the arc runs
clockwise from ``lo`` to ``hi``, so ``lo > hi`` wraps through north. Arc sets are
kept canonical — sorted, disjoint, non-adjacent — and the whole circle is
:data:`FULL_CIRCLE` ``((0.0, 360.0),)``, the only arc whose ``hi`` reaches 360.
Arc endpoints are not distinguished as open or closed: the sets differ on
measure zero only, which is how conflict bands treat their boundaries.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import TypeAlias

import numpy as np
from numpy.typing import ArrayLike

from . import _checks
from .errors import InvalidTypeError

Arc: TypeAlias = tuple[float, float]
ArcSet: TypeAlias = tuple[Arc, ...]

FULL_CIRCLE: ArcSet = ((0.0, 360.0),)
EMPTY: ArcSet = ()


def _scalar_or_array(x: np.ndarray, like: ArrayLike):
    return float(x) if np.ndim(like) == 0 else x


def _is_finite_number(x) -> bool:
    return isinstance(x, (float, int)) and not isinstance(x, bool) and math.isfinite(x)


def _mod(x: float, period: float) -> float:
    """``x mod period`` in ``[0, period)`` for a finite number, as numpy's float modulo gives it."""
    r = math.fmod(x, period)
    if r < 0.0:
        r += period  # (numpy's float modulo: the C remainder, then the divisor's sign)
    return 0.0 if r == 0.0 or r >= period else r  # (+0, and a tiny negative's rounding to the period)


def _wrap(angle, period: float):
    """Wrap to ``[0, period)`` (scalar in, float out; array in, array out); scalars without numpy."""
    if _is_finite_number(angle):
        return _mod(float(angle), period)
    a = np.mod(np.asarray(angle, dtype=float), period)
    a = np.where(a >= period, 0.0, a)  # float rounding of tiny negatives gives exactly the period
    return _scalar_or_array(a, angle)


def _centred(angle, period: float):
    """Wrap a difference of angles to ``(-period/2, period/2]`` (exact: a modulo, then one shift)."""
    a = _wrap(angle, period)
    if isinstance(a, float):
        return a - period if a > 0.5 * period else a
    return np.where(a > 0.5 * period, a - period, a)


def wrap_deg(angle_deg: ArrayLike):
    """Wrap to ``[0, 360)`` (scalar in, float out; array in, array out)."""
    return _wrap(angle_deg, 360.0)


def wrap_pm180_deg(angle_deg: ArrayLike):
    """Wrap a difference of angles to ``(-180, 180]`` (exact: a modulo, then one shift)."""
    return _centred(angle_deg, 360.0)


def wrap_2pi(angle: ArrayLike):
    """Wrap radians to ``[0, 2π)``."""
    return _wrap(angle, 2.0 * math.pi)


def wrap_pi(angle: ArrayLike):
    """Wrap a difference of radians to ``(-π, π]``."""
    return _centred(angle, 2.0 * math.pi)


def angular_distance_deg(a_deg: ArrayLike, b_deg: ArrayLike):
    """Unsigned smallest angle between two directions, in ``[0, 180]``."""
    return np.abs(wrap_pm180_deg(np.subtract(a_deg, b_deg)))


# ---------------------------------------------------------------- arc sets


def _to_intervals(arcs: Iterable[Arc]) -> list[tuple[float, float]]:
    """Split arcs into sorted, merged intervals of ``[0, 360]``, keeping every endpoint exactly.

    An arc spanning a full turn or more (``hi - lo >= 360`` as given) is the whole circle; an arc
    whose endpoints coincide after wrapping has zero width and is dropped.
    """
    pieces: list[tuple[float, float]] = []
    for arc in arcs:
        if isinstance(arc, (str, bytes)) or not isinstance(arc, Sequence) or len(arc) != 2:
            raise InvalidTypeError(f"an arc must be a pair (lo_deg, hi_deg), got {arc!r}")
        lo, hi = (_checks.real(f"arc {arc!r} endpoint", x) for x in arc)
        if hi - lo >= 360.0:
            return [(0.0, 360.0)]
        start, end = float(wrap_deg(lo)), float(wrap_deg(hi))
        if start < end:
            pieces.append((start, end))
        elif start > end:
            pieces += [(start, 360.0), (0.0, end)]
    pieces.sort()
    merged: list[tuple[float, float]] = []
    for lo, hi in pieces:
        if hi <= lo:
            continue
        if merged and lo <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], hi))
        else:
            merged.append((lo, hi))
    return merged


def _from_intervals(intervals: list[tuple[float, float]]) -> ArcSet:
    """Canonical arc set from merged intervals of ``[0, 360]`` (joins the pieces at north)."""
    intervals = [(lo, hi) for lo, hi in intervals if hi > lo]
    if not intervals:
        return EMPTY
    if intervals[0] == (0.0, 360.0):
        return FULL_CIRCLE
    if len(intervals) > 1 and intervals[0][0] == 0.0 and intervals[-1][1] == 360.0:
        intervals = intervals[1:-1] + [(intervals[-1][0], intervals[0][1])]
    return tuple(sorted((lo, 0.0 if hi == 360.0 else hi) for lo, hi in intervals))


def normalize_arcs(arcs: Iterable[Arc]) -> ArcSet:
    """Canonical form of a union of arcs: sorted, disjoint, endpoints in ``[0, 360)``."""
    return _from_intervals(_to_intervals(arcs))


def arcs_union(*sets: Iterable[Arc]) -> ArcSet:
    """Union of any number of arc sets."""
    return normalize_arcs(arc for s in sets for arc in s)


def arcs_complement(arcs: Iterable[Arc]) -> ArcSet:
    """The rest of the circle."""
    gaps, cursor = [], 0.0
    for lo, hi in _to_intervals(arcs):
        gaps.append((cursor, lo))
        cursor = hi
    gaps.append((cursor, 360.0))
    return _from_intervals(gaps)


def arcs_intersection(*sets: Iterable[Arc]) -> ArcSet:
    """Intersection of arc sets (by De Morgan on the circle)."""
    return arcs_complement(arcs_union(*(arcs_complement(s) for s in sets)))


def arcs_length(arcs: Iterable[Arc]) -> float:
    """Total angular measure in degrees."""
    return float(sum(hi - lo for lo, hi in _to_intervals(arcs)))


def arcs_contain(arcs: Iterable[Arc], angle_deg: ArrayLike, tol_deg: float = 0.0):
    """Whether each angle lies in the arc set (endpoints included, widened by ``tol_deg``)."""
    a = np.asarray(angle_deg, dtype=float)
    inside = np.zeros(a.shape, dtype=bool)
    for lo, hi in _to_intervals(arcs):
        inside |= (np.asarray(wrap_deg(a - lo + tol_deg)) <= hi - lo + 2.0 * tol_deg)
    return bool(inside) if a.ndim == 0 else inside


def arc_intervals(arcs: Iterable[Arc]) -> tuple[tuple[float, float], ...]:
    """The arc set as sorted, disjoint intervals ``(lo, hi)`` of ``[0, 360]`` with ``lo < hi``.

    For a linear course axis (plots): an arc through north becomes two intervals, one ending at
    360 and one starting at 0; the whole circle is ``((0.0, 360.0),)``.
    """
    return tuple(_to_intervals(arcs))


def arc_endpoints(arcs: Iterable[Arc]) -> tuple[float, ...]:
    """All endpoints of a canonical arc set (where a course constraint can bind)."""
    return tuple(x for arc in normalize_arcs(arcs) if arc != FULL_CIRCLE[0] for x in arc)
