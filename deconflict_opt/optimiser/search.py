"""The search over the discrete choices: one NLP solve per (passing sides, course windows, speed laws, ...)."""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np

from ..angles import wrap_pi
from ..budget import Budget
from ..dynamics import PASSIVE_FLOOR, SpeedLaw, law_names
from ..resolution import Alternative, ChoiceCoverage
from ..status import Status
from . import backends
from .backends import BackendResult, NLPSolve
from .choices import Side, TurnDirection
from .dynamic.model import ChoiceStart, DynamicModel
from .formulation import SolverStart, SolveSetup, objective_scale, warm_choice
from .problem import STOP_TOL, Problem

EXIT_LAGS = (0.0, 2.0)
"""Exit guesses (entry transients after the evasion legs' closest approach) re-tried at the best choice
(the first also at the next best)."""
RESTART_ROUNDS = 3
"""Rounds of restarts of the best answer (:meth:`DynamicSearch.restart_round`): another round follows
one that found a cheaper optimum, from that one (campaign seed 629: IPOPT's first round found 0.475980,
its second the SQP's 0.475975)."""
RESTART_GAIN = 1e-9
"""Relative drop of the best objective by which a round of restarts counts as having found a cheaper one."""
MAX_SIDE_ROWS = 3
"""Constraint rows up to which, when no start gives an optimum, every combination of passing sides is tried."""
MAX_REFINEMENTS = 40
"""Solves of the refinements of the best answer (braking modes, exit guesses, restarts, neighbours) at
most: a budget that bounds a solve's time (the neighbour rounds of three UAVs can ask for 150)."""
RECOVERY_STEPS = 6
"""Bisection steps on the share of the required distances in the dynamic recovery (:meth:`DynamicSearch.continuation`):
the largest share a manoeuvre found keeps, to 2^-6 (each step solves about a dozen NLPs)."""
SCREEN_RANDOM_STARTS = 1
"""Random starts of every discrete choice in the screen (:meth:`DynamicSearch.screen`), beside its nearest."""
SCREEN_MAX_TURN = math.radians(60.0)
"""The screen's random starts turn by at most this (rad)."""
SCREEN_SEED = 0x5C4EE4
"""Seed of the screen's random starts (a solve is repeatable)."""
MAX_SCREEN_CHOICES = 64
"""Discrete choices up to which the screen solves every one (two UAVs have at most 32); beyond it there
is no screen yet (three UAVs that may turn and brake have 512: a bound that excludes most is needed)."""
POLISHED_CHOICES = 3
"""The screen's cheapest choices (below the best answer before it) solved again by the chosen method."""
RESCALE_BELOW = 1e-2
"""An instantaneous answer whose objective is below this share of the scale it was solved at is solved again
at its own scale (:meth:`Search.rescaled`)."""
RESCALE_ROUNDS = 3
"""Re-solves at a new scale, at most, in a row."""
NEIGHBOUR_ROUNDS = 4
"""Rounds of the search over the discrete choices next to the best answer's (:meth:`DynamicSearch.neighbour_round`):
another round follows one that found a cheaper optimum, from that one."""



@dataclasses.dataclass(frozen=True)
class Answer:
    """A checked optimum of one discrete choice: its objective, the model's reading of it (``motion``),
    the back-end's result, the rows' passing sides and the NLP setup it was solved with."""

    objective: float
    motion: object
    result: BackendResult
    sides: tuple[Side, ...]
    setup: SolveSetup

    @property
    def choice(self) -> tuple:
        """The discrete choice: passing sides, speed laws, course windows (turn directions)."""
        return self.sides, self.setup.laws, self.setup.key[1]

    def start(self, x=None, p=None, multipliers: bool = False) -> SolverStart:
        """A start of this answer's own NLP: from ``x`` (default its solution) with parameters ``p``
        (default its own), and its multipliers when they fit the start."""
        res = self.result
        return SolverStart(key=(self.sides, self.setup.key), x=res.x if x is None else x,
                           p=self.setup.p if p is None else p, lam_g=res.lam_g if multipliers else None,
                           lam_x=res.lam_x if multipliers else None)


