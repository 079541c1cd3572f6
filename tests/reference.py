"""Brute-force references for the nearest-safe-manoeuvre functions.

Written from the definitions only (docs/design.md), sharing no code with
``deconflict_opt.analytic``: closest approach from first principles, a dense
grid over the decision box, then a local polish.

Every problem is put in *offset* coordinates ``y = (y1, y2)``: the decision
variables minus their initial values, scaled so that the cost is the Euclidean
norm ``|y|`` (course offsets in degrees wrapped to [-180, 180], speed offsets in
m/s, or m/s divided by ``speed_per_degree``). The initial point ``y = 0`` is
dangerous; the answer is the infimum of ``|y|`` over the closed feasible set
(safe by the formula, inside the box, outside the forbidden sectors).

Grid. A coarse grid over the whole box gives an upper bound ``c``; every cheaper
point lies in ``|y_i| <= c``, which is then gridded densely (limit lines such as
sector edges are always grid lines).

Polish, interior. For a direction ``θ`` let ``s(θ)`` be where the ray
``s (cos θ, sin θ)`` first enters the feasible set; the optimum is ``min_θ s(θ)``.
Starting from the directions of the few cheapest feasible grid points (in
different places), ``θ`` is zoomed in on (65 rays per level, vectorised); ``s(θ)``
is found by sampling the ray (uniformly, and geometrically densely around the
best cost so far) and bisecting the first infeasible -> feasible step. The best
only ever improves, and it is always a point the predicate declared feasible.

Polish, limits. Near a corner of a limit line and the safety boundary the
feasible set is a thin wedge that rays barely cross, so every limit line is
searched on its own as well (1-D: the foot of the perpendicular if feasible,
else the nearest end of a feasible run, by bisection).

The result is an upper bound on the infimum that is reached by a verified
feasible point; the tests require the library to match it to 1e-6 both ways.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

# --------------------------------------------------------------- kinematics


RAD = math.pi / 180.0


def closest_approach(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2):
    """``D_min`` from first principles (numpy broadcasting, angles in degrees clockwise from north).

    ``r = p2 - p1 = D (sin α, cos α)``, ``v_i = V_i (sin K_i, cos K_i)``, ``u = v2 - v1``,
    ``t = max(0, -r·u / |u|²)`` (0 when u = 0), ``D_min = |r + u t|``.
    """
    a = np.radians(bearing_deg)
    k1 = np.radians(course1_deg)
    k2 = np.radians(course2_deg)
    return _d_min(distance * np.sin(a), distance * np.cos(a),
                  speed2 * np.sin(k2) - speed1 * np.sin(k1), speed2 * np.cos(k2) - speed1 * np.cos(k1))


def _d_min(rx, ry, ux, uy):
    """``|r + u t|`` with ``t = max(0, -r·u / |u|²)``, and ``t = 0`` when ``u = 0``."""
    uu = ux * ux + uy * uy
    ru = rx * ux + ry * uy
    t = np.divide(-ru, uu, out=np.zeros(np.shape(ru)), where=uu > 0.0)
    np.maximum(t, 0.0, out=t)
    return np.hypot(rx + ux * t, ry + uy * t)


def strictly_forbidden(course_deg, sectors, tol=0.0):
    """True where a course lies strictly inside one of the arcs ``(lo, hi)`` (clockwise lo -> hi).

    Edges are allowed; ``tol`` (degrees) widens the allowed edges.
    """
    k = np.asarray(course_deg, dtype=float)
    out = np.zeros(k.shape, dtype=bool)
    for lo, hi in sectors:
        width = (hi - lo) % 360.0
        x = (k - lo) % 360.0
        out |= (x > tol) & (x < width - tol)
    return out


def allowed_measure(sectors, step=0.01):
    """Measure in degrees of the allowed courses (sampled)."""
    k = np.arange(0.0, 360.0, step)
    return step * float(np.count_nonzero(~strictly_forbidden(k, sectors)))


def wrap180(x):
    """Wrap degrees to (-180, 180]."""
    y = np.mod(np.asarray(x, dtype=float) + 180.0, 360.0) - 180.0
    return np.where(y == -180.0, 180.0, y)


# ------------------------------------------------------ generic minimiser

GRID_KEEP = 4000
"""Cheapest feasible grid points considered when choosing polish starts."""
COARSE_FACTOR = 4.0
"""The first, global grid is this much coarser than the requested steps."""
FINE_POINTS = 201
"""The dense grid over the promising part of the box has at most the requested steps and at
least this many points per dimension."""
STARTS = 3
"""Polish starts: the cheapest grid point and the next cheapest ones in other places."""
START_SEPARATION = 6.0
"""Starts are at least this many grid steps apart."""
RAYS = 65
"""Rays per zoom level (odd: the current best direction is one of them)."""
RAY_SAMPLES = 16
"""Uniform samples along each ray, from 0 to the best cost so far."""
GEOMETRIC_SAMPLES = 24
"""Extra samples at ``best * (1 - 2^-k)`` and ``best * (1 + window * 2^-k)``: rays whose entry is
close to the best (either side) are bracketed tightly."""
BISECTION_RTOL = 1e-13
"""Bisection stops at this bracket relative to the cost: far below the tests' 1e-6 deg."""
LEVEL_RTOL = 1e-4
"""Bracket tolerance of intermediate levels, relative to cost * (ray spacing)^2."""
HOPELESS = 4.0
"""A start whose best exceeds the overall best by this many grid diagonals is dropped: polishing
moves a start by about one grid cell."""
STOP_ABS = 1e-10
"""deg: a start has converged when the rays either side of its best are this close to it."""
MAX_BISECTIONS = 60
"""Safety cap (the brackets start at <= cost / 15 and stop at BISECTION_RTOL: < 40 steps)."""
ZOOM = 8.0
"""Window shrink per level (when the best ray did not move far); the ray spacing is window / 32,
so the next window still spans 4 ray spacings either side of the new best."""
MIN_WINDOW = 1e-8
"""Stop zooming when the angular half-window (rad) is below this. On the smooth safety boundary
the error is then ~cost * 1e-19; corners with limit lines are the line search's job, and even at
a corner this leaves at most ~cost * 1e-9."""
MAX_LEVELS = 80
"""Safety cap on zoom levels (typically 5-15)."""


