"""The dynamic model's validation campaigns, in small: random encounters and the paper's column."""

from __future__ import annotations

import pytest

from deconflict_opt import Status, Vehicle, solve
from validation import column, dynamic

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)


def test_random_dynamic_encounters_pass_every_check():
    """Optimal answers are flown clear and cost at least the instantaneous optimum. (IPOPT and SQP
    agreeing is not asked: under the search's budget of refinements each may stop at another choice's
    optimum, and two of our methods agreeing is no evidence of optimality; the reference campaign,
    ``tests/test_validation_dynamic_reference.py``, checks each against a search it did not run.)"""
    cases = dynamic.campaign(6, first_seed=100)  # every vehicle model, 2 and 3 UAVs
    assert {(c.model, c.n) for c in cases} == {(m, n) for m in dynamic.SCALES for n in (2, 3)}
    for case in cases:
        assert case.status["ipopt"] is Status.OPTIMAL
        assert not case.problems(agreement=False), (case.seed, case.problems(agreement=False))


def test_column_with_a_crossing_uav_is_resolved_and_flown_clear():
    enc = column.scenarios(Vehicle.load("paper"))["column + crossing UAV"]
    res = solve(enc)
    assert res.status is Status.OPTIMAL
    check = res.verify()
    assert check.ok and check.min_separation >= enc.d_min * (1 - 1e-4)
