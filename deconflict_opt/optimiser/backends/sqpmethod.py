"""CasADi's own SQP (``sqpmethod``) with its active-set QP solver ``qrqp``: the fast re-planning path.

For the tiny dense NLPs of a few UAVs, an active-set QP inside CasADi avoids both IPOPT's fixed
cost and the Python round trips of the qpsolvers-based SQP (measured 0.11 ms against 2.6 ms for
IPOPT on the paper's Figure 7 course problem, evaluated through its buffer: see
:class:`~deconflict_opt.formulation.Buffered`).
"""

from __future__ import annotations

import time

import numpy as np

from ..formulation import InstantaneousNLP
from ...options import OWN_RULES, SolverOptions
from ...status import Status
from . import BackendResult, NLPSolve

STATUS = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Maximum_Iterations_Exceeded": Status.ITERATION_LIMIT,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
}
"""sqpmethod return status -> library status; anything else is a numerical error."""
KKT_TOL = 1e-8    # stationarity residual, relative to 1 + |∇f|
FEAS_TOL = 1e-9   # constraint violation, m/s


OPTIONS = SolverOptions
"""sqpmethod's options: the tolerance and iteration limit."""


def solve(problem: NLPSolve, options: SolverOptions = OWN_RULES) -> BackendResult:
    """One ``sqpmethod`` solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx``."""
    nlp, x0, p, lbx, ubx, ubg = problem.nlp, problem.x0, problem.p, problem.lbx, problem.ubx, problem.ubg
    lam_g0, lam_x0 = problem.lam_g0, problem.lam_x0
    solver = nlp.sqpmethod(options)
    t = time.perf_counter()
    try:
        x, f, _, lam_x, lam_g, _ = solver(x0, p, lbx, ubx, -np.inf, ubg, 0.0 if lam_x0 is None else lam_x0,
                                          0.0 if lam_g0 is None else lam_g0)
    except RuntimeError as exc:  # qrqp gives up on some degenerate QPs by raising
        return BackendResult(np.asarray(x0, dtype=float), float(nlp.objective(x0, p)), Status.NUMERICAL_ERROR,
                             f"sqpmethod failed: {exc}".splitlines()[0], 0, time.perf_counter() - t,
                             np.zeros(nlp.n_constraints), np.zeros(len(x0)))
    elapsed = time.perf_counter() - t
    stats = solver.stats()
    code = stats.get("return_status", "unknown")
    x, lam_g, lam_x = x.ravel(), lam_g.ravel(), lam_x.ravel()
    status = STATUS.get(code, Status.NUMERICAL_ERROR)
    if code == "Search_Direction_Becomes_Too_Small" and _kkt(nlp, x, p, ubg, lbx, ubx):
        status = Status.OPTIMAL  # it stops this way when started at the optimum: the KKT check decides
    return BackendResult(x, nlp.unscaled(float(f.ravel()[0]), x, p), status, code, int(stats.get("iter_count", 0)),
                         elapsed, lam_g, lam_x)


def _kkt(nlp: InstantaneousNLP, x, p, ubg, lbx, ubx) -> bool:
    """First-order optimality of ``x``, multipliers fitted by non-negative least squares on the active set.

    (The solver's own multipliers are not computed when it stops at its first iterate.)
    """
    from scipy.optimize import nnls

    _, grad, g, jac, _ = nlp.derivatives(x, p, np.zeros(nlp.n_constraints))
    grad, g = grad.ravel(), g.ravel()
    if float(np.max(g - ubg, initial=0.0)) > FEAS_TOL:
        return False
    jac = jac.reshape(g.size, x.size)
    eye = np.eye(x.size)
    columns = [jac[i] for i in np.flatnonzero(g >= ubg - FEAS_TOL)]
    columns += [-eye[i] for i in np.flatnonzero(x <= lbx + 1e-12)] + [eye[i] for i in np.flatnonzero(x >= ubx - 1e-12)]
    scale = 1.0 + float(np.max(np.abs(grad), initial=0.0))
    if not columns:
        return float(np.max(np.abs(grad), initial=0.0)) <= KKT_TOL * scale
    _, residual = nnls(np.array(columns).T, -grad)
    return residual <= KKT_TOL * scale
