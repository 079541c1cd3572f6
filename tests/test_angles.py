"""Angle wrapping and arc-set arithmetic on the circle (deconflict_opt.angles, docs/design.md, conventions).

The arc-set properties are checked against two models that share no code with the library:

* a dense grid of the circle (0.01 deg), on which an arc set is a boolean array, compared only at
  grid points away from every endpoint;
* an "elementary interval" model: the endpoints cut the circle into pieces on which membership is
  constant, so membership at each piece's midpoint gives the exact measure.

Both models read an arc ``(lo, hi)`` as the docstring defines it: clockwise from ``lo`` to ``hi``,
the whole circle when the span ``hi - lo`` is a full turn or more.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from deconflict_opt.angles import (
    EMPTY,
    FULL_CIRCLE,
    angular_distance_deg,
    arc_endpoints,
    arc_intervals,
    arcs_complement,
    arcs_contain,
    arcs_intersection,
    arcs_length,
    arcs_union,
    normalize_arcs,
    wrap_2pi,
    wrap_deg,
    wrap_pi,
    wrap_pm180_deg,
)
from deconflict_opt.errors import DeconflictError, InvalidInputError, InvalidTypeError

# ------------------------------------------------------------------ tolerances (with reasons)

WRAP_TOL_DEG = 1e-12
"""Wrapping a moderate angle is exact except for one rounding of ``180 - r`` (<= 1.5e-14 deg)."""

WRAP_TOL_RAD = 1e-12
"""Same for radians: the rounding of ``pi - x`` for |x| <= 1e3 is below 6e-14 rad."""

MODERATE_DEG = 1e15
"""Below 2**55 deg, ``180 - x`` is exact, so wrapping is exact; huge values are tested separately."""

DEG_RAD_TOL_DEG = 1e-9
"""Round trip through radians() and degrees(): a few ulps of 720 deg, far below 1e-9."""

MODERATE_RAD = 1e3
"""Domain of the radian wrap properties: keeps the rounding of ``pi - x`` under WRAP_TOL_RAD."""

ENDPOINT_TOL_DEG = 1e-9
"""Arc endpoints are recomputed as ``start + width`` (a few ulps of 360, ~1e-13 deg); 1e-9 is far above
that rounding and far below any angle the library cares about."""

LENGTH_TOL_DEG = 1e-9
"""Measure of an arc set: a sum of at most a few dozen rounded differences of numbers below 360."""

GRID_STEP_DEG = 0.01
"""The dense membership model of the circle."""

GRID = (np.arange(int(round(360.0 / GRID_STEP_DEG))) + 0.5) * GRID_STEP_DEG

GRID_MARGIN_DEG = 1e-6
"""Grid points closer than this to an endpoint are not compared (arc endpoints are measure-zero
ambiguous, and the library rounds them by ~1e-13 deg)."""

LATTICE_DEG = 1e-7
"""Arc endpoints in the property tests lie on this lattice, so distinct endpoints are >= 1e-7 apart:
well above the endpoint rounding, so arcs never degenerate to sub-ulp widths (those cases are
explicit regression tests)."""

MIN_WIDTH_DEG = 1e-6
"""Random arcs are either empty (span exactly 0 mod 360), full (span >= 360) or at least this wide,
and at least this far from a full turn."""

# ------------------------------------------------------------------ independent models


def ang_diff(a: float, b: float) -> float:
    """|a - b| on the circle, by the exact IEEE remainder (independent of the library)."""
    return abs(math.remainder(a - b, 360.0))


def model_arc_member(lo: float, hi: float, theta: np.ndarray) -> np.ndarray:
    """Membership of angles in one raw arc, read as the docstring defines it."""
    span = hi - lo
    if span >= 360.0:
        return np.ones(np.shape(theta), dtype=bool)
    width = span % 360.0
    return np.remainder(np.asarray(theta, dtype=float) - lo, 360.0) <= width


def model_member(arcs, theta: np.ndarray) -> np.ndarray:
    inside = np.zeros(np.shape(theta), dtype=bool)
    for lo, hi in arcs:
        inside |= model_arc_member(lo, hi, theta)
    return inside


def endpoints_of(*sets) -> list[float]:
    return [x for arcs in sets for arc in arcs for x in arc]


def far_from(endpoints, theta: np.ndarray, margin: float = GRID_MARGIN_DEG) -> np.ndarray:
    """Mask of angles at least ``margin`` from every endpoint (on the circle)."""
    keep = np.ones(np.shape(theta), dtype=bool)
    for e in endpoints:
        d = np.abs(np.remainder(theta - e + 180.0, 360.0) - 180.0)
        keep &= d > margin
    return keep


def elementary_pieces(endpoints) -> list[tuple[float, float]]:
    """The pieces ``(midpoint, length)`` into which the endpoints cut the circle."""
    cuts = sorted({e % 360.0 for e in endpoints} | {0.0, 360.0})
    return [((a + b) / 2.0, b - a) for a, b in zip(cuts, cuts[1:]) if b > a]


def model_measure(arcs, endpoints) -> float:
    """Exact measure of a raw arc union: constant membership on each elementary piece."""
    pieces = elementary_pieces(endpoints)
    mids = np.array([m for m, _ in pieces])
    lengths = np.array([w for _, w in pieces])
    return float(np.sum(lengths[model_member(arcs, mids)])) if pieces else 0.0


def assert_canonical(arcs) -> None:
    """Sorted, disjoint, non-adjacent arcs with endpoints in [0, 360) (except FULL_CIRCLE)."""
    assert isinstance(arcs, tuple)
    for arc in arcs:
        assert isinstance(arc, tuple) and len(arc) == 2
        assert all(type(x) is float for x in arc), arc
    if arcs == FULL_CIRCLE:
        return
    for lo, hi in arcs:
        assert 0.0 <= lo < 360.0 and 0.0 <= hi < 360.0, arcs
        assert lo != hi, arcs
    los = [lo for lo, _ in arcs]
    assert los == sorted(los) and len(set(los)) == len(los), arcs
    wrapping = [i for i, (lo, hi) in enumerate(arcs) if lo > hi]
    assert len(wrapping) <= 1, arcs
    if wrapping:
        assert wrapping == [len(arcs) - 1], arcs  # the arc through north has the largest lo
        if len(arcs) > 1:
            assert arcs[-1][1] < arcs[0][0], arcs  # disjoint and not adjacent across north
    for (lo1, hi1), (lo2, _) in zip(arcs, arcs[1:]):
        assert lo1 < hi1 < lo2, arcs  # disjoint and not adjacent


def assert_arcsets_close(a, b, tol: float = ENDPOINT_TOL_DEG) -> None:
    """Same arcs, endpoints equal on the circle to ``tol`` (order-insensitive across north)."""
    assert len(a) == len(b), (a, b)
    if a == FULL_CIRCLE or b == FULL_CIRCLE:
        assert a == b
        return
    remaining = list(b)
    for lo, hi in a:
        match = [arc for arc in remaining if ang_diff(arc[0], lo) <= tol and ang_diff(arc[1], hi) <= tol]
        assert match, (a, b)
        remaining.remove(match[0])


def assert_agrees_with_grid(result, expected_mask: np.ndarray, endpoints) -> None:
    keep = far_from(endpoints, GRID)
    assert keep.sum() > 0.9 * GRID.size
    got_model = model_member(result, GRID)
    got_library = arcs_contain(result, GRID)
    bad = np.flatnonzero(keep & (got_model != expected_mask))
    assert bad.size == 0, f"{result} differs from the grid model at {GRID[bad[:5]]}"
    bad = np.flatnonzero(keep & (got_library != expected_mask))
    assert bad.size == 0, f"arcs_contain({result}) differs from the grid model at {GRID[bad[:5]]}"


# ------------------------------------------------------------------ strategies
#
# Two families of arc sets:
#
# * "exact" arcs have endpoints on a binary lattice (multiples of 2**-10 deg), on which every
#   difference, sum and wrap the library computes is exact. The set algebra must then hold exactly
#   (``==``), shared endpoints and adjacency included.
# * "decimal" arcs have endpoints on a 1e-7 deg lattice (not representable in binary), all distinct on
#   the circle, so wrapping rounds; the library keeps endpoints as given (once wrapped), so the
#   identities that only move endpoints around (idempotence, double complement, A | ~A) must hold
#   exactly, and the rest to ENDPOINT_TOL_DEG.
#
# Exact arcs include zero-width arcs (lo == hi mod 360: empty sets); the floating-point and
# degenerate cases that were once wrong are explicit regression tests above the properties.

BINARY_LATTICE_DEG = 2.0 ** -10

exact_endpoint = st.one_of(
    st.integers(-720 * 1024, 720 * 1024).map(lambda k: k * BINARY_LATTICE_DEG),
    st.sampled_from([0.0, 10.0, 90.0, 180.0, 270.0, 350.0, 360.0, -10.0, 370.0, -360.0, 720.0]),
)
"""Shared special values make arcs touch, overlap exactly and meet at north."""


def _non_degenerate(arc) -> bool:
    """Full, zero-width, or clear of both 0 and 360 by MIN_WIDTH_DEG, judged on the floats' exact values.

    (``(360.0000001, 1e-7)`` looks zero-width, but the float 360.0000001 is 360 + 1.0000002e-7: the arc
    is a full turn minus 2e-14 deg. Such ill-conditioned slivers are excluded, and the float span the
    models compute must agree with the exact one.)
    """
    lo, hi = arc
    span = Fraction(hi) - Fraction(lo)
    width = span % 360
    float_span = hi - lo
    return ((span >= 360 and float_span >= 360.0) or (width == 0 and float_span % 360.0 == 0.0)
            or (MIN_WIDTH_DEG <= width <= 360 - MIN_WIDTH_DEG and float_span < 360.0))


@st.composite
def _full_arc(draw):
    lo = float(draw(st.integers(-720, 720)))
    return (lo, lo + draw(st.sampled_from([360.0, 400.0, 720.0])))


exact_arc = st.one_of(st.tuples(exact_endpoint, exact_endpoint).filter(_non_degenerate), _full_arc())
exact_arcs = st.lists(exact_arc, max_size=5)


@st.composite
def _decimal_arc_sets(draw, how_many: int):
    """``how_many`` arc sets whose endpoints (all of them together) are distinct on the circle."""
    n_arcs = [draw(st.integers(0, 4)) for _ in range(how_many)]
    ends = draw(st.lists(st.integers(-7_200_000_000, 7_200_000_000).map(lambda k: k * LATTICE_DEG),
                         min_size=2 * sum(n_arcs), max_size=2 * sum(n_arcs),
                         unique_by=lambda x: round(x % 360.0, 5)))
    circle = sorted(x % 360.0 for x in ends)
    assume(all(b - a > MIN_WIDTH_DEG for a, b in zip(circle, circle[1:])))
    assume(not circle or 360.0 - circle[-1] + circle[0] > MIN_WIDTH_DEG)
    sets, i = [], 0
    for n in n_arcs:
        sets.append([(ends[i + 2 * j], ends[i + 2 * j + 1]) for j in range(n)])
        i += 2 * n
    return sets


def decimal_arc_sets(how_many: int):
    return _decimal_arc_sets(how_many)


@st.composite
def shared_decimal_arcs(draw):
    """Arcs whose decimal endpoints come from a small pool, so that they touch and repeat."""
    pool = draw(st.lists(st.integers(-7_200_000_000, 7_200_000_000).map(lambda k: k * LATTICE_DEG),
                         min_size=1, max_size=4))
    pool += [x + 360.0 for x in pool]  # the same directions written another way
    end = st.sampled_from(pool)
    return draw(st.lists(st.tuples(end, end).filter(_non_degenerate), max_size=5))


PROPERTY_SETTINGS = settings(max_examples=200, deadline=None)
DECIMAL_SETTINGS = settings(max_examples=100, deadline=None)

# ------------------------------------------------------------------ wrap_deg and friends


def reference_wrap_deg(x: float) -> float:
    """[0, 360) by exact fmod (independent of numpy)."""
    r = math.fmod(x, 360.0)
    if r < 0.0:
        r += 360.0
    return 0.0 if r >= 360.0 else r


def reference_wrap_pm180(x: float) -> float:
    """(-180, 180] by the exact IEEE remainder."""
    r = math.remainder(x, 360.0)
    return 180.0 if r == -180.0 else r


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (359.5, 359.5),
        (360.0, 0.0),
        (-360.0, 0.0),
        (720.5, 0.5),
        (-10.0, 350.0),
        (725.0, 5.0),
        (-1e-17, 0.0),  # float mod gives exactly 360 here; must become 0
        (-1e-300, 0.0),
        (-5e-324, 0.0),
        (360.0 - 1e-14, 0.0),  # rounds to exactly 360.0 in binary64
        (math.nextafter(360.0, 0.0), math.nextafter(360.0, 0.0)),  # largest float below 360: kept
        (360.0 - 1e-13, 360.0 - 1e-13),
        (1e20, 280.0),  # 1e20 is an integer; 1e20 mod 360 = 280 exactly
        (-1e20, 80.0),
        (1e300, 0.0),
    ],
)
def test_wrap_deg_edge_cases(angle, expected):
    got = wrap_deg(angle)
    assert type(got) is float
    assert 0.0 <= got < 360.0
    assert got == expected


@pytest.mark.parametrize(
    ("angle", "expected"),
    [
        (0.0, 0.0),
        (180.0, 180.0),
        (-180.0, 180.0),
        (540.0, 180.0),
        (-540.0, 180.0),
        (190.0, -170.0),
        (-190.0, 170.0),
        (359.0, -1.0),
        (360.0 - 1e-14, -1e-14),  # 360 - 1e-14 is 360.0 in binary64; 0 is within tolerance
        (math.nextafter(360.0, 0.0), -5.684341886080802e-14),
        (-1e-17, -1e-17),
        (1e-17, 1e-17),
        (179.99999999999997, 179.99999999999997),
        (-179.99999999999997, -179.99999999999997),
        (180.00000000000003, -179.99999999999997),
        (360.0 * 10**12 + 190.0, -170.0),  # exact in binary; 190 mod 360 = -170
    ],
)
def test_wrap_pm180_deg_edge_cases(angle, expected):
    got = wrap_pm180_deg(angle)
    assert type(got) is float
    assert -180.0 < got <= 180.0
    assert ang_diff(got, expected) <= WRAP_TOL_DEG
    assert abs(got - expected) <= WRAP_TOL_DEG or abs(got) == 180.0  # only +-180 may flip sign


# Regression test, was a bug (fixed in the library): wrap_pm180_deg computes 180 - x first, which loses
# the 180 once ulp(x) > 4 (|x| >= 2**55 ~ 3.6e16): 1e20 wraps to 100, not -80
@pytest.mark.parametrize(("angle", "expected"), [(1e20, -80.0), (1e300, 0.0), (1e17 + 180.0, 96.0)])
def test_wrap_pm180_deg_huge_values(angle, expected):
    # 1e20 mod 360 = 280 exactly (wrap_deg gets it right), so the difference is -80.
    assert wrap_pm180_deg(angle) == pytest.approx(expected, abs=WRAP_TOL_DEG)


# Regression test, was a bug (fixed in the library): wrap_pi computes pi - x first; for x = 1e20 the
# result is off by pi from wrap_2pi(x) (same cause as wrap_pm180_deg)
def test_wrap_pi_huge_value_consistent_with_wrap_2pi():
    x = 1e20
    r = wrap_2pi(x)  # 1.8955899103166374, exact fmod by the float 2*pi
    expected = r if r <= math.pi else r - 2.0 * math.pi
    assert wrap_pi(x) == pytest.approx(expected, abs=WRAP_TOL_RAD)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_wrap_deg_range_for_every_finite_float(x):
    got = wrap_deg(x)
    assert 0.0 <= got < 360.0


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_wrap_pm180_deg_range_for_every_finite_float(x):
    got = wrap_pm180_deg(x)
    assert -180.0 < got <= 180.0


@given(st.floats(-MODERATE_DEG, MODERATE_DEG))
def test_wrap_deg_matches_exact_fmod(x):
    # compared on the circle: a result just below 360 and a reference of 0 are the same direction
    assert ang_diff(wrap_deg(x), reference_wrap_deg(x)) <= WRAP_TOL_DEG


@given(st.floats(-MODERATE_DEG, MODERATE_DEG))
def test_wrap_pm180_deg_matches_exact_remainder(x):
    got = wrap_pm180_deg(x)
    assert ang_diff(got, reference_wrap_pm180(x)) <= WRAP_TOL_DEG
    # and it is congruent to wrap_deg(x): equal, or 360 less
    assert ang_diff(got, wrap_deg(x)) <= WRAP_TOL_DEG


@given(st.floats(-MODERATE_DEG, MODERATE_DEG))
def test_wrap_functions_idempotent(x):
    assert wrap_deg(wrap_deg(x)) == wrap_deg(x)
    assert wrap_pm180_deg(wrap_pm180_deg(x)) == wrap_pm180_deg(x)


def test_wrap_vectorised_shape_and_type():
    arr = np.array([[-10.0, 725.0], [-1e-17, 180.0]])
    w = wrap_deg(arr)
    assert isinstance(w, np.ndarray) and w.shape == (2, 2)
    np.testing.assert_array_equal(w, [[350.0, 5.0], [0.0, 180.0]])
    p = wrap_pm180_deg(arr)
    assert isinstance(p, np.ndarray) and p.shape == (2, 2)
    np.testing.assert_allclose(p, [[-10.0, 5.0], [0.0, 180.0]], atol=WRAP_TOL_DEG)
    assert isinstance(wrap_deg([370.0, -1.0]), np.ndarray)
    np.testing.assert_array_equal(wrap_deg([370.0, -1.0]), [10.0, 359.0])
    assert type(wrap_deg(np.float64(370.0))) is float
    assert type(wrap_deg(5)) is float and wrap_deg(5) == 5.0


@pytest.mark.parametrize(
    ("angle", "expected"),
    [(0.0, 0.0), (2 * math.pi, 0.0), (-2 * math.pi, 0.0), (-1e-17, 0.0), (-math.pi / 2, 1.5 * math.pi),
     (7.0, 7.0 - 2 * math.pi)],
)
def test_wrap_2pi_edge_cases(angle, expected):
    got = wrap_2pi(angle)
    assert type(got) is float
    assert 0.0 <= got < 2 * math.pi
    assert got == pytest.approx(expected, abs=WRAP_TOL_RAD)


@pytest.mark.parametrize(
    ("angle", "expected"),
    [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi), (3 * math.pi, math.pi), (-1e-17, -1e-17),
     (1.5 * math.pi, -0.5 * math.pi), (-1.5 * math.pi, 0.5 * math.pi)],
)
def test_wrap_pi_edge_cases(angle, expected):
    got = wrap_pi(angle)
    assert type(got) is float
    assert -math.pi < got <= math.pi
    assert got == pytest.approx(expected, abs=WRAP_TOL_RAD)


@given(st.floats(-MODERATE_RAD, MODERATE_RAD))
def test_radian_wraps_match_exact_references(x):
    two_pi = 2.0 * math.pi
    r = math.fmod(x, two_pi)
    r = r + two_pi if r < 0.0 else r
    got = wrap_2pi(x)
    assert 0.0 <= got < two_pi
    assert abs(math.remainder(got - r, two_pi)) <= WRAP_TOL_RAD
    got_pm = wrap_pi(x)
    assert -math.pi < got_pm <= math.pi
    assert abs(math.remainder(got_pm - math.remainder(x, two_pi), two_pi)) <= WRAP_TOL_RAD


@given(st.floats(-720.0, 720.0))
def test_radian_and_degree_wraps_agree(x_deg):
    got = math.degrees(wrap_2pi(math.radians(x_deg)))
    assert 0.0 <= got <= 360.0  # degrees() of a value just below 2*pi may round to 360
    assert ang_diff(got, wrap_deg(x_deg)) <= DEG_RAD_TOL_DEG
    assert ang_diff(math.degrees(wrap_pi(math.radians(x_deg))), wrap_pm180_deg(x_deg)) <= DEG_RAD_TOL_DEG


# ------------------------------------------------------------------ angular distance


@pytest.mark.parametrize(
    ("a", "b", "expected"),
    [(10.0, 350.0, 20.0), (350.0, 10.0, 20.0), (0.0, 180.0, 180.0), (180.0, 0.0, 180.0), (90.0, 90.0, 0.0),
     (-10.0, 10.0, 20.0), (725.0, 5.0, 0.0), (0.0, 359.9, 0.1), (45.0, 315.0, 90.0)],
)
def test_angular_distance_examples(a, b, expected):
    assert angular_distance_deg(a, b) == pytest.approx(expected, abs=WRAP_TOL_DEG)


@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))
def test_angular_distance_symmetric_bounded_and_correct(a, b):
    d = angular_distance_deg(a, b)
    assert 0.0 <= d <= 180.0
    assert d == pytest.approx(angular_distance_deg(b, a), abs=WRAP_TOL_DEG)
    assert d == pytest.approx(ang_diff(a, b), abs=1e-9)  # rounding of a - b at 1e6 is ~1e-10


def test_angular_distance_vectorised():
    d = angular_distance_deg(np.array([10.0, 0.0, 180.0]), np.array([350.0, 180.0, -180.0]))
    np.testing.assert_allclose(d, [20.0, 180.0, 0.0], atol=WRAP_TOL_DEG)
    np.testing.assert_allclose(angular_distance_deg([0.0, 90.0], 270.0), [90.0, 180.0], atol=WRAP_TOL_DEG)


# ------------------------------------------------------------------ arc sets: examples


def test_constants():
    assert FULL_CIRCLE == ((0.0, 360.0),)
    assert EMPTY == ()


@pytest.mark.parametrize(
    ("arcs", "expected"),
    [
        ([], EMPTY),
        ([(10.0, 20.0)], ((10.0, 20.0),)),
        ([(350.0, 10.0)], ((350.0, 10.0),)),  # wraps through north
        ([(-10.0, 10.0)], ((350.0, 10.0),)),
        ([(370.0, 380.0)], ((10.0, 20.0),)),
        ([(340.0, 360.0)], ((340.0, 0.0),)),
        ([(0.0, 20.0)], ((0.0, 20.0),)),
        ([(350.0, 360.0), (0.0, 10.0)], ((350.0, 10.0),)),  # joined at north
        ([(10.0, 20.0), (20.0, 30.0)], ((10.0, 30.0),)),  # adjacent: merged
        ([(30.0, 40.0), (10.0, 20.0)], ((10.0, 20.0), (30.0, 40.0))),  # sorted
        ([(10.0, 30.0), (15.0, 20.0)], ((10.0, 30.0),)),  # contained
        ([(300.0, 20.0), (10.0, 50.0), (100.0, 120.0)], ((100.0, 120.0), (300.0, 50.0))),
        ([(10.0, 10.0)], EMPTY),  # zero span: a point, measure zero
        ([(0.0, 360.0)], FULL_CIRCLE),
        ([(10.0, 370.0)], FULL_CIRCLE),
        ([(-10.0, 350.0)], FULL_CIRCLE),
        ([(0.0, 720.0)], FULL_CIRCLE),
        ([(0.0, 180.0), (180.0, 360.0)], FULL_CIRCLE),
        ([(90.0, 270.0), (270.0, 90.0)], FULL_CIRCLE),
        ([(10.0, 20.0), (0.0, 360.0)], FULL_CIRCLE),
    ],
)
def test_normalize_examples(arcs, expected):
    got = normalize_arcs(arcs)
    assert got == expected
    assert_canonical(got)


def test_normalize_accepts_any_iterable():
    assert normalize_arcs(iter([(10, 20)])) == ((10.0, 20.0),)
    assert normalize_arcs(a for a in [(350, 10)]) == ((350.0, 10.0),)


def test_set_operations_examples():
    assert arcs_complement(((350.0, 10.0),)) == ((10.0, 350.0),)
    assert arcs_complement(((10.0, 350.0),)) == ((350.0, 10.0),)
    assert arcs_complement(((0.0, 10.0),)) == ((10.0, 0.0),)
    assert arcs_complement(FULL_CIRCLE) == EMPTY
    assert arcs_complement(EMPTY) == FULL_CIRCLE
    assert arcs_intersection(((350.0, 20.0),), ((10.0, 30.0),)) == ((10.0, 20.0),)
    assert arcs_intersection(((300.0, 60.0),), ((30.0, 330.0),)) == ((30.0, 60.0), (300.0, 330.0))
    assert arcs_intersection(((10.0, 20.0),), ((30.0, 40.0),)) == EMPTY
    assert arcs_intersection(((10.0, 20.0),), FULL_CIRCLE) == ((10.0, 20.0),)
    assert arcs_intersection(((10.0, 20.0),), EMPTY) == EMPTY
    assert arcs_union(((350.0, 5.0),), ((0.0, 10.0),), ((100.0, 110.0),)) == ((100.0, 110.0), (350.0, 10.0))
    assert arcs_union() == EMPTY
    assert arcs_union(EMPTY, EMPTY) == EMPTY
    assert arcs_union(((10.0, 20.0),), FULL_CIRCLE) == FULL_CIRCLE
    assert arcs_intersection() == FULL_CIRCLE  # empty intersection: the whole circle


def test_length_examples():
    assert arcs_length(EMPTY) == 0.0
    assert arcs_length(FULL_CIRCLE) == 360.0
    assert arcs_length([(10.0, 370.0)]) == 360.0
    assert arcs_length([(350.0, 10.0)]) == 20.0
    assert arcs_length([(10.0, 20.0), (15.0, 30.0)]) == 20.0
    assert arcs_length([(10.0, 10.0)]) == 0.0
    assert arcs_length([(10.0, 9.0)]) == 359.0


def test_contain_examples_wraparound_and_endpoints():
    north = ((350.0, 10.0),)
    assert arcs_contain(north, 0.0) is True
    assert arcs_contain(north, 355.0) is True
    assert arcs_contain(north, 5.0) is True
    assert arcs_contain(north, -5.0) is True
    assert arcs_contain(north, 365.0) is True
    assert arcs_contain(north, 360.0) is True
    assert arcs_contain(north, 180.0) is False
    assert arcs_contain(north, 11.0) is False
    assert arcs_contain(north, 349.0) is False
    # endpoints included
    assert arcs_contain(north, 350.0) is True
    assert arcs_contain(north, 10.0) is True
    assert arcs_contain(((10.0, 20.0),), 10.0) is True
    assert arcs_contain(((10.0, 20.0),), 20.0) is True
    # canonical arc ending at north
    assert arcs_contain(((340.0, 0.0),), 0.0) is True
    assert arcs_contain(((340.0, 0.0),), 1.0) is False


def test_contain_tolerance_examples():
    arcs = ((10.0, 20.0),)
    assert arcs_contain(arcs, 9.5, tol_deg=1.0) is True
    assert arcs_contain(arcs, 8.5, tol_deg=1.0) is False
    assert arcs_contain(arcs, 20.9, tol_deg=1.0) is True
    assert arcs_contain(arcs, 21.1, tol_deg=1.0) is False
    north = ((350.0, 10.0),)
    assert arcs_contain(north, 349.5, tol_deg=1.0) is True
    assert arcs_contain(north, 10.5, tol_deg=1.0) is True
    assert arcs_contain(north, 12.0, tol_deg=1.0) is False
    assert arcs_contain(arcs, 200.0, tol_deg=180.0) is True  # tolerance wider than the gap


def test_contain_full_and_empty():
    theta = np.linspace(-720.0, 720.0, 1001)
    assert arcs_contain(FULL_CIRCLE, theta).all()
    assert not arcs_contain(EMPTY, theta).any()
    assert not arcs_contain(EMPTY, theta, tol_deg=10.0).any()
    assert arcs_contain(FULL_CIRCLE, 123.0) is True
    assert arcs_contain(EMPTY, 123.0) is False


def test_contain_vectorised_shapes():
    arcs = ((350.0, 10.0), (90.0, 100.0))
    theta = np.array([[0.0, 95.0, 180.0], [355.0, 101.0, -5.0]])
    got = arcs_contain(arcs, theta)
    assert isinstance(got, np.ndarray) and got.dtype == bool and got.shape == (2, 3)
    np.testing.assert_array_equal(got, [[True, True, False], [True, False, True]])
    for idx in np.ndindex(theta.shape):
        assert arcs_contain(arcs, float(theta[idx])) == got[idx]
    lst = arcs_contain(arcs, [0.0, 180.0])
    assert isinstance(lst, np.ndarray) and lst.tolist() == [True, False]
    assert isinstance(arcs_contain(arcs, np.float64(0.0)), bool)


def test_arc_endpoints():
    assert arc_endpoints([(350.0, 10.0), (90.0, 100.0)]) == (90.0, 100.0, 350.0, 10.0)
    assert arc_endpoints(FULL_CIRCLE) == ()
    assert arc_endpoints(EMPTY) == ()
    assert arc_endpoints([(10.0, 20.0), (20.0, 30.0)]) == (10.0, 30.0)


def test_arc_intervals_split_an_arc_through_north():
    # the arc set's own convention (lo > hi wraps), as course_bands returns it: two pieces of [0, 360]
    assert arc_intervals([(324.5, 74.4)]) == ((0.0, 74.4), (324.5, 360.0))
    assert arc_intervals([(90.0, 100.0), (95.0, 120.0)]) == ((90.0, 120.0),)
    assert arc_intervals(FULL_CIRCLE) == ((0.0, 360.0),)
    assert arc_intervals(EMPTY) == ()


@pytest.mark.parametrize(
    "bad", [[(math.nan, 10.0)], [(0.0, math.inf)], [(-math.inf, 0.0)], [(10.0, 20.0), (math.nan, math.nan)]]
)
def test_non_finite_arcs_rejected(bad):
    with pytest.raises(ValueError, match="finite"):
        normalize_arcs(bad)
    with pytest.raises(ValueError, match="finite"):
        arcs_complement(bad)
    with pytest.raises(ValueError, match="finite"):
        arcs_contain(bad, 0.0)


# Regression test, was a bug (fixed in the library): angles raises a plain ValueError/TypeError for bad
# arcs, not the library's InvalidInputError/InvalidTypeError (errors.py contract)
@pytest.mark.parametrize("bad", [[(math.nan, 10.0)], [("north", 10.0)], [(10.0,)], [(1.0, 2.0, 3.0)], [None]])
def test_bad_arcs_raise_library_errors(bad):
    with pytest.raises((InvalidInputError, InvalidTypeError)) as info:
        normalize_arcs(bad)
    assert isinstance(info.value, DeconflictError)


# Regression test, was a bug: numeric strings, bools and bytes were accepted as arc endpoints
@pytest.mark.parametrize("bad", [[("10", 20.0)], [(True, 20.0)], [(10.0, b"20")]])
def test_non_numeric_arc_endpoints_rejected(bad):
    with pytest.raises(InvalidTypeError):
        normalize_arcs(bad)


# ------------------------------------------------------------------ arc sets: floating-point and degenerate cases (regressions)


# Regression test, was a bug (fixed in the library): a wrap-around arc one ulp short of a full turn has
# its width computed as wrap_deg(hi - lo) = wrap_deg(-1.4e-14) = 0, so it is read as empty;
# arcs_complement produces such arcs
def test_nearly_full_arc_from_complement_is_not_empty():
    tiny = ((100.0, 100.00000000000001),)  # one ulp wide
    rest = arcs_complement(tiny)  # ((100.00000000000001, 100.0),): the rest of the circle
    assert arcs_length(rest) == pytest.approx(360.0, abs=LENGTH_TOL_DEG)  # was 0.0
    assert arcs_contain(rest, 200.0)  # was False
    assert normalize_arcs(rest) == rest  # was ()


# Regression test, was a bug (fixed in the library): same cause at north: complement of ((0, 1e-15),) is
# ((1e-15, 0.0),), whose length is 0 and whose complement is FULL_CIRCLE
def test_complement_of_complement_of_sliver_at_north():
    sliver = ((0.0, 1e-15),)
    rest = arcs_complement(sliver)
    assert arcs_length(rest) == pytest.approx(360.0, abs=LENGTH_TOL_DEG)  # was 0.0
    assert arcs_complement(rest) == sliver  # was FULL_CIRCLE


# Regression test, was a bug (fixed in the library): normalize_arcs recomputes hi as (wrap(lo) + wrap(hi
# - lo)) - 360 for arcs through north, perturbing it in the last bits: (11.0, 0.9) comes back as (11.0,
# 0.8999999999999773)
def test_canonical_wraparound_arc_is_a_fixed_point():
    assert normalize_arcs([(11.0, 0.9)]) == ((11.0, 0.9),)


# Regression test, was a bug (fixed in the library): normalize_arcs is not exactly idempotent (same
# rounding): ((300.40424762202997, 288.18493551883347),) -> hi 288.1849355188335
def test_normalize_exactly_idempotent():
    once = normalize_arcs([(660.40424762203, 626.3176839400933), (-478.81976980565736, -431.81506448116653)])
    assert normalize_arcs(once) == once


# Regression test, was a bug (fixed in the library): the union of an arc set and its complement is not
# the full circle for decimal endpoints: re-splitting the complement's arc through north (start + width
# - 360) ends a few ulps short, leaving a sub-ulp gap; the resulting nearly-full arc is then read as
# empty (see above)
@pytest.mark.parametrize("arcs", [[(111.7, 262.7)], [(10.1, 20.2)], [(0.4, 177.7)]])
def test_union_with_complement_is_full_circle_decimal(arcs):
    union = arcs_union(arcs, arcs_complement(arcs))
    # e.g. (111.7, 262.7) was ((111.7, 111.69999999999999),), of length 0.0
    assert arcs_length(union) == pytest.approx(360.0, abs=LENGTH_TOL_DEG)
    assert union == FULL_CIRCLE


# Regression test, was a bug (fixed in the library): arcs_complement of a zero-width arc (x, x) (an
# empty set for normalize_arcs) returns ((x, x),) instead of FULL_CIRCLE: the gaps (0, x) and (x, 360)
# are joined at north into (x, x)
def test_complement_of_zero_width_arc_is_full_circle():
    assert normalize_arcs([(10.0, 10.0)]) == EMPTY  # a point has no measure
    assert arcs_complement([(10.0, 10.0)]) == FULL_CIRCLE  # was ((10.0, 10.0),)


# Regression test, was a bug (fixed in the library): consequence of the zero-width complement:
# intersecting a zero-width arc with (5, 50) returns (5, 50) instead of EMPTY
def test_intersection_with_zero_width_arc_is_empty():
    assert arcs_intersection([(10.0, 10.0)], [(5.0, 50.0)]) == EMPTY  # was ((5.0, 50.0),)
    assert arcs_intersection([(10.0, 10.0)], FULL_CIRCLE) == EMPTY  # was FULL_CIRCLE


# Regression test, was a bug (fixed in the library): a zero-width arc beside a real one makes
# arcs_complement return a non-canonical set: complement of [(10,10), (20,30)] is ((10, 20), (30, 10))
# (adjacent arcs), not ((30, 20),)
def test_complement_with_zero_width_arc_is_canonical():
    got = arcs_complement([(10.0, 10.0), (20.0, 30.0)])
    assert got == ((30.0, 20.0),)


# ------------------------------------------------------------------ arc sets: exact properties


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_normalize_canonical_and_idempotent(arcs):
    once = normalize_arcs(arcs)
    assert_canonical(once)
    assert normalize_arcs(once) == once
    assert normalize_arcs(list(reversed(arcs))) == once  # order of the input does not matter


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_normalize_agrees_with_grid_model(arcs):
    assert_agrees_with_grid(normalize_arcs(arcs), model_member(arcs, GRID), endpoints_of(arcs))


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_normalize_agrees_with_elementary_pieces(arcs):
    """Membership at every piece's midpoint (away from endpoints by construction) and exact measure."""
    result = normalize_arcs(arcs)
    pieces = elementary_pieces(endpoints_of(arcs))
    mids = np.array([m for m, _ in pieces])
    np.testing.assert_array_equal(arcs_contain(result, mids), model_member(arcs, mids))
    np.testing.assert_array_equal(model_member(result, mids), model_member(arcs, mids))
    assert arcs_length(arcs) == pytest.approx(model_measure(arcs, endpoints_of(arcs)), abs=LENGTH_TOL_DEG)
    assert arcs_length(result) == arcs_length(arcs)


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_length_equals_grid_measure(arcs):
    grid_measure = float(np.count_nonzero(model_member(arcs, GRID))) * GRID_STEP_DEG
    # each endpoint can shift the count by at most one grid cell
    slack = GRID_STEP_DEG * (len(endpoints_of(arcs)) + 1)
    assert abs(arcs_length(arcs) - grid_measure) <= slack
    assert 0.0 <= arcs_length(arcs) <= 360.0


