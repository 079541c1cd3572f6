"""The independent reference of the dynamic optimiser, in small: solve is no dearer than warm-started solves."""

from __future__ import annotations

import pytest

from validation import dynamic_reference as ref

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)

VARIANT_SEEDS = (2, 8, 14, 20)
"""Two 'paper' UAVs each (the quickest of the campaign's cases), one per permission variant: as generated,
first UAV speed-only, first UAV turn-only, last UAV non-cooperative."""
SEEDS = VARIANT_SEEDS[1:]
"""The restricted ones are solved (about 20-70 s each on a loaded machine; seed 2 pays the most NLP builds)."""


def test_variants_restrict_the_permissions_by_block_of_seeds():
    assert [ref.variant(s) for s in VARIANT_SEEDS] == list(ref.VARIANTS)
    first, last = ref.case_encounter(8).uavs[0], ref.case_encounter(20).uavs[-1]
    assert (first.can_turn, first.can_change_speed) == (False, True)
    assert (last.can_turn, last.can_change_speed) == (False, False)
    kept = ref.instantaneous(ref.case_encounter(14)).uavs[0]
    assert kept.vehicle.name == "ideal" and (kept.can_turn, kept.can_change_speed) == (True, False)


@pytest.mark.parametrize("seed", SEEDS)
def test_solve_is_no_dearer_than_the_reference(seed):
    for case in ref.run(seed, count=1):
        assert case.n == 2 and case.vehicle == "paper"
        assert case.passed, (case.method, case.solved, case.reference)
