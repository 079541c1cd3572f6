"""Nearest safe manoeuvres: statuses, boundary property, symmetries, limits and hazards.

The global optimality against brute force is in test_nearest_bruteforce.py.
"""

import math

import numpy as np
import pytest

from deconflict_opt import KNOT, NMI, InvalidInputError, Pair, Status
from deconflict_opt.angles import arcs_contain, wrap_deg, wrap_pm180_deg
from deconflict_opt.analytic import (nearest_safe_course_speed, nearest_safe_courses,
                                     nearest_safe_courses_batch, nearest_safe_speeds)
from independent import pair_d_min, random_pairs

BOUNDARY_REL = 1e-9  # the returned point lies on the boundary curve to rounding
COST_REL = 1e-9      # invariances hold to rounding of the Newton polish
FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)


def _on_boundary_or_limit(result, pair):
    d = float(pair_d_min(pair, **_motion(result)))
    assert d >= pair.d_min * (1 - BOUNDARY_REL)
    if not result.limit:  # off the limits the point is on the cone boundary, or relative motion stopped
        assert d == pytest.approx(pair.d_min, rel=BOUNDARY_REL) or d == pytest.approx(pair.distance, rel=1e-9)
    assert result.d_cpa == pytest.approx(d, rel=1e-9)


def _motion(result):
    return {k: getattr(result, k) for k in ("course1_deg", "course2_deg", "speed1", "speed2") if hasattr(result, k)}


@pytest.mark.parametrize("pair", random_pairs(11, 60), ids=lambda p: f"a{p.bearing_deg:.0f}")
def test_every_method_returns_a_safe_point_on_the_boundary(pair):
    for result in (nearest_safe_courses(pair), nearest_safe_speeds(pair),
                   nearest_safe_course_speed(pair, speed_per_degree=0.05)):
        if result.status is Status.OPTIMAL:
            _on_boundary_or_limit(result, pair)
        else:
            assert result.status is Status.NO_MANOEUVRE and result.reason


def test_figure7_nearest_is_better_than_the_papers_point():
    r = nearest_safe_courses(FIG7)
    paper_cost = math.hypot(63 - 45, 323 - 315)
    assert r.status is Status.OPTIMAL and r.cost < paper_cost
    assert float(pair_d_min(FIG7, course1_deg=63, course2_deg=323)) / NMI == pytest.approx(1.018, abs=5e-4)


def test_swapping_the_uavs_swaps_the_answer():
    for p in random_pairs(12, 30):
        a, b = nearest_safe_courses(p), nearest_safe_courses(p.swapped())
        assert b.cost == pytest.approx(a.cost, rel=COST_REL, abs=1e-9)
        s, t = nearest_safe_speeds(p), nearest_safe_speeds(p.swapped())
        assert t.cost == pytest.approx(s.cost, rel=COST_REL, abs=1e-12)
        if a.status is Status.OPTIMAL:
            # the swapped optimum is a mirror candidate; it must be as good when evaluated in the original
            assert float(pair_d_min(p, course1_deg=b.course2_deg, course2_deg=b.course1_deg)) >= p.d_min * (1 - 1e-9)


@pytest.mark.parametrize("turn", [37.0, 180.0, 299.5])
def test_rotating_the_encounter_rotates_the_answer(turn):
    for p in random_pairs(13, 20):
        q = Pair(p.bearing_deg + turn, p.distance, p.course1_deg + turn, p.speed1, p.course2_deg + turn,
                 p.speed2, p.d_min)
        a, b = nearest_safe_courses(p), nearest_safe_courses(q)
        assert b.cost == pytest.approx(a.cost, rel=COST_REL, abs=1e-9)
        assert nearest_safe_speeds(q).cost == pytest.approx(nearest_safe_speeds(p).cost, rel=COST_REL, abs=1e-12)


def test_units_do_not_change_the_manoeuvre():
    for p in random_pairs(14, 20):
        metres = Pair(p.bearing_deg, p.distance * NMI, p.course1_deg, p.speed1 * KNOT, p.course2_deg,
                      p.speed2 * KNOT, NMI)
        a, b = nearest_safe_courses(p), nearest_safe_courses(metres)
        assert b.cost == pytest.approx(a.cost, rel=COST_REL, abs=1e-9)
        s, t = nearest_safe_speeds(p), nearest_safe_speeds(metres)
        assert t.cost / KNOT == pytest.approx(s.cost, rel=COST_REL, abs=1e-12)


def test_statuses_before_search():
    lost = Pair(0, 90.0, 0, 10.0, 180, 10.0, 100.0)
    calm = Pair(0, 1000.0, 180, 10.0, 0, 10.0, 100.0)
    for f in (nearest_safe_courses, nearest_safe_speeds, lambda p: nearest_safe_course_speed(p, 1.0)):
        assert f(lost).status is Status.LOSS_OF_SEPARATION and "lost" in f(lost).reason
        assert f(calm).status is Status.NO_CONFLICT and f(calm).cost == 0.0


def test_counter_courses_have_no_speed_manoeuvre():
    head_on = Pair(0, 1000.0, 0, 10.0, 180, 8.0, 100.0)
    r = nearest_safe_speeds(head_on)
    assert r.status is Status.NO_MANOEUVRE and "counter-courses" in r.reason
    assert (r.speed1, r.speed2) == (10.0, 8.0)


