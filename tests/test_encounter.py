"""Encounters as validated, frozen data (deconflict_opt.encounter, docs/design.md, conventions).

Convention under test: bearing α from UAV 1 to UAV 2, ``p2 - p1 = D (sin α, cos α)``; velocity
``v = V (sin K, cos K)``; x east, y north; degrees in [0, 360) at the API.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from deconflict_opt.angles import EMPTY, FULL_CIRCLE, normalize_arcs
from deconflict_opt.encounter import UAV, CourseSector, Encounter, Pair
from deconflict_opt.errors import DeconflictError, InvalidInputError, InvalidTypeError
from deconflict_opt.units import KNOT, NMI
from deconflict_opt.vehicle import Braking, Vehicle

# ------------------------------------------------------------------ tolerances (with reasons)

ANGLE_TOL_DEG = 1e-9
"""Courses and bearings pass through sin/cos/atan2 or a +180 shift: a few ulps of 360 deg."""

REL_TOL = 1e-12
"""Positions and velocities from trigonometry: a few ulps relative to the largest magnitude."""

PAPER_ROUNDING_NMI = 0.005
"""The paper prints closest approaches to two decimals (0.42, 0.23 miles)."""

DESIGN_ROUNDING_NMI = 0.0005
"""docs/design.md gives Figure 7's 'optimal' closest approach to three decimals (1.018 miles)."""

MIN_DISTANCE_FOR_BEARING = 1e-6
"""Below a micrometre the bearing recovered by atan2 from rounded positions is meaningless."""


def ang_diff(a: float, b: float) -> float:
    return abs(math.remainder(a - b, 360.0))


def cpa_distance(rx: float, ry: float, ux: float, uy: float) -> float:
    """Closest approach of straight-line motion (docs/design.md, braking laws), written independently of the library."""
    uu = ux * ux + uy * uy
    t = 0.0 if uu == 0.0 else max(0.0, -(rx * ux + ry * uy) / uu)
    return math.hypot(rx + ux * t, ry + uy * t)


IDEAL = Vehicle.ideal()
FIXED_WING = Vehicle("fixed_wing_test", 14.0, 30.0, 16.0, 0.8, Braking(12.0, 0.03, 6.0), 1.5)


def uav(name="A", x=0.0, y=0.0, course_deg=0.0, speed=10.0, vehicle=IDEAL, **kw) -> UAV:
    return UAV(name, x, y, course_deg, speed, vehicle, **kw)


def two_uavs():
    return (uav("A", 0.0, 0.0, 90.0, 10.0), uav("B", 1000.0, 0.0, 270.0, 12.0))


PAIR_FIELDS = ("bearing_deg", "distance", "course1_deg", "speed1", "course2_deg", "speed2", "d_min")
GOOD_PAIR = dict(bearing_deg=90.0, distance=3 * NMI, course1_deg=45.0, speed1=15 * KNOT, course2_deg=315.0,
                 speed2=20 * KNOT, d_min=NMI)

angle = st.floats(-1e4, 1e4)
distance = st.floats(0.0, 1e6)
speed = st.floats(0.0, 100.0)
d_min = st.floats(1e-3, 1e4)
pairs = st.builds(Pair, angle, distance, angle, speed, angle, speed, d_min)


# ------------------------------------------------------------------ the error classes


def test_error_hierarchy():
    assert issubclass(InvalidInputError, DeconflictError) and issubclass(InvalidInputError, ValueError)
    assert issubclass(InvalidTypeError, DeconflictError) and issubclass(InvalidTypeError, TypeError)


# ------------------------------------------------------------------ Pair: normalisation


@pytest.mark.parametrize(("raw", "wrapped"), [(-10.0, 350.0), (725.0, 5.0), (360.0, 0.0), (-360.0, 0.0),
                                              (0.0, 0.0), (359.5, 359.5), (-1e-17, 0.0), (1080.0 + 45.0, 45.0)])
@pytest.mark.parametrize("field", ["bearing_deg", "course1_deg", "course2_deg"])
def test_pair_normalises_angles(field, raw, wrapped):
    p = Pair(**{**GOOD_PAIR, field: raw})
    got = getattr(p, field)
    assert type(got) is float
    assert got == wrapped