@dataclasses.dataclass(frozen=True)
class Recovery:
    """The dynamic recovery: the largest ``share`` of the required distances a manoeuvre found keeps, its
    answer, and the model (distances times ``share``) it was solved on."""

    share: float
    answer: Answer
    model: DynamicModel



class Search:
    """The enumeration of discrete choices: one NLP solve per (passing sides, course windows, ...).

    This class solves the instantaneous model; :class:`DynamicSearch` the dynamic one. They differ
    only in how a start becomes an NLP solve (:meth:`prepare`) and how an answer is read and checked
    (:meth:`read`).
    """

    def __init__(self, problem: Problem, nlp, backend, warm: SolverStart | None, budget: Budget) -> None:
        self.problem, self.nlp, self.backend, self.warm, self.budget = problem, nlp, backend, warm, budget
        self.tried: list[Alternative] = []
        self.answers: list[Answer] = []
        self.boxes: list = []
        self.seen: set = set()
        self.iterations, self.solve_time, self.build_time = 0, 0.0, 0.0
        self.recovery = None
        self.limit = math.inf
        """Solves after which :meth:`attempt` solves no more (the refinements' budget)."""

    def run(self, starts):
        """Every start, both sides of the worst pair, and the recovery if nothing separated came out;
        returns the cheapest separated answer ``(objective, motion, result, sides, setup)`` or None."""
        problem = self.problem
        for start in starts:
            self.attempt(start.label, start.theta, start.speed, start.forced, start.distinct)
        worst = problem.worst_pair()
        for side in Side:  # both passing sides of the worst pair, whatever the starts gave
            if not any(alt.sides[worst] == side for alt in self.tried):
                first = starts[0]
                self.attempt(f"{first.label}, worst pair forced to side {side}", first.theta, first.speed,
                             {**first.forced, worst: side}, False)
        if not self.answers and not self.budget.exhausted():
            self.rescue(starts)
        return self.rescaled()

    def rescaled(self) -> Answer | None:
        """The best answer, solved again from itself with the objective over the answer's own size when it
        ended far below the scale it was solved at (:data:`RESCALE_BELOW`): the solvers' stopping tests
        are relative to that scale, so that directions of tiny weight looked flat (weights 1e-12 on the
        courses and 1 on the speeds: IPOPT stopped on a speed change, hundreds of times too costly)."""
        best = self.best()
        for _ in range(RESCALE_ROUNDS):
            if best is None or not 0.0 < best.objective < RESCALE_BELOW * best.setup.p[-1]:
                break
            p = best.setup.p.copy()
            p[-1] = best.objective  # (not objective_scale's floor: tiny weights give tiny optima, the case here)
            k, speed = best.motion
            self.attempt(f"rescaled to {p[-1]:.3g}", wrap_pi(k - self.problem.course0), speed,
                         dict(enumerate(best.sides)), True,
                         previous=best.start(p=p))
            best = self.best()
        return best

    def best(self) -> Answer | None:
        """The cheapest answer so far, or None."""
        return min(self.answers, key=lambda a: a.objective) if self.answers else None

    def replan(self, start):
        """Only the warm start's discrete choice, from its solution and multipliers (``keep_choice``);
        the answer or None (its choice may then be tried again by :meth:`run`)."""
        warm = self.warm
        self.attempt("previous choice", start.theta, start.speed, dict(enumerate(warm.sides)), False,
                     warm.laws or None, warm.exit_lag, from_warm=True)
        self.seen.clear()
        return self.answers[0] if self.answers else None

    def rescue(self, starts) -> None:
        """The recovery search (max-min separation) may still find a separated motion: solve from it."""
        problem = self.problem
        self.recovery = max_min_recovery(problem, self.nlp, self.boxes)
        k, sp, _ = self.recovery
        if problem.separated(k, sp):
            self.attempt("recovery", wrap_pi(k - problem.course0), sp, {}, True)

    def attempt(self, label, theta, speed, forced, distinct, laws=None, exit_lag=1.0, from_warm=False,
                previous=None, backend=None) -> None:
        """Solve one discrete choice from one start.

        Each pair passes on the side its start is beyond, except pairs whose side the start was
        made for (``forced``: row index -> side). A choice already solved is skipped unless the
        start is ``distinct`` (a different local optimum of the same choice; a start from ``previous``
        is told apart by its solution too). ``from_warm`` starts the solver from the warm Resolution's
        solution instead of the start; ``previous`` (a :class:`.SolverStart`) from its own solution, with
        its multipliers when the NLP is the same, or from another choice's solution by variable
        (``values``, :attr:`.ChoiceStart.values`).
        ``backend`` (default the method's) solves it.
        """
        problem = self.problem
        if len(self.tried) >= self.limit or self.budget.exhausted():
            return
        sides = tuple(Side(forced.get(q, side)) for q, side in enumerate(problem.sides_at(theta, speed)))
        setup = self.prepare(theta, speed, sides, laws, exit_lag, self.warm if from_warm else previous)
        if from_warm and warm_choice(self.warm, setup.key[0]) is None:
            return  # the warm Resolution is of another NLP structure: nothing to start from
        origin = () if previous is None else (tuple(np.round(previous.x, 9)) if previous.x is not None else
                                              tuple(sorted((k, round(v, 9)) for k, v in previous.values.items())),)
        key = (sides, setup.key) + ((tuple(np.round(theta, 9)), tuple(np.round(speed, 9))) + origin if distinct else ())
        if key in self.seen:
            return
        self.seen.add(key)
        source = previous if previous is not None and previous.lam_g is not None else self.warm  # (a restart's own)
        mult = (source.multipliers_for((sides, setup.key)) if source is not None else None) or SolverStart()
        built = setup.nlp.lazy_build_time
        problem_in = NLPSolve(setup.nlp, setup.x0, setup.p, setup.lbx, setup.ubx)
        if backend is not None:
            res = backend(problem_in)
        else:
            res = self.backend(dataclasses.replace(problem_in, lam_g0=mult.lam_g, lam_x0=mult.lam_x,
                                                   hessian0=mult.hessian))
        self.iterations += res.iterations
        self.solve_time += res.solve_time  # (the back-ends time their solve, not a first-use build)
        self.build_time += setup.nlp.lazy_build_time - built
        # bounds are exact: a solver's answer an ulp outside (IPOPT's -1e-17 for a full stop) is rounding
        x = np.clip(res.x, setup.lbx, setup.ubx)
        finite = bool(np.all(np.isfinite(x)))  # (a failed back-end's x can hold inf or NaN: nothing to read)
        ok, motion = self.read(setup, x) if finite else (False, None)
        status = res.status
        if status is Status.OPTIMAL and not ok:
            status = Status.NUMERICAL_ERROR  # the solver's word is not the evidence
        self.tried.append(Alternative(label, sides, res.objective, status, setup.laws))
        if status is Status.OPTIMAL:
            self.answers.append(Answer(res.objective, motion, res, sides, setup))
        best = self.best()
        self.budget.report(len(self.tried), None if best is None else best.objective, label)

    def prepare(self, theta, speed, sides, laws, exit_lag, previous=None) -> SolveSetup:
        """The NLP solve of a start; from ``previous`` (a Resolution's warm data) when it is of the
        same structure, with its objective scale (so that its multipliers fit)."""
        problem, nlp = self.problem, self.nlp
        lbx, ubx, windows = problem.bounds_for(theta)
        if warm_choice(previous, problem.structure) is not None:
            x0, scale = np.clip(previous.x, lbx, ubx), previous.p[-1]
        else:
            x0 = np.clip(nlp.decision(theta, speed), lbx, ubx)
            f0 = float(nlp.objective(x0, problem.parameters(sides)))
            scale = objective_scale(f0, problem.objective_unit)
        return SolveSetup(nlp, x0, problem.parameters(sides, scale), lbx, ubx, (problem.structure, windows))

    def read(self, setup: SolveSetup, x):
        """``(separated, (courses, speeds))``, checked by the closest-approach formula."""
        self.boxes += [(setup.x0, setup.lbx, setup.ubx), (x, setup.lbx, setup.ubx)]
        theta, speed = self.nlp.unpack(x, self.problem.speed0)
        k, sp = self.problem.snapped(theta, speed)
        if not self.problem.separated(k, sp):  # snapping onto a bound can cross the boundary by rounding
            raw = (self.problem.course0 + theta, speed)
            if self.problem.separated(*raw):
                return True, raw
        return self.problem.separated(k, sp), (k, sp)


