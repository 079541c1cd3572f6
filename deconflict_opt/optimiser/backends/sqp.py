"""Sequential quadratic programming with QP subproblems through qpsolvers (OSQP by default).

Each iteration solves the elastic QP

    min ½ dᵀ H d + ∇fᵀ d + ρ Σ s   s.t.  g + J d <= ubg + s,  s >= 0,  lbx <= x + d <= ubx

with ``H`` the exact Hessian of the Lagrangian made positive definite (eigenvalue floor), then
takes a backtracking step on the l1 merit function ``f + μ Σ max(0, g - ubg)``: along the arc
``x + α d + α² (c - d)`` from the QP step ``d`` to its second-order correction ``c`` when the full
step is rejected (Fletcher's curvilinear search). The elastic slacks keep every subproblem feasible
when the linearisation is not. Once the full steps are small
(:data:`CHORD_STEP`), the last Hessian serves again (a chord step), which is how the last, converging
iterations save most of a derivative evaluation each: a zero step is a KKT point whatever ``H``. Such
a small step is taken at once and its merit checked by the next evaluation, which gives f and g anyway.
An active-set back-end starts each subproblem from the last one's multipliers (:data:`DUAL_START`),
and a warm start's multipliers start the first.

A KKT point where the exact Lagrangian's Hessian, reduced to the active constraints' tangent space,
has a negative eigenvalue is a saddle, not a minimum, and the floored ``H`` cannot see it (the dynamic
NLP has valleys of them: a turn onset and the entry window's end moving together, the course change
growing with them). From there the iteration goes on from a step along that curvature
(:meth:`_Solve.negative_curvature`); the cheapest converged point is the answer.

A solve not converged after :data:`AUGMENT_AFTER` iterations is usually crawling along curved
constraints: the floor has discarded the curvature the multipliers put into ``H``. From then on ``H``
is made positive definite by adding curvature along the active constraints' normals instead
(:func:`_augmented`), which leaves the reduced Hessian exact.
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass, field

import numpy as np
from scipy import sparse
from scipy.linalg import null_space

from ... import _checks
from ...errors import DeconflictError, InvalidInputError
from ...options import OWN_RULES, SolverOptions
from ...status import Status
from . import BackendResult, NLPSolve

MAX_ITER = 300            # (a crawl along a nearly flat valley, a turn onset and the entry window's end moving
                          # together by equal steps, took 240 iterations to converge on campaign seeds 601 and 639)
STEP_TOL = 1e-10          # converged when the step (relative to 1 + |x|) is below this ...
FEAS_TOL = 1e-9           # ... and the constraints are violated by less than this (m/s)
DECREASE_TOL = 1e-9       # ... or the step's predicted decrease, relative to 1 + |f| (f ~ 1: scaled), is below this
STALL_DECREASE = 1e-7     # ... or the line search stalls on a step predicting less than this (relative) ...
STALL_ALPHA = 1e-2        # ... taking less than this share of it (the model is poor along a nearly flat step)
STALLED = "converged (line search stalled, predicted gain below tolerance)"
CHORD_STEP = 1e-2         # after a full step below this (relative), the next iteration keeps the Hessian (a chord
                          # step: it converges at a rate of about the step since the Hessian's evaluation, and
                          # the Hessian is two thirds of a derivative evaluation)
CHORD_CONTRACTION = 0.5   # ... and below this share of the step before
EIG_FLOOR = 1e-8          # smallest Hessian eigenvalue, relative to the largest (and to 1) ...
ABS_EIG_FLOOR = 1e-4      # ... and at least this: the solvers see f ~ 1 and x ~ 1, and a direction the
                          # objective barely sees (a window's end) must not take a huge step
AUGMENT_AFTER = 30        # iterations with the floored Hessian before it is augmented (:func:`_augmented`)
AUGMENT_FACTORS = (1.0, 10.0, 100.0, 1e3)
"""Multiples of the Hessian's most negative eigenvalue tried as the weight of the active normals
(:func:`_augmented`)."""
NEGATIVE_CURVATURE = 1e-6  # a reduced Hessian's eigenvalue below minus this makes a KKT point a saddle ...
ESCAPE_STEP = 0.1         # ... left by a step of this length (scaled variables ~ 1) along its eigenvector ...
MAX_ESCAPES = 5           # ... at most this many times per solve (campaign seed 201: up to three in a solve)
PENALTY_MARGIN = 1.5      # the merit's penalty over the largest multiplier, at least ...
PENALTY_SPAN = 10.0       # ... and at most this times that after a step that was not elastic
ACTIVE_LAM = 1e-9         # a constraint whose QP multiplier exceeds this (relative to 1 + the largest) is active
ELASTIC = 1e3             # price of a unit of elastic slack, relative to 1 + |∇f|
ELASTIC_CURVATURE = 1e-6  # of the slacks in the elastic QP, which keeps it strictly convex (with 1e-9 against ρ ~ 1e3
                          # and H up to 1e3, daqp failed on it, and the solve with it; the steps are the same)
ELASTIC_PATIENCE = 5      # elastic steps in a row before the choice of sides is declared infeasible
MAX_SOC = 4               # second-order corrections per iteration (IPOPT's max_soc) ...
KAPPA_SOC = 0.99          # ... each to cut the constraint violation at least by this factor (IPOPT's kappa_soc)
DEFAULTS = SolverOptions(tol=STEP_TOL, max_iter=MAX_ITER)
"""The stopping rules where the user's :class:`.SolverOptions` leave them None."""
QP_OPTIONS = {"osqp": dict(eps_abs=1e-10, eps_rel=1e-10, polishing=True, max_iter=4000, verbose=False),
              "daqp": dict(primal_tol=1e-12)}
