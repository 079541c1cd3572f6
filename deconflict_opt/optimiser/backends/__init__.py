"""Solver back-ends of the optimiser: one module each, one problem object in (:class:`NLPSolve`), one
result type and status vocabulary out (:class:`BackendResult`), each with its options dataclass.

The registry (:func:`backend`) names them: ``"ipopt"`` (:class:`~deconflict_opt.options.SolverOptions`),
``"sqp"`` (:class:`.sqp.SqpOptions`), ``"sqpmethod"`` (:class:`~deconflict_opt.options.SolverOptions`) and
``"slsqp"`` (:class:`.slsqp.SlsqpOptions`); a module is imported when its back-end is first asked for
(qpsolvers takes a while to import).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...errors import InvalidInputError
from ...status import Status

NAMES = ("ipopt", "sqp", "sqpmethod", "slsqp")
"""The registered back-ends, each a module of this package with ``solve(problem, options)`` and ``OPTIONS``
(its options dataclass)."""


@dataclass(frozen=True)
class NLPSolve:
    """One solve asked of a back-end: ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx`` from ``x0``.

    Attributes
    ----------
    nlp : CompiledNLP
        The compiled functions (:mod:`..formulation`).
    x0, p, lbx, ubx : ndarray
        Start, parameters and bounds (the solver's scaled variables).
    ubg : float or ndarray
        Upper bound of the constraints.
    lam_g0, lam_x0 : ndarray or None
        Multipliers of a previous solution (a warm start), when the back-end takes them.
    hessian0 : ndarray or None
        The SQP method's last Hessian of a previous solution (its own warm start).
    """

    nlp: Any
    x0: np.ndarray
    p: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    ubg: float | np.ndarray = 0.0
    lam_g0: np.ndarray | None = None
    lam_x0: np.ndarray | None = None
    hessian0: np.ndarray | None = None


@dataclass(frozen=True)
class Backend:
    """A registered back-end: its name, its solve and its options' type."""

    name: str
    solve: Callable[..., BackendResult]
    options: type

    def __call__(self, problem: NLPSolve, options=None) -> BackendResult:
        return self.solve(problem, self.options() if options is None else options)


def backend(name: str) -> Backend:
    """The back-end registered under ``name`` (one of :data:`NAMES`)."""
    if name not in NAMES:
        raise InvalidInputError(f"back-end must be one of {list(NAMES)}, got {name!r}")
    module = importlib.import_module(f".{name}", __name__)
    return Backend(name, module.solve, module.OPTIONS)


@dataclass(frozen=True)
class BackendResult:
    """What a back-end returns for one NLP solve.

    Attributes
    ----------
    x : ndarray
        Decision vector found.
    objective : float
    status : Status
        Translated from the back-end's own codes.
    reason : str
        The back-end's own words (its return status).
    iterations : int
    solve_time : float
        Seconds of this solve.
    lam_g, lam_x : ndarray
        Multipliers of the constraints and of the bounds (for warm starts).
    hessian : ndarray or None
        The SQP method's last Hessian of the Lagrangian (for its warm starts); None from the others.
    """

    x: np.ndarray
    objective: float
    status: Status
    reason: str
    iterations: int
    solve_time: float
    lam_g: np.ndarray
    lam_x: np.ndarray
    hessian: np.ndarray | None = None