@PROPERTY_SETTINGS
@given(exact_arcs, exact_arcs)
def test_union_agrees_with_grid_model(a, b):
    result = arcs_union(a, b)
    assert_canonical(result)
    assert_agrees_with_grid(result, model_member(a, GRID) | model_member(b, GRID), endpoints_of(a, b))
    assert arcs_length(result) <= arcs_length(a) + arcs_length(b)
    assert arcs_length(result) >= max(arcs_length(a), arcs_length(b))
    assert arcs_union(b, a) == result
    assert arcs_union(a, a) == normalize_arcs(a)


@PROPERTY_SETTINGS
@given(exact_arcs, exact_arcs)
def test_intersection_agrees_with_grid_model(a, b):
    result = arcs_intersection(a, b)
    assert_canonical(result)
    assert_agrees_with_grid(result, model_member(a, GRID) & model_member(b, GRID), endpoints_of(a, b))
    assert arcs_length(result) <= min(arcs_length(a), arcs_length(b))
    assert arcs_intersection(b, a) == result
    assert arcs_intersection(a, a) == normalize_arcs(a)
    # inclusion-exclusion on the measure
    assert arcs_length(arcs_union(a, b)) + arcs_length(result) == pytest.approx(
        arcs_length(a) + arcs_length(b), abs=LENGTH_TOL_DEG)


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_complement_agrees_with_grid_model(a):
    result = arcs_complement(a)
    assert_canonical(result)
    assert_agrees_with_grid(result, ~model_member(a, GRID), endpoints_of(a))
    assert arcs_length(result) + arcs_length(a) == 360.0
    assert arcs_intersection(a, result) == EMPTY
    assert arcs_union(a, result) == FULL_CIRCLE


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_complement_of_complement(a):
    assert arcs_complement(arcs_complement(a)) == normalize_arcs(a)


