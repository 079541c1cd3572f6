"""The paper's validation table is part of the suite: every row's check must pass."""

import pytest

from validation import paper

TABLE = paper.rows()


@pytest.mark.parametrize("row", TABLE, ids=[r.item for r in TABLE])
def test_row(row):
    assert row.ok, f"{row.item}: paper {row.paper}, computed {row.computed} ({row.note})"


def test_table_covers_figures_and_errata():
    items = " ".join(r.item for r in TABLE)
    for fig in ("Fig. 3", "Fig. 5", "Fig. 6", "Fig. 7", "Fig. 8", "Fig. 9", "Fig. 10"):
        assert fig in items
    for eq in ("(6)", "(31)", "(43)", "(54)", "(57)", "(62)", "(11)"):
        assert eq in items


def test_main_prints_the_table(capsys):
    assert paper.main() == 0
    out = capsys.readouterr().out
    assert "Fig. 7: nearest safe courses" in out and "0 failed" in out
