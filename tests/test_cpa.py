"""Closest approach and the situational-disturbance matrix against first principles."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from deconflict_opt import KNOT, NMI, Encounter, InvalidInputError, Pair, Vehicle
from deconflict_opt.analytic import cpa
from deconflict_opt.analytic import (closest_approach, closest_approach_arrays, closest_approach_many,
                                     disturbance_matrix, pairwise_closest_approach)
from independent import d_min_of, pair_d_min

REL = 1e-12  # same formula in a different arrangement: agreement to rounding

angles = st.floats(0, 360, allow_nan=False)
speeds = st.floats(0, 50, allow_nan=False)


def test_paper_figure7_and_figure8_closest_approach():
    fig7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)
    fig8 = Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)
    assert closest_approach(fig7).distance / NMI == pytest.approx(0.42, abs=0.005)  # paper: 0.42 mi
    assert closest_approach(fig8).distance / NMI == pytest.approx(0.23, abs=0.005)  # paper: 0.23 mi
    assert closest_approach(fig7).approaching


def test_zero_relative_velocity_keeps_distance():
    cpa = closest_approach(Pair(30, 500.0, 80, 10.0, 80, 10.0, 100.0))
    assert cpa.distance == pytest.approx(500.0, rel=REL) and cpa.time == 0.0 and not cpa.approaching


def test_receding_pair_is_closest_now():
    cpa = closest_approach(Pair(0, 500.0, 180, 10.0, 0, 10.0, 100.0))
    assert cpa.distance == pytest.approx(500.0) and cpa.time == 0.0


@given(angles, st.floats(0, 1e4), angles, speeds, angles, speeds)
@settings(max_examples=300, deadline=None)
def test_scalar_matches_first_principles_and_time_is_the_minimiser(a, d, k1, v1, k2, v2):
    p = Pair(a, d, k1, v1, k2, v2, 1.0)
    cpa = closest_approach(p)
    # absolute scale: the initial distance (a collision course has D_min = 0 up to rounding of D)
    assert cpa.distance == pytest.approx(float(pair_d_min(p)), rel=1e-9, abs=1e-11 * (1 + d))
    rx, ry, ux, uy = p.relative_state()
    ts = cpa.time + np.linspace(-5, 5, 11)
    ts = ts[ts >= 0]
    dist = np.hypot(rx + ux * ts, ry + uy * ts)
    assert np.all(dist >= cpa.distance - 1e-9 * (1 + d))


def test_arrays_and_many_agree_with_scalar():
    rng = np.random.default_rng(3)
    n = 40000  # more than one chunk
    cols = [rng.uniform(0, 360, n), rng.uniform(0, 5000, n), rng.uniform(0, 360, n), rng.uniform(0, 30, n),
            rng.uniform(0, 360, n), rng.uniform(0, 30, n)]
    d, t = closest_approach_many(*cols)
    np.testing.assert_allclose(d, d_min_of(*cols), rtol=1e-9, atol=1e-9)
    assert np.all(t >= 0)
    d2, _ = closest_approach_arrays(np.zeros((2, 3)), 1.0, 0.0, 0.0)  # broadcasting, zero velocity
    assert d2.shape == (2, 3) and np.all(d2 == 1.0)


def _three_uavs():
    v = Vehicle.ideal()
    from deconflict_opt import UAV
    return Encounter((UAV("A", 0, 0, 90, 10, v), UAV("B", 2000, 0, 270, 10, v),
                      UAV("C", 1000, -3000, 0, 5, v)), d_min=300.0)


def test_disturbance_matrix_matches_pairs():
    enc = _three_uavs()
    m = disturbance_matrix(enc)
    assert m.names == ("A", "B", "C")
    np.testing.assert_array_equal(m.distance, m.distance.T)
    assert np.all(np.isinf(np.diag(m.distance)))
    for i in range(3):
        for j in range(3):
            if i != j:
                assert m.distance[i, j] == pytest.approx(closest_approach(enc.pair(i, j)).distance, rel=1e-9)
                assert m.time[i, j] == pytest.approx(closest_approach(enc.pair(i, j)).time, rel=1e-9)
    assert m.dangerous[0, 1] and m.level[0, 1] == pytest.approx(1.0)  # head-on collision course
    assert m.conflicts()[0][:2] == ("A", "B")
    assert np.all((m.level >= 0) & (m.level <= 1))


def test_pairwise_large_blocks_match_naive():
    rng = np.random.default_rng(5)
    n = 300
    x, y, vx, vy = (rng.normal(size=n) * s for s in (1000, 1000, 10, 10))
    d, t = pairwise_closest_approach(x, y, vx, vy)
    np.testing.assert_array_equal(d, d.T)
    np.testing.assert_array_equal(t, t.T)
    i, j = 17, 251
    ref = d_min_of(math.degrees(math.atan2(x[j] - x[i], y[j] - y[i])), math.hypot(x[j] - x[i], y[j] - y[i]),
                   math.degrees(math.atan2(vx[i], vy[i])), math.hypot(vx[i], vy[i]),
                   math.degrees(math.atan2(vx[j], vy[j])), math.hypot(vx[j], vy[j]))
    assert d[i, j] == pytest.approx(float(ref), rel=1e-9)


@pytest.mark.parametrize("n", [2, 3, 7, 90])
def test_pairwise_few_uavs_in_one_square_block_equal_the_triangle_blocks(n, monkeypatch):
    rng = np.random.default_rng(n)
    x, y, vx, vy = (rng.normal(size=n) * s for s in (1000, 1000, 10, 10))
    vx[1], vy[1] = vx[0], vy[0]  # a pair with zero relative velocity
    square = pairwise_closest_approach(x, y, vx, vy)
    monkeypatch.setattr(cpa, "CHUNK", 1)  # row by row through the upper triangle, mirrored
    for got, expected in zip(square, pairwise_closest_approach(x, y, vx, vy)):
        np.testing.assert_array_equal(got, expected)


def test_pairwise_reuses_buffers_and_checks_them():
    rng = np.random.default_rng(6)
    x, y, vx, vy = (rng.normal(size=50) for _ in range(4))
    buffers = (np.full((50, 50), -1.0), np.full((50, 50), -1.0))
    d, t = pairwise_closest_approach(x, y, vx, vy, out=buffers)
    assert d is buffers[0] and t is buffers[1]
    ref_d, ref_t = pairwise_closest_approach(x, y, vx, vy)
    np.testing.assert_array_equal(d, ref_d)
    np.testing.assert_array_equal(t, ref_t)
    with pytest.raises(InvalidInputError, match="out distance"):
        pairwise_closest_approach(x, y, vx, vy, out=(np.empty((3, 3)), np.empty((50, 50))))
