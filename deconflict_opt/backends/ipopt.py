"""IPOPT through CasADi's ``nlpsol``."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ..formulation import InstantaneousNLP
from ..status import Status
from . import BackendResult

STATUS = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.OPTIMAL,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
}
"""IPOPT return status -> library status; anything else is a numerical error."""


def solve(nlp: InstantaneousNLP, x0, p, lbx, ubx, ubg, lam_g0=None, lam_x0=None) -> BackendResult:
    """One IPOPT solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx``; when the adaptive
    barrier runs out of iterations, a second try from x0 with a small fixed (monotone) barrier."""
    warm = lam_g0 is not None and lam_x0 is not None
    first = _run(nlp.ipopt(warm), nlp, x0, p, lbx, ubx, ubg, lam_g0 if warm else None, lam_x0 if warm else None)
    if first.status is not Status.ITERATION_LIMIT:
        return first
    second = _run(nlp.ipopt(False, monotone=True), nlp, x0, p, lbx, ubx, ubg, None, None)
    return dataclasses.replace(second, iterations=first.iterations + second.iterations,
                               solve_time=first.solve_time + second.solve_time,
                               reason=f"adaptive barrier: {first.reason}; monotone: {second.reason}")


def _run(solver, nlp, x0, p, lbx, ubx, ubg, lam_g0, lam_x0) -> BackendResult:
    args = dict(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=ubg)
    if lam_g0 is not None:
        args.update(lam_g0=lam_g0, lam_x0=lam_x0)
    t = time.perf_counter()
    out = solver(**args)
    elapsed = time.perf_counter() - t
    stats = solver.stats()
    code = stats.get("return_status", "unknown")
    x = np.array(out["x"]).reshape(-1)
    return BackendResult(x, nlp.unscaled(float(out["f"]), x, p), STATUS.get(code, Status.NUMERICAL_ERROR),
                         code, int(stats.get("iter_count", 0)), elapsed, np.array(out["lam_g"]).reshape(-1),
                         np.array(out["lam_x"]).reshape(-1))
