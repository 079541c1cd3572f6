"""Independent brute-force verification of the nearest safe manoeuvres.

The references (``tests/reference.py``) share no code with ``deconflict_opt.analytic``:
closest approach from its definition, a dense grid over each decision box and a ray
polish (see that module). For hundreds of seeded random dangerous encounters, in every
speed regime (general, equal speeds exactly, nearly equal, V2 >> V1, V1 >> V2, one speed
almost zero), each library function must return

* status OPTIMAL (or INFEASIBLE / NO_MANOEUVRE exactly when the brute force finds nothing),
* a cost within COST_TOL of the brute force: never worse (<= ref + tol), never impossible
  (>= ref - tol),
* a point that is safe by the independent formula and inside its box / outside the
  forbidden course sectors, and whose cost is the reported one.

The batch course function must agree with the scalar one, and the statuses that need no
search (NO_CONFLICT, LOSS_OF_SEPARATION) must agree with the independent formula.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pytest

import reference as ref
from deconflict_opt.analytic.nearest import (nearest_safe_course_speed, nearest_safe_courses,
                                             nearest_safe_courses_batch, nearest_safe_speeds)
from deconflict_opt.encounter import Pair
from deconflict_opt.status import Status

COST_TOL = 1e-6
"""deg (or m/s): the brute force is polished to ~1e-10, so a larger gap is a real difference."""
SAFETY_RTOL = 1e-9
"""Relative shortfall of D_min below d_min tolerated at the library's point: it sits on the
boundary D_min = d_min, so only rounding of the returned angles/speeds may push it below."""
EDGE_TOL = 1e-9
"""deg: a course on a forbidden sector's edge is allowed; rounding may put it this far inside."""
SPEED_TOL = 1e-9
"""m/s: a speed at a box limit may overshoot it by rounding this much."""
CONSISTENCY_TOL = 1e-9
"""The reported cost must equal the cost recomputed from the reported point (rounding only)."""
BATCH_COST_TOL = 1e-9
"""Batch and scalar course costs: the same method, so they agree to rounding."""
DANGER_MARGIN = 1e-6
"""Random encounters count as dangerous only if D_min < d_min (1 - margin), so that no status
hinges on rounding."""

N_COURSES = 200
N_SECTOR_CASES = 60
N_SPEEDS = 200
N_COURSE_SPEED = 200
N_INFEASIBLE = 12
N_STATUS = 300

REGIMES = ("general", "equal", "nearly_equal", "v2_much_faster", "v1_much_faster", "one_tiny")


# ------------------------------------------------------------ random encounters


def _speeds(rng, regime):
    if regime == "general":
        return rng.uniform(3.0, 60.0), rng.uniform(3.0, 60.0)
    if regime == "equal":
        v = rng.uniform(3.0, 60.0)
        return v, v
    if regime == "nearly_equal":
        v = rng.uniform(3.0, 60.0)
        return v, v * (1.0 + rng.choice([-1.0, 1.0]) * 10.0 ** rng.uniform(-9.0, -3.0))
    if regime == "v2_much_faster":
        v = rng.uniform(1.0, 8.0)
        return v, v * rng.uniform(4.0, 25.0)
    if regime == "v1_much_faster":
        v = rng.uniform(1.0, 8.0)
        return v * rng.uniform(4.0, 25.0), v
    if regime == "one_tiny":
        tiny, fast = 10.0 ** rng.uniform(-3.0, -0.5), rng.uniform(5.0, 60.0)
        return (tiny, fast) if rng.random() < 0.5 else (fast, tiny)
    raise ValueError(regime)


def _random_pair(rng, regime, distance_range=(1.05, 6.0)):
    d_min = rng.uniform(200.0, 2000.0)
    v1, v2 = _speeds(rng, regime)
    return Pair(rng.uniform(0.0, 360.0), d_min * rng.uniform(*distance_range), rng.uniform(0.0, 360.0), v1,
                rng.uniform(0.0, 360.0), v2, d_min)


