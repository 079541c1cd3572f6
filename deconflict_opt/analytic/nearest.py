"""Nearest safe manoeuvres: the point of the safe set closest to the initial point.

The optimal evasion of the paper (Figs 7, 9, 10) is the safe point nearest to
the initial one. The safe set is not convex, so each function searches the
whole of both cone boundaries (both arcsin branches of each), the box limits
(speeds only decrease by braking) and the edges of forbidden course sectors,
and returns the global minimum:

* courses ``(K1, K2)``, metric ``sqrt(ΔK1² + ΔK2²)`` in degrees;
* speeds ``(V1, V2)``, metric ``sqrt(ΔV1² + ΔV2²)`` in m/s — exact, since each
  side of the safe set is a convex polygon (box ∩ half-plane);
* course of 1 and speed of 2 ``(K1, V2)``, metric
  ``sqrt(ΔK1² + (ΔV2 / speed_per_degree)²)`` in degrees.

On a smooth boundary curve the nearest point is a stationary point of the
distance along the curve; those are found by safeguarded Newton iterations from
a grid of starts covering the whole curve (the curves are written as exact
functions of one angle, so every point returned lies on the boundary to
rounding). The constrained candidates (curve ∩ limit, foot of the perpendicular
on a limit, corners) are closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .. import _checks
from ..angles import (ArcSet, arc_endpoints, arcs_complement, arcs_contain, normalize_arcs, wrap_pi,
                      wrap_pm180_deg)
from ..encounter import Pair
from ..errors import InvalidInputError
from ..status import Status
from .cone import SIDES, SIGN, CollisionCone, same_motion
from .cpa import below_separation, closest_approach, closest_approach_many

DEG = 180.0 / math.pi
SCALAR_STARTS = 24
"""Newton starts per boundary branch for a single encounter (every track is kept as a candidate)."""
BATCH_SAMPLES, BATCH_KEEP = 8, 4
"""Batch mode: samples per branch to rank starts, and the number of best samples polished
(against 48 starts per branch, all polished: identical optima on 10^5 random encounters; keep = 2 was not).
"""
NEWTON_ITERATIONS, NEWTON_MAX_STEP, NEWTON_TOL = 40, 0.25, 1e-13
"""Newton polish: iteration cap, step limit (rad), and the step (rad) below which a track has converged."""
MARGIN_RTOL = 1e-9
"""A candidate counts as safe when its cone margin is below this times ``V1 + V2`` (rounding on the boundary)."""
LIMIT_TOL = 1e-9
"""Tolerance (deg, m/s) for a candidate sitting on a course-sector edge or a speed limit."""


@dataclass(frozen=True)
class NearestSafe:
    """What every nearest-safe result carries.

    Attributes
    ----------
    status : Status
        ``OPTIMAL``, ``NO_CONFLICT``, ``LOSS_OF_SEPARATION``, ``NO_MANOEUVRE`` or ``INFEASIBLE``.
    reason : str
        Why, in words (empty for a plain optimum).
    d_cpa : float
        Closest approach at the returned motion, m (recomputed from the CPA formula).
    cost : float
        Distance from the initial point in the method's metric (0 without a manoeuvre).
    side : int or None
        Boundary reached: 1 (``K_ot = α - β``) or 2 (``K_ot = α + β``); None off the cone boundary.
    limit : str
        The limit the point sits on ("speed1 minimum", "course2 sector edge", ...), or "".
    """

    status: Status
    reason: str
    d_cpa: float
    cost: float
    side: int | None
    limit: str


@dataclass(frozen=True)
class SafeCourses(NearestSafe):
    """Nearest safe pair of courses; unchanged courses when no manoeuvre is returned."""

    course1_deg: float = 0.0
    course2_deg: float = 0.0


@dataclass(frozen=True)
class SafeSpeeds(NearestSafe):
    """Nearest safe pair of speeds reached by braking."""

    speed1: float = 0.0
    speed2: float = 0.0


@dataclass(frozen=True)
class SafeCourseSpeed(NearestSafe):
    """Nearest safe (course of UAV 1, speed of UAV 2)."""

    course1_deg: float = 0.0
    speed2: float = 0.0


# ------------------------------------------------------------ boundary curves
# A boundary curve is y = Y(t) for one angle t; each family returns (Y, Y', Y'').


def _course_curve(t, c, q, sigma, kappa, derivatives=True):
    """``y = c + κ + σ asin(q sin(t - c))``, the solutions of ``sin(y - c) = q sin(t - c)`` (q <= 1).

    At ``q == 1`` (equal speeds) the two branches are the straight lines of the paper's Fig. 5,
    written as lines so that no kink of ``asin(sin x)`` enters the Newton iteration.
    """
    x = t - c
    s = np.sin(x)
    qs = q * s
    y = np.arcsin(np.clip(qs, -1.0, 1.0))
    line = q == 1.0
    if np.any(line):
        y = np.where(line, x, y)
    y = c + kappa + sigma * y
    if not derivatives:
        return y
    r2 = np.maximum(1.0 - qs * qs, 1e-300)
    r = np.sqrt(r2)
    y1 = sigma * q * np.cos(x) / r
    y2 = sigma * q * (q * q - 1.0) * s / (r2 * r)
    if np.any(line):
        y1, y2 = np.where(line, sigma, y1), np.where(line, 0.0, y2)
    return y, y1, y2


def _speed_curve(t, c, a, derivatives=True):
    """``V2 = a sin(K1 - c)``: the (K1, V2) boundary, eq. (30) with one γ throughout."""
    s = np.sin(t - c)
    if not derivatives:
        return a * s
    return a * s, a * np.cos(t - c), -a * s


def _wrap(x):
    """Wrap to [-π, π] (np.rint is several times faster than a floating modulo in the Newton loop)."""
    return x - (2.0 * math.pi) * np.rint(x * (0.5 / math.pi))


def _minimize_along(curve, params, t0, y0, wt, wy, wrap_y, samples, keep):
    """Local minima of the weighted distance from ``(t0, y0)`` along a family of curves.

    ``params`` are arrays of shape (n, C) (C curves per encounter); ``t0, y0`` shape (n, 1).
    The curves are sampled at ``samples`` angles each; the ``keep`` best samples per encounter
    (all of them when ``keep`` is None) are polished by Newton's method on the distance,
    falling back to Gauss-Newton where the curvature makes the Hessian indefinite. Tracks
    leave the iteration as they converge.
    Returns ``(t, y, curve_index)`` of shape (n, keep).
    """
    n, ncurves = params[0].shape
    offsets = 2.0 * math.pi * np.arange(samples) / samples
    t = (t0[:, :, None] + offsets + np.zeros((n, ncurves, 1))).reshape(n, -1)
    p = [np.broadcast_to(a[:, :, None], (n, ncurves, samples)).reshape(n, -1) for a in params]
    index = np.broadcast_to(np.repeat(np.arange(ncurves), samples), t.shape)
    if keep is not None and keep < t.shape[1]:
        y = curve(t, *p, derivatives=False)
        dy = _wrap(y - y0) if wrap_y else y - y0
        h = wt * _wrap(t - t0) ** 2 + wy * dy * dy
        best = np.argpartition(h, keep - 1, axis=1)[:, :keep]
        t, index = np.take_along_axis(t, best, 1), np.take_along_axis(index, best, 1)
        p = [np.take_along_axis(a, best, 1) for a in p]
    shape = t.shape
    t = t.reshape(-1).copy()
    p = [np.ascontiguousarray(a).reshape(-1) for a in p]
    t0f, y0f = (np.broadcast_to(a, shape).reshape(-1) for a in (t0, y0))
    active = np.arange(t.size)
    for _ in range(NEWTON_ITERATIONS):
        ta = t[active]
        y, y1, y2 = curve(ta, *(a[active] for a in p))
        dt = _wrap(ta - t0f[active])
        dy = y - y0f[active]
        if wrap_y:
            dy = _wrap(dy)
        grad = wt * dt + wy * dy * y1
        gauss_newton = wt + wy * y1 * y1
        hess = gauss_newton + wy * dy * y2
        step = np.clip(-grad / np.where(hess > 0.0, hess, gauss_newton), -NEWTON_MAX_STEP, NEWTON_MAX_STEP)
        t[active] = ta + step
        active = active[np.abs(step) > NEWTON_TOL]
        if active.size == 0:
            break
    t = t.reshape(shape)
    return t, curve(t, *(a.reshape(shape) for a in p), derivatives=False), index


def _course_boundary_points(k1, v1, k2, v2, gamma1, gamma2, samples, keep):
    """Nearest points on both boundaries of the dangerous-course area, vectorised over encounters.

    All inputs are arrays of shape (n, 1), angles in radians. The boundary is written over the
    course of the *faster* UAV (``q = V_slow / V_fast <= 1``), so both branches are smooth
    functions (the paper's eq. 12 and its second branch, eq. 11).
    """
    swap = v2 > v1  # parametrise by K1 and solve for K2
    fast, slow = np.where(swap, v2, v1), np.where(swap, v1, v2)
    q = np.divide(slow, fast, out=np.zeros_like(fast), where=fast > 0.0)
    t0, y0 = np.where(swap, k1, k2), np.where(swap, k2, k1)
    one = np.ones_like(k1)
    c = np.hstack([gamma1, gamma1, gamma2, gamma2])
    sigma = one * np.array([1.0, -1.0, 1.0, -1.0])
    kappa = one * np.array([0.0, math.pi, 0.0, math.pi])
    t, y, index = _minimize_along(_course_curve, (c, q * one, sigma, kappa), t0, y0, 1.0, 1.0, True,
                                  samples, keep)
    course1, course2 = np.where(swap, t, y), np.where(swap, y, t)
    return course1, course2, np.where(index < 2, 1, 2)


# ----------------------------------------------------------------- helpers


def _precheck(pair: Pair) -> tuple[Status, str] | None:
    """Statuses decided before any search: lost separation, or no conflict."""
    if not isinstance(pair, Pair):
        raise InvalidInputError(f"pair must be a Pair, got {pair!r}")
    if pair.separation_lost:
        return (Status.LOSS_OF_SEPARATION,
                f"distance {pair.distance:.6g} m <= d_min {pair.d_min:.6g} m at t = 0: separation already lost")
    d = closest_approach(pair).distance
    if not below_separation(d, pair.d_min):
        return Status.NO_CONFLICT, f"closest approach {d:.6g} m >= d_min {pair.d_min:.6g} m"
    return None


def _solve_sin(amplitude: float, rhs: float, shift: float) -> list[float]:
    """Angles ``x`` with ``amplitude * sin(x - shift) = rhs``."""
    if amplitude == 0.0 or abs(rhs) > abs(amplitude):
        return []
    x = math.asin(max(-1.0, min(1.0, rhs / amplitude)))
    return [shift + x, shift + math.pi - x]


def _allowed(forbidden_deg, field: str) -> ArcSet:
    try:
        return arcs_complement(normalize_arcs(forbidden_deg))
    except (TypeError, ValueError) as exc:
        raise InvalidInputError(f"{field} must be a sequence of (lo_deg, hi_deg) arcs, got {forbidden_deg!r}") from exc


class _Candidates:
    """Candidate points (x, y) with the limit each sits on; picks the nearest admissible one."""

    def __init__(self) -> None:
        self.x: list[float] = []
        self.y: list[float] = []
        self.limits: list[str] = []

    def add(self, x, y, limit: str = "") -> None:
        x, y = np.broadcast_arrays(np.ravel(x), np.ravel(y))
        self.x += x.tolist()
        self.y += y.tolist()
        self.limits += [limit] * x.size

    def nearest(self, cost, admissible):
        """Index of the cheapest admissible candidate (None if there is none) and arrays."""
        x, y = np.array(self.x), np.array(self.y)
        if x.size == 0:
            return None, x, y
        c = np.where(admissible(x, y), cost(x, y), np.inf)
        i = int(np.argmin(c))
        return (i if np.isfinite(c[i]) else None), x, y


def _side_of(cone: CollisionCone, k1, v1, k2, v2, tol: float) -> int | None:
    """Which single cone boundary a point lies on (None if none or both: zero relative velocity)."""
    on = [side for side in SIDES if abs(cone.margin(side, k1, v1, k2, v2)) <= tol]
    return on[0] if len(on) == 1 else None


def _safe(cone: CollisionCone, k1, v1, k2, v2, tol: float, side: int | None = None):
    """Safe (on the given side only, when one is given)."""
    if side is not None:
        return cone.margin(side, k1, v1, k2, v2) <= tol
    return np.minimum(cone.margin(1, k1, v1, k2, v2), cone.margin(2, k1, v1, k2, v2)) <= tol


def _check_side(side) -> int | None:
    if side is not None and side not in SIDES:
        raise InvalidInputError(f"side must be 1, 2 or None, got {side!r}")
    return side


def _unchanged(cls, pair: Pair, status: Status, reason: str, **motion):
    return cls(status=status, reason=reason, d_cpa=closest_approach(pair).distance, cost=0.0,
               side=None, limit="", **motion)


# ------------------------------------------------------------------ courses


@lru_cache(maxsize=256)
def _course_stationary_points(pair: Pair) -> tuple[np.ndarray, np.ndarray]:
    """All local nearest points on both boundaries (K1, K2 in rad), for one pair.

    Memoised: they do not depend on hazards or on the side asked for, and the optimiser asks for
    both sides of the same pair in a row. Read-only arrays.
    """
    cone = CollisionCone.of(pair)
    col = lambda x: np.array([[x]])  # noqa: E731 - one encounter as an (n=1, 1) array
    k1, k2, _ = _course_boundary_points(col(math.radians(pair.course1_deg)), col(pair.speed1),
                                        col(math.radians(pair.course2_deg)), col(pair.speed2),
                                        col(cone.gamma(1)), col(cone.gamma(2)), SCALAR_STARTS, None)
    for a in (k1, k2):
        a.flags.writeable = False
    return k1, k2


def nearest_safe_courses(pair: Pair, forbidden1_deg=(), forbidden2_deg=(), side: int | None = None
                         ) -> SafeCourses:
    """Nearest safe pair of evasion courses (speeds unchanged, turns instantaneous).

    Parameters
    ----------
    pair : Pair
        The encounter.
    forbidden1_deg, forbidden2_deg : sequence of (lo_deg, hi_deg)
        Course sectors forbidden to each UAV by navigational hazards (edges allowed).
    side : {1, 2, None}
        Restrict the answer to one passing side (the optimiser's warm starts use both).

    Returns
    -------
    SafeCourses
        The global minimiser of ``sqrt(ΔK1² + ΔK2²)`` over safe allowed courses.

    Examples
    --------
    The paper's Figure 7 (its "optimal" 63°/323° is safe but not nearest):

    >>> from deconflict_opt import Pair, NMI, KNOT
    >>> r = nearest_safe_courses(Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI))
    >>> round(r.course1_deg, 2), round(r.course2_deg, 2), round(r.d_cpa / NMI, 6)
    (52.11, 328.63, 1.0)
    """
    allowed1 = _allowed(forbidden1_deg, "forbidden1_deg")
    allowed2 = _allowed(forbidden2_deg, "forbidden2_deg")
    side = _check_side(side)
    initial = dict(course1_deg=pair.course1_deg, course2_deg=pair.course2_deg)
    decided = _precheck(pair)
    if decided:
        return _unchanged(SafeCourses, pair, *decided, **initial)
    if not allowed1 or not allowed2:
        return _unchanged(SafeCourses, pair, Status.INFEASIBLE,
                          f"every course of UAV {1 if not allowed1 else 2} is forbidden", **initial)
    cone = CollisionCone.of(pair)
    k10, k20 = math.radians(pair.course1_deg), math.radians(pair.course2_deg)
    v1, v2 = pair.speed1, pair.speed2
    cand = _Candidates()
    cand.add(*_course_stationary_points(pair))
    for edge in map(math.radians, arc_endpoints(forbidden1_deg)):
        cand.add(edge, k20, "course1 sector edge")
        cand.add(edge, [math.radians(e) for e in arc_endpoints(forbidden2_deg)], "course1 and course2 sector edges")
        for j in SIDES:
            g = cone.gamma(j)
            cand.add(edge, _solve_sin(v2, v1 * math.sin(edge - g), g), "course1 sector edge")
    for edge in map(math.radians, arc_endpoints(forbidden2_deg)):
        cand.add(k10, edge, "course2 sector edge")
        for j in SIDES:
            g = cone.gamma(j)
            cand.add(_solve_sin(v1, v2 * math.sin(edge - g), g), edge, "course2 sector edge")
    tol = MARGIN_RTOL * (v1 + v2)
    i, x, y = cand.nearest(
        lambda a, b: np.hypot(wrap_pi(a - k10), wrap_pi(b - k20)) * DEG,
        lambda a, b: (_safe(cone, a, v1, b, v2, tol, side)
                      & arcs_contain(allowed1, np.degrees(a), LIMIT_TOL)
                      & arcs_contain(allowed2, np.degrees(b), LIMIT_TOL)))
    if i is None:
        return _unchanged(SafeCourses, pair, Status.INFEASIBLE,
                          "no allowed pair of courses keeps d_min (hazard sectors cover every safe course)",
                          **initial)
    if same_motion(x[i], v1, y[i], v2):
        y[i] = x[i]
    new = pair.with_motion(course1_deg=math.degrees(x[i]), course2_deg=math.degrees(y[i]))
    return SafeCourses(status=Status.OPTIMAL, reason="", d_cpa=closest_approach(new).distance,
                       cost=float(math.hypot(wrap_pi(x[i] - k10), wrap_pi(y[i] - k20)) * DEG),
                       side=_side_of(cone, x[i], v1, y[i], v2, tol), limit=cand.limits[i],
                       course1_deg=new.course1_deg, course2_deg=new.course2_deg)


@dataclass(frozen=True)
class SafeCoursesBatch:
    """Nearest safe courses of many encounters (arrays; no hazard sectors).

    ``status`` holds :class:`Status` values as strings; where it is not "optimal" the
    courses are the initial ones and ``cost`` is 0.
    """

    status: np.ndarray
    course1_deg: np.ndarray
    course2_deg: np.ndarray
    d_cpa: np.ndarray
    cost: np.ndarray
    side: np.ndarray


def nearest_safe_courses_batch(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2, d_min,
                               ) -> SafeCoursesBatch:
    """Vectorised :func:`nearest_safe_courses` (no hazards) for arrays of encounters.

    Same method with fewer Newton starts: every branch is sampled at
    :data:`BATCH_SAMPLES` angles and the :data:`BATCH_KEEP` best samples are polished.
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float).reshape(-1) for a in
                                   (bearing_deg, distance, course1_deg, speed1, course2_deg, speed2, d_min)))
    for name, a in zip(("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2", "d_min"),
                       arrays):
        bad = ~np.isfinite(a) | ((a < 0.0) if name in ("distance", "speed1", "speed2") else False)
        bad |= (a <= 0.0) if name == "d_min" else False
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise InvalidInputError(f"{name}[{i}] is invalid: {a[i]!r}")
    alpha, dist, k1d, v1, k2d, v2, dmin = arrays
    d0, _ = closest_approach_many(alpha, dist, k1d, v1, k2d, v2)
    lost = dist <= dmin
    status = np.where(lost, Status.LOSS_OF_SEPARATION.value,
                      np.where(below_separation(d0, dmin), Status.OPTIMAL.value, Status.NO_CONFLICT.value))
    work = status == Status.OPTIMAL.value
    course1, course2 = np.mod(k1d, 360.0), np.mod(k2d, 360.0)
    cost, side = np.zeros_like(dist), np.zeros(dist.shape, dtype=int)
    if work.any():
        a, beta = np.radians(alpha[work]), np.arcsin(dmin[work] / dist[work])
        col = lambda x: x[:, None]  # noqa: E731
        k10, k20 = np.radians(k1d[work]), np.radians(k2d[work])
        k1, k2, sides = _course_boundary_points(col(k10), col(v1[work]), col(k20), col(v2[work]),
                                                col(a - beta), col(a + beta), BATCH_SAMPLES, BATCH_KEEP)
        c = np.hypot(wrap_pi(k1 - col(k10)), wrap_pi(k2 - col(k20)))
        best = np.argmin(c, axis=1)[:, None]
        pick = lambda arr: np.take_along_axis(arr, best, 1)[:, 0]  # noqa: E731
        k1, k2 = pick(k1), pick(k2)
        k2 = np.where(same_motion(k1, v1[work], k2, v2[work]), k1, k2)
        course1[work] = np.mod(np.degrees(k1), 360.0)
        course2[work] = np.mod(np.degrees(k2), 360.0)
        cost[work] = pick(c) * DEG
        side[work] = pick(sides)
    d_cpa, _ = closest_approach_many(alpha, dist, course1, v1, course2, v2)
    return SafeCoursesBatch(status, course1, course2, d_cpa, cost, side)


