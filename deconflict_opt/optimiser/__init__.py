"""The optimiser: ``solve(encounter)`` chooses the coordinated manoeuvre as a nonlinear program.

Describe → solve → result. The modules, from the entry point inwards:

- :mod:`.solver` — :func:`solve` and :class:`Method`: checks the input, sets up the search, builds the
  :class:`~deconflict_opt.resolution.Resolution` (:mod:`.resolutions`).
- :mod:`.problem` — one encounter in the NLP's terms (parameters, bounds, course windows, passing sides,
  the closest-approach checks).
- :mod:`.starts` — starts of the search: the analytic method's nearest safe points and a user's guess.
- :mod:`.search` — the search over the discrete choices (passing side per pair, turn direction and course
  window per UAV, speed law per UAV): one NLP solve per choice and start, every answer checked, the
  cheapest kept; :class:`.DynamicSearch` adds the dynamic model's refinements and its screen.
- :mod:`.formulation` — the instantaneous NLP and what every compiled NLP shares; :mod:`.dynamic` —
  the dynamic NLP (:mod:`.dynamic.formulation`) and the model that sets it up and reads it
  (:mod:`.dynamic.model`); :mod:`.closest_search` — compiled closest-approach searches.
- :mod:`.backends` — the solvers (IPOPT, our SQP, CasADi's sqpmethod, SciPy's SLSQP), one result type.
- :mod:`.nlp_cache` — compiled NLPs kept across processes.

``solve`` and ``Method`` are imported lazily, so that the models can be imported without the search.
"""

from __future__ import annotations

import importlib

_EXPORTS = {"solve": "solver", "Method": "solver"}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'deconflict_opt.optimiser' has no attribute {name!r}")
    return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