def d_of(pair, course1_deg=None, speed1=None, course2_deg=None, speed2=None):
    """Independent closest approach of a Pair with some motion replaced."""
    return float(ref.closest_approach(
        pair.bearing_deg, pair.distance,
        pair.course1_deg if course1_deg is None else course1_deg, pair.speed1 if speed1 is None else speed1,
        pair.course2_deg if course2_deg is None else course2_deg, pair.speed2 if speed2 is None else speed2))


def _dangerous(pair):
    return pair.distance > pair.d_min and d_of(pair) < pair.d_min * (1.0 - DANGER_MARGIN)


def _dangerous_pairs(seed, n):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        p = _random_pair(rng, REGIMES[len(out) % len(REGIMES)])
        if _dangerous(p):
            out.append(p)
    return out


def _random_sectors(rng, course):
    """1-2 forbidden arcs, the first often straddling the current course (so that it binds)."""
    while True:
        arcs = []
        for k in range(rng.integers(1, 3)):
            if k == 0 and rng.random() < 0.6:
                arcs.append(((course - rng.uniform(1.0, 40.0)) % 360.0, (course + rng.uniform(1.0, 40.0)) % 360.0))
            else:
                lo = rng.uniform(0.0, 360.0)
                arcs.append((lo, (lo + rng.uniform(5.0, 120.0)) % 360.0))
        if ref.allowed_measure(arcs) >= 20.0:
            return tuple(arcs)


def _coarse_feasible(feasible_offsets, box, n1, n2, exclude_origin_corner=None):
    """Any feasible point on a coarse sub-grid of the reference's grid (used to pre-sort cases)."""
    (a1, b1), (a2, b2) = box
    g1, g2 = np.linspace(a1, b1, n1)[:, None], np.linspace(a2, b2, n2)[None, :]
    ok = np.broadcast_to(feasible_offsets(g1, g2), (n1, n2)).copy()
    if exclude_origin_corner is not None:
        ok[exclude_origin_corner] = False
    return bool(ok.any())


# Courses ------------------------------------------------------------------------------------