@PROPERTY_SETTINGS
@given(exact_arcs, exact_arcs)
def test_de_morgan(a, b):
    assert arcs_complement(arcs_union(a, b)) == arcs_intersection(arcs_complement(a), arcs_complement(b))
    assert arcs_complement(arcs_intersection(a, b)) == arcs_union(arcs_complement(a), arcs_complement(b))


@PROPERTY_SETTINGS
@given(exact_arcs, exact_arcs, exact_arcs)
def test_associative_and_distributive(a, b, c):
    assert arcs_union(arcs_union(a, b), c) == arcs_union(a, arcs_union(b, c)) == arcs_union(a, b, c)
    assert arcs_intersection(arcs_intersection(a, b), c) == arcs_intersection(a, arcs_intersection(b, c)) \
        == arcs_intersection(a, b, c)
    assert arcs_intersection(a, arcs_union(b, c)) == arcs_union(arcs_intersection(a, b), arcs_intersection(a, c))


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_full_and_empty_are_identities(a):
    n = normalize_arcs(a)
    assert arcs_union(a, EMPTY) == n
    assert arcs_union(a, FULL_CIRCLE) == FULL_CIRCLE
    assert arcs_intersection(a, FULL_CIRCLE) == n
    assert arcs_intersection(a, EMPTY) == EMPTY


