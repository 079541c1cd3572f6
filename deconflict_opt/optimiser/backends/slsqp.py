"""scipy's SLSQP on the NLP's exact first derivatives: the screen of every discrete choice.

SLSQP keeps its own quasi-Newton (BFGS) Hessian and solves its QPs by least squares, so one solve
needs the values and first derivatives only (:attr:`.CompiledNLP.first_order`, a third of the cost of
the exact Hessian the other back-ends evaluate): on the two-UAV dynamic NLPs a solve takes tens of
milliseconds where IPOPT takes hundreds. Its points are not as exact as IPOPT's: the search polishes
the cheapest ones with the chosen method.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from ...status import Status
from . import BackendResult, NLPSolve



@dataclass(frozen=True)
class SlsqpOptions:
    """SLSQP's options.

    Attributes
    ----------
    ftol : float
        scipy's ``ftol``: the objective's (scaled, ~1) change at which it stops.
    maxiter : int
        scipy's ``maxiter``.
    constraint_margin : float
        SLSQP is given ``g <= ubg - constraint_margin`` (scaled units): it meets its constraints only to
        its own tolerance, and its points must be feasible on the model's check.
    """

    ftol: float = 1e-12
    maxiter: int = 300
    constraint_margin: float = 1e-9


OPTIONS = SlsqpOptions
STATUS = {0: Status.OPTIMAL, 9: Status.ITERATION_LIMIT}
"""SLSQP's exit mode -> library status; anything else (incompatible linearised constraints, a line
search that failed, ...) is a numerical error."""


def solve(problem: NLPSolve, options: SlsqpOptions = SlsqpOptions()) -> BackendResult:
    """One SLSQP solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx`` (multipliers are neither
    taken nor returned: SLSQP has no warm start of them)."""
    nlp, x0, p, lbx, ubx, ubg = problem.nlp, problem.x0, problem.p, problem.lbx, problem.ubx, problem.ubg
    margin = options.constraint_margin
    values, first_order = _Memo(nlp.values, p), _Memo(nlp.first_order, p)
    t = time.perf_counter()
    # values alone where SLSQP asks for values (its line search), derivatives where it asks for them
    result = minimize(lambda x: float(values(x)[0][0]), np.asarray(x0, dtype=float),
                      jac=lambda x: first_order(x)[1].ravel(), method="SLSQP", bounds=list(zip(lbx, ubx)),
                      options={"ftol": options.ftol, "maxiter": options.maxiter},
                      constraints=[{"type": "ineq", "fun": lambda x: ubg - margin - values(x)[1].ravel(),
                                    "jac": lambda x: -first_order(x)[3].reshape(nlp.n_constraints, len(x))}])
    elapsed = time.perf_counter() - t
    x = np.clip(result.x, lbx, ubx)
    # (no multipliers: scipy's layout of them varies by version, and the polish starts the exact method cold)
    return BackendResult(x, nlp.unscaled(float(result.fun), x, p), STATUS.get(int(result.status), Status.NUMERICAL_ERROR),
                         str(result.message), int(result.nit), elapsed, np.zeros(nlp.n_constraints), np.zeros(len(x)))


class _Memo:
    """A Function of ``(x, p)`` at fixed ``p``, its last result kept (SLSQP asks for the objective and the
    constraints, and for their derivatives, one after the other at the same point)."""

    def __init__(self, function, p) -> None:
        self.function, self.p, self.key, self.out = function, p, None, None

    def __call__(self, x):
        key = x.tobytes()
        if key != self.key:
            self.key, self.out = key, [np.asarray(o).ravel() for o in self.function(x, self.p)]
        return self.out