@given(pairs)
def test_pair_angles_always_in_range(p):
    for field in ("bearing_deg", "course1_deg", "course2_deg"):
        value = getattr(p, field)
        assert type(value) is float and 0.0 <= value < 360.0


def test_pair_accepts_ints_and_numpy_scalars_and_stores_floats():
    p = Pair(np.float64(90.0), np.int64(5556), 45, np.float32(7.5), 315, 10, 1852)
    for field in PAIR_FIELDS:
        assert type(getattr(p, field)) is float
    assert p.distance == 5556.0 and p.speed1 == 7.5 and p.d_min == 1852.0


# ------------------------------------------------------------------ Pair: validation


@pytest.mark.parametrize("field", PAIR_FIELDS)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_pair_rejects_non_finite(field, bad):
    with pytest.raises(InvalidInputError, match=f"Pair.{field}") as info:
        Pair(**{**GOOD_PAIR, field: bad})
    assert isinstance(info.value, ValueError) and isinstance(info.value, DeconflictError)
    assert repr(bad) in str(info.value)  # names the offending value


@pytest.mark.parametrize("field", ["distance", "speed1", "speed2"])
@pytest.mark.parametrize("bad", [-1.0, -1e-300])
def test_pair_rejects_negative_distance_and_speeds(field, bad):
    with pytest.raises(InvalidInputError, match=f"Pair.{field}.*>= 0") as info:
        Pair(**{**GOOD_PAIR, field: bad})
    assert repr(bad) in str(info.value)


HUGE_INTS = [pytest.param(10 ** 400, id="1e400"), pytest.param(-(10 ** 400), id="-1e400"),
             pytest.param(10 ** 5000, id="1e5000")]
"""Integers beyond the largest float (the last one beyond what Python will even print: hence the ids)."""


@pytest.mark.parametrize("field", PAIR_FIELDS)
@pytest.mark.parametrize("bad", HUGE_INTS)
def test_pair_rejects_integers_beyond_the_floats(field, bad):
    with pytest.raises(InvalidInputError, match=rf"Pair.{field}.*got -?1e\+\d+ \(an int\)"):
        Pair(**{**GOOD_PAIR, field: bad})


@pytest.mark.parametrize("bad", [0.0, -0.0, -5.0])
def test_pair_rejects_non_positive_d_min(bad):
    with pytest.raises(InvalidInputError, match=r"Pair.d_min.*> 0"):
        Pair(**{**GOOD_PAIR, "d_min": bad})


@pytest.mark.parametrize("field", PAIR_FIELDS)
@pytest.mark.parametrize("bad", ["90", None, True, False, [1.0], 1 + 0j, np.array([1.0])])
def test_pair_rejects_non_numbers_and_bools(field, bad):
    with pytest.raises(InvalidTypeError, match=f"Pair.{field}") as info:
        Pair(**{**GOOD_PAIR, field: bad})
    assert isinstance(info.value, TypeError) and isinstance(info.value, DeconflictError)


def test_pair_zero_distance_and_zero_speeds_are_allowed():
    p = Pair(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)
    assert p.separation_lost
    assert p.relative_state() == (0.0, 0.0, 0.0, 0.0)


@pytest.mark.parametrize(("dist", "lost"), [(999.0, True), (1000.0, True), (1000.001, False), (5000.0, False)])
def test_separation_lost(dist, lost):
    assert Pair(0.0, dist, 0.0, 1.0, 0.0, 1.0, 1000.0).separation_lost is lost


# ------------------------------------------------------------------ Pair: swap and motion


@given(pairs)
def test_swapped_twice_is_identity(p):
    q = p.swapped().swapped()
    assert ang_diff(q.bearing_deg, p.bearing_deg) <= ANGLE_TOL_DEG
    assert 0.0 <= q.bearing_deg < 360.0
    assert (q.distance, q.course1_deg, q.speed1, q.course2_deg, q.speed2, q.d_min) == \
        (p.distance, p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min)


@given(pairs)
def test_swapped_exchanges_the_uavs(p):
    s = p.swapped()
    assert ang_diff(s.bearing_deg, p.bearing_deg + 180.0) <= ANGLE_TOL_DEG
    assert (s.course1_deg, s.speed1, s.course2_deg, s.speed2) == (p.course2_deg, p.speed2, p.course1_deg, p.speed1)
    assert (s.distance, s.d_min) == (p.distance, p.d_min)
    # seen from the other UAV, relative position and velocity change sign
    scale = max(1.0, p.distance, p.speed1 + p.speed2)
    np.testing.assert_allclose(s.relative_state(), -np.array(p.relative_state()), rtol=0, atol=REL_TOL * scale)