class DynamicSearch(Search):
    """The same enumeration on the dynamic model (:mod:`.dynamic.model`), plus the braking modes."""

    def __init__(self, problem: Problem, nlp, backend, warm: SolverStart | None, budget: Budget,
                 model: DynamicModel, screen_limit: float | None = None) -> None:
        super().__init__(problem, nlp, backend, warm, budget)
        self.model = model
        self.screen_limit = MAX_SCREEN_CHOICES if screen_limit is None else screen_limit
        """Discrete choices up to which the screen solves every one (:data:`MAX_SCREEN_CHOICES`, or any number)."""
        self.recovered: Recovery | None = None
        """When no manoeuvre keeps the required distances: the largest share of them one kept (:meth:`continuation`)."""
        self.screened = False
        """Whether the screen solved every discrete choice (:meth:`screen`)."""

    def coverage(self) -> ChoiceCoverage:
        """How many combinations of discrete choices the model has, and whether the screen solved each."""
        return ChoiceCoverage(self.model.choice_count(), self.screened)

    def rescaled(self) -> Answer | None:
        """The best answer as it is: the dynamic model's refinements re-solve it from its own solution."""
        return self.best()

    def run(self, starts):
        best = super().run(starts) or self.every_side(starts) or self.continuation(starts)
        self.limit = len(self.tried) + MAX_REFINEMENTS
        if best is not None:  # every braking mode of the UAVs that brake, at the best answer's sides
            motion, sides, setup = best.motion, best.sides, best.setup
            braking = [i for i, law in enumerate(setup.laws) if law.brakes]
            theta = motion.theta
            speed = np.maximum(motion.v_e, PASSIVE_FLOOR * self.problem.speed0)
            for modes in itertools.product((SpeedLaw.ACTIVE, SpeedLaw.PASSIVE), repeat=len(braking)):
                laws = list(setup.laws)
                for i, mode in zip(braking, modes):
                    laws[i] = mode
                if tuple(laws) != setup.laws:
                    self.attempt(f"braking {', '.join(m.value for m in modes)}", theta, speed, dict(enumerate(sides)), False, laws)
            # the exit's timing has local optima (an early exit bound by the exit window's samples, a
            # late one by the evasion legs' cone): the cheapest choice again with earlier and later
            # exits, the next cheapest with the earliest; then the restarts of the best (:meth:`restart_round`)
            for answer, lags in zip(self.cheapest_choices(2), (EXIT_LAGS, EXIT_LAGS[:1])):
                for lag in lags:
                    self.attempt(f"choice {answer.sides}, exit guess × {lag:g}", answer.motion.theta,
                                 answer.motion.v_e, dict(enumerate(answer.sides)), False, answer.setup.laws, lag)
            # the choices next to the best while that moves, then its restarts, while they pay
            for round_ in range(1, NEIGHBOUR_ROUNDS + 1):
                if not self.cheaper(self.neighbour_round, round_) and not self.restart_rounds():
                    break
            self.screen()
            best = self.best()
        return best

    def screen(self) -> None:
        """Every discrete choice (:meth:`.DynamicModel.every_choice`, when there are at most :attr:`screen_limit`)
        solved by SLSQP (:mod:`.backends.slsqp`) from its nearest start (the answer's speeds made to fit it)
        and from :data:`SCREEN_RANDOM_STARTS` random ones (:meth:`.DynamicModel.random_start`):
        a choice's NLP is not convex, and the refinements reach only the choices near the best answer's.
        The cheapest screened choices below the best answer are then solved by the chosen method from
        the screen's points (:data:`POLISHED_CHOICES`)."""
        slsqp = backends.backend("slsqp")
        best, rng = self.best(), np.random.default_rng(SCREEN_SEED)
        choices = self.model.every_choice(best.motion)
        if len(choices) > self.screen_limit:
            return
        self.limit, first = math.inf, len(self.answers)
        names, turns = self.problem.names, self.problem.structure.turn
        for choice in choices:
            directions = [f"{name} {TurnDirection.of(t).label}" for name, t, may in zip(names, choice.theta, turns) if may]
            label = f"screen: sides {choice.sides}, {', '.join(directions) or 'no turns'}, laws {law_names(choice.laws)}"
            starts = [(choice, "nearest", 1.0)] + [(self.model.random_start(choice, rng, SCREEN_MAX_TURN),
                                                    f"random {k + 1}", float(rng.uniform(0.5, 2.0)))
                                                   for k in range(SCREEN_RANDOM_STARTS)]
            for start, kind, lag in starts:
                self.attempt(f"{label}, {kind}", start.theta, start.speed, dict(enumerate(start.sides)), True,
                             start.laws, lag, backend=slsqp)
        screened = [a for a in self.answers[first:] if a.objective < best.objective * (1.0 - RESTART_GAIN)]
        self.screened = not self.budget.exhausted()  # (a budget that ran out skipped the rest)
        for answer in cheapest_by_choice(screened)[:POLISHED_CHOICES]:
            a_setup = answer.setup
            self.attempt(f"choice {answer.sides}, polished from the screen", answer.motion.theta, answer.motion.v_e,
                         dict(enumerate(answer.sides)), True, a_setup.laws, a_setup.key[-1],
                         previous=answer.start(x=answer.motion.x))

    def continuation(self, starts) -> Answer | None:
        """When no start gave a separated manoeuvre: the required distances scaled by a share, bisected
        (:data:`RECOVERY_STEPS`), each share solved from the last share's answer and its choice's neighbours
        (:meth:`around`), else from the starts, and the full distances solved around every answer found (a
        continuation: manoeuvres that no start's NLP reached, as two paper vehicles head-on 2000 m apart
        need: braking, which no start of theirs does). Returns the full distances' answer,
        or None with :attr:`recovered` set to the largest share kept (the manoeuvre the search found that
        keeps the most separation, flown by the vehicles' dynamics) when some share was kept."""
        lo, hi = 0.0, 1.0
        for _ in range(0 if self.budget.exhausted() else RECOVERY_STEPS):
            share = 0.5 * (lo + hi)
            search = DynamicSearch(self.problem, self.nlp, self.backend, None, self.budget,
                                    self.model.with_distances(share))
            prefix = f"recovery at {share:.4g} of the distances: "
            if self.recovered is not None:
                search.around(self.recovered.answer, prefix + "from the last share's answer")
            answer = search.best() or search.first_answer(starts, prefix)
            self.absorb(search)
            if answer is None:
                hi = share
                continue
            lo, self.recovered = share, Recovery(share, answer, search.model)
            self.around(answer, f"full distances from the answer at {share:.4g} of them")
            if self.answers:
                return self.best()
        return None

    def around(self, answer: Answer, label: str) -> None:
        """An answer's discrete choice solved again on this search's model from its solution, and if that
        gives no optimum, every choice next to it (:meth:`.DynamicModel.neighbours`)."""
        motion, setup = answer.motion, answer.setup
        values = self.model.named(setup, motion.x, motion.theta, motion.v_e)
        self.attempt(label, motion.theta, motion.v_e, dict(enumerate(answer.sides)), True, setup.laws,
                     setup.key[-1], previous=SolverStart(values=values))
        for start in [] if self.answers else self.model.neighbours(setup, motion, answer.sides):
            self.attempt_choice(start, f"{label}, {start.label}", setup.key[-1])

    def absorb(self, search: Search) -> None:
        """Count another search's solves as this one's."""
        self.tried += search.tried
        self.iterations += search.iterations
        self.solve_time += search.solve_time

    def first_answer(self, starts, prefix: str) -> Answer | None:
        """The starts in turn until one gives an optimum (labels prefixed); that answer or None."""
        for start in starts:
            self.attempt(prefix + start.label, start.theta, start.speed, start.forced, start.distinct)
            if self.answers:
                return self.answers[0]
        return None

    def every_side(self, starts):
        """When no start gave an optimum: each start with every combination of passing sides (at most
        :data:`MAX_SIDE_ROWS` rows), as three 'paper' UAVs need, whose one feasible combination (1, 2, 2)
        no start is beyond; the cheapest answer or None."""
        rows = len(self.problem.structure.rows)
        for start in starts if rows <= MAX_SIDE_ROWS else ():
            for sides in itertools.product(Side, repeat=rows):
                self.attempt(f"{start.label}, sides {sides}", start.theta, start.speed, dict(enumerate(sides)), False)
        return self.best()

    def cheaper(self, search, *args) -> bool:
        """Whether ``search(*args)`` found an optimum cheaper (by :data:`RESTART_GAIN`) than the best before it."""
        before = self.best().objective
        search(*args)
        return self.best().objective < before - RESTART_GAIN * abs(before)

    def restart_rounds(self) -> bool:
        """Rounds of restarts of the best answer while a round finds a cheaper optimum; whether one did."""
        for round_ in range(1, RESTART_ROUNDS + 1):
            if not self.cheaper(self.restart_round, "" if round_ == 1 else f" (round {round_})"):
                return round_ > 1
        return True

    def neighbour_round(self, round_: int) -> None:
        """Every discrete choice one change away from the best answer's (:meth:`.DynamicModel.neighbours`):
        each speed law, course interval and passing side, one at a time."""
        best = self.best()
        motion, sides, setup = best.motion, best.sides, best.setup
        suffix = "" if round_ == 1 else f" (round {round_})"
        for start in self.model.neighbours(setup, motion, sides):
            self.attempt_choice(start, start.label + suffix, setup.key[-1])

    def attempt_choice(self, start: ChoiceStart, label: str, exit_lag: float) -> None:
        """Solve a discrete choice from its start (:class:`.ChoiceStart`: another answer's solution made to
        fit); distinct, since a choice has local optima."""
        self.attempt(label, start.theta, start.speed, dict(enumerate(start.sides)), True, start.laws, exit_lag,
                     previous=SolverStart(values=start.values))

    def restart_round(self, suffix: str) -> None:
        """The best answer solved again with the windows reset to its transients, then that one's answer
        moved (:meth:`.DynamicModel.restarts`); ``suffix`` ends their labels."""
        for answer in self.cheapest_choices(1):
            self.restart(answer, "windows reset to the transients" + suffix,
                         self.model.tight_windows(answer.setup, answer.motion.x))
        for answer in self.cheapest_choices(1):
            for label, x, theta in self.model.restarts(answer.setup, answer.motion):
                self.restart(answer, label + suffix, x, theta)

    def restart(self, answer, label, x, theta=None) -> None:
        """An answer's choice solved again from ``x`` (its solution changed; None: skipped), with its
        multipliers: IPOPT, started cold, re-centres in its barrier and finds the same optimum again.
        ``theta`` (default the answer's) chooses the course windows; another window's NLP starts
        without the multipliers (:meth:`attempt`)."""
        if x is not None:
            motion, sides, setup = answer.motion, answer.sides, answer.setup
            theta = motion.theta if theta is None else theta
            self.attempt(f"choice {sides}, {label}", theta, motion.v_e, dict(enumerate(sides)), True,
                         setup.laws, setup.key[-1], previous=answer.start(x=x, multipliers=True))

    def cheapest_choices(self, count: int) -> list:
        """The best answer of each of the ``count`` cheapest discrete choices (passing sides, speed laws,
        course windows and turn directions)."""
        return cheapest_by_choice(self.answers)[:count]

    def rescue(self, starts) -> None:
        """The recovery search of the instantaneous model from the starts (max-min separation), and the
        dynamic NLP from its motion when that is separated: its large turns can reach a choice that no
        analytic start led to (closed-loop campaign seed 249, the first UAV unable to turn: every start
        infeasible, the recovery optimal)."""
        for start in starts:
            lbx, ubx, _ = self.problem.bounds_for(start.theta)
            self.boxes.append((np.clip(self.nlp.decision(start.theta, start.speed), lbx, ubx), lbx, ubx))
        super().rescue(starts)

    def prepare(self, theta, speed, sides, laws, exit_lag, previous=None) -> SolveSetup:
        return self.model.setup(theta, speed, sides, laws, exit_lag, previous)

    def read(self, setup: SolveSetup, x):
        """``(feasible, commands)``; values within rounding of a bound (onsets at 0) are put on it."""
        for bound in (setup.lbx, setup.ubx):
            near = np.isfinite(bound) & (np.abs(x - bound) <= STOP_TOL * np.maximum(1.0, np.abs(bound)))
            x = np.where(near, bound, x)
        return self.model.motion(setup, x)


