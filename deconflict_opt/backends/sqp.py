"""Sequential quadratic programming with QP subproblems through qpsolvers (OSQP by default).

Each iteration solves the elastic QP

    min ½ dᵀ H d + ∇fᵀ d + ρ Σ s   s.t.  g + J d <= ubg + s,  s >= 0,  lbx <= x + d <= ubx

with ``H`` the exact Hessian of the Lagrangian made positive definite (eigenvalue floor), then
takes a backtracking step on the l1 merit function ``f + μ Σ max(0, g - ubg)``. The elastic
slacks keep every subproblem feasible when the linearisation is not. Once the full steps are small
(:data:`CHORD_STEP`), the last Hessian serves again (a chord step), which is how the last, converging
iterations save most of a derivative evaluation each: a zero step is a KKT point whatever ``H``.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
from scipy import sparse

from ..errors import DeconflictError
from ..formulation import InstantaneousNLP
from ..status import Status
from . import BackendResult

MAX_ITER = 100
STEP_TOL = 1e-10          # converged when the step (relative to 1 + |x|) is below this ...
FEAS_TOL = 1e-9           # ... and the constraints are violated by less than this (m/s)
DECREASE_TOL = 1e-10      # ... or the step's predicted decrease, relative to 1 + |f| (f ~ 1: scaled), is below this
STALL_DECREASE = 1e-7     # ... or the line search stalls on a step predicting less than this (relative)
CHORD_STEP = 1e-2         # after a full step below this (relative), the next iteration keeps the Hessian (a chord
                          # step: it converges at a rate of about the step since the Hessian's evaluation, and
                          # the Hessian is two thirds of a derivative evaluation)
EIG_FLOOR = 1e-8          # smallest Hessian eigenvalue, relative to the largest (and to 1) ...
ABS_EIG_FLOOR = 1e-4      # ... and at least this: the solvers see f ~ 1 and x ~ 1, and a direction the
                          # objective barely sees (a window's end) must not take a huge step
ELASTIC = 1e3             # price of a unit of elastic slack, relative to 1 + |∇f|
ELASTIC_PATIENCE = 5      # elastic steps in a row before the choice of sides is declared infeasible
QP_OPTIONS = {"osqp": dict(eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=4000, verbose=False)}
SPARSE = {"osqp"}
FALLBACK = "daqp"
"""Back-ends that take sparse matrices (qpsolvers would convert, with a warning, on every call)."""
"""Tight tolerances for OSQP (ADMM): its defaults (1e-3) would stall the outer iteration."""


def _qpsolvers():
    try:
        import qpsolvers
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise DeconflictError("method='sqp' needs qpsolvers: pip install qpsolvers[osqp]") from exc
    return qpsolvers


def _positive_definite(h: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(0.5 * (h + h.T))
    floor = max(EIG_FLOOR * max(1.0, float(np.max(np.abs(w), initial=0.0))), ABS_EIG_FLOOR)
    return (v * np.maximum(w, floor)) @ v.T


def _qp(qpsolvers, P, q, G, h, lb, ub, solver):
    """One QP through qpsolvers; None when the back-end finds no solution or fails outright.

    When OSQP (ADMM) does not reach its tolerance on a small, ill-conditioned subproblem, the
    subproblem is solved again by the active-set solver daqp (a dependency)."""
    sol = _qp_once(qpsolvers, P, q, G, h, lb, ub, solver)
    if sol is None and solver == "osqp" and FALLBACK in qpsolvers.available_solvers:
        sol = _qp_once(qpsolvers, P, q, G, h, lb, ub, FALLBACK)
    return sol


def _qp_once(qpsolvers, P, q, G, h, lb, ub, solver):
    if solver in SPARSE:
        P, G = sparse.csc_matrix(P), sparse.csc_matrix(G)
    problem = qpsolvers.Problem(P, q, G, h, None, None, lb, ub)
    try:
        with warnings.catch_warnings():  # an infeasible QP is expected (it sends us elastic), not news
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(problem, solver=solver, **QP_OPTIONS.get(solver, {}))
    except Exception:  # noqa: BLE001 - a back-end's failure is a status of the SQP method, not a crash
        return None
    return sol if sol.found and sol.x is not None else None


def _qp_step(qpsolvers, h, grad, g, jac, ubg, lo, hi, solver):
    """The QP step and its constraint multipliers; elastic slacks only when the linearisation is infeasible."""
    n, m = grad.size, g.size
    sol = _qp(qpsolvers, h, grad, jac, ubg - g, lo, hi, solver)
    if sol is not None:
        z = np.zeros(m) if sol.z is None else np.maximum(np.asarray(sol.z, dtype=float), 0.0)
        return sol.x, z, False
    rho = ELASTIC * (1.0 + float(np.max(np.abs(grad), initial=0.0)))
    P = np.zeros((n + m, n + m))
    P[:n, :n] = h
    P[n:, n:] = 1e-9 * np.eye(m)  # keeps the elastic QP strictly convex
    sol = _qp(qpsolvers, P, np.concatenate([grad, rho * np.ones(m)]), np.hstack([jac, -np.eye(m)]), ubg - g,
              np.concatenate([lo, np.zeros(m)]), np.concatenate([hi, np.full(m, np.inf)]), solver)
    if sol is None:
        return None
    z = np.zeros(m) if sol.z is None else np.maximum(np.asarray(sol.z, dtype=float), 0.0)
    return sol.x[:n], z, True


def _second_order_correction(qpsolvers, h, grad, g_new, jac, d, ubg, lo, hi, solver):
    """Fletcher's second-order correction: the QP again with each constraint's linearisation shifted
    by its actual value at x + d (the Maratos effect, and inactive constraints curving across the
    step); the plain step when that QP has no solution."""
    sol = _qp(qpsolvers, h, grad, jac, ubg - (g_new - jac @ d), lo, hi, solver)
    return d if sol is None else sol.x


def solve(nlp: InstantaneousNLP, x0, p, lbx, ubx, ubg, lam_g0=None, lam_x0=None, qp_solver: str = "osqp",
          hessian0: np.ndarray | None = None) -> BackendResult:
    """SQP solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx``; ``hessian0`` (a previous
    result's, at a nearby solution) makes the first iteration a chord step."""
    qpsolvers = _qpsolvers()
    if qp_solver not in qpsolvers.available_solvers:
        raise DeconflictError(f"QP solver {qp_solver!r} is not installed; available: {qpsolvers.available_solvers}")
    derivatives, first_order = nlp.derivatives, nlp.first_order  # built on first use: build time, not solve time
    start = time.perf_counter()
    x = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
    m = nlp.constraints.size1_out(0)
    lam = np.zeros(m) if lam_g0 is None else np.maximum(np.asarray(lam_g0, dtype=float), 0.0)
    penalty = 1.0
    elastic_run = 0
    chord = hessian0 is not None and np.shape(hessian0) == (x.size, x.size)
    hess = np.asarray(hessian0, dtype=float) if chord else None
    at_x = None  # (f, g) at x when known

    def merit(z, values=None):
        f_z, g_z = values if values is not None else (np.array(a, dtype=float) for a in nlp.values(z, p))
        return float(f_z.ravel()[0]) + penalty * float(np.sum(np.maximum(0.0, g_z.ravel() - ubg)))

    status, reason, it = Status.ITERATION_LIMIT, f"no convergence in {MAX_ITER} iterations", MAX_ITER
    for k in range(MAX_ITER):
        if chord:  # the last Hessian again: only the first derivatives are evaluated
            f, grad, g, jac = (np.array(a, dtype=float) for a in first_order(x, p))
        else:
            f, grad, g, jac, h = (np.array(a, dtype=float) for a in derivatives(x, p, lam))
        grad, g = grad.ravel(), g.ravel()
        at_x = (f, g)
        if not all(np.all(np.isfinite(a)) for a in (f, grad, g, jac) + (() if chord else (h,))):
            status, reason, it = Status.NUMERICAL_ERROR, "non-finite derivatives", k
            break
        jac = jac.reshape(m, x.size)
        if not chord:
            hess = _positive_definite(h.reshape(x.size, x.size))
        step = _qp_step(qpsolvers, hess, grad, g, jac, ubg, lbx - x, ubx - x, qp_solver)
        if step is None:
            status, reason, it = Status.NUMERICAL_ERROR, f"QP subproblem failed ({qp_solver})", k
            break
        d, lam_qp, elastic = step
        elastic_run = elastic_run + 1 if elastic else 0
        if elastic_run > ELASTIC_PATIENCE:
            status, reason, it = Status.INFEASIBLE, (f"linearised separation constraints infeasible for "
                                                     f"{elastic_run} iterations in a row"), k
            break
        violation = float(np.max(g - ubg, initial=0.0))
        size = float(np.max(np.abs(d), initial=0.0)) / (1.0 + float(np.max(np.abs(x), initial=0.0)))
        flat = abs(float(grad @ d)) <= DECREASE_TOL * (1.0 + abs(float(f.ravel()[0])))  # nothing left to gain
        if (size <= STEP_TOL or flat) and violation <= FEAS_TOL:
            lam = lam_qp  # (a zero step is a KKT point whatever the Hessian: a chord step may decide it)
            status, reason, it = Status.OPTIMAL, "converged", k
            break
        penalty = max(penalty, 1.5 * float(np.max(lam_qp, initial=0.0)))
        phi0 = merit(x, (f, g))  # f and g at x came with the derivatives
        slope = float(grad @ d) - penalty * float(np.sum(np.maximum(0.0, g - ubg)))
        f_new, g_new = (np.array(a, dtype=float).ravel() for a in nlp.values(x + d, p))
        alpha, trial = 1.0, merit(x + d, (f_new, g_new))
        if trial > phi0 + 1e-4 * min(slope, 0.0) and not elastic:
            corrected = _second_order_correction(qpsolvers, hess, grad, g_new, jac, d, ubg, lbx - x, ubx - x, qp_solver)
            corrected_merit = merit(x + corrected)
            if corrected_merit <= phi0 + 1e-4 * min(slope, 0.0):
                d, trial = corrected, corrected_merit
        while trial > phi0 + 1e-4 * alpha * min(slope, 0.0) and alpha > 1e-10:
            alpha *= 0.5
            trial = merit(x + alpha * d)
        if alpha <= 1e-6 and abs(float(grad @ d)) <= STALL_DECREASE * (1.0 + abs(float(f.ravel()[0]))) \
                and violation <= FEAS_TOL:
            lam = lam_qp  # the merit cannot resolve what is left to gain (rounding, kinks): done
            status, reason, it = Status.OPTIMAL, "converged (line search stalled, predicted gain below tolerance)", k
            break
        x = np.clip(x + alpha * d, lbx, ubx)
        lam = (1.0 - alpha) * lam + alpha * lam_qp
        at_x = None
        chord = alpha == 1.0 and not elastic and size <= CHORD_STEP
    f, g = at_x if at_x is not None else (np.array(a, dtype=float) for a in nlp.values(x, p))
    g = g.ravel()
    if status is Status.OPTIMAL and float(np.max(g - ubg, initial=0.0)) > FEAS_TOL:
        status, reason = Status.INFEASIBLE, "converged to a point violating the separation constraints"
    return BackendResult(x, nlp.unscaled(float(f.ravel()[0]), x, p), status, reason, it, time.perf_counter() - start,
                         lam, np.zeros_like(x), hess)