"""Tight tolerances: OSQP's (ADMM) defaults (1e-3) would stall the outer iteration, and daqp's primal
tolerance (1e-6) lets a step break its linearised constraints by more than FEAS_TOL, so that the step
meant to restore feasibility cannot."""
DUAL_START = {"daqp": "dual_start"}
"""Back-ends warm-started by the multipliers of the last subproblem (its active set): near convergence
the active set no longer changes and daqp ends in one iteration instead of dozens."""
SPARSE = {"osqp"}
"""Back-ends that take sparse matrices (qpsolvers would convert, with a warning, on every call)."""
FALLBACK = "daqp"
"""The active-set back-end that retries a subproblem OSQP did not solve."""


@dataclass(frozen=True)
class SqpOptions:
    """The SQP method's options.

    Attributes
    ----------
    qp_solver : str
        The qpsolvers back-end of the QP subproblems (checked to be installed when a solve starts).
    rules : SolverOptions
        The step tolerance and the iteration limit, where not :data:`DEFAULTS`.
    """

    qp_solver: str = "osqp"
    rules: SolverOptions = field(default=OWN_RULES)


OPTIONS = SqpOptions


def _qpsolvers():
    try:
        import qpsolvers
    except ImportError as exc:  # pragma: no cover - a declared dependency
        raise DeconflictError("method='sqp' needs qpsolvers: pip install qpsolvers[osqp]") from exc
    return qpsolvers


def installed_qp_solver(name: object) -> str:
    """``name`` if it is a qpsolvers back-end installed here, else the library's error listing those that are."""
    _checks.text("qp_solver", name)
    available = _qpsolvers().available_solvers
    if name not in available:
        raise InvalidInputError(f"qp_solver {name!r} is not an installed qpsolvers back-end; available: {available}")
    return name


def _positive_definite(h: np.ndarray) -> np.ndarray:
    w, v = np.linalg.eigh(0.5 * (h + h.T))
    return _floored(w, v)


def _floored(w: np.ndarray, v: np.ndarray) -> np.ndarray:
    floor = max(EIG_FLOOR * max(1.0, float(np.max(np.abs(w), initial=0.0))), ABS_EIG_FLOOR)
    return (v * np.maximum(w, floor)) @ v.T