def test_swapped_example():
    s = Pair(**GOOD_PAIR).swapped()
    assert s.bearing_deg == 270.0 and s.course1_deg == 315.0 and s.course2_deg == 45.0
    assert s.speed1 == 20 * KNOT and s.speed2 == 15 * KNOT


def test_with_motion_replaces_and_normalises():
    p = Pair(**GOOD_PAIR)
    q = p.with_motion(course1_deg=-10.0, speed2=3.0)
    assert q.course1_deg == 350.0 and q.speed2 == 3.0
    assert (q.bearing_deg, q.distance, q.speed1, q.course2_deg, q.d_min) == \
        (p.bearing_deg, p.distance, p.speed1, p.course2_deg, p.d_min)
    assert p.with_motion() == p
    assert p.with_motion(course2_deg=0.0).course2_deg == 0.0  # 0 is not "unchanged"
    with pytest.raises(InvalidInputError, match="Pair.speed1"):
        p.with_motion(speed1=-1.0)


# ------------------------------------------------------------------ Pair: relative state (the convention)


@pytest.mark.parametrize(
    ("bearing", "expected_r"),
    [(0.0, (0.0, 1000.0)), (90.0, (1000.0, 0.0)), (180.0, (0.0, -1000.0)), (270.0, (-1000.0, 0.0)),
     (45.0, (1000.0 / math.sqrt(2), 1000.0 / math.sqrt(2)))],
)
def test_relative_position_convention(bearing, expected_r):
    rx, ry, ux, uy = Pair(bearing, 1000.0, 0.0, 0.0, 0.0, 0.0, 1.0).relative_state()
    assert (rx, ry) == pytest.approx(expected_r, abs=REL_TOL * 1000.0)
    assert (ux, uy) == (0.0, 0.0)


@pytest.mark.parametrize(
    ("k1", "v1", "k2", "v2", "expected_u"),
    [
        (0.0, 10.0, 0.0, 0.0, (0.0, -10.0)),  # UAV 1 north: UAV 2 drifts south relative to it
        (90.0, 10.0, 0.0, 0.0, (-10.0, 0.0)),
        (0.0, 0.0, 90.0, 5.0, (5.0, 0.0)),  # UAV 2 east
        (0.0, 0.0, 180.0, 5.0, (0.0, -5.0)),
        (0.0, 10.0, 180.0, 5.0, (0.0, -15.0)),  # head-on
        (30.0, 7.0, 30.0, 7.0, (0.0, 0.0)),  # in trail: no relative motion
    ],
)
def test_relative_velocity_convention(k1, v1, k2, v2, expected_u):
    _, _, ux, uy = Pair(0.0, 1000.0, k1, v1, k2, v2, 1.0).relative_state()
    assert (ux, uy) == pytest.approx(expected_u, abs=REL_TOL * 20.0)


@given(pairs)
def test_relative_state_geometry(p):
    rx, ry, ux, uy = p.relative_state()
    assert all(type(c) is float for c in (rx, ry, ux, uy))
    assert math.hypot(rx, ry) == pytest.approx(p.distance, rel=REL_TOL, abs=1e-300)
    if p.distance > MIN_DISTANCE_FOR_BEARING:
        assert ang_diff(math.degrees(math.atan2(rx, ry)), p.bearing_deg) <= ANGLE_TOL_DEG
    # law of cosines for |v2 - v1|
    expected_u2 = p.speed1 ** 2 + p.speed2 ** 2 - 2 * p.speed1 * p.speed2 * math.cos(
        math.radians(p.course1_deg - p.course2_deg))
    scale = (p.speed1 + p.speed2) ** 2
    assert ux * ux + uy * uy == pytest.approx(max(expected_u2, 0.0), abs=REL_TOL * max(scale, 1e-300))