# ------------------------------------------------------------------- speeds


def _clip_polygon(vertices: list[tuple[float, float]], a: float, b: float) -> list[tuple[float, float]]:
    """The part of a convex polygon where ``a x + b y <= 0`` (Sutherland-Hodgman, one plane)."""
    out = []
    for (px, py), (qx, qy) in zip(vertices, vertices[1:] + vertices[:1]):
        fp, fq = a * px + b * py, a * qx + b * qy
        if fp <= 0.0:
            out.append((px, py))
        if (fp < 0.0 < fq) or (fq < 0.0 < fp):
            s = fp / (fp - fq)
            out.append((px + s * (qx - px), py + s * (qy - py)))
    return out


def _nearest_on_polygon(poly: list[tuple[float, float]], x0: float, y0: float) -> tuple[float, float]:
    """Nearest point of a polygon's boundary to ``(x0, y0)``."""
    best, point = math.inf, poly[0]
    for (px, py), (qx, qy) in zip(poly, poly[1:] + poly[:1]):
        ex, ey = qx - px, qy - py
        ee = ex * ex + ey * ey
        s = 0.0 if ee == 0.0 else min(1.0, max(0.0, ((x0 - px) * ex + (y0 - py) * ey) / ee))
        cx, cy = px + s * ex, py + s * ey
        d = math.hypot(cx - x0, cy - y0)
        if d < best:
            best, point = d, (cx, cy)
    return point