@PROPERTY_SETTINGS
@given(exact_arcs, st.floats(0.0, 30.0))
def test_contain_with_tolerance_matches_distance_model(arcs, tol):
    """An angle is contained with tolerance ``tol`` iff its distance to the set is at most ``tol``."""
    dist = np.full(GRID.shape, math.inf)
    for lo, hi in arcs:  # distance to the union = smallest distance to one of its arcs
        if hi - lo < 360.0 and (hi - lo) % 360.0 == 0.0:
            continue  # a zero-width arc is the empty set (measure zero), as normalize_arcs says
        to_ends = np.minimum(np.abs(np.remainder(GRID - lo + 180.0, 360.0) - 180.0),
                             np.abs(np.remainder(GRID - hi + 180.0, 360.0) - 180.0))
        dist = np.minimum(dist, np.where(model_arc_member(lo, hi, GRID), 0.0, to_ends))
    keep = far_from(endpoints_of(arcs), GRID) & (np.abs(dist - tol) > GRID_MARGIN_DEG)
    got = arcs_contain(arcs, GRID, tol_deg=tol)
    assert got.shape == GRID.shape and got.dtype == bool
    bad = np.flatnonzero(keep & (got != (dist <= tol)))
    assert bad.size == 0, f"arcs_contain({arcs}, tol={tol}) wrong at {GRID[bad[:5]]}"
    # widening never removes an angle; the canonical form answers the same
    assert not (arcs_contain(arcs, GRID) & ~got).any()
    np.testing.assert_array_equal(arcs_contain(normalize_arcs(arcs), GRID, tol_deg=tol), got)