def cheapest_by_choice(answers: list[Answer]) -> list[Answer]:
    """The cheapest answer of each discrete choice, cheapest first."""
    best: dict = {}
    for answer in sorted(answers, key=lambda a: a.objective):
        best.setdefault(answer.choice, answer)
    return list(best.values())



def max_min_recovery(problem: Problem, nlp, boxes) -> tuple[np.ndarray, np.ndarray, str]:
    """When no manoeuvre keeps d_min: the one that maximises the smallest separation, and why.

    Like DAIDALUS's recovery bands. The smallest closest approach over all pairs is maximised by
    a bounded derivative-free search (Powell) from every start tried, within the same limits and
    hazard windows; the reason names the binding pair and the limits the answer sits on.
    """
    from scipy.optimize import minimize

    names, speed0 = problem.names, problem.speed0

    def motion(x, lbx, ubx):
        return problem.snapped(*nlp.unpack(np.clip(x, lbx, ubx), speed0))

    def smallest(x, lbx, ubx):  # of the distances over their requirements: pairs and zones alike
        return float(np.min(problem.clearance_ratios(*motion(x, lbx, ubx))))

    best = None
    for x0, lbx, ubx in boxes:
        x = x0
        if x.size:
            r = minimize(lambda z, lo=lbx, hi=ubx: -smallest(z, lo, hi), x0, method="Powell", bounds=list(zip(lbx, ubx)),
                         options={"xtol": 1e-8, "ftol": 1e-12, "maxfev": 400 * x.size})
            x = np.clip(r.x, lbx, ubx)
        value = smallest(x, lbx, ubx)
        if best is None or value > best[0]:
            best = (value, x, lbx, ubx)
    value, x, lbx, ubx = best
    k, sp = motion(x, lbx, ubx)
    row = int(np.argmin(problem.clearance_ratios(k, sp)))
    a, b = problem.structure.rows[row]
    required = problem.pair_objects[row].d_min
    other = names[b] if b >= 0 else f"zone {problem.row_zones[row].name}"
    scale = np.maximum(1.0, np.abs(ubx - lbx))
    binding, i_x = [], 0
    for i, name in enumerate(names):
        if problem.structure.turn[i]:
            if min(x[i_x] - lbx[i_x], ubx[i_x] - x[i_x]) <= 1e-6 * scale[i_x]:
                binding.append(f"{name} at a course limit")
            i_x += 1
    for i, name in enumerate(names):
        if problem.structure.speed[i]:
            if x[i_x] - lbx[i_x] <= 1e-6 * scale[i_x]:
                binding.append(f"{name} at its lowest speed")
            elif ubx[i_x] - x[i_x] <= 1e-6 * scale[i_x]:
                binding.append(f"{name} at its highest allowed speed")
            i_x += 1
    limits = "; binding: " + ", ".join(binding) if binding else ""
    return k, sp, (f"no manoeuvre within the limits keeps the required distances: the best reaches "
                   f"{value * required:.6g} m (required {required:.6g} m) between {names[a]} and {other}{limits}")