def _speed_limits(value: float, lo: float, name: str) -> str:
    if abs(value - lo) <= LIMIT_TOL:
        return f"{name} minimum"
    return ""


def _check_min_speed(field: str, value: float, initial: float) -> float:
    lo = _checks.non_negative(field, value)
    if lo > initial:
        raise InvalidInputError(f"{field} ({lo!r}) exceeds the initial speed ({initial!r}): braking cannot reach it")
    return lo


def nearest_safe_speeds(pair: Pair, min_speed1: float = 0.0, min_speed2: float = 0.0,
                        side: int | None = None) -> SafeSpeeds:
    """Nearest safe pair of evasion speeds reached by braking (courses unchanged).

    The speeds stay in ``[min_speed_i, initial speed_i]``. Each side of the safe set is
    the box cut by a half-plane through the origin, so the answer is exact.
    Counter-courses (the relative course cannot change; only stopping both UAVs would
    hold the distance) give ``NO_MANOEUVRE``; on parallel courses the only remedy is to
    match speeds, which stops the relative motion and holds the current distance.

    Examples
    --------
    >>> from deconflict_opt import Pair, NMI, KNOT
    >>> r = nearest_safe_speeds(Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI))
    >>> r.status.value, round(r.d_cpa / NMI, 6)
    ('optimal', 1.0)
    """
    initial = dict(speed1=pair.speed1, speed2=pair.speed2)
    side = _check_side(side)
    lo1 = _check_min_speed("min_speed1", min_speed1, pair.speed1)
    lo2 = _check_min_speed("min_speed2", min_speed2, pair.speed2)
    decided = _precheck(pair)
    if decided:
        return _unchanged(SafeSpeeds, pair, *decided, **initial)
    cone = CollisionCone.of(pair)
    k1, k2 = math.radians(pair.course1_deg), math.radians(pair.course2_deg)
    box = [(lo1, lo2), (pair.speed1, lo2), (pair.speed1, pair.speed2), (lo1, pair.speed2)]
    best = None
    for j in (SIDES if side is None else (side,)):
        g = cone.gamma(j)
        poly = _clip_polygon(box, SIGN[j] * math.sin(k1 - g), -SIGN[j] * math.sin(k2 - g))
        if poly:
            x, y = _nearest_on_polygon(poly, pair.speed1, pair.speed2)
            d = math.hypot(x - pair.speed1, y - pair.speed2)
            if best is None or d < best[0]:
                best = (d, x, y)
    if best is None:
        return _unchanged(SafeSpeeds, pair, Status.NO_MANOEUVRE,
                          "no braking manoeuvre within the speed ranges keeps d_min", **initial)
    cost, s1, s2 = best
    if s1 <= LIMIT_TOL and s2 <= LIMIT_TOL:
        counter = abs(wrap_pm180_deg(pair.course1_deg - pair.course2_deg)) == 180.0
        why = ("the relative course does not depend on the speeds (counter-courses)" if counter else
               "every reachable pair of braked speeds is dangerous")
        return _unchanged(SafeSpeeds, pair, Status.NO_MANOEUVRE,
                          f"{why}: only stopping both UAVs would hold the distance", **initial)
    tol = MARGIN_RTOL * (pair.speed1 + pair.speed2)
    if same_motion(k1, s1, k2, s2):
        s1 = s2 = min(s1, s2)
    new = pair.with_motion(speed1=s1, speed2=s2)
    limit = ", ".join(filter(None, (_speed_limits(s1, lo1, "speed1"), _speed_limits(s2, lo2, "speed2"))))
    stopped = abs(cone.margin(1, k1, s1, k2, s2)) <= tol and abs(cone.margin(2, k1, s1, k2, s2)) <= tol
    reason = ("relative motion stopped (parallel courses, speeds matched): the distance is held"
              if stopped else "")
    return SafeSpeeds(status=Status.OPTIMAL, reason=reason, d_cpa=closest_approach(new).distance, cost=cost,
                      side=_side_of(cone, k1, s1, k2, s2, tol), limit=limit, speed1=s1, speed2=s2)


