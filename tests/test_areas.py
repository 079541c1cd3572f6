"""Dangerous areas against the independent closest-approach formula; boundary curves; speed-area lines."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict_opt import KNOT, NMI, Pair
from deconflict_opt.analytic import (course_area_boundary, course_speed_boundary, dangerous_course_speed,
                                     dangerous_courses, dangerous_speeds, speed_area)
from independent import pair_d_min

ON_CURVE_REL = 1e-9  # boundary samples are exact points of D_min = d_min
NEAR_BOUNDARY = 1e-9  # grid points with |D_min - d_min| below this (relative) may be classified either way

pairs = st.builds(Pair, st.floats(0, 360), st.floats(1.05, 6.0), st.floats(0, 360), st.floats(0.1, 3.0),
                  st.floats(0, 360), st.floats(0.1, 3.0), st.just(1.0))


def _agree(ours, d, pair, **motion):
    """Equal away from the boundary and from zero relative velocity (where D_min is ill-conditioned)."""
    m = {"course1_deg": pair.course1_deg, "speed1": pair.speed1, "course2_deg": pair.course2_deg,
         "speed2": pair.speed2, **motion}
    k1, k2 = np.radians(m["course1_deg"]), np.radians(m["course2_deg"])
    w = np.hypot(m["speed1"] * np.sin(k1) - m["speed2"] * np.sin(k2), m["speed1"] * np.cos(k1) - m["speed2"] * np.cos(k2))
    clear = (np.abs(d - 1.0) > NEAR_BOUNDARY) & (w > NEAR_BOUNDARY * (np.abs(m["speed1"]) + np.abs(m["speed2"])))
    return np.array_equal(ours[clear], (d < 1.0)[clear])


@given(pairs)
@settings(max_examples=60, deadline=None)
def test_memberships_equal_first_principles(pair):
    k = np.arange(0, 360, 2.0)
    k1, k2 = np.meshgrid(k, k, indexing="ij")
    assert _agree(dangerous_courses(pair, k1, k2), pair_d_min(pair, course1_deg=k1, course2_deg=k2), pair,
                  course1_deg=k1, course2_deg=k2)
    v = np.linspace(0, 4, 81)
    s1, s2 = np.meshgrid(v, v, indexing="ij")
    assert _agree(dangerous_speeds(pair, s1, s2), pair_d_min(pair, speed1=s1, speed2=s2), pair, speed1=s1, speed2=s2)
    c1, w2 = np.meshgrid(k, v, indexing="ij")
    assert _agree(dangerous_course_speed(pair, c1, w2), pair_d_min(pair, course1_deg=c1, speed2=w2), pair,
                  course1_deg=c1, speed2=w2)


@pytest.mark.parametrize("speeds", [(15, 20), (15, 15), (20, 15), (5, 40)])
def test_course_boundaries_lie_on_d_min(speeds):
    pair = Pair(75, 3 * NMI, 0, speeds[0] * KNOT, 0, speeds[1] * KNOT, NMI)
    curves = course_area_boundary(pair)
    assert curves and {c.side for c in curves} == {1, 2}
    for c in curves:
        d = pair_d_min(pair, course1_deg=c.x, course2_deg=c.y)
        np.testing.assert_allclose(d, NMI, rtol=ON_CURVE_REL)
        assert np.all((c.x >= 0) & (c.x < 360) & (c.y >= 0) & (c.y < 360))


@pytest.mark.parametrize("speeds", [(20, 15), (15, 20)])  # V1 > V2n and V1 < V2n
def test_course_speed_boundaries_lie_on_d_min(speeds):
    pair = Pair(90, 3 * NMI, 45, speeds[0] * KNOT, 315, speeds[1] * KNOT, NMI)
    curves = course_speed_boundary(pair)
    assert curves
    for c in curves:
        assert np.all(c.y >= 0)
        np.testing.assert_allclose(pair_d_min(pair, course1_deg=c.x, speed2=c.y), NMI, rtol=ON_CURVE_REL)


def test_speed_area_lines_and_condition_18():
    fig8 = Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)
    area = speed_area(fig8)
    assert area.bounded and 0 < area.k_lower < area.k_upper < math.inf
    for k in (area.k_lower, area.k_upper):  # each line V1 = k V2 is on the boundary
        assert float(pair_d_min(fig8, speed1=k * 10.0, speed2=10.0)) == pytest.approx(NMI, rel=1e-9)
    # equal speeds changed alike: the area is a cone through the origin
    grid = np.linspace(0.5, 15, 30)
    s1, s2 = np.meshgrid(grid, grid)
    np.testing.assert_array_equal(dangerous_speeds(fig8, s1, s2), dangerous_speeds(fig8, 0.37 * s1, 0.37 * s2))
    for k1, k2, word in ((0, 180, "counter"), (10, 10, "parallel")):
        a = speed_area(Pair(0, 3 * NMI, k1, 10.0, k2, 12.0, NMI))
        assert not a.bounded and word in a.reason


def test_lost_separation_makes_everything_dangerous():
    lost = Pair(0, 50.0, 0, 10.0, 90, 10.0, 100.0)
    assert dangerous_courses(lost, np.arange(0, 360, 10.0), 0.0).all()
    assert dangerous_speeds(lost, np.zeros(3), np.zeros(3)).all()