@dataclass(frozen=True)
class Reference:
    """The brute-force optimum in offset coordinates (``cost = |y|``; ``inf`` when nothing is feasible)."""

    cost: float
    y1: float
    y2: float
    grid_cost: float
    starts: int


def _grid(lo, hi, step, extra=()):
    n = max(2, int(round((hi - lo) / step)) + 1)
    g = np.linspace(lo, hi, n)
    extra = np.asarray([e for e in extra if lo <= e <= hi], dtype=float)
    return np.unique(np.concatenate([g, extra]))


def nearest_feasible(feasible, box, steps, lines1=(), lines2=(), theta_range=None):
    """Infimum of ``|y|`` over ``{y in box : feasible(y1, y2)}``.

    Parameters
    ----------
    feasible : callable(y1, y2) -> bool array
        Vectorised predicate (must include the box itself).
    box : ((a1, b1), (a2, b2))
        Box of offsets containing 0.
    steps : (h1, h2)
        Grid steps.
    lines1, lines2 : sequences
        Limit lines ``y1 = c`` and ``y2 = c`` (box edges, sector edges). They are added to the
        grid (so that thin allowed slivers are sampled) and searched on their own, because
        near a corner of a limit and the safety boundary the feasible set is a thin wedge that
        rays from the origin barely cross.
    theta_range : (lo, hi) or None
        Directions of rays that can stay in the box (speeds only decrease).
    """
    (a1, b1), (a2, b2) = box
    extra1, extra2 = lines1, lines2

    def cheapest(lo1, hi1, lo2, hi2, h1, h2):
        g1 = _grid(lo1, hi1, h1, extra1)
        g2 = _grid(lo2, hi2, h2, extra2)
        # Broadcast (n1, 1) against (1, n2): the trigonometry is done per grid line only.
        ok = feasible(g1[:, None], g2[None, :])
        cost = np.where(ok, np.hypot(g1[:, None], g2[None, :]), np.inf).ravel()
        n = min(GRID_KEEP, cost.size)
        keep = np.argpartition(cost, n - 1)[:n]
        keep = keep[np.isfinite(cost[keep])]
        keep = keep[np.argsort(cost[keep], kind="stable")]
        i1, i2 = np.unravel_index(keep, (g1.size, g2.size))
        return g1[i1], g2[i2], cost[keep]

    # Coarse grid over the whole box, then a dense one over the part of the box that can hold a
    # point at most as costly as the best coarse one (|y_i| <= cost): nothing cheaper is outside.
    steps = (float(steps[0]), float(steps[1]))
    coarse = (COARSE_FACTOR * steps[0], COARSE_FACTOR * steps[1])
    y1, y2, c = cheapest(a1, b1, a2, b2, *coarse)
    if c.size:
        r = float(c[0]) + max(coarse)
        lo1, hi1, lo2, hi2 = max(a1, -r), min(b1, r), max(a2, -r), min(b2, r)
        steps = (min(steps[0], (hi1 - lo1) / (FINE_POINTS - 1)), min(steps[1], (hi2 - lo2) / (FINE_POINTS - 1)))
        y1, y2, c = cheapest(lo1, hi1, lo2, hi2, *steps)
    else:
        y1, y2, c = cheapest(a1, b1, a2, b2, *steps)
    if not c.size:
        return Reference(math.inf, math.nan, math.nan, math.inf, 0)
    h = math.hypot(*steps)
    chosen = []
    for i in range(c.size):
        if all(math.hypot(y1[i] - y1[j], y2[i] - y2[j]) > START_SEPARATION * h for j in chosen):
            chosen.append(i)
            if len(chosen) == STARTS:
                break
    idx = np.array(chosen)
    theta = np.arctan2(y2[idx], y1[idx])
    if theta_range is not None:  # express the start directions inside the admissible range
        theta = theta_range[0] + np.mod(theta - theta_range[0], 2.0 * math.pi)
    best = c[idx].copy()
    best_y1, best_y2 = y1[idx].copy(), y2[idx].copy()
    window = np.clip(4.0 * h / np.maximum(best, 1e-300), 0.05, math.pi)
    done = np.zeros(idx.size, dtype=bool)
    offsets = np.linspace(-1.0, 1.0, RAYS)
    below = np.concatenate([np.linspace(0.0, 1.0, RAY_SAMPLES), 1.0 - 2.0 ** -np.arange(1.0, GEOMETRIC_SAMPLES + 1.0)])
    above = 2.0 ** -np.arange(0.0, GEOMETRIC_SAMPLES)
    rows = np.arange(idx.size)
    for _ in range(MAX_LEVELS):
        done |= window < MIN_WINDOW
        if done.all():
            break
        th = theta[:, None] + window[:, None] * offsets
        if theta_range is not None:
            th = np.clip(th, theta_range[0], theta_range[1])
        cos, sin = np.cos(th), np.sin(th)
        # Samples from 0 to a little beyond the best cost (the neighbours of the best ray are
        # needed to decide convergence), dense near the best cost on both sides.
        frac = np.sort(np.hstack([np.broadcast_to(below, (idx.size, below.size)),
                                  1.0 + window[:, None] * above]), axis=1)
        s = best[:, None] * frac  # (starts, samples)
        f = feasible(s[:, None, :] * cos[:, :, None], s[:, None, :] * sin[:, :, None])
        hit = f.any(axis=2)
        j = np.argmax(f, axis=2)  # first feasible sample of each ray
        hi = np.take_along_axis(s, j, 1)
        lo = np.take_along_axis(s, np.maximum(j - 1, 0), 1)
        lo = np.where(j == 0, 0.0, lo)  # j == 0 would mean the initial point is feasible
        hi = np.where(hit, hi, best[:, None])  # placeholder; rays without a hit are never refined
        # Bracket tolerance: to rounding at the end; earlier levels need only resolve cost
        # differences between neighbouring rays, which are at least ~ cost * (ray spacing)^2.
        tol = best[:, None] * np.maximum(BISECTION_RTOL, LEVEL_RTOL * (window[:, None] / (RAYS // 2)) ** 2)
        for _ in range(MAX_BISECTIONS):
            # Only rays that can still beat the best ray of their start need refining.
            active = hit & (hi - lo > tol) & (lo < np.where(hit, hi, np.inf).min(axis=1, keepdims=True))
            active &= ~done[:, None]
            if not active.any():
                break
            mid = 0.5 * (lo + hi)
            fm = feasible(mid * cos, mid * sin)
            hi = np.where(active & fm, mid, hi)
            lo = np.where(active & ~fm, mid, lo)
        # ``hi`` is feasible by construction (a feasible sample or a feasible midpoint), or inf.
        hi = np.where(hit, hi, np.inf)
        k = np.argmin(hi, axis=1)
        new, new_theta = hi[rows, k], th[rows, k]
        better = (new < best) & ~done
        moved = np.abs(new_theta - theta)
        new_y1, new_y2 = new * cos[rows, k], new * sin[rows, k]  # the very products that were tested
        best_y1 = np.where(better, new_y1, best_y1)
        best_y2 = np.where(better, new_y2, best_y2)
        theta = np.where(better, new_theta, theta)
        best = np.where(better, new, best)
        # Converged when both neighbouring rays are within STOP_ABS of the best: for a boundary
        # that is smooth or has a corner there, no ray in between can be better by more.
        left, right = hi[rows, np.maximum(k - 1, 0)], hi[rows, np.minimum(k + 1, RAYS - 1)]
        inner = (k > 0) & (k < RAYS - 1)
        done |= inner & (np.maximum(left, right) - best < STOP_ABS)
        done |= best > best.min() + HOPELESS * h
        window = np.where(done, window, np.where(better & (moved > window / ZOOM), window, window / ZOOM))
    i = int(np.argmin(best))
    y = (float(best_y1[i]), float(best_y2[i]))
    cost = float(best[i])
    line_cost, point = _line_search(feasible, lines1, lines2, box, cost)
    if line_cost < cost:
        cost, y = line_cost, point
    # The polished point must itself satisfy the predicate.
    assert bool(np.all(feasible(np.array([y[0]]), np.array([y[1]])))), "reference polish left the feasible set"
    return Reference(float(math.hypot(*y)), y[0], y[1], float(c[0]), len(chosen))


LINE_SAMPLES = 4001
"""Samples along each limit line (within the disc of the best cost so far)."""
LINE_BISECTIONS = 50


def _line_search(feasible, lines1, lines2, box, best):
    """Cheapest feasible point on the limit lines ``y1 = c`` (``lines1``) and ``y2 = c`` (``lines2``).

    On a line the cost ``hypot(c, t)`` grows with ``|t|`` (``t`` the other coordinate), so the
    optimum there is the foot ``t = 0`` if feasible, else the end nearest to it of a feasible run:
    the nearest feasible sample on each side of the foot is bisected against its (infeasible)
    neighbour towards the foot. Only the part of each line cheaper than ``best`` is sampled.
    Returns ``(cost, (y1, y2))``, or ``(inf, None)``.
    """
    (a1, b1), (a2, b2) = box
    spec = [(0, v, (a2, b2)) for v in lines1] + [(1, v, (a1, b1)) for v in lines2]
    spec = [(axis, v, span) for axis, v, span in spec if abs(v) < best]
    if not spec:
        return math.inf, None
    axis = np.array([a for a, _, _ in spec])
    c = np.array([v for _, v, _ in spec], dtype=float)
    reach = np.sqrt(best * best - c * c)
    lo = np.maximum([span[0] for _, _, span in spec], -reach)
    hi = np.minimum([span[1] for _, _, span in spec], reach)
    keep = lo <= hi
    axis, c, lo, hi = axis[keep], c[keep], lo[keep], hi[keep]
    if not c.size:
        return math.inf, None
    t = lo[:, None] + (hi - lo)[:, None] * np.linspace(0.0, 1.0, LINE_SAMPLES)
    t = np.sort(np.hstack([t, np.clip(0.0, lo, hi)[:, None]]), axis=1)  # the foot is a sample
    vertical = (axis == 0)[:, None]
    cc = np.broadcast_to(c[:, None], t.shape)
    f = np.broadcast_to(feasible(np.where(vertical, cc, t), np.where(vertical, t, cc)), t.shape)
    rows = np.arange(c.size)
    goods, bads, refine, found = [], [], [], []
    for side in (1, -1):  # nearest feasible sample with t >= 0, then with t <= 0
        key = np.where(f & (side * t >= 0.0), np.abs(t), np.inf)
        j = np.argmin(key, axis=1)
        inner = np.clip(j - side, 0, t.shape[1] - 1)  # its neighbour towards the foot
        found.append(np.isfinite(key[rows, j]))
        goods.append(t[rows, j])
        bads.append(t[rows, inner])
        refine.append(found[-1] & (side * t[rows, j] > 0.0) & ~f[rows, inner])
    c2, vertical2 = np.concatenate([c, c]), np.concatenate([axis == 0, axis == 0])
    good, bad = np.concatenate(goods), np.concatenate(bads)
    refine, found = np.concatenate(refine), np.concatenate(found)
    for _ in range(LINE_BISECTIONS):
        if not refine.any():
            break
        mid = 0.5 * (good + bad)
        fm = np.broadcast_to(feasible(np.where(vertical2, c2, mid), np.where(vertical2, mid, c2)), mid.shape)
        good = np.where(refine & fm, mid, good)
        bad = np.where(refine & ~fm, mid, bad)
        refine &= np.abs(good - bad) > BISECTION_RTOL * best
    cost = np.where(found, np.hypot(c2, good), np.inf)
    k = int(np.argmin(cost))
    if not np.isfinite(cost[k]):
        return math.inf, None
    point = (float(c2[k]), float(good[k])) if vertical2[k] else (float(good[k]), float(c2[k]))
    return float(cost[k]), point


# ------------------------------------------------------------- the problems

COURSE_STEP = 0.5
"""Course grid step, degrees."""
COURSE_STEP_KV = 0.25
"""Course grid step of the (course, speed) problem, degrees (one course dimension only)."""
SPEED_POINTS = 401
"""Grid points per speed dimension."""


EDGE_NUDGE = 1e-11
"""deg: sector-edge lines are also searched this far to either side, because ``k + (edge - k)``
may round into the forbidden side of an edge; the cost error is at most this."""


def _edge_lines(sectors, course):
    """Offsets of the sector edges from a course, each nudged both ways as well."""
    return [float(wrap180(e - course)) + d for arc in sectors for e in arc for d in (-EDGE_NUDGE, 0.0, EDGE_NUDGE)]


def _relative_position(bearing_deg, distance):
    a = math.radians(bearing_deg)
    return distance * math.sin(a), distance * math.cos(a)


def courses(bearing_deg, distance, k1, v1, k2, v2, d_min, forbidden1=(), forbidden2=()):
    """Nearest safe (K1, K2); returns the Reference and the courses in degrees."""
    rx, ry = _relative_position(bearing_deg, distance)

    def feasible(y1, y2):
        a1, a2 = (k1 + y1) * RAD, (k2 + y2) * RAD
        ok = _d_min(rx, ry, v2 * np.sin(a2) - v1 * np.sin(a1), v2 * np.cos(a2) - v1 * np.cos(a1)) >= d_min
        ok &= (np.abs(y1) <= 180.0) & (np.abs(y2) <= 180.0)
        if forbidden1:
            ok &= ~strictly_forbidden(k1 + y1, forbidden1)
        if forbidden2:
            ok &= ~strictly_forbidden(k2 + y2, forbidden2)
        return ok

    ref = nearest_feasible(feasible, ((-180.0, 180.0), (-180.0, 180.0)), (COURSE_STEP, COURSE_STEP),
                           _edge_lines(forbidden1, k1), _edge_lines(forbidden2, k2))
    return ref, (k1 + ref.y1) % 360.0, (k2 + ref.y2) % 360.0


def speeds(bearing_deg, distance, k1, v1, k2, v2, d_min, min1=0.0, min2=0.0):
    """Nearest safe (V1, V2) with ``min_i <= V_i <= v_i``; returns the Reference and the speeds."""
    rx, ry = _relative_position(bearing_deg, distance)
    s1, c1, s2, c2 = math.sin(k1 * RAD), math.cos(k1 * RAD), math.sin(k2 * RAD), math.cos(k2 * RAD)
    box = ((min1 - v1, 0.0), (min2 - v2, 0.0))

    def feasible(y1, y2):
        w1, w2 = v1 + y1, v2 + y2
        ok = _d_min(rx, ry, w2 * s2 - w1 * s1, w2 * c2 - w1 * c1) >= d_min
        return ok & (y1 >= box[0][0]) & (y1 <= 0.0) & (y2 >= box[1][0]) & (y2 <= 0.0)

    steps = (max(v1 - min1, 1e-12) / (SPEED_POINTS - 1), max(v2 - min2, 1e-12) / (SPEED_POINTS - 1))
    ref = nearest_feasible(feasible, box, steps, (box[0][0], 0.0), (box[1][0], 0.0),
                           theta_range=(-math.pi, -0.5 * math.pi))
    return ref, v1 + ref.y1, v2 + ref.y2


def course_speed(bearing_deg, distance, k1, v1, k2, v2, d_min, speed_per_degree, forbidden1=(), min2=0.0):
    """Nearest safe (K1, V2), metric ``hypot(ΔK1, ΔV2 / speed_per_degree)``; Reference, K1, V2."""
    rx, ry = _relative_position(bearing_deg, distance)
    s2, c2 = math.sin(k2 * RAD), math.cos(k2 * RAD)
    lo2 = (min2 - v2) / speed_per_degree

    def feasible(y1, y2):
        a1, w2 = (k1 + y1) * RAD, v2 + y2 * speed_per_degree
        ok = _d_min(rx, ry, w2 * s2 - v1 * np.sin(a1), w2 * c2 - v1 * np.cos(a1)) >= d_min
        ok &= (np.abs(y1) <= 180.0) & (y2 >= lo2) & (y2 <= 0.0)
        if forbidden1:
            ok &= ~strictly_forbidden(k1 + y1, forbidden1)
        return ok

    steps = (COURSE_STEP_KV, max(-lo2, 1e-12) / (SPEED_POINTS - 1))
    ref = nearest_feasible(feasible, ((-180.0, 180.0), (lo2, 0.0)), steps, _edge_lines(forbidden1, k1),
                           (lo2, 0.0), theta_range=(-math.pi, 0.0))
    return ref, (k1 + ref.y1) % 360.0, v2 + ref.y2 * speed_per_degree
