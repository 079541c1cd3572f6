"""The dynamic model's validation campaigns, in small: random encounters and the paper's column."""

from __future__ import annotations

from deconflict_opt import Status, Vehicle, solve
from validation import column, dynamic


def test_random_dynamic_encounters_pass_every_check():
    """Optimal answers are flown clear and cost at least the instantaneous optimum, and IPOPT and SQP
    agree to 1e-6 (as in all of the campaign's 1000 encounters)."""
    cases = dynamic.campaign(6, first_seed=100)  # every vehicle model, 2 and 3 UAVs
    assert {(c.model, c.n) for c in cases} == {(m, n) for m in dynamic.SCALES for n in (2, 3)}
    for case in cases:
        assert case.status["ipopt"] is Status.OPTIMAL
        assert not case.problems(), (case.seed, case.problems())


def test_column_with_a_crossing_uav_is_resolved_and_flown_clear():
    enc = column.scenarios(Vehicle.load("paper"))["column + crossing UAV"]
    res = solve(enc)
    assert res.status is Status.OPTIMAL
    check = res.verify()
    assert check.ok and check.min_separation >= enc.d_min * (1 - 1e-4)
