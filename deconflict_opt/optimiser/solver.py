"""``solve(encounter)``: the entry point of the optimiser, and its methods.

It checks the input, answers what needs no NLP (no conflict, a loss of separation already, nothing
free to move), sets up the :class:`.Problem` and the search over the discrete choices (:mod:`.search`,
from the starts of :mod:`.starts`) with the method's back-end, and turns the search's outcome into a
Resolution (:mod:`.resolutions`), which lists every alternative tried.
"""

from __future__ import annotations

import dataclasses
import math
import time
from enum import Enum

import numpy as np

from .. import _checks
from ..angles import wrap_pi
from ..budget import Budget
from ..encounter import Encounter
from ..errors import InvalidInputError, InvalidTypeError
from ..options import Limits, SolverOptions, Weights
from ..resolution import Resolution, SolverStats
from ..status import Status
from . import backends
from .dynamic.model import DynamicModel
from .formulation import nlp_for
from .problem import Problem
from .resolutions import answer_resolution, cut_short, instantaneous_resolution, recovery_resolution
from .search import DynamicSearch, Search
from .starts import Start, analytic_starts, guess_start

SQPMETHOD_MAX_VARS = 8
"""Beyond this many decision variables method="sqpmethod" hands over to IPOPT (circle problem: qrqp
took 0.4 s at n = 5 and over a minute at n = 20, IPOPT 0.8 s)."""


class Method(str, Enum):
    """Numerical method of :func:`solve`."""

    IPOPT = "ipopt"
    """IPOPT through CasADi."""
    SQP = "sqp"
    """Sequential QP, QP subproblems through qpsolvers (OSQP by default)."""
    SQPMETHOD = "sqpmethod"
    """CasADi's SQP with its active-set QP qrqp, the fastest for a few UAVs; IPOPT where it fails
    or the problem is larger (:data:`SQPMETHOD_MAX_VARS`)."""


def method_of(method) -> Method:
    """The :class:`Method` of a name (or a Method), or an error naming the valid ones."""
    try:
        return Method(method)
    except ValueError:
        raise InvalidInputError(f"method must be one of {[m.value for m in Method]}, got {method!r}") from None


