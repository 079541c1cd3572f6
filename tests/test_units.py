"""Unit constants: the paper's miles and knots written in SI (docs/design.md, conventions)."""

from __future__ import annotations

import math

import pytest

import deconflict_opt
from deconflict_opt import units
from deconflict_opt.units import G0, KNOT, NMI

REL_TOL = 1e-15
"""A few ulps: derived values (3 * NMI, 15 * KNOT) differ from the exact decimal by rounding only."""


def test_nautical_mile_is_exactly_1852_metres():
    assert NMI == 1852.0
    assert isinstance(NMI, float)


def test_knot_is_one_nautical_mile_per_hour():
    assert KNOT == 1852.0 / 3600.0
    assert isinstance(KNOT, float)
    assert KNOT * 3600.0 == pytest.approx(NMI, rel=REL_TOL)


def test_standard_gravity():
    assert G0 == 9.80665


@pytest.mark.parametrize(
    ("expression", "expected_si"),
    [
        (lambda: 3 * NMI, 5556.0),
        (lambda: 1.0 * NMI, 1852.0),
        (lambda: 0.42 * NMI, 777.84),
        (lambda: 15 * KNOT, 15 * 1852 / 3600),  # 7.7166... m/s
        (lambda: 20 * KNOT, 185.2 / 18.0),
        (lambda: 25 * KNOT, 12.861111111111111),
        (lambda: 36 * KNOT, 18.52),
    ],
)
def test_paper_examples_written_in_si(expression, expected_si):
    assert expression() == pytest.approx(expected_si, rel=REL_TOL)


def test_three_miles_is_exactly_5556_metres():
    # The module's own doctest value; integers times 1852.0 are exact.
    assert 3 * NMI == 5556.0


def test_knot_times_hour_is_distance():
    # A UAV at 15 kn covers 15 nautical miles in one hour.
    assert 15 * KNOT * 3600.0 == pytest.approx(15 * NMI, rel=REL_TOL)


def test_constants_reexported_from_package():
    assert deconflict_opt.NMI is units.NMI
    assert deconflict_opt.KNOT is units.KNOT


def test_constants_are_finite_and_positive():
    for value in (NMI, KNOT, G0):
        assert math.isfinite(value) and value > 0.0
