"""A solve's budget: a request to stop and a time limit cut the search short with its best answer so far."""

from __future__ import annotations

import pytest

from deconflict_opt import InvalidInputError, InvalidTypeError, Limits, Status, solve
from deconflict_opt.budget import Progress
from validation.circle import circle

LIMITS = Limits(max_course_change_deg=30.0)


def _stop_after(solves: int):
    """``should_stop`` that says stop once ``solves`` NLP solves were started."""
    asked = []

    def should_stop() -> bool:
        asked.append(None)
        return len(asked) > solves
    return should_stop


def test_progress_is_told_after_every_solve():
    seen: list[Progress] = []
    res = solve(circle(5), limits=LIMITS, progress=seen.append)
    assert res.status is Status.OPTIMAL
    assert [p.solves for p in seen] == list(range(1, len(res.alternatives) + 1))
    assert [p.last for p in seen] == [a.label for a in res.alternatives]
    assert seen[-1].best_objective == pytest.approx(res.objective, rel=1e-12)
    assert all(b.elapsed >= a.elapsed for a, b in zip(seen, seen[1:]))


@pytest.mark.parametrize("solves", [1, 2])
def test_a_request_to_stop_returns_the_best_of_the_solves_done(solves):
    full = solve(circle(5), limits=LIMITS)
    assert len(full.alternatives) > solves + 1
    res = solve(circle(5), limits=LIMITS, should_stop=_stop_after(solves))
    assert res.status is Status.INTERRUPTED
    assert "cut short by a request to stop" in res.reason
    done = full.alternatives[:solves]  # (the search is deterministic: the same solves in the same order)
    assert [a.label for a in res.alternatives] == [a.label for a in done]
    optimal = [a.objective for a in done if a.status is Status.OPTIMAL]
    assert optimal, "the first solves of this encounter give an answer"
    assert res.objective == pytest.approx(min(optimal), rel=1e-12)
    assert res.verify().ok


def test_a_time_limit_before_any_solve_returns_the_programme_and_says_so():
    enc = circle(5)
    res = solve(enc, limits=LIMITS, time_limit=1e-9)
    assert res.status is Status.TIME_LIMIT
    assert "time limit of 1e-09 s" in res.reason and "no answer yet" in res.reason
    assert [m.course_deg for m in res.manoeuvres] == pytest.approx([u.course_deg for u in enc.uavs])
    assert not res.status.solved


@pytest.mark.parametrize("field, value, error", [("time_limit", -1.0, InvalidInputError),
                                                 ("time_limit", 0.0, InvalidInputError),
                                                 ("time_limit", "soon", InvalidTypeError),
                                                 ("progress", 3, InvalidTypeError),
                                                 ("should_stop", "yes", InvalidTypeError)])
def test_bad_budget_arguments_are_refused_naming_the_field(field, value, error):
    with pytest.raises(error, match=field):
        solve(circle(3), **{field: value})