def _equal_speeds_nearly_parallel(seed, n):
    """Equal speeds and courses a few degrees apart: u is small, and the nearest safe point is often
    on the diagonal K1 = K2 (u = 0, distance held), which is safe only exactly there."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        d_min, v, k1 = rng.uniform(200.0, 2000.0), rng.uniform(3.0, 60.0), rng.uniform(0.0, 360.0)
        p = Pair(rng.uniform(0.0, 360.0), d_min * rng.uniform(1.05, 3.0), k1, v,
                 k1 + rng.choice([-1.0, 1.0]) * rng.uniform(0.5, 10.0), v, d_min)
        if _dangerous(p):
            out.append(p)
    return out


COURSE_PAIRS = _dangerous_pairs(20240611, N_COURSES) + _equal_speeds_nearly_parallel(99, 12)


@dataclass(frozen=True)
class SectorCase:
    pair: Pair
    forbidden1: tuple
    forbidden2: tuple


def _sector_feasible_coarse(case):
    p = case.pair

    def f(y1, y2):
        ok = ref.closest_approach(p.bearing_deg, p.distance, p.course1_deg + y1, p.speed1,
                                  p.course2_deg + y2, p.speed2) >= p.d_min
        return ok & ~ref.strictly_forbidden(p.course1_deg + y1, case.forbidden1) & \
            ~ref.strictly_forbidden(p.course2_deg + y2, case.forbidden2)

    # 4 deg offsets: a subset of the reference's 2 deg coarse grid.
    return _coarse_feasible(f, ((-180.0, 180.0), (-180.0, 180.0)), 91, 91)



def _draw_cases(rng, n, make_case, feasible):
    """Random dangerous cases sorted by a coarse feasibility test: n feasible, up to N_INFEASIBLE not."""
    feasible_cases, infeasible_cases = [], []
    while len(feasible_cases) < n:
        p = _random_pair(rng, REGIMES[len(feasible_cases) % len(REGIMES)])
        if not _dangerous(p):
            continue
        case = make_case(p)
        if feasible(case):
            feasible_cases.append(case)
        elif len(infeasible_cases) < N_INFEASIBLE:
            infeasible_cases.append(case)
    return feasible_cases, infeasible_cases

def _sector_cases(seed):
    rng = np.random.default_rng(seed)
    feasible, infeasible = _draw_cases(rng, N_SECTOR_CASES, lambda p: SectorCase(p, _random_sectors(rng, p.course1_deg), _random_sectors(rng, p.course2_deg)), _sector_feasible_coarse)
    # Hazards leaving each UAV only a sliver around its (dangerous) course: nothing is allowed and safe.
    while len(infeasible) < N_INFEASIBLE:
        p = _random_pair(rng, REGIMES[len(infeasible) % len(REGIMES)])
        if p.distance > p.d_min and d_of(p) < 0.3 * p.d_min:
            eps = rng.uniform(0.05, 0.3)
            infeasible.append(SectorCase(p, (((p.course1_deg + eps) % 360.0, (p.course1_deg - eps) % 360.0),),
                                         (((p.course2_deg + eps) % 360.0, (p.course2_deg - eps) % 360.0),)))
    return feasible, infeasible


SECTOR_CASES, SECTOR_INFEASIBLE = _sector_cases(777)


@lru_cache(maxsize=None)
def course_reference(i):
    p = COURSE_PAIRS[i]
    return ref.courses(p.bearing_deg, p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min)


@lru_cache(maxsize=None)
def course_result(i):
    return nearest_safe_courses(COURSE_PAIRS[i])


@lru_cache(maxsize=None)
def _sector_reference(case):
    p = case.pair
    return ref.courses(p.bearing_deg, p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min,
                       case.forbidden1, case.forbidden2)


def _report(pair, result, reference, extra=""):
    return f"\n  pair = {pair!r}{extra}\n  library   = {result!r}\n  reference = {reference!r}"


def check_courses(pair, result, reference, forbidden1=(), forbidden2=()):
    r, k1, k2 = reference
    msg = _report(pair, result, (r, k1, k2), f"\n  forbidden1 = {forbidden1!r}, forbidden2 = {forbidden2!r}")
    if not math.isfinite(r.cost):
        assert result.status is Status.INFEASIBLE, msg
        return
    assert result.status is Status.OPTIMAL, msg
    assert result.cost <= r.cost + COST_TOL, "library worse than brute force" + msg
    assert result.cost >= r.cost - COST_TOL, "library claims a cost below the brute-force infimum" + msg
    d = d_of(pair, course1_deg=result.course1_deg, course2_deg=result.course2_deg)
    assert d >= pair.d_min * (1.0 - SAFETY_RTOL), f"library point unsafe: D_min = {d!r}" + msg
    cost = math.hypot(float(ref.wrap180(result.course1_deg - pair.course1_deg)),
                      float(ref.wrap180(result.course2_deg - pair.course2_deg)))
    assert abs(cost - result.cost) <= CONSISTENCY_TOL, f"reported cost != cost of the point ({cost!r})" + msg
    assert not ref.strictly_forbidden(result.course1_deg, forbidden1, EDGE_TOL), "course1 forbidden" + msg
    assert not ref.strictly_forbidden(result.course2_deg, forbidden2, EDGE_TOL), "course2 forbidden" + msg
    assert 0.0 <= result.course1_deg < 360.0 and 0.0 <= result.course2_deg < 360.0, msg


@pytest.mark.parametrize("i", range(len(COURSE_PAIRS)))
def test_courses_match_brute_force(i):
    check_courses(COURSE_PAIRS[i], course_result(i), course_reference(i))


@pytest.mark.parametrize("i", range(N_SECTOR_CASES))
def test_courses_with_sectors_match_brute_force(i):
    case = SECTOR_CASES[i]
    result = nearest_safe_courses(case.pair, case.forbidden1, case.forbidden2)
    check_courses(case.pair, result, _sector_reference(case), case.forbidden1, case.forbidden2)


@pytest.mark.parametrize("i", range(len(SECTOR_INFEASIBLE)))
def test_courses_with_sectors_coarsely_infeasible(i):
    """Cases where a coarse grid finds no allowed safe pair: INFEASIBLE unless the brute force finds one."""
    case = SECTOR_INFEASIBLE[i]
    result = nearest_safe_courses(case.pair, case.forbidden1, case.forbidden2)
    check_courses(case.pair, result, _sector_reference(case), case.forbidden1, case.forbidden2)


def test_sector_cases_exercise_the_sectors():
    """The sectors must matter: in many cases the optimum sits on a sector edge."""
    on_edge = 0
    for case in SECTOR_CASES:
        r, k1, k2 = _sector_reference(case)
        edges1 = [e for arc in case.forbidden1 for e in arc]
        edges2 = [e for arc in case.forbidden2 for e in arc]
        near = lambda k, edges: any(abs(float(ref.wrap180(k - e))) < 1e-6 for e in edges)  # noqa: E731
        on_edge += near(k1, edges1) or near(k2, edges2)
    assert on_edge >= N_SECTOR_CASES // 4, on_edge


def test_course_cases_cover_the_regimes():
    pairs = COURSE_PAIRS
    assert sum(p.speed1 == p.speed2 for p in pairs) >= 30
    assert sum(p.speed2 > 4 * p.speed1 for p in pairs) >= 30
    assert sum(p.speed1 > 4 * p.speed2 for p in pairs) >= 30
    assert sum(min(p.speed1, p.speed2) < 0.5 for p in pairs) >= 30
    assert len(pairs) >= N_COURSES and all(_dangerous(p) for p in pairs)


# Batch ---------------------------------------------------------------------------------------


def _batch(pairs):
    cols = [np.array([getattr(p, k) for p in pairs]) for k in
            ("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2", "d_min")]
    return nearest_safe_courses_batch(*cols)


def test_batch_equals_scalar_on_the_dangerous_encounters():
    batch = _batch(COURSE_PAIRS)
    bad = []
    for i, p in enumerate(COURSE_PAIRS):
        s = course_result(i)
        d = d_of(p, course1_deg=batch.course1_deg[i], course2_deg=batch.course2_deg[i])
        if (batch.status[i] != s.status.value or abs(batch.cost[i] - s.cost) > BATCH_COST_TOL
                or d < p.d_min * (1.0 - SAFETY_RTOL)):
            bad.append(f"[{i}] {p!r}: batch ({batch.status[i]}, cost {batch.cost[i]!r}, "
                       f"K1 {batch.course1_deg[i]!r}, K2 {batch.course2_deg[i]!r}, D_min {d!r}) vs scalar "
                       f"({s.status.value}, cost {s.cost!r}, K1 {s.course1_deg!r}, K2 {s.course2_deg!r})")
    assert not bad, f"{len(bad)} of {len(COURSE_PAIRS)} differ:\n" + "\n".join(bad[:20])


# Statuses that need no search -----------------------------------------------------------------


def _status_pairs(seed):
    rng = np.random.default_rng(seed)
    pairs = [_random_pair(rng, REGIMES[i % len(REGIMES)], (0.3, 6.0)) for i in range(N_STATUS)]
    # Exactly at d_min is already a loss of separation; no motion holds the distance.
    pairs += [Pair(30.0, 500.0, 10.0, 20.0, 200.0, 25.0, 500.0), Pair(30.0, 900.0, 10.0, 0.0, 200.0, 0.0, 500.0),
              Pair(0.0, 0.0, 10.0, 5.0, 20.0, 5.0, 1.0), Pair(75.0, 800.0, 40.0, 12.0, 40.0, 12.0, 500.0)]
    return pairs


def _expected_status(p):
    if p.distance <= p.d_min:
        return Status.LOSS_OF_SEPARATION
    d = d_of(p)
    if abs(d - p.d_min) <= 1e-9 * p.d_min:
        return None  # on the boundary: rounding decides
    return Status.NO_CONFLICT if d >= p.d_min else Status.OPTIMAL


STATUS_PAIRS = _status_pairs(4242)


def test_batch_statuses_agree_with_the_independent_formula():
    batch = _batch(STATUS_PAIRS)
    counts = {}
    for i, p in enumerate(STATUS_PAIRS):
        want = _expected_status(p)
        if want is None:
            continue
        counts[want] = counts.get(want, 0) + 1
        assert batch.status[i] == want.value, f"[{i}] {p!r}: batch {batch.status[i]}, expected {want.value}"
        if want is not Status.OPTIMAL:
            assert batch.cost[i] == 0.0, (i, p)
            assert batch.course1_deg[i] == p.course1_deg and batch.course2_deg[i] == p.course2_deg, (i, p)
        else:
            d = d_of(p, course1_deg=batch.course1_deg[i], course2_deg=batch.course2_deg[i])
            assert d >= p.d_min * (1.0 - SAFETY_RTOL), (i, p, d)
    assert all(counts.get(s, 0) >= 20 for s in (Status.LOSS_OF_SEPARATION, Status.NO_CONFLICT, Status.OPTIMAL)), counts


def test_scalar_statuses_agree_with_the_independent_formula():
    for i, p in enumerate(STATUS_PAIRS):
        want = _expected_status(p)
        if want in (None, Status.OPTIMAL):
            continue
        for result in (nearest_safe_courses(p), nearest_safe_speeds(p), nearest_safe_course_speed(p, 1.0)):
            assert result.status is want, f"[{i}] {p!r}: {result!r}, expected {want.value}"
            assert result.cost == 0.0, (i, p, result)


# Speeds ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SpeedCase:
    pair: Pair
    min1: float
    min2: float


def _speed_box_feasible(case):
    p = case.pair

    def f(y1, y2):
        return ref.closest_approach(p.bearing_deg, p.distance, p.course1_deg, p.speed1 + y1,
                                    p.course2_deg, p.speed2 + y2) >= p.d_min

    box = ((case.min1 - p.speed1, 0.0), (case.min2 - p.speed2, 0.0))
    origin = (0, 0) if case.min1 == 0.0 and case.min2 == 0.0 else None  # both stopped: not a manoeuvre
    # 41 points per side: a subset of the reference's 401-point grid.
    return _coarse_feasible(f, box, 41, 41, exclude_origin_corner=origin)


def _min_speed(rng, v):
    return 0.0 if rng.random() < 0.6 else v * rng.uniform(0.0, 0.9)


def _speed_cases(seed):
    rng = np.random.default_rng(seed)
    feasible, infeasible = _draw_cases(rng, N_SPEEDS, lambda p: SpeedCase(p, _min_speed(rng, p.speed1), _min_speed(rng, p.speed2)), _speed_box_feasible)
    # Parallel courses in trail (one overtakes the other): only matching the speeds helps,
    # which stops the relative motion (u = 0) and holds the distance.
    for k in range(10):
        d_min, course = rng.uniform(200.0, 2000.0), rng.uniform(0.0, 360.0)
        slow, fast = rng.uniform(3.0, 20.0), rng.uniform(25.0, 60.0)
        offset = rng.uniform(-0.8, 0.8) * 180.0 / math.pi * math.asin(1.0 / 6.0)
        ahead = k % 2 == 0  # UAV 2 ahead of UAV 1 (UAV 1 faster), or behind (UAV 2 faster)
        bearing = course + offset + (0.0 if ahead else 180.0)
        v1, v2 = (fast, slow) if ahead else (slow, fast)
        p = Pair(bearing, d_min * rng.uniform(1.5, 5.0), course, v1, course, v2, d_min)
        assert _dangerous(p), p
        feasible.append(SpeedCase(p, 0.0, 0.0))
    # Counter-courses: the relative course cannot change; only stopping both would help.
    for _ in range(3):
        d_min, course = rng.uniform(200.0, 2000.0), rng.uniform(0.0, 360.0)
        p = Pair(course + rng.uniform(-5.0, 5.0), d_min * 4.0, course, rng.uniform(5.0, 40.0),
                 course + 180.0, rng.uniform(5.0, 40.0), d_min)
        if _dangerous(p):
            infeasible.append(SpeedCase(p, 0.0, 0.0))
    return feasible, infeasible


SPEED_CASES, SPEED_INFEASIBLE = _speed_cases(31337)


def _speed_reference(case):
    p = case.pair
    return ref.speeds(p.bearing_deg, p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min,
                      case.min1, case.min2)


def check_speeds(case, result, reference):
    p = case.pair
    r, s1, s2 = reference
    msg = _report(p, result, (r, s1, s2), f", min_speed1 = {case.min1!r}, min_speed2 = {case.min2!r}")
    # Both UAVs stopped is not a manoeuvre (the library's documented rule): treat it as none found.
    stopped = math.isfinite(r.cost) and s1 <= 1e-9 and s2 <= 1e-9
    if not math.isfinite(r.cost) or stopped:
        assert result.status is Status.NO_MANOEUVRE, msg
        return
    assert result.status is Status.OPTIMAL, msg
    assert result.cost <= r.cost + COST_TOL, "library worse than brute force" + msg
    assert result.cost >= r.cost - COST_TOL, "library claims a cost below the brute-force infimum" + msg
    d = d_of(p, speed1=result.speed1, speed2=result.speed2)
    assert d >= p.d_min * (1.0 - SAFETY_RTOL), f"library point unsafe: D_min = {d!r}" + msg
    assert case.min1 - SPEED_TOL <= result.speed1 <= p.speed1 + SPEED_TOL, "speed1 outside its box" + msg
    assert case.min2 - SPEED_TOL <= result.speed2 <= p.speed2 + SPEED_TOL, "speed2 outside its box" + msg
    cost = math.hypot(result.speed1 - p.speed1, result.speed2 - p.speed2)
    assert abs(cost - result.cost) <= CONSISTENCY_TOL, f"reported cost != cost of the point ({cost!r})" + msg


@pytest.mark.parametrize("i", range(len(SPEED_CASES)))
def test_speeds_match_brute_force(i):
    case = SPEED_CASES[i]
    result = nearest_safe_speeds(case.pair, case.min1, case.min2)
    check_speeds(case, result, _speed_reference(case))


@pytest.mark.parametrize("i", range(len(SPEED_INFEASIBLE)))
def test_speeds_coarsely_infeasible(i):
    """No braking point found on a coarse grid: NO_MANOEUVRE unless the brute force finds one."""
    case = SPEED_INFEASIBLE[i]
    result = nearest_safe_speeds(case.pair, case.min1, case.min2)
    check_speeds(case, result, _speed_reference(case))


# Course of 1 and speed of 2 --------------------------------------------------------------------


@dataclass(frozen=True)
class CourseSpeedCase:
    pair: Pair
    speed_per_degree: float
    forbidden1: tuple
    min2: float


def _course_speed_feasible(case):
    p, k = case.pair, case.speed_per_degree

    def f(y1, y2):
        ok = ref.closest_approach(p.bearing_deg, p.distance, p.course1_deg + y1, p.speed1, p.course2_deg,
                                  p.speed2 + y2 * k) >= p.d_min
        return ok & ~ref.strictly_forbidden(p.course1_deg + y1, case.forbidden1)

    # 5 deg x 21 speeds: a subset of the reference's 1 deg x 101-point coarse grid.
    return _coarse_feasible(f, ((-180.0, 180.0), ((case.min2 - p.speed2) / k, 0.0)), 73, 21)


def _course_speed_cases(seed):
    rng = np.random.default_rng(seed)
    def make(p):
        sectors = _random_sectors(rng, p.course1_deg) if rng.random() < 0.3 else ()
        return CourseSpeedCase(p, 10.0 ** rng.uniform(-1.3, 0.5), sectors, _min_speed(rng, p.speed2))

    feasible, infeasible = _draw_cases(rng, N_COURSE_SPEED, make, _course_speed_feasible)
    # In trail on the same course, UAV 2 behind and faster; speed is cheap, so the optimum is to
    # brake UAV 2 to exactly the speed of UAV 1 (u = 0, distance held).
    for _ in range(8):
        d_min, course = rng.uniform(200.0, 2000.0), rng.uniform(0.0, 360.0)
        slow, fast = rng.uniform(3.0, 20.0), rng.uniform(25.0, 60.0)
        offset = rng.uniform(-0.8, 0.8) * 180.0 / math.pi * math.asin(1.0 / 6.0)
        p = Pair(course + 180.0 + offset, d_min * rng.uniform(1.5, 5.0), course, slow, course, fast, d_min)
        assert _dangerous(p), p
        feasible.append(CourseSpeedCase(p, rng.uniform(2.0, 5.0), (), 0.0))
    return feasible, infeasible


COURSE_SPEED_CASES, COURSE_SPEED_INFEASIBLE = _course_speed_cases(271828)


def _course_speed_reference(case):
    p = case.pair
    return ref.course_speed(p.bearing_deg, p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2,
                            p.d_min, case.speed_per_degree, case.forbidden1, case.min2)


def check_course_speed(case, result, reference):
    p = case.pair
    r, k1, s2 = reference
    msg = _report(p, result, (r, k1, s2), f", speed_per_degree = {case.speed_per_degree!r}, "
                                          f"forbidden1 = {case.forbidden1!r}, min_speed2 = {case.min2!r}")
    if not math.isfinite(r.cost):
        assert result.status is Status.INFEASIBLE, msg
        return
    assert result.status is Status.OPTIMAL, msg
    assert result.cost <= r.cost + COST_TOL, "library worse than brute force" + msg
    assert result.cost >= r.cost - COST_TOL, "library claims a cost below the brute-force infimum" + msg
    d = d_of(p, course1_deg=result.course1_deg, speed2=result.speed2)
    assert d >= p.d_min * (1.0 - SAFETY_RTOL), f"library point unsafe: D_min = {d!r}" + msg
    assert case.min2 - SPEED_TOL <= result.speed2 <= p.speed2 + SPEED_TOL, "speed2 outside its box" + msg
    assert not ref.strictly_forbidden(result.course1_deg, case.forbidden1, EDGE_TOL), "course1 forbidden" + msg
    cost = math.hypot(float(ref.wrap180(result.course1_deg - p.course1_deg)),
                      (result.speed2 - p.speed2) / case.speed_per_degree)
    assert abs(cost - result.cost) <= CONSISTENCY_TOL, f"reported cost != cost of the point ({cost!r})" + msg


@pytest.mark.parametrize("i", range(len(COURSE_SPEED_CASES)))
def test_course_speed_matches_brute_force(i):
    case = COURSE_SPEED_CASES[i]
    result = nearest_safe_course_speed(case.pair, case.speed_per_degree, case.forbidden1, case.min2)
    check_course_speed(case, result, _course_speed_reference(case))


@pytest.mark.parametrize("i", range(len(COURSE_SPEED_INFEASIBLE)))
def test_course_speed_coarsely_infeasible(i):
    """No point found on a coarse grid: INFEASIBLE unless the brute force finds one."""
    case = COURSE_SPEED_INFEASIBLE[i]
    result = nearest_safe_course_speed(case.pair, case.speed_per_degree, case.forbidden1, case.min2)
    check_course_speed(case, result, _course_speed_reference(case))


# Regressions ----------------------------------------------------------------------------------
# Found by this file (drawn above as COURSE_PAIRS[103], SPEED_CASES[201], [208], [209]) against the
# library before commit d390a77 ("snap zero-relative-velocity optima"): the optimum is the point
# u = v2 - v1 = 0 (equal speeds and courses), which is safe only exactly (D_min = D there, while
# D_min < d_min on one side arbitrarily close). The library returned courses / speeds one ulp
# apart, so the relative velocity was ~1e-15 m/s in a dangerous direction: status OPTIMAL with
# d_cpa = 191.6 m < d_min = 586.5 m (courses, scalar and batch) and d_cpa 554.4 / 36.2 / 153.4 m
# (speeds, reason "the distance is held"). Fixed since; kept as plain regression tests.

DIAGONAL_PAIR = Pair(bearing_deg=106.33574902589797, distance=681.3172779000762, course1_deg=10.287666369779082,
                     speed1=22.660745069992537, course2_deg=6.739543836448099, speed2=22.660745069992537,
                     d_min=586.5020901166508)

MATCHED_SPEED_PAIRS = [
    Pair(bearing_deg=195.7127293234389, distance=2944.4787991305298, course1_deg=16.418772489090617,
         speed1=14.39481711830508, course2_deg=16.418772489090617, speed2=38.586419826074085, d_min=1251.6134470874672),
    Pair(bearing_deg=200.6655336595786, distance=931.2948833781878, course1_deg=201.22736181125282,
         speed1=52.56412297500827, course2_deg=201.22736181125282, speed2=8.485716626965244, d_min=355.8690372489391),
    Pair(bearing_deg=118.85772832453239, distance=3834.555844731001, course1_deg=292.34409313068704,
         speed1=12.636889508286776, course2_deg=292.34409313068704, speed2=36.77052056751936, d_min=1447.5424999728257),
]


def test_regression_equal_speeds_optimum_on_the_diagonal():
    p = DIAGONAL_PAIR
    r = nearest_safe_courses(p)
    reference = ref.courses(p.bearing_deg, p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min)
    check_courses(p, r, reference)
    # The infimum is the diagonal point: cost |ΔK| / √2.
    assert r.cost == pytest.approx(abs(p.course1_deg - p.course2_deg) / math.sqrt(2.0), abs=COST_TOL)
    assert r.d_cpa >= p.d_min * (1.0 - SAFETY_RTOL), r
    batch = _batch([p])
    d = d_of(p, course1_deg=batch.course1_deg[0], course2_deg=batch.course2_deg[0])
    assert batch.status[0] == "optimal" and abs(batch.cost[0] - r.cost) <= BATCH_COST_TOL, batch
    assert d >= p.d_min * (1.0 - SAFETY_RTOL) and batch.d_cpa[0] >= p.d_min * (1.0 - SAFETY_RTOL), (batch, d)


@pytest.mark.parametrize("pair", MATCHED_SPEED_PAIRS, ids=range(len(MATCHED_SPEED_PAIRS)))
def test_regression_parallel_courses_speeds_matched(pair):
    case = SpeedCase(pair, 0.0, 0.0)
    r = nearest_safe_speeds(pair)
    check_speeds(case, r, _speed_reference(case))
    assert r.cost == pytest.approx(abs(pair.speed1 - pair.speed2), abs=COST_TOL)
    assert r.d_cpa >= pair.d_min * (1.0 - SAFETY_RTOL), r


# The reference itself --------------------------------------------------------------------------


def test_reference_reproduces_a_hand_solvable_case():
    """Head-on at equal speeds, UAV 2 dead ahead: the cheapest fix turns both by the same angle.

    r = D (0, 1), v1 = V (sin K1, cos K1) with K1 = 0, v2 = -V (0, 1) rotated by K2 = 180.
    Turning each by δ (both to the same side, i.e. K1 = δ, K2 = 180 + δ) keeps the speeds
    opposite: u = -2V (sin δ, cos δ), D_min = D sin δ, so δ = asin(d/D) and the cost is √2 δ.
    Turning both by δ in opposite senses (K1 = δ, K2 = 180 - δ) gives u = -2V cos δ (0, 1),
    which never helps; so that is the optimum, by symmetry on either side.
    """
    D, d = 5000.0, 1000.0
    r, k1, k2 = ref.courses(0.0, D, 0.0, 20.0, 180.0, 20.0, d)
    delta = math.degrees(math.asin(d / D))
    assert r.cost == pytest.approx(math.sqrt(2.0) * delta, abs=1e-9)
    assert d_of(Pair(0.0, D, 0.0, 20.0, 180.0, 20.0, d), course1_deg=k1, course2_deg=k2) >= d