# ------------------------------------------------------- course and speed


def nearest_safe_course_speed(pair: Pair, speed_per_degree: float, forbidden1_deg=(),
                              min_speed2: float = 0.0, side: int | None = None) -> SafeCourseSpeed:
    """Nearest safe (course of UAV 1, braked speed of UAV 2): the paper's area Ω_KV.

    Parameters
    ----------
    pair : Pair
        The encounter.
    speed_per_degree : float
        Metric scale, m/s of speed change worth one degree of course change.
    forbidden1_deg : sequence of (lo_deg, hi_deg)
        Course sectors forbidden to UAV 1.
    min_speed2 : float
        Lowest speed UAV 2 may brake to (``0 <= min_speed2 <= speed2``).
    side : {1, 2, None}
        Restrict the answer to one passing side.
    """
    scale = _checks.positive("speed_per_degree", speed_per_degree)
    side = _check_side(side)
    allowed1 = _allowed(forbidden1_deg, "forbidden1_deg")
    lo2 = _check_min_speed("min_speed2", min_speed2, pair.speed2)
    initial = dict(course1_deg=pair.course1_deg, speed2=pair.speed2)
    decided = _precheck(pair)
    if decided:
        return _unchanged(SafeCourseSpeed, pair, *decided, **initial)
    if not allowed1:
        return _unchanged(SafeCourseSpeed, pair, Status.INFEASIBLE, "every course of UAV 1 is forbidden", **initial)
    cone = CollisionCone.of(pair)
    k10, k2 = math.radians(pair.course1_deg), math.radians(pair.course2_deg)
    v1, v20 = pair.speed1, pair.speed2
    cand = _Candidates()
    amplitudes, shifts = [], []
    for j in SIDES:
        g = cone.gamma(j)
        sin2 = math.sin(k2 - g)
        if abs(sin2) > 1e-12:
            amplitudes.append(v1 / sin2)
            shifts.append(g)
        else:  # K2 on the boundary direction: the boundary is the vertical line K1 = γ (or γ + π)
            cand.add([g, g + math.pi], v20)
        for level, name in ((lo2, "speed2 minimum"), (v20, "")):
            cand.add(_solve_sin(v1, level * sin2, g), level, name)
        for edge in map(math.radians, arc_endpoints(forbidden1_deg)):
            cand.add(edge, [v20, lo2, v1 * math.sin(edge - g) / sin2 if sin2 else v20], "course1 sector edge")
    cand.add(k10, lo2, "speed2 minimum")
    if amplitudes:
        row = lambda xs: np.array([xs], dtype=float)  # noqa: E731
        t, y, _ = _minimize_along(_speed_curve, (row(shifts), row(amplitudes)), np.array([[k10]]),
                                  np.array([[v20]]), DEG * DEG, 1.0 / scale ** 2, False, SCALAR_STARTS, None)
        cand.add(t, y)
    tol = MARGIN_RTOL * (v1 + v20)
    cost = lambda a, b: np.hypot(wrap_pi(a - k10) * DEG, (b - v20) / scale)  # noqa: E731
    i, x, y = cand.nearest(cost, lambda a, b: (_safe(cone, a, v1, k2, b, tol, side)
                                               & (b >= lo2 - LIMIT_TOL) & (b <= v20 + LIMIT_TOL)
                                               & arcs_contain(allowed1, np.degrees(a), LIMIT_TOL)))
    if i is None:
        return _unchanged(SafeCourseSpeed, pair, Status.INFEASIBLE,
                          "no allowed course of UAV 1 with a reachable speed of UAV 2 keeps d_min", **initial)
    s2 = min(v20, max(lo2, y[i]))
    course1 = math.degrees(x[i])
    if same_motion(x[i], v1, k2, s2) and v1 <= v20:
        course1, s2 = pair.course2_deg, v1  # exactly UAV 2's motion (a radian round trip is not exact)
    new = pair.with_motion(course1_deg=course1, speed2=s2)
    return SafeCourseSpeed(status=Status.OPTIMAL, reason="", d_cpa=closest_approach(new).distance,
                           cost=float(cost(x[i], y[i])), side=_side_of(cone, x[i], v1, k2, s2, tol),
                           limit=cand.limits[i], course1_deg=new.course1_deg, speed2=s2)