def test_in_trail_the_follower_matches_speed():
    trail = Pair(0, 1000.0, 0, 12.0, 0, 8.0, 100.0)  # UAV 1 behind and faster
    r = nearest_safe_speeds(trail)
    assert r.status is Status.OPTIMAL and "stopped" in r.reason
    assert r.speed1 == pytest.approx(8.0) and r.speed2 == pytest.approx(8.0) and r.d_cpa == pytest.approx(1000.0)


def test_speed_minimum_is_honoured_or_reported():
    p = Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)
    free = nearest_safe_speeds(p)
    limited = nearest_safe_speeds(p, min_speed1=free.speed1 + 0.5)
    assert limited.status is Status.OPTIMAL and limited.cost >= free.cost
    assert limited.speed1 >= free.speed1 + 0.5 - 1e-12
    with pytest.raises(InvalidInputError, match="min_speed2"):
        nearest_safe_speeds(p, min_speed2=p.speed2 + 1.0)


def test_forbidden_sectors_are_honoured():
    free = nearest_safe_courses(FIG7)
    block = (wrap_deg(free.course1_deg - 3), wrap_deg(free.course1_deg + 3))
    r = nearest_safe_courses(FIG7, forbidden1_deg=[block])
    assert r.status is Status.OPTIMAL and r.cost >= free.cost
    assert not arcs_contain([block], r.course1_deg, tol_deg=-1e-9)
    assert float(pair_d_min(FIG7, course1_deg=r.course1_deg, course2_deg=r.course2_deg)) >= NMI * (1 - 1e-9)
    everything = nearest_safe_courses(FIG7, forbidden2_deg=[(0, 360)])
    assert everything.status is Status.INFEASIBLE and "UAV 2" in everything.reason


def test_course_speed_uses_speed_when_it_is_cheap():
    cheap = nearest_safe_course_speed(FIG7, speed_per_degree=100.0)  # speed nearly free
    dear = nearest_safe_course_speed(FIG7, speed_per_degree=1e-3)    # speed very expensive
    assert cheap.course1_deg == pytest.approx(FIG7.course1_deg, abs=0.5)
    assert dear.speed2 == pytest.approx(FIG7.speed2, rel=1e-6)
    for r in (cheap, dear):
        assert r.status is Status.OPTIMAL and r.d_cpa >= NMI * (1 - 1e-9)


def test_course_speed_cannot_brake_below_minimum():
    r = nearest_safe_course_speed(FIG7, speed_per_degree=100.0, min_speed2=FIG7.speed2 - 0.1)
    assert r.speed2 >= FIG7.speed2 - 0.1 - 1e-9 and r.d_cpa >= NMI * (1 - 1e-9)


def test_batch_matches_scalar_including_statuses():
    pairs = random_pairs(15, 50) + random_pairs(16, 5, dangerous=False) + [Pair(0, 50.0, 0, 1.0, 90, 1.0, 100.0)]
    cols = [np.array([getattr(p, f) for p in pairs]) for f in
            ("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2", "d_min")]
    batch = nearest_safe_courses_batch(*cols)
    for i, p in enumerate(pairs):
        r = nearest_safe_courses(p)
        assert batch.status[i] == r.status.value
        assert batch.cost[i] == pytest.approx(r.cost, rel=1e-9, abs=1e-9)
        if r.status is Status.OPTIMAL:
            assert abs(wrap_pm180_deg(batch.course1_deg[i] - r.course1_deg)) < 1e-6


def test_batch_rejects_bad_values_naming_the_field():
    with pytest.raises(InvalidInputError, match=r"speed2\[1\]"):
        nearest_safe_courses_batch(0, 10, 0, 1, 0, [1, -1], 1)
    with pytest.raises(InvalidInputError, match=r"d_min\[0\]"):
        nearest_safe_courses_batch(0, 10, 0, 1, 0, 1, 0)


def test_malformed_sectors_are_refused():
    with pytest.raises(InvalidInputError, match="forbidden1_deg"):
        nearest_safe_courses(FIG7, forbidden1_deg=[(1, 2, 3)])


def test_one_side_restrictions_partition_the_optimum():
    for p in random_pairs(17, 40):
        for f in (nearest_safe_courses, nearest_safe_speeds, lambda q, **k: nearest_safe_course_speed(q, 0.05, **k)):
            best = f(p)
            per_side = [f(p, side=s) for s in (1, 2)]
            costs = [r.cost for r in per_side if r.status is Status.OPTIMAL]
            if best.status is Status.OPTIMAL:
                assert min(costs) == pytest.approx(best.cost, rel=1e-9, abs=1e-12)
            for s, r in zip((1, 2), per_side):
                if r.status is Status.OPTIMAL:
                    assert r.cost >= best.cost - 1e-12
                    assert r.side in (s, None)
                    assert float(pair_d_min(p, **_motion(r))) >= p.d_min * (1 - BOUNDARY_REL)
    with pytest.raises(InvalidInputError, match="side"):
        nearest_safe_courses(FIG7, side=3)