def solve(encounter: Encounter, method: str | Method = Method.IPOPT, weights: Weights | None = None,
          limits: Limits | None = None, warm_start=None, qp_solver: str = "osqp", keep_choice: bool = False,
          time_limit: float | None = None, progress=None, should_stop=None,
          solver_options: SolverOptions | None = None, every_choice: bool = False) -> Resolution:
    """Choose the coordinated manoeuvre of an encounter (instantaneous manoeuvres at t = 0).

    Parameters
    ----------
    encounter : Encounter
        Two or more UAVs, ``d_min``; each UAV's ``can_turn`` / ``can_change_speed`` say what it may do
        (a UAV that may do neither flies its programme: it is non-cooperative).
    method : {"ipopt", "sqp", "sqpmethod"}
        IPOPT through CasADi; sequential QP with QP subproblems through qpsolvers; or CasADi's
        own SQP with an active-set QP (fastest for a few UAVs).
    weights : Weights
        Objective weights (default: course changes in rad² plus relative speed changes squared).
    limits : Limits
        Largest course change and the speed factors (default: any course, braking only).
    warm_start : Resolution or mapping of name to (course_deg, speed), optional
        An extra start, tried with the analytic ones; a Resolution's solution and multipliers warm-start
        the solver on its own discrete choice.
    qp_solver : str
        The qpsolvers back-end of the SQP method (checked to be installed when the method is "sqp").
    keep_choice : bool
        Real-time re-planning: re-solve only the discrete choice of ``warm_start`` (a Resolution: its
        passing sides, braking modes and exit timing) from its solution. It keeps the previous sides
        (no flip-flop between updates) and gives up the enumeration's guarantee of the best choice;
        when that one solve gives no checked optimum, the whole enumeration runs.
    time_limit : float, optional
        Seconds after which no further NLP solve starts: the best answer so far is returned with status
        ``time_limit`` (:mod:`.budget`).
    progress : callable, optional
        ``(Progress) -> None``, told after each NLP solve (solves so far, best objective, elapsed time).
    should_stop : callable, optional
        ``() -> bool``, asked before each NLP solve; True returns the best answer so far as ``interrupted``.
    solver_options : SolverOptions, optional
        The back-end's tolerance and iteration limit per NLP solve (default: its own, tight ones).
    every_choice : bool
        Dynamic model: solve every combination of passing sides, course intervals and speed laws however
        many there are (by default only up to :data:`.search.MAX_SCREEN_CHOICES`, 64: two UAVs; three
        that may turn and brake have 512, a minute or more). ``Resolution.coverage`` says what was solved.

    Returns
    -------
    Resolution
        Checked by the closest-approach formula; ``Resolution.verify()`` flies it independently.
    """
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    method = method_of(method)
    _checks.text("qp_solver", qp_solver)
    if method is Method.SQP:  # (the only method that uses it; qpsolvers takes a while to import)
        from .backends.sqp import installed_qp_solver
        installed_qp_solver(qp_solver)
    if not isinstance(every_choice, bool):
        raise InvalidTypeError(f"every_choice must be a bool, got {every_choice!r}")
    if warm_start is not None and not isinstance(warm_start, Resolution):
        warm_start = _checks.motions("warm_start", warm_start, encounter.names)
    weights = Weights() if weights is None else weights
    limits = Limits() if limits is None else limits
    solver_options = SolverOptions() if solver_options is None else solver_options
    for name, value, cls in (("weights", weights, Weights), ("limits", limits, Limits),
                             ("solver_options", solver_options, SolverOptions)):
        if not isinstance(value, cls):
            raise InvalidTypeError(f"{name} must be a {cls.__name__}, got {value!r}")
    budget = Budget(time_limit, should_stop, progress)
    problem = Problem(encounter, weights, limits)
    n = len(problem.names)
    zero, speed0 = np.zeros(n), problem.speed0
    course0 = problem.course0
    stats0 = SolverStats(method.value, 0, 0.0, 0.0, 0)
    for name, pair in zip(problem.row_names, problem.pair_objects):
        if pair.separation_lost:
            return instantaneous_resolution(problem, Status.LOSS_OF_SEPARATION,
                               f"{name} already {pair.distance:.6g} m apart (required {pair.d_min:.6g} m) at t = 0",
                               course0, speed0, 0.0, stats0, ())
    if problem.separated(course0, speed0):
        return instantaneous_resolution(problem, Status.NO_CONFLICT, "every pair and zone keeps its distance on the programme", course0,
                           speed0, 0.0, stats0, ())
    free = [turn or (change and hi > lo) for turn, change, lo, hi in
            zip(problem.structure.turn, problem.structure.speed, problem.speed_lo, problem.speed_hi)]
    if not any(free):  # (a hovering UAV that may only brake has nothing to change either)
        return instantaneous_resolution(problem, Status.INFEASIBLE, "no UAV may turn or change speed", course0, speed0, 0.0,
                           stats0, ())
    boxed = [name for name, turn, w in zip(problem.names, problem.structure.turn, problem.windows) if turn and not w]
    if boxed:
        return instantaneous_resolution(problem, Status.INFEASIBLE, f"every course within ±{limits.max_course_change_deg:g}° is "
                           f"forbidden to {', '.join(boxed)} (hazard sectors)", course0, speed0, 0.0, stats0, ())
    t_build = time.perf_counter()
    nlp, built = nlp_for(problem.structure)  # the dynamic model uses it for its recovery motion
    build_time = time.perf_counter() - t_build
    warm = warm_start.warm if isinstance(warm_start, Resolution) else None
    if keep_choice and (warm is None or warm.x is None):
        raise InvalidInputError(f"keep_choice needs warm_start = an optimal Resolution, got {warm_start!r}")
    model = DynamicModel(problem, weights) if problem.dynamic else None
    backend = backend_for(method, qp_solver, solver_options)
    search = (DynamicSearch(problem, nlp, backend, warm, budget, model, math.inf if every_choice else None) if model
              else Search(problem, nlp, backend, warm, budget))
    guess = [guess_start(problem, warm_start)] if warm_start is not None else []
    best = search.replan(guess[0]) if keep_choice else None
    if best is None:
        starts = analytic_starts(problem) + guess
        starts.append(Start("programme", zero, speed0.copy()))
        best = search.run(starts)
    tried, iterations, solve_time = search.tried, search.iterations, search.solve_time
    build_time = (build_time if built else 0.0) + (model.build_time if model else 0.0) + search.build_time
    stats = SolverStats(method.value, iterations, build_time, solve_time, len(tried))
    if budget.stopped is not None:
        return cut_short(problem, search, best, stats, budget)
    if best is None and model and search.recovered is not None:
        return recovery_resolution(problem, search.recovered, stats, tried)
    if best is None:
        k, sp, reason = search.recovery
        status = Status.NUMERICAL_ERROR if problem.separated(k, sp) else Status.INFEASIBLE
        if status is Status.NUMERICAL_ERROR:
            reason = "a separated manoeuvre exists (returned) but no NLP solve converged from it"
            if tried and all(a.status is Status.ITERATION_LIMIT for a in tried):
                status, reason = Status.ITERATION_LIMIT, f"every NLP solve ({len(tried)}) reached its iteration limit; {reason}"
        failures = {a.status for a in tried} - {Status.INFEASIBLE}
        if model and failures:  # the dynamic NLPs failed to converge: say so, not that none exists
            status = Status.ITERATION_LIMIT if Status.ITERATION_LIMIT in failures else Status.NUMERICAL_ERROR
            reason = (f"no dynamic NLP solve converged ({', '.join(sorted(a.status.value for a in tried))}); "
                      f"returned: the instantaneous model's recovery motion")
        elif model:
            reason += " (recovery motion of the instantaneous model)"
        return instantaneous_resolution(problem, status, reason, k, sp, float(nlp.objective(
            nlp.decision(wrap_pi(k - course0), sp), problem.parameters(tried[0].sides))), stats, tried)
    return answer_resolution(problem, search, best, stats)


def backend_for(method: Method, qp_solver: str, options: SolverOptions):
    """``(NLPSolve) -> BackendResult`` of a method (a previous Hessian serves the SQP method only: the
    others build theirs)."""
    if method is Method.IPOPT:
        ipopt = backends.backend("ipopt")
        return lambda problem: ipopt(problem, options)
    if method is Method.SQPMETHOD:
        ipopt, sqpmethod = backends.backend("ipopt"), backends.backend("sqpmethod")

        def fast_then_robust(problem):
            """sqpmethod first; IPOPT from the same start where it fails (its qrqp is less robust),
            and straight away for larger problems, where its dense QPs lose to IPOPT."""
            if problem.x0.size > SQPMETHOD_MAX_VARS:
                return ipopt(problem, options)
            first = sqpmethod(problem, options)
            if first.status is Status.OPTIMAL:
                return first
            second = ipopt(problem, options)
            return dataclasses.replace(second, iterations=first.iterations + second.iterations,
                                       solve_time=first.solve_time + second.solve_time,
                                       reason=f"sqpmethod: {first.reason}; ipopt: {second.reason}")
        return fast_then_robust
    sqp = backends.backend("sqp")
    chosen = sqp.options(qp_solver=qp_solver, rules=options)
    return lambda problem: sqp(problem, chosen)