@PROPERTY_SETTINGS
@given(exact_arcs, st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=20))
def test_contain_vectorised_equals_scalar_calls(arcs, angles):
    vec = arcs_contain(arcs, np.array(angles))
    assert vec.tolist() == [arcs_contain(arcs, a) for a in angles]
    # an angle and the same angle plus whole turns are the same direction (away from endpoints)
    for a, got in zip(angles, vec):
        if far_from(endpoints_of(arcs), np.array([a]), margin=GRID_MARGIN_DEG)[0]:
            assert arcs_contain(arcs, a + 720.0) == got
            assert arcs_contain(arcs, wrap_deg(a)) == got


@PROPERTY_SETTINGS
@given(exact_arcs)
def test_arc_endpoints_bound_the_canonical_set(arcs):
    n = normalize_arcs(arcs)
    ends = arc_endpoints(arcs)
    assert len(ends) == (0 if n == FULL_CIRCLE else 2 * len(n))
    for e in ends:
        # every endpoint of the result is an endpoint of the input, on the circle
        assert min(ang_diff(e, x) for x in endpoints_of(arcs)) == 0.0


# ------------------------------------------------------------------ arc sets: with rounding (decimal endpoints)


@DECIMAL_SETTINGS
@given(decimal_arc_sets(1))
def test_decimal_normalize_canonical_idempotent_and_grid(sets):
    (arcs,) = sets
    once = normalize_arcs(arcs)
    assert_canonical(once)
    assert normalize_arcs(once) == once
    assert_agrees_with_grid(once, model_member(arcs, GRID), endpoints_of(arcs))
    assert arcs_length(once) == pytest.approx(model_measure(arcs, endpoints_of(arcs)), abs=LENGTH_TOL_DEG)


