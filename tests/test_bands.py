"""Conflict bands against dense sampling with an independent closest-approach formula."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict_opt import NMI, KNOT, InvalidInputError, Pair
from deconflict_opt.angles import FULL_CIRCLE, arcs_contain, wrap_deg
from deconflict_opt.analytic import course_bands, speed_bands
from independent import pair_d_min

EDGE_DEG = 0.01   # samples this close to a band edge are not compared (the edge itself is checked exactly)
EDGE_REL = 1e-9   # d_cpa at an exact band edge equals d_min to this relative error

pairs = st.builds(Pair, st.floats(0, 360), st.floats(1.01, 8.0), st.floats(0, 360), st.floats(0.05, 3.0),
                  st.floats(0, 360), st.floats(0.05, 3.0), st.just(1.0))


ILL_CONDITIONED = 1e-6  # |v1 - v2| below this times V1 + V2: D_min's rounding error exceeds EDGE_REL


def _ill_conditioned(pair, **motion):
    """Relative velocity (almost) zero: D_min depends on the rounding of a vanishing vector."""
    m = {"course1_deg": pair.course1_deg, "speed1": pair.speed1, "course2_deg": pair.course2_deg,
         "speed2": pair.speed2, **motion}
    k1, k2 = math.radians(m["course1_deg"]), math.radians(m["course2_deg"])
    w = math.hypot(m["speed1"] * math.sin(k1) - m["speed2"] * math.sin(k2),
                   m["speed1"] * math.cos(k1) - m["speed2"] * math.cos(k2))
    return w <= ILL_CONDITIONED * (m["speed1"] + m["speed2"])


def _course_field(uav):
    return "course1_deg" if uav == 1 else "course2_deg"


@given(pairs, st.sampled_from([1, 2]))
@settings(max_examples=200, deadline=None)
def test_course_bands_agree_with_dense_sampling(pair, uav):
    bands = course_bands(pair, uav)
    k = np.arange(0, 360, 0.05)
    danger = pair_d_min(pair, **{_course_field(uav): k}) < 1.0
    edges = np.array([e for arc in bands for e in arc if arc != FULL_CIRCLE[0]])
    far = np.ones_like(k, dtype=bool) if edges.size == 0 else \
        np.min(np.abs(wrap_deg(k[:, None] - edges[None, :] + 180) - 180), axis=1) > EDGE_DEG
    assert np.array_equal(arcs_contain(bands, k)[far], danger[far])
    for e in edges:
        # at equal speeds a band may end where the courses coincide: the relative velocity vanishes
        # there and D_min jumps (no value to compare, the edge position is the check)
        d = float(pair_d_min(pair, **{_course_field(uav): e}))
        assert _ill_conditioned(pair, **{_course_field(uav): e}) or d == pytest.approx(1.0, rel=EDGE_REL)


@given(pairs, st.sampled_from([1, 2]))
@settings(max_examples=200, deadline=None)
def test_speed_bands_agree_with_dense_sampling(pair, uav):
    top = 10.0
    bands = speed_bands(pair, uav, (0.0, top))
    v = np.linspace(0, top, 20001)
    field = "speed1" if uav == 1 else "speed2"
    danger = pair_d_min(pair, **{field: v}) < 1.0
    inside = np.zeros_like(danger)
    for lo, hi in bands:
        inside |= (v >= lo) & (v <= hi)
    edges = [e for band in bands for e in band if 0.0 < e < top]
    far = np.all([np.abs(v - e) > 1e-3 for e in edges], axis=0) if edges else np.ones_like(danger)
    assert np.array_equal(inside[far], danger[far])
    for e in edges:  # in trail, a band may end where the speeds match (relative velocity ~ zero)
        assert _ill_conditioned(pair, **{field: e}) or \
            float(pair_d_min(pair, **{field: e})) == pytest.approx(1.0, rel=EDGE_REL)


def test_figure7_bands_and_rotation_invariance():
    p = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)
    base = course_bands(p, 1)
    assert len(base) == 1 and arcs_contain(base, 45.0)
    turned = Pair(90 + 40, 3 * NMI, 45 + 40, 15 * KNOT, 315 + 40, 20 * KNOT, NMI)
    for (lo, hi), (lo2, hi2) in zip(base, course_bands(turned, 1)):
        assert wrap_deg(lo2 - lo) == pytest.approx(40.0) and wrap_deg(hi2 - hi) == pytest.approx(40.0)


def test_unbounded_speed_band_and_stationary_uav():
    # UAV 2 crossing ahead (collision at t = 100 s): UAV 1 dangerous only in a speed window
    p = Pair(45, 1000.0 * math.sqrt(2), 0, 10.0, 270, 10.0, 100.0)
    (lo, hi), = speed_bands(p, 1)
    assert 0 < lo < 10.0 < hi < math.inf
    # head-on, UAV 2 flying at UAV 1: every positive speed of UAV 1 is dangerous, and so is 0
    head_on = Pair(0, 1000.0, 0, 10.0, 180, 10.0, 100.0)
    assert speed_bands(head_on, 1) == ((0.0, math.inf),)
    hover = Pair(0, 1000.0, 0, 0.0, 180, 10.0, 100.0)
    assert course_bands(hover, 1) == FULL_CIRCLE


def test_lost_separation_bands_cover_everything():
    p = Pair(0, 50.0, 0, 10.0, 90, 10.0, 100.0)
    assert course_bands(p) == FULL_CIRCLE and speed_bands(p, 2, (1.0, 5.0)) == ((1.0, 5.0),)


@pytest.mark.parametrize("bad", [dict(uav=3), dict(uav="1")])
def test_bad_uav(bad):
    with pytest.raises(InvalidInputError, match="uav"):
        course_bands(Pair(0, 1000.0, 0, 10.0, 90, 10.0, 100.0), **bad)


@pytest.mark.parametrize("rng", [(-1.0, 5.0), (5.0, 1.0), (0.0, float("nan"))])
def test_bad_speed_range(rng):
    with pytest.raises(InvalidInputError, match="speed_range"):
        speed_bands(Pair(0, 1000.0, 0, 10.0, 90, 10.0, 100.0), 1, rng)