def test_relative_state_reproduces_paper_figure_7():
    # alpha = 90, D = 3 mi, V1 = 15 kn, V2 = 20 kn, K1 = 45, K2 = 315: paper says min D = 0.42 mi.
    p = Pair(90.0, 3 * NMI, 45.0, 15 * KNOT, 315.0, 20 * KNOT, 1 * NMI)
    assert cpa_distance(*p.relative_state()) / NMI == pytest.approx(0.42, abs=PAPER_ROUNDING_NMI)
    # docs/design.md, braking laws errata: the paper's "optimal" courses (63, 323) give 1.018 mi.
    q = p.with_motion(course1_deg=63.0, course2_deg=323.0)
    assert cpa_distance(*q.relative_state()) / NMI == pytest.approx(1.018, abs=DESIGN_ROUNDING_NMI)


def test_relative_state_reproduces_paper_equation_19():
    # alpha = 45, D = 3 mi, K1 = 90, K2 = 180, V1 = 18 kn, V2 = 21 kn: paper says D_min = 0.23 mi.
    p = Pair(45.0, 3 * NMI, 90.0, 18 * KNOT, 180.0, 21 * KNOT, 1 * NMI)
    assert cpa_distance(*p.relative_state()) / NMI == pytest.approx(0.23, abs=PAPER_ROUNDING_NMI)


def test_opposite_bearing_convention_would_not_reproduce_the_paper():
    # Guard that the check above can fail: bearing from 2 to 1 gives a different closest approach.
    p = Pair(270.0, 3 * NMI, 45.0, 15 * KNOT, 315.0, 20 * KNOT, 1 * NMI)
    assert abs(cpa_distance(*p.relative_state()) / NMI - 0.42) > 10 * PAPER_ROUNDING_NMI


# ------------------------------------------------------------------ UAV


def test_uav_normalises_course_and_stores_floats():
    u = uav(course_deg=-10.0, x=1, y=np.int64(2), speed=np.float64(3.0))
    assert u.course_deg == 350.0
    assert uav(course_deg=725.0).course_deg == 5.0
    for field in ("x", "y", "course_deg", "speed"):
        assert type(getattr(u, field)) is float


@given(st.floats(-1e4, 1e4), st.floats(0.0, 100.0))
def test_uav_velocity_convention(course, spd):
    vx, vy = uav(course_deg=course, speed=spd).velocity
    assert vx == pytest.approx(spd * math.sin(math.radians(course)), abs=REL_TOL * max(spd, 1.0))
    assert vy == pytest.approx(spd * math.cos(math.radians(course)), abs=REL_TOL * max(spd, 1.0))


def test_uav_velocity_examples():
    assert uav(course_deg=90.0, speed=10.0).velocity == pytest.approx((10.0, 0.0), abs=1e-12)
    assert uav(course_deg=0.0, speed=10.0).velocity == pytest.approx((0.0, 10.0), abs=1e-12)
    assert uav(course_deg=225.0, speed=math.sqrt(2)).velocity == pytest.approx((-1.0, -1.0), abs=1e-12)


@pytest.mark.parametrize("bad_speed", [13.9, 0.0, 30.01, 100.0])
def test_uav_speed_outside_vehicle_range_names_uav_and_field(bad_speed):
    with pytest.raises(InvalidInputError, match=r"UAV 'alpha'.*speed") as info:
        uav("alpha", speed=bad_speed, vehicle=FIXED_WING)
    message = str(info.value)
    assert "fixed_wing_test" in message and repr(bad_speed) in message


