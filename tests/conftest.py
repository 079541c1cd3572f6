"""Session-wide test set-up."""

from __future__ import annotations

import os

import pytest

from deconflict_opt.optimiser import nlp_cache


@pytest.fixture(scope="session", autouse=True)
def nlp_cache_dir(tmp_path_factory):
    """One temporary NLP cache for the whole session (:mod:`deconflict_opt.optimiser.nlp_cache`): the tests never
    read or fill the user's cache, and the subprocesses they start (the CLI, notebooks, process pools)
    load the structures an earlier test built instead of building them again. A session started with
    the cache disabled (``DECONFLICT_OPT_CACHE_DIR=off``) runs without one."""
    if os.environ.get(nlp_cache.ENV, "x").strip().lower() in nlp_cache.DISABLED:
        yield None
        return
    folder = tmp_path_factory.mktemp("nlp_cache")
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv(nlp_cache.ENV, str(folder))
        yield folder
