"""IPOPT through CasADi's ``nlpsol``."""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from ...options import OWN_RULES, SolverOptions
from ...status import Status
from . import BackendResult, NLPSolve

OPTIONS = SolverOptions
"""IPOPT's options: the tolerance and iteration limit (the rest are :data:`..formulation.IPOPT_DEFAULTS`)."""

STATUS = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.OPTIMAL,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Maximum_CpuTime_Exceeded": Status.ITERATION_LIMIT,
}
"""IPOPT return status -> library status; anything else is a numerical error."""


def solve(problem: NLPSolve, options: SolverOptions = OWN_RULES) -> BackendResult:
    """One IPOPT solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx``.

    A warm start (multipliers given) that does not end optimal is tried again cold from x0: at a
    previous optimum a hair outside a constraint, the warm barrier can call the problem infeasible
    where the cold one converges at once. When the adaptive barrier runs out of iterations, a last
    try from x0 with a small fixed (monotone) barrier. ``options``: IPOPT's tolerance and iteration limit, when not its defaults."""
    nlp, x0, p, lbx, ubx, ubg = problem.nlp, problem.x0, problem.p, problem.lbx, problem.ubx, problem.ubg
    lam_g0, lam_x0 = problem.lam_g0, problem.lam_x0
    tries: dict[str, BackendResult] = {}
    if lam_g0 is not None and lam_x0 is not None:
        tries["warm start"] = _run(nlp.ipopt(True, options=options), nlp, x0, p, lbx, ubx, ubg, lam_g0, lam_x0)
    if not tries or tries["warm start"].status is not Status.OPTIMAL:
        tries["adaptive barrier"] = _run(nlp.ipopt(False, options=options), nlp, x0, p, lbx, ubx, ubg, None, None)
        if tries["adaptive barrier"].status is Status.ITERATION_LIMIT:
            tries["monotone"] = _run(nlp.ipopt(False, monotone=True, options=options), nlp, x0, p, lbx, ubx, ubg, None, None)
    return _combined(tries)


def _combined(tries: dict[str, BackendResult]) -> BackendResult:
    """The last try, with the iterations and time of all and each one's words."""
    last = list(tries.values())[-1]
    if len(tries) == 1:
        return last
    return dataclasses.replace(last, iterations=sum(t.iterations for t in tries.values()),
                               solve_time=sum(t.solve_time for t in tries.values()),
                               reason="; ".join(f"{name}: {t.reason}" for name, t in tries.items()))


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