@pytest.mark.parametrize("edge", [14.0, 30.0, 22.0])
def test_uav_speed_at_vehicle_limits_accepted(edge):
    assert uav(speed=edge, vehicle=FIXED_WING).speed == edge


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        (dict(x=math.nan), InvalidInputError, r"UAV 'A': x"),
        (dict(y=math.inf), InvalidInputError, r"UAV 'A': y"),
        (dict(course_deg=math.nan), InvalidInputError, r"UAV 'A': course_deg"),
        (dict(speed=-1.0), InvalidInputError, r"UAV 'A': speed"),
        (dict(speed=math.inf), InvalidInputError, r"UAV 'A': speed"),
        (dict(x="0"), InvalidTypeError, r"UAV 'A': x"),
        (dict(speed=True), InvalidTypeError, r"UAV 'A': speed"),
        (dict(vehicle="paper"), InvalidTypeError, r"UAV 'A': vehicle"),
        (dict(vehicle=None), InvalidTypeError, r"UAV 'A': vehicle"),
        (dict(can_turn=1), InvalidTypeError, r"UAV 'A': can_turn"),
        (dict(can_change_speed="yes"), InvalidTypeError, r"UAV 'A': can_change_speed"),
        (dict(name=""), InvalidTypeError, r"UAV.name"),
        (dict(name=7), InvalidTypeError, r"UAV.name"),
        (dict(name=None), InvalidTypeError, r"UAV.name"),
    ],
)
def test_uav_validation(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        uav(**kwargs)


@pytest.mark.parametrize("field", ["x", "y", "course_deg", "speed"])
@pytest.mark.parametrize("bad", HUGE_INTS)
def test_uav_rejects_integers_beyond_the_floats(field, bad):
    with pytest.raises(InvalidInputError, match=rf"UAV 'A': {field}.*1e\+\d+ \(an int\)"):
        uav(**{field: bad})


def test_uav_flags():
    u = uav(can_turn=False, can_change_speed=False)
    assert u.can_turn is False and u.can_change_speed is False
    assert uav().can_turn is True and uav().can_change_speed is True


# ------------------------------------------------------------------ CourseSector


@pytest.mark.parametrize(("lo", "hi", "stored"), [(-30.0, 5.0, (330.0, 5.0)), (370.0, 380.0, (10.0, 20.0)),
                                                 (350.0, 10.0, (350.0, 10.0)), (30.0, -5.0, (30.0, 355.0)),
                                                 (10.0, 10.0, (10.0, 10.0))])
def test_course_sector_normalises(lo, hi, stored):
    h = CourseSector("A", lo, hi)
    assert (h.from_deg, h.to_deg) == stored
    assert 0.0 <= h.from_deg < 360.0 and 0.0 <= h.to_deg < 360.0


@pytest.mark.parametrize(("lo", "hi"), [(0.0, 360.0), (10.0, 370.0), (-30.0, 725.0)])
def test_course_sector_of_a_full_turn_is_kept_as_a_full_turn(lo, hi):
    # like angles' arcs, a span of a full turn or more is every course
    h = CourseSector("A", lo, hi)
    assert 0.0 <= h.from_deg < 360.0
    assert h.to_deg - h.from_deg >= 360.0


@pytest.mark.parametrize(
    ("kwargs", "error", "pattern"),
    [
        (dict(uav="", from_deg=0.0, to_deg=10.0), InvalidTypeError, "CourseSector.uav"),
        (dict(uav=3, from_deg=0.0, to_deg=10.0), InvalidTypeError, "CourseSector.uav"),
        (dict(uav="A", from_deg=math.nan, to_deg=10.0), InvalidInputError, "CourseSector.from_deg"),
        (dict(uav="A", from_deg=0.0, to_deg="10"), InvalidTypeError, "CourseSector.to_deg"),
    ],
)
def test_course_sector_validation(kwargs, error, pattern):
    with pytest.raises(error, match=pattern):
        CourseSector(**kwargs)


# Regression test, was a bug (fixed in the library): CourseSector wraps to_deg, so a sector of a whole
# turn (0 -> 360, or 10 -> 370) becomes the zero-width (0, 0) and forbids nothing; angles.FULL_CIRCLE is
# (0, 360)
@pytest.mark.parametrize(("lo", "hi"), [(0.0, 360.0), (10.0, 370.0)])
def test_full_turn_course_sector_forbids_every_course(lo, hi):
    enc = Encounter(two_uavs(), 100.0, (CourseSector("A", lo, hi),))
    assert enc.forbidden_courses("A") == FULL_CIRCLE  # was EMPTY


# ------------------------------------------------------------------ Encounter: validation


def test_encounter_stores_tuples():
    enc = Encounter(list(two_uavs()), 100, [CourseSector("A", 10.0, 20.0)])
    assert isinstance(enc.uavs, tuple) and isinstance(enc.hazards, tuple)
    assert enc.d_min == 100.0 and type(enc.d_min) is float
    assert enc.hazards == (CourseSector("A", 10.0, 20.0),)


@pytest.mark.parametrize("uavs", [(), (uav("A"),), [uav("A")]])
def test_encounter_needs_two_uavs(uavs):
    with pytest.raises(InvalidInputError, match=r"Encounter.uavs.*at least 2"):
        Encounter(uavs, 100.0)


def test_encounter_rejects_duplicate_names():
    with pytest.raises(InvalidInputError, match=r"duplicate UAV names \['A'\]"):
        Encounter((uav("A"), uav("B", x=100.0), uav("A", x=200.0)), 100.0)


def test_encounter_rejects_hazard_naming_unknown_uav():
    with pytest.raises(InvalidInputError, match=r"Encounter.hazards\[1\].uav.*'C'"):
        Encounter(two_uavs(), 100.0, (CourseSector("A", 0.0, 10.0), CourseSector("C", 0.0, 10.0)))


@pytest.mark.parametrize(
    ("uavs", "pattern"),
    [
        ("AB", r"Encounter.uavs"),
        (None, r"Encounter.uavs"),
        (5, r"Encounter.uavs"),
        ((u for u in two_uavs()), r"Encounter.uavs"),  # a generator is not a sequence
        ((uav("A"), "B"), r"Encounter.uavs\[1\]"),
        ((uav("A"), Pair(**GOOD_PAIR)), r"Encounter.uavs\[1\]"),
    ],
)
def test_encounter_rejects_wrong_uav_types(uavs, pattern):
    with pytest.raises(InvalidTypeError, match=pattern):
        Encounter(uavs, 100.0)


@pytest.mark.parametrize(("bad", "error"), [(0.0, InvalidInputError), (-1.0, InvalidInputError),
                                            (math.nan, InvalidInputError), ("100", InvalidTypeError),
                                            (True, InvalidTypeError)])
def test_encounter_rejects_bad_d_min(bad, error):
    with pytest.raises(error, match="Encounter.d_min"):
        Encounter(two_uavs(), bad)


@pytest.mark.parametrize("bad", HUGE_INTS)
def test_encounter_rejects_a_d_min_beyond_the_floats(bad):
    with pytest.raises(InvalidInputError, match=r"Encounter.d_min.*1e\+\d+ \(an int\)"):
        Encounter(two_uavs(), bad)


@pytest.mark.parametrize("hazards", [("A", 0.0, 10.0), [(("A", 0.0, 10.0))], [Pair(**GOOD_PAIR)]])
def test_encounter_rejects_wrong_hazard_types(hazards):
    with pytest.raises(InvalidTypeError, match=r"Encounter.hazards\[0\]"):
        Encounter(two_uavs(), 100.0, hazards)


# Regression test, was a bug (fixed in the library): a non-iterable hazards argument (None, a bare
# CourseSector) raises a plain TypeError from tuple(), not InvalidTypeError naming Encounter.hazards
@pytest.mark.parametrize("hazards", [None, CourseSector("A", 0.0, 10.0)])
def test_encounter_rejects_non_iterable_hazards(hazards):
    with pytest.raises(InvalidTypeError, match="Encounter.hazards"):
        Encounter(two_uavs(), 100.0, hazards)


# ------------------------------------------------------------------ Encounter: queries


def test_index_by_name_and_position():
    enc = Encounter((uav("A"), uav("B", x=1.0), uav("C", x=2.0)), 1.0)
    assert [enc.index(n) for n in ("A", "B", "C")] == [0, 1, 2]
    assert enc.index(2) == 2 and enc.index(-1) == 2 and enc.index(-3) == 0
    with pytest.raises(InvalidInputError, match=r"no UAV named 'D'.*\['A', 'B', 'C'\]"):
        enc.index("D")
    for bad in (3, -4):
        with pytest.raises(InvalidInputError, match="out of range"):
            enc.index(bad)
    for bad in (True, 1.0, None):  # not an index: either library error is acceptable
        with pytest.raises(DeconflictError):
            enc.index(bad)


def test_pair_of_an_encounter_example():
    # B is 1000 m due east of A; A flies east at 10 m/s, B west at 12 m/s
    enc = Encounter(two_uavs(), 100.0)
    p = enc.pair()
    assert p.bearing_deg == pytest.approx(90.0, abs=ANGLE_TOL_DEG)
    assert p.distance == pytest.approx(1000.0, rel=REL_TOL)
    assert (p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min) == (90.0, 10.0, 270.0, 12.0, 100.0)
    q = enc.pair("B", "A")
    assert q.bearing_deg == pytest.approx(270.0, abs=ANGLE_TOL_DEG)
    assert (q.course1_deg, q.speed1) == (270.0, 12.0)
    assert enc.pair(1, 0) == q


@settings(max_examples=200)
@given(pairs.filter(lambda p: p.distance > MIN_DISTANCE_FOR_BEARING))
def test_from_pair_then_pair_round_trips(p):
    enc = Encounter.from_pair(p, IDEAL)
    assert [u.name for u in enc.uavs] == ["UAV1", "UAV2"]
    assert (enc.uavs[0].x, enc.uavs[0].y) == (0.0, 0.0)
    q = enc.pair()
    assert ang_diff(q.bearing_deg, p.bearing_deg) <= ANGLE_TOL_DEG
    assert q.distance == pytest.approx(p.distance, rel=REL_TOL)
    assert (q.course1_deg, q.speed1, q.course2_deg, q.speed2, q.d_min) == \
        (p.course1_deg, p.speed1, p.course2_deg, p.speed2, p.d_min)
    back = enc.pair("UAV2", "UAV1")
    s = p.swapped()
    assert ang_diff(back.bearing_deg, s.bearing_deg) <= ANGLE_TOL_DEG
    assert (back.course1_deg, back.speed1, back.course2_deg, back.speed2) == \
        (s.course1_deg, s.speed1, s.course2_deg, s.speed2)


def test_from_pair_at_zero_distance_puts_both_at_origin():
    enc = Encounter.from_pair(Pair(123.0, 0.0, 10.0, 1.0, 20.0, 2.0, 5.0), IDEAL)
    assert enc.pair().distance == 0.0
    assert (enc.uavs[1].x, enc.uavs[1].y) == (0.0, 0.0)


def test_from_pair_names_hazards_and_validation():
    p = Pair(**GOOD_PAIR)
    enc = Encounter.from_pair(p, IDEAL, names=("own", "intruder"), hazards=(CourseSector("own", 100.0, 120.0),))
    assert [u.name for u in enc.uavs] == ["own", "intruder"]
    assert enc.forbidden_courses("own") == ((100.0, 120.0),)
    assert enc.d_min == p.d_min
    with pytest.raises(InvalidTypeError, match="pair"):
        Encounter.from_pair(GOOD_PAIR, IDEAL)
    with pytest.raises(InvalidInputError, match="duplicate"):
        Encounter.from_pair(p, IDEAL, names=("X", "X"))
    with pytest.raises(InvalidInputError, match=r"hazards\[0\].uav"):
        Encounter.from_pair(p, IDEAL, hazards=(CourseSector("UAV3", 0.0, 1.0),))


@pytest.mark.parametrize(("names", "error", "pattern"), [
    (("A",), InvalidInputError, r"names must be two distinct non-empty strings, got 1: \('A',\)"),
    (("A", "B", "C"), InvalidInputError, r"names must be two .* got 3"),
    ((), InvalidInputError, r"names must be two .* got 0"),
    (("A", "A"), InvalidInputError, r"names must be two distinct .* duplicate \('A', 'A'\)"),
    (("A", ""), InvalidTypeError, r"names\[1\] must be a non-empty string, got ''"),
    ((3, "B"), InvalidTypeError, r"names\[0\] .* got 3"),
    ("AB", InvalidTypeError, r"names must be a pair of strings, got 'AB'"),
    (None, InvalidTypeError, r"names must be a pair of strings, got None"),
])
def test_from_pair_needs_two_distinct_names(names, error, pattern):
    with pytest.raises(error, match=pattern):
        Encounter.from_pair(Pair(**GOOD_PAIR), IDEAL, names=names)


def test_from_pair_speed_outside_vehicle_range_names_uav():
    slow = Vehicle("slow", 0.0, 5.0, 10.0, 0.0, None, 1.0)
    with pytest.raises(InvalidInputError, match=r"UAV 'UAV1': speed"):
        Encounter.from_pair(Pair(0.0, 100.0, 0.0, 6.0, 0.0, 1.0, 10.0), slow)
    with pytest.raises(InvalidInputError, match=r"UAV 'UAV2': speed"):
        Encounter.from_pair(Pair(0.0, 100.0, 0.0, 1.0, 0.0, 6.0, 10.0), slow)


coords = st.floats(-1e5, 1e5)


@settings(max_examples=100)
@given(st.lists(st.tuples(coords, coords, angle, speed), min_size=2, max_size=5), st.data())
def test_pair_relative_state_matches_positions_and_velocities(rows, data):
    uavs = tuple(uav(f"U{i}", x, y, c, v) for i, (x, y, c, v) in enumerate(rows))
    enc = Encounter(uavs, 50.0)
    i = data.draw(st.integers(0, len(uavs) - 1))
    j = data.draw(st.integers(0, len(uavs) - 1))
    assume(i != j)
    rx, ry, ux, uy = enc.pair(i, j).relative_state()
    a, b = uavs[i], uavs[j]
    scale_r = max(1.0, abs(a.x), abs(a.y), abs(b.x), abs(b.y))
    assert rx == pytest.approx(b.x - a.x, abs=1e-9 * scale_r)
    assert ry == pytest.approx(b.y - a.y, abs=1e-9 * scale_r)
    assert ux == pytest.approx(b.velocity[0] - a.velocity[0], abs=1e-9 * max(1.0, a.speed + b.speed))
    assert uy == pytest.approx(b.velocity[1] - a.velocity[1], abs=1e-9 * max(1.0, a.speed + b.speed))


def test_forbidden_courses():
    uavs = two_uavs() + (uav("C", x=-500.0),)
    hazards = (CourseSector("A", 350.0, 10.0), CourseSector("A", 5.0, 20.0), CourseSector("B", 90.0, 100.0),
               CourseSector("A", 200.0, 210.0))
    enc = Encounter(uavs, 100.0, hazards)
    assert enc.forbidden_courses("A") == ((200.0, 210.0), (350.0, 20.0))
    assert enc.forbidden_courses(0) == enc.forbidden_courses("A")
    assert enc.forbidden_courses("B") == ((90.0, 100.0),)
    assert enc.forbidden_courses("C") == EMPTY
    assert enc.forbidden_courses(-1) == EMPTY
    with pytest.raises(InvalidInputError):
        enc.forbidden_courses("Z")


@given(st.lists(st.tuples(angle, angle), max_size=6))
def test_forbidden_courses_is_union_of_sectors(sectors):
    enc = Encounter(two_uavs(), 1.0, tuple(CourseSector("A", lo, hi) for lo, hi in sectors))
    got = enc.forbidden_courses("A")
    # the sectors as stored (normalised endpoints), unioned by the one arc module
    assert got == normalize_arcs([(h.from_deg, h.to_deg) for h in enc.hazards])
    assert enc.forbidden_courses("B") == EMPTY


def test_states():
    uavs = (uav("A", 1.0, 2.0, 90.0, 10.0), uav("B", -3.0, 4.0, 180.0, 5.0), uav("C", 0.0, 0.0, 45.0, 0.0))
    x, y, vx, vy = Encounter(uavs, 1.0).states()
    for arr in (x, y, vx, vy):
        assert isinstance(arr, np.ndarray) and arr.shape == (3,) and arr.dtype == float
    np.testing.assert_array_equal(x, [1.0, -3.0, 0.0])
    np.testing.assert_array_equal(y, [2.0, 4.0, 0.0])
    np.testing.assert_allclose(vx, [10.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(vy, [0.0, -5.0, 0.0], atol=1e-12)


# ------------------------------------------------------------------ frozen


@pytest.mark.parametrize(
    ("obj", "field", "value"),
    [
        (Pair(**GOOD_PAIR), "distance", 1.0),
        (Pair(**GOOD_PAIR), "bearing_deg", 1.0),
        (uav(), "speed", 1.0),
        (uav(), "name", "Z"),
        (CourseSector("A", 0.0, 10.0), "to_deg", 20.0),
        (Encounter(two_uavs(), 1.0), "d_min", 2.0),
        (Encounter(two_uavs(), 1.0), "uavs", ()),
        (IDEAL, "max_speed", 1.0),
        (Braking(1.0, 1.0, 1.0), "mass", 2.0),
    ],
)
def test_frozen(obj, field, value):
    before = getattr(obj, field)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, field, value)
    assert getattr(obj, field) == before


def test_equal_values_are_equal_and_hashable():
    assert Pair(**GOOD_PAIR) == Pair(**{**GOOD_PAIR, "bearing_deg": 450.0})
    assert hash(Pair(**GOOD_PAIR)) == hash(Pair(**{**GOOD_PAIR, "bearing_deg": -270.0}))
    assert uav() == uav()
    assert Encounter(two_uavs(), 1.0) == Encounter(list(two_uavs()), 1)