@DECIMAL_SETTINGS
@given(decimal_arc_sets(2))
def test_decimal_union_intersection_complement_grid(sets):
    a, b = sets
    ends = endpoints_of(a, b)
    ma, mb = model_member(a, GRID), model_member(b, GRID)
    for result, expected in ((arcs_union(a, b), ma | mb), (arcs_intersection(a, b), ma & mb),
                             (arcs_complement(a), ~ma), (arcs_complement(b), ~mb)):
        assert_canonical(result)
        assert_agrees_with_grid(result, expected, ends)
    assert arcs_length(arcs_complement(a)) + arcs_length(a) == pytest.approx(360.0, abs=LENGTH_TOL_DEG)
    assert arcs_length(arcs_union(a, b)) + arcs_length(arcs_intersection(a, b)) == pytest.approx(
        arcs_length(a) + arcs_length(b), abs=LENGTH_TOL_DEG)


@DECIMAL_SETTINGS
@given(decimal_arc_sets(2))
def test_decimal_de_morgan_and_double_complement(sets):
    a, b = sets
    assert arcs_complement(arcs_complement(a)) == normalize_arcs(a)
    assert arcs_union(a, arcs_complement(a)) == FULL_CIRCLE
    assert arcs_intersection(a, arcs_complement(a)) == EMPTY
    assert_arcsets_close(arcs_complement(arcs_union(a, b)),
                         arcs_intersection(arcs_complement(a), arcs_complement(b)))
    assert_arcsets_close(arcs_complement(arcs_intersection(a, b)),
                         arcs_union(arcs_complement(a), arcs_complement(b)))


