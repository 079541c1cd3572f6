"""The exhaustive reference of the dynamic optimiser, in small: every combination, and solve no dearer."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from deconflict_opt import Limits, Weights
from deconflict_opt.optimiser.dynamic.model import DynamicModel
from deconflict_opt.optimiser.problem import Problem
from validation import dynamic_exhaustive as ex
from validation.dynamic_reference import case_encounter

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)

SEEDS = (14, 20)
"""Two 'paper' UAVs, the first turn-only and the last non-cooperative (few combinations: quick)."""
CHEAPER_TWO_CHANGES_AWAY = {36: 0.0158928699963, 58: 0.00747028125606}
"""Encounters whose exhaustive reference (verified) the refinements missed by ×1.41 and ×1.57, both methods: its
combination is two changes from their best answer's, or another local optimum of it (the screen reaches it)."""


def model_of(seed: int) -> DynamicModel:
    return DynamicModel(Problem(case_encounter(seed), Weights(), Limits()), Weights())


@pytest.mark.parametrize("seed", [3, 10, 14])
def test_every_combination_is_listed_once(seed):
    model = model_of(seed)
    every = ex.choices(model)
    counts = [len(model.course_intervals(i) or (None,)) * len(model.speed_laws(i)) for i in range(model.n)]
    assert len(every) == 2 ** len(model.problem.structure.rows) * math.prod(counts)
    assert len(set(every)) == len(every)


@pytest.mark.parametrize("seed", [3, 10])
def test_starts_lie_in_their_combination(seed):
    model = model_of(seed)
    rng = np.random.default_rng(0)
    for choice, draw in itertools.product(ex.choices(model)[::7], (None, rng)):
        theta, speed = ex.start_motion(model, choice, draw)
        for i, (interval, law) in enumerate(zip(choice.intervals, choice.laws)):
            lo, hi = ex.law_range(model, i, law)
            assert lo <= speed[i] <= hi
            if interval is None:
                assert theta[i] == 0.0
            else:
                assert interval[0] <= theta[i] <= interval[1]
                assert (theta[i] < 0.0) == (interval[1] <= 0.0 and interval[0] < 0.0)  # the direction's sign


@pytest.mark.parametrize("seed", SEEDS)
def test_solve_is_no_dearer_than_the_exhaustive_reference(seed):
    for case in ex.run(seed, count=1):
        assert case.reference.best is not None and case.reference.counted > 0
        assert case.passed, (case.method, case.solved, case.reference.best)


@pytest.mark.parametrize("seed", sorted(CHEAPER_TWO_CHANGES_AWAY))
def test_solve_reaches_the_cheaper_combination_the_reference_found(seed):
    cases = ex.run(seed, count=1)
    assert cases[0].reference.best.objective == pytest.approx(CHEAPER_TWO_CHANGES_AWAY[seed], rel=1e-6)
    assert all(case.passed for case in cases), [(c.method, c.solved.objective) for c in cases]