def _augmented(h: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """The Lagrangian's Hessian made positive definite without changing it on the active constraints'
    tangent space: ``H + c Σ n nᵀ`` over the unit normals of the constraints and bounds the last QP held
    active, with the smallest ``c`` of :data:`AUGMENT_FACTORS` × |λ_min(H)| that makes it positive
    definite (Debreu: there is one when the reduced Hessian is; else the largest), then the
    eigenvalue floor.

    The separation constraints curve (their multipliers make ``H`` strongly indefinite where the
    reduced Hessian is positive definite); flooring ``H``'s negative eigenvalues alone loses that
    curvature along the tangent space too, and the steps then crawl along the constraints. The added
    term vanishes on the tangent space, where the convergence rate is decided, and a zero step is
    still a KKT point (it adds nothing to the QP's gradient). Where the reduced Hessian is nearly
    singular (a window's end, which the objective barely sees) no ``c`` makes ``H`` positive definite,
    and the largest still keeps the tangent block near the truth, which the floor of ``H`` does not."""
    h = 0.5 * (h + h.T)
    w, v = np.linalg.eigh(h)
    lowest = float(w[0]) if w.size else 0.0
    if lowest >= 0.0 or not normals.size:
        return _floored(w, v)
    outer = normals.T @ normals
    for factor in AUGMENT_FACTORS:
        wa, va = np.linalg.eigh(h + factor * -lowest * outer)
        if wa[0] > 0.0:
            break
    return _floored(wa, va)


def _qp(qpsolvers, P, q, G, h, lb, ub, solver, dual=None):
    """One QP through qpsolvers; None when the back-end finds no solution or fails outright.

    When OSQP (ADMM) does not reach its tolerance on a small, ill-conditioned subproblem, the
    subproblem is solved again by the active-set solver daqp (a dependency). ``dual`` (the bounds'
    multipliers, then the constraints') warm-starts an active-set back-end (:data:`DUAL_START`)."""
    sol = _qp_once(qpsolvers, P, q, G, h, lb, ub, solver, dual)
    if sol is None and solver == "osqp" and FALLBACK in qpsolvers.available_solvers:
        sol = _qp_once(qpsolvers, P, q, G, h, lb, ub, FALLBACK, dual)
    return sol


def _qp_once(qpsolvers, P, q, G, h, lb, ub, solver, dual=None):
    if solver in SPARSE:
        P, G = sparse.csc_matrix(P), sparse.csc_matrix(G)
    options = dict(QP_OPTIONS.get(solver, {}))
    if solver in DUAL_START and dual is not None and dual.size == lb.size + h.size:
        options[DUAL_START[solver]] = dual
    problem = qpsolvers.Problem(P, q, G, h, None, None, lb, ub)
    try:
        with warnings.catch_warnings():  # an infeasible QP is expected (it sends us elastic), not news
            warnings.simplefilter("ignore")
            sol = qpsolvers.solve_problem(problem, solver=solver, **options)
    except Exception:  # noqa: BLE001 - a back-end's failure is a status of the SQP method, not a crash
        return None
    return sol if sol.found and sol.x is not None else None


def _dual(sol) -> np.ndarray:
    """A QP solution's multipliers of the bounds, then of the constraints (lower bounds negative)."""
    return np.concatenate([np.zeros(sol.x.size) if sol.z_box is None else np.asarray(sol.z_box, dtype=float),
                           np.zeros(0) if sol.z is None else np.asarray(sol.z, dtype=float)])


def _qp_step(qpsolvers, h, grad, g, jac, ubg, lo, hi, solver, dual=None):
    """The QP step, its constraint multipliers, whether elastic, and its multipliers of the bounds and
    the constraints (:func:`_dual`; those of an elastic step are of another QP: None). Elastic slacks
    only when the linearisation is infeasible."""
    n, m = grad.size, g.size
    sol = _qp(qpsolvers, h, grad, jac, ubg - g, lo, hi, solver, dual)
    if sol is not None:
        z = np.zeros(m) if sol.z is None else np.maximum(np.asarray(sol.z, dtype=float), 0.0)
        return sol.x, z, False, _dual(sol)
    rho = ELASTIC * (1.0 + float(np.max(np.abs(grad), initial=0.0)))
    P = np.zeros((n + m, n + m))
    P[:n, :n] = h
    P[n:, n:] = ELASTIC_CURVATURE * np.eye(m)
    sol = _qp(qpsolvers, P, np.concatenate([grad, rho * np.ones(m)]), np.hstack([jac, -np.eye(m)]), ubg - g,
              np.concatenate([lo, np.zeros(m)]), np.concatenate([hi, np.full(m, np.inf)]), solver)
    if sol is None:
        return None
    z = np.zeros(m) if sol.z is None else np.maximum(np.asarray(sol.z, dtype=float), 0.0)
    return sol.x[:n], z, True, None


@dataclass(frozen=True)
class _Point:
    """An iterate and what was evaluated there (f and g as the solvers see them)."""

    x: np.ndarray
    f: float
    grad: np.ndarray
    g: np.ndarray
    jac: np.ndarray
    violation: float  # l1, the merit function's
    worst: float      # the largest constraint violation (0 when feasible)


@dataclass(frozen=True)
class _Step:
    """A QP step from a point, with what its line search needs."""

    point: _Point
    d: np.ndarray
    lam: np.ndarray
    elastic: bool
    phi0: float
    slope: float

    def bound(self, alpha: float) -> float:
        """Largest merit accepted at ``x + alpha d`` (Armijo)."""
        return self.phi0 + 1e-4 * alpha * min(self.slope, 0.0)


class _Solve:
    """The state of one SQP solve: the problem, the penalty, the Hessian kept for chord steps."""

    def __init__(self, nlp, p, lbx, ubx, ubg, qp_solver: str, hessian0) -> None:
        self.qpsolvers = _qpsolvers()
        installed_qp_solver(qp_solver)
        self.nlp, self.p, self.lbx, self.ubx, self.ubg, self.qp_solver = nlp, p, lbx, ubx, ubg, qp_solver
        self.derivatives, self.first_order = nlp.derivatives, nlp.first_order  # first use builds: build time
        self.m = nlp.n_constraints
        self.chord = hessian0 is not None and np.shape(hessian0) == (lbx.size, lbx.size)
        self.hess = np.asarray(hessian0, dtype=float) if self.chord else None
        self.exact = None  # the last exact Hessian of the Lagrangian (symmetric), for the saddle test
        self.penalty = 1.0
        self.dual = None  # the last subproblem's multipliers (bounds, then constraints): its active set
        self.augment = False
        """Whether the Hessian is made positive definite by :func:`_augmented` (from iteration
        :data:`AUGMENT_AFTER`; before, by the eigenvalue floor alone)."""

    def evaluate(self, x, lam) -> _Point | None:
        """The derivatives at x (first derivatives only on a chord step); None if any is not finite."""
        if self.chord:
            f, grad, g, jac = self.first_order(x, self.p)
        else:
            f, grad, g, jac, h = self.derivatives(x, self.p, lam)
            if not math.isfinite(h.sum() + jac.sum()):
                return None
            h = h.reshape(x.size, x.size)
            self.exact = 0.5 * (h + h.T)
            self.hess = (_augmented(h, self.normals(x, jac.reshape(self.m, x.size), lam)) if self.augment
                         else _positive_definite(h))
        if not math.isfinite(f.sum() + grad.sum() + g.sum() + jac.sum()):  # (a sum is finite only if every term is)
            return None
        g = g.ravel()
        return _Point(x, float(f.ravel()[0]), grad.ravel(), g, jac.reshape(self.m, x.size),
                      _violation(g, self.ubg), float((g - self.ubg).max(initial=0.0)))

    def active(self, x, lam) -> tuple[np.ndarray, np.ndarray]:
        """Masks of the constraints with a positive multiplier and of the bounds x is on."""
        lam = np.asarray(lam, dtype=float)
        return lam > ACTIVE_LAM * (1.0 + float(np.max(lam, initial=0.0))), (x <= self.lbx) | (x >= self.ubx)

    def normals(self, x, jac, lam) -> np.ndarray:
        """Unit normals (rows) of the constraints with a positive multiplier and of the bounds x is on."""
        held, on_bound = self.active(x, lam)
        rows = jac[held]
        norms = np.linalg.norm(rows, axis=1)
        rows = rows[norms > 0.0] / norms[norms > 0.0, None]
        return np.vstack([rows, np.eye(x.size)[on_bound]])

    def negative_curvature(self, point: _Point, lam) -> np.ndarray | None:
        """A step from a KKT point along the most negative curvature of the exact Lagrangian's Hessian
        on the tangent space of the active constraints (positive multiplier or at their bound, and the
        bounds x is on), downhill; None when there is none (a minimum) or no exact Hessian yet."""
        if self.exact is None:
            return None
        held, on_bound = self.active(point.x, lam)
        held |= point.g >= self.ubg - FEAS_TOL
        normals = np.vstack([point.jac[held], np.eye(point.x.size)[on_bound]])
        tangent = null_space(normals) if normals.size else np.eye(point.x.size)
        if not tangent.size:
            return None
        w, v = np.linalg.eigh(tangent.T @ self.exact @ tangent)
        if w[0] >= -NEGATIVE_CURVATURE:
            return None
        direction = tangent @ v[:, 0]
        return ESCAPE_STEP * (-direction if float(point.grad @ direction) > 0.0 else direction)

    def update_penalty(self, lam, elastic: bool) -> None:
        """The l1 merit's penalty: at least ``PENALTY_MARGIN`` × the largest multiplier (the exact-penalty
        threshold), and, after a step that was not elastic, at most ``PENALTY_SPAN`` times that: an elastic
        step's multipliers are its slack price, and a penalty kept at that size makes the merit function
        all violation, its line searches taking slivers of steps along curved constraints."""
        needed = PENALTY_MARGIN * float(lam.max(initial=0.0))
        self.penalty = max(self.penalty, needed) if elastic else max(needed, min(self.penalty, PENALTY_SPAN * needed))

    def merit(self, f: float, g) -> float:
        return f + self.penalty * _violation(g, self.ubg)

    def merit_of(self, point: _Point) -> float:
        return point.f + self.penalty * point.violation

    def merit_at(self, z) -> tuple[float, np.ndarray]:
        f, g = (a.ravel() for a in self.nlp.values(z, self.p))
        return self.merit(float(f[0]), g), g

    def qp(self, h, grad, jac, rhs, x):
        return _qp(self.qpsolvers, h, grad, jac, rhs, self.lbx - x, self.ubx - x, self.qp_solver, self.dual)

    def step(self, point: _Point):
        """The QP step from a point (its multipliers, whether elastic), or None if the QP failed."""
        qp = _qp_step(self.qpsolvers, self.hess, point.grad, point.g, point.jac, self.ubg, self.lbx - point.x,
                      self.ubx - point.x, self.qp_solver, self.dual)
        if qp is None:
            return None
        if qp[3] is not None:
            self.dual = qp[3]
        return qp[:3]

    def search(self, step: _Step, lam) -> tuple[np.ndarray, np.ndarray, bool]:
        """The next iterate and multipliers after a line search, and whether the search stalled on a step
        predicting a gain below tolerance at a feasible point (the merit cannot resolve what is left to
        gain, rounding or kinks: converged, the iterate and its QP multipliers are the answer)."""
        move, alpha = self.line_search(step)
        point = step.point
        if alpha <= STALL_ALPHA and abs(float(point.grad @ step.d)) <= STALL_DECREASE * (1.0 + abs(point.f)) \
                and point.worst <= FEAS_TOL:
            return point.x, step.lam, True
        return np.clip(point.x + move, self.lbx, self.ubx), (1.0 - alpha) * lam + alpha * step.lam, False

    def line_search(self, step: _Step) -> tuple[np.ndarray, float]:
        """The move from ``step.point`` on the merit function, and its step length ``α``: the full step;
        where it fails, the second-order corrections (:meth:`corrections`); then halving ``α`` along the
        arc ``α d + α² (c - d)`` to the last correction ``c`` that helped (Fletcher's curvilinear search:
        the bend follows the constraints' curvature, which grows like α², so that a shortened step along
        a curved constraint stays on it; the arc is a convex combination of x, x + d and x + c, within
        the bounds)."""
        x, d = step.point.x, step.d
        trial, g_new = self.merit_at(x + d)
        bend = np.zeros_like(d)
        if trial > step.bound(1.0) and not step.elastic:
            corrected, value = self.corrections(step, g_new)
            if value is not None:
                bend, trial = corrected - d, value
        alpha = 1.0
        while trial > step.bound(alpha) and alpha > 1e-10:
            alpha *= 0.5
            trial, _ = self.merit_at(x + alpha * d + alpha ** 2 * bend)
        return alpha * d + alpha ** 2 * bend, alpha

    def corrections(self, step: _Step, g_new) -> tuple[np.ndarray, float | None]:
        """Fletcher's second-order correction, repeated as IPOPT does: the QP again with each constraint's
        linearisation shifted by its value at the last trial step (the Maratos effect, and constraints
        curving across the step), at most :data:`MAX_SOC` times while each trial cuts the violation by
        :data:`KAPPA_SOC`. A long step along a nearly flat objective can leave a curved constraint by
        more than it gains, and one correction cuts that only about tenfold.

        Returns the first corrected step that passes the Armijo test, else the last one that cut the
        violation (``step.d`` if none did), and the merit there (None for ``step.d``)."""
        point, bound = step.point, step.bound(1.0)
        best, value, violation = step.d, None, _violation(g_new, self.ubg)
        for _ in range(MAX_SOC):
            sol = self.qp(self.hess, point.grad, point.jac, self.ubg - (g_new - point.jac @ best), point.x)
            if sol is None:
                break
            trial, g_trial = self.merit_at(point.x + sol.x)
            cut = _violation(g_trial, self.ubg)
            if trial > bound and cut > KAPPA_SOC * violation:
                break  # the corrections no longer converge
            best, value, violation, g_new = sol.x, trial, cut, g_trial
            if trial <= bound:
                break
        return best, value


def _violation(g, ubg) -> float:
    """The l1 constraint violation (the merit function's)."""
    return float(np.maximum(np.ravel(g) - ubg, 0.0).sum())


def solve(problem: NLPSolve, options: SqpOptions = SqpOptions()) -> BackendResult:
    """SQP solve of ``min f(x, p) s.t. g(x, p) <= ubg, lbx <= x <= ubx``; the problem's ``hessian0`` (a
    previous result's, at a nearby solution) makes the first iteration a chord step.

    A small full step before a chord step is taken at once and its merit checked with the next
    evaluation, which gives f and g anyway; where it fails, the line search runs from the step's
    start as usual (one chord evaluation lost): the iterates are those of the plain method."""
    nlp, x0, p, lbx, ubx, ubg = problem.nlp, problem.x0, problem.p, problem.lbx, problem.ubx, problem.ubg
    lam_g0, lam_x0, qp_solver = problem.lam_g0, problem.lam_x0, options.qp_solver
    run = _Solve(nlp, p, lbx, ubx, ubg, qp_solver, problem.hessian0)
    start = time.perf_counter()
    x = np.clip(np.asarray(x0, dtype=float), lbx, ubx)
    lam = np.zeros(run.m) if lam_g0 is None else np.maximum(np.asarray(lam_g0, dtype=float), 0.0)
    if lam_g0 is not None:  # the previous solution's active set starts the first subproblem
        run.dual = np.concatenate([np.zeros(x.size) if lam_x0 is None else np.asarray(lam_x0, dtype=float), lam])
    elastic_run, point, unchecked, last_size, escapes = 0, None, None, np.inf, 0
    saddle = None  # (x, f, g, multipliers, QP multipliers, H) of the last KKT point left along negative curvature
    rules = options.rules.over(DEFAULTS)
    status, reason, it = Status.ITERATION_LIMIT, f"no convergence in {rules.max_iter} iterations", rules.max_iter
    for k in range(rules.max_iter):
        if k == AUGMENT_AFTER:
            run.augment, run.chord = True, False  # (an unchecked chord step is still checked below)
        point = run.evaluate(x, lam)
        if point is None:
            status, reason, it = Status.NUMERICAL_ERROR, "non-finite derivatives", k
            break
        if unchecked is not None:
            (step, lam_before), unchecked = unchecked, None
            if run.merit_of(point) > step.bound(1.0):  # back to where the step started
                run.chord = False
                x, lam, stalled = run.search(step, lam_before)
                if stalled:
                    point = step.point
                    status, reason, it = Status.OPTIMAL, STALLED, k
                    break
                point = None
                continue
        qp = run.step(point)
        if qp is None:
            status, reason, it = Status.NUMERICAL_ERROR, f"QP subproblem failed ({qp_solver})", k
            break
        d, lam_qp, elastic = qp
        elastic_run = elastic_run + 1 if elastic else 0
        if elastic_run > ELASTIC_PATIENCE:
            status, reason, it = Status.INFEASIBLE, (f"linearised separation constraints infeasible for "
                                                     f"{elastic_run} iterations in a row"), k
            break
        violation = point.worst
        size = float(np.abs(d).max(initial=0.0)) / (1.0 + float(np.abs(x).max(initial=0.0)))
        flat = abs(float(point.grad @ d)) <= DECREASE_TOL * (1.0 + abs(point.f))  # nothing left to gain
        if (size <= rules.tol or flat) and violation <= FEAS_TOL:
            lam = lam_qp  # (a zero step is a KKT point whatever the Hessian: a chord step may decide it)
            escape = run.negative_curvature(point, lam) if escapes < MAX_ESCAPES else None
            if escape is None or (saddle is not None and point.f >= saddle[1]):
                status, reason, it = Status.OPTIMAL, "converged", k
                break
            escapes += 1
            saddle = (x, point.f, point.g, lam, run.dual, run.hess)
            x, run.chord, point = np.clip(x + escape, lbx, ubx), False, None
            continue
        run.update_penalty(lam_qp, elastic)
        step = _Step(point, d, lam_qp, elastic, run.merit_of(point), float(point.grad @ d) - run.penalty * point.violation)
        # the next iteration keeps the Hessian while the steps are small (and, augmented, contracting: the
        # augmented Hessian is stiff along the normals, its steps small also where they are not converging)
        run.chord = not elastic and size <= CHORD_STEP and (not run.augment or size <= CHORD_CONTRACTION * last_size)
        last_size = size
        if run.chord:
            unchecked, x, lam, point = (step, lam), np.clip(x + d, lbx, ubx), lam_qp, None
            continue
        x, lam, stalled = run.search(step, lam)
        if stalled:
            status, reason, it = Status.OPTIMAL, STALLED, k
            break
        point = None
    if point is not None:
        f, g = point.f, point.g
    else:
        f, g = (a.ravel() for a in nlp.values(x, p))
        f = float(f[0])
    if saddle is not None and (status is not Status.OPTIMAL or f >= saddle[1]):  # the escape did not pay
        x, f, g, lam, run.dual, run.hess = saddle
        status, reason = Status.OPTIMAL, "converged"
    if status is Status.OPTIMAL and float(np.max(g - ubg, initial=0.0)) > FEAS_TOL:
        status, reason = Status.INFEASIBLE, "converged to a point violating the separation constraints"
    return BackendResult(x, nlp.unscaled(f, x, p), status, reason, it, time.perf_counter() - start,
                         lam, np.zeros_like(x) if run.dual is None else run.dual[:x.size], run.hess)