@DECIMAL_SETTINGS
@given(shared_decimal_arcs())
def test_decimal_shared_endpoints(arcs):
    """Touching arcs with non-binary endpoints: merging must not open or close sub-ulp gaps."""
    once = normalize_arcs(arcs)
    assert_canonical(once)
    assert normalize_arcs(once) == once
    assert_agrees_with_grid(once, model_member(arcs, GRID), endpoints_of(arcs))
    complement = arcs_complement(arcs)
    assert_canonical(complement)
    assert arcs_union(arcs, complement) == FULL_CIRCLE
    assert arcs_intersection(arcs, complement) == EMPTY
    assert arcs_complement(complement) == once
    assert arcs_length(once) + arcs_length(complement) == pytest.approx(360.0, abs=LENGTH_TOL_DEG)


@given(st.floats(allow_nan=False, allow_infinity=False))
def test_wrap_of_a_scalar_equals_the_array_path(x):
    # a scalar is wrapped without numpy: the same bits as numpy's float modulo gives a 1-element array
    for scalar, array in ((wrap_deg, lambda a: wrap_deg(np.array([a]))[0]),
                          (wrap_pm180_deg, lambda a: wrap_pm180_deg(np.array([a]))[0]),
                          (wrap_2pi, lambda a: wrap_2pi(np.array([a]))[0]),
                          (wrap_pi, lambda a: wrap_pi(np.array([a]))[0])):
        got, expected = scalar(x), float(array(x))
        assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)
