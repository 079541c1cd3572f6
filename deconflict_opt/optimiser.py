"""``solve(encounter)``: the coordinated manoeuvre as a nonlinear program.

Describe → solve → result. The discrete choice (the side on which each pair passes) is
enumerated from analytic warm starts — both boundaries of the worst pair's dangerous area —
each choice is solved as a smooth NLP (:mod:`.formulation`) by IPOPT or by SQP, every candidate
is checked against the closest-approach formula, and the cheapest feasible one is kept.
The result lists every alternative tried.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from collections.abc import Mapping
from enum import Enum

import numpy as np

from . import _checks
from .analytic import (course_bands, disturbance_matrix, nearest_safe_course_speed, nearest_safe_courses,
                       nearest_safe_speeds)
from .analytic.cone import SAME_MOTION_TOL, CollisionCone, same_motion
from .analytic.cpa import below_separation, closest_approach_arrays, pairwise_closest_approach
from .angles import FULL_CIRCLE, arcs_complement, arcs_contain, arcs_intersection, wrap_pi, wrap_pm180_deg
from .encounter import Encounter
from .errors import InvalidInputError, InvalidTypeError
from .dynamic_problem import ChoiceStart, DynamicModel, needs_dynamics
from .dynamics import PASSIVE_FLOOR, SpeedLaw, law_names
from .backends import BackendResult
from .budget import Budget
from .formulation import Parameters, SolverStart, SolveSetup, Structure, nlp_for, objective_scale, warm_choice
from .options import Limits, SolverOptions, Weights
from .resolution import Alternative, Manoeuvre, PairSeparation, Resolution, SolverStats, speed_unchanged
from .status import Status


RELATIVE_SPEED_FLOOR = 0.01
"""m/s: relative speed changes are taken relative to at least this (a hovering UAV has no scale)."""
SQPMETHOD_MAX_VARS = 8
"""Beyond this many decision variables method="sqpmethod" hands over to IPOPT (circle problem: qrqp
took 0.4 s at n = 5 and over a minute at n = 20, IPOPT 0.8 s)."""
MAX_PAIR_STARTS = 2
"""Dangerous pairs (worst first) whose analytic nearest points seed the enumeration."""
STOP_TOL = SAME_MOTION_TOL
"""Speeds within this (relative) of a bound sit on it; course changes (rad) within it are zero."""
EXIT_LAGS = (0.0, 2.0)
"""Exit guesses (entry transients after the evasion legs' closest approach) re-tried at the best choice
(the first also at the next best)."""
RESTART_ROUNDS = 3
"""Rounds of restarts of the best answer (:meth:`_DynamicSearch.restart_round`): another round follows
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
"""Bisection steps on the share of the required distances in the dynamic recovery (:meth:`_DynamicSearch.continuation`):
the largest share a manoeuvre found keeps, to 2^-6 (each step solves about a dozen NLPs)."""
SCREEN_RANDOM_STARTS = 1
"""Random starts of every discrete choice in the screen (:meth:`_DynamicSearch.screen`), beside its nearest."""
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
at its own scale (:meth:`_Search.rescaled`)."""
RESCALE_ROUNDS = 3
"""Re-solves at a new scale, at most, in a row."""
NEIGHBOUR_ROUNDS = 4
"""Rounds of the search over the discrete choices next to the best answer's (:meth:`_DynamicSearch.neighbour_round`):
another round follows one that found a cheaper optimum, from that one."""


class Method(str, Enum):
    """Numerical method of :func:`solve`."""

    IPOPT = "ipopt"
    """IPOPT through CasADi."""
    SQP = "sqp"
    """Sequential QP, QP subproblems through qpsolvers (OSQP by default)."""
    SQPMETHOD = "sqpmethod"
    """CasADi's SQP with its active-set QP qrqp, the fastest for a few UAVs; IPOPT where it fails
    or the problem is larger (:data:`SQPMETHOD_MAX_VARS`)."""


def _method(method) -> Method:
    try:
        return Method(method)
    except ValueError:
        raise InvalidInputError(f"method must be one of {[m.value for m in Method]}, got {method!r}") from None


class Problem:
    """One encounter in the NLP's terms: parameters, bounds and per-pair cones."""

    def __init__(self, encounter: Encounter, weights: Weights, limits: Limits) -> None:
        self.encounter = encounter
        uavs = encounter.uavs
        self.names = [u.name for u in uavs]
        unknown = sorted(set(weights.responsibility) - set(self.names))
        if unknown:
            raise InvalidInputError(f"Weights.responsibility: no UAV named {unknown}")
        self.zones = encounter.zones
        self.structure = Structure(tuple(u.can_turn for u in uavs), tuple(u.can_change_speed for u in uavs),
                                   len(self.zones))
        self.course0 = np.radians([u.course_deg for u in uavs])
        self.speed0 = np.array([u.speed for u in uavs])
        r = np.array([weights.responsibility.get(n, 1.0) for n in self.names])
        scale = (np.full(len(uavs), weights.speed_scale) if weights.speed_scale
                 else np.maximum(self.speed0, RELATIVE_SPEED_FLOOR))
        self.course_weight = weights.course / r
        self.speed_weight = weights.speed / (r * scale ** 2)
        lo = np.array([max(u.vehicle.min_speed, limits.min_speed_factor * u.speed) for u in uavs])
        hi = np.array([min(u.vehicle.max_speed, limits.max_speed_factor * u.speed) for u in uavs])
        self.speed_bounds = tuple(zip(lo.tolist(), hi.tolist()))
        self.limits = limits
        # one relative-form Pair per constraint row: UAV pairs, then (UAV, zone) with the zone motionless
        self.row_zones = [None] * len(self.structure.pairs) + [z for z in self.zones for _ in uavs]
        """The keep-out zone of each constraint row (None for a pair of UAVs)."""
        self.pair_objects = [encounter.pair(a, b) for a, b in self.structure.pairs]
        self.pair_objects += [encounter.zone_pair(i, z) for z in self.zones for i in range(len(uavs))]
        self.row_names = [f"{self.names[a]}-{self.names[b]}" for a, b in self.structure.pairs]
        self.row_names += [f"{self.names[i]}-zone {z.name}" for z in self.zones for i in range(len(uavs))]
        self.cones = [None if p.separation_lost else CollisionCone.of(p) for p in self.pair_objects]
        self.speed_lo, self.speed_hi = lo, hi
        self.windows = [self._course_windows(i) if u.can_turn else [] for i, u in enumerate(uavs)]
        self.dynamic = needs_dynamics(encounter)
        # the weights' size, proportional to them, scales an NLP whose start costs nothing (time: dynamic only)
        used = (weights.course, weights.speed) + ((weights.time,) if self.dynamic else ())
        self.objective_unit = max(used) / float(r.min())

    def _course_windows(self, i: int) -> list[tuple[float, float]]:
        """Intervals of course change (rad) allowed to UAV i: within ±max change, outside hazard sectors.

        Worked out relative to the programme course, so the only cut of the θ line is the reverse
        course (θ = ±180°), where θ's own range ends anyway.
        """
        k0 = math.degrees(self.course0[i])
        span = self.limits.max_course_change_deg
        forbidden = [(lo - k0, hi - k0 + (360.0 if hi - lo >= 360.0 else 0.0))
                     for lo, hi in self.encounter.forbidden_courses(i)]
        if span >= 180.0 and not forbidden:
            return [(-math.pi, math.pi)]  # (what the arcs below give for the whole circle)
        reach = FULL_CIRCLE if span >= 180.0 else ((-span, span),)
        windows = []
        for lo, hi in arcs_intersection(reach, arcs_complement(forbidden)):
            if (lo, hi) == FULL_CIRCLE[0]:
                return [(-math.pi, math.pi)]
            start = float(wrap_pm180_deg(lo))
            end = start + (hi - lo) % 360.0
            pieces = [(start, end)] if end <= 180.0 else [(start, 180.0), (-180.0, end - 360.0)]
            windows += [(math.radians(a), math.radians(b)) for a, b in pieces if b > a]
        return windows

    def bounds_for(self, theta) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """Bounds of the decision vector with each turning UAV in the allowed window nearest ``theta``.

        The allowed courses are a union of windows (hazard sectors cut them): which window is a
        discrete choice, taken from the start like the passing sides.
        """
        lo, hi, chosen = [], [], []
        for i in range(len(self.windows)):
            if self.structure.turn[i]:
                a, b, j = self.window(i, theta[i])
                lo.append(a)
                hi.append(b)
                chosen.append(j)
        speed = list(self.structure.speed)
        return (np.concatenate([lo, self.speed_lo[speed]]), np.concatenate([hi, self.speed_hi[speed]]),
                tuple(chosen))

    def window(self, i: int, theta: float) -> tuple[float, float, int]:
        """UAV i's allowed course-change interval nearest ``theta`` (rad), and its index."""
        gaps = [0.0 if a <= theta <= b else min(abs(theta - a), abs(theta - b)) for a, b in self.windows[i]]
        j = gaps.index(min(gaps))  # (the first of the nearest, as argmin)
        return (*self.windows[i][j], j)

    def parameters(self, sides, objective_scale: float = 1.0) -> np.ndarray:
        gamma = np.array([c.gamma(s) for c, s in zip(self.cones, sides)])
        sign = np.array([1.0 if s == 1 else -1.0 for s in sides])
        return Parameters(self.course0, self.speed0, self.course_weight, self.speed_weight, gamma, sign,
                          objective_scale).vector()

    def sides_at(self, theta, speed) -> tuple[int, ...]:
        """Passing side of every pair at a motion: the cone boundary it is beyond (or nearest to)."""
        k = self.course0 + theta
        sides = []
        for (a, b), cone in zip(self.structure.rows, self.cones):
            kb, vb = (k[b], speed[b]) if b >= 0 else (0.0, 0.0)
            m1, m2 = (cone.margin(s, k[a], speed[a], kb, vb) for s in (1, 2))
            sides.append(1 if m1 <= m2 else 2)
        return tuple(sides)

    def snapped(self, theta, speed):
        """Courses (rad) and speeds with near-identical motions made identical, and limits exact.

        A speed within rounding of its bound is put on it and a course change within rounding of
        zero is zero. A pair whose optimum is zero relative velocity (equal speeds, courses matched) is safe only
        exactly there; an ulp apart, its relative course is anything. Copying one UAV's motion to
        the other restores the exact point the solver converged to.
        """
        theta = np.where(np.abs(theta) <= STOP_TOL, 0.0, theta)  # "no turn" exactly
        v = np.array(speed, dtype=float)
        for bound in (self.speed_lo, self.speed_hi):  # a stop (V = 0) must be exact for the CPA check
            v = np.where(np.abs(v - bound) <= STOP_TOL * np.maximum(1.0, bound), bound, v)
        k = self.course0 + theta
        for a, b in self.structure.pairs:
            if same_motion(k[a], v[a], k[b], v[b]):
                k[b], v[b] = k[a], v[a]
        return k, v

    def separated(self, k, speed) -> bool:
        """Every pair keeps d_min and every UAV its distance from every zone, at courses ``k`` (rad) and
        speeds, by the closest-approach formula."""
        ratios = self.clearance_ratios(k, speed)
        return not below_separation(ratios, 1.0).any()

    def clearance_ratios(self, k, speed) -> np.ndarray:
        """Closest approach of every constraint row over its required distance (d_min or zone radius)."""
        d, _ = self.separations(k, speed)
        ratios = [d[a, b] / self.encounter.d_min for a, b in self.structure.pairs]
        if self.zones:
            zd, _ = self.zone_clearances(k, speed)
            ratios += [zd[i, j] / z.radius for j, z in enumerate(self.zones) for i in range(len(self.names))]
        return np.array(ratios)

    def zone_clearances(self, k, speed):
        """Closest approach of each UAV (rows) to each zone centre (columns), and when."""
        x = np.array([u.x for u in self.encounter.uavs])[:, None]
        y = np.array([u.y for u in self.encounter.uavs])[:, None]
        cx = np.array([z.x for z in self.zones])[None, :]
        cy = np.array([z.y for z in self.zones])[None, :]
        vx, vy = (speed * np.sin(k))[:, None], (speed * np.cos(k))[:, None]
        return closest_approach_arrays(cx - x, cy - y, -vx, -vy)  # broadcast to (UAV, zone)

    def separations(self, k, speed) -> np.ndarray:
        """Closest approach of every pair at courses ``k`` (rad) and speeds (the CPA formula, not the cones)."""
        x = np.array([u.x for u in self.encounter.uavs])
        y = np.array([u.y for u in self.encounter.uavs])
        d, t = pairwise_closest_approach(x, y, speed * np.sin(k), speed * np.cos(k))
        return d, t


@dataclasses.dataclass(frozen=True)
class Start:
    """A start of the search: a motion (course changes in rad, speeds) and the passing sides it was made
    for (``forced``: row index -> side; the other rows pass on the side the motion is beyond). A
    ``distinct`` start is solved even when its choice already was (another local optimum of it)."""

    label: str
    theta: np.ndarray
    speed: np.ndarray
    forced: Mapping[int, int] = dataclasses.field(default_factory=dict)
    distinct: bool = False


@dataclasses.dataclass(frozen=True)
class Answer:
    """A checked optimum of one discrete choice: its objective, the model's reading of it (``motion``),
    the back-end's result, the rows' passing sides and the NLP setup it was solved with."""

    objective: float
    motion: object
    result: BackendResult
    sides: tuple[int, ...]
    setup: SolveSetup

    @property
    def choice(self) -> tuple:
        """The discrete choice: passing sides, speed laws, course windows (turn directions)."""
        return self.sides, self.setup.laws, self.setup.key[1]


@dataclasses.dataclass(frozen=True)
class Recovery:
    """The dynamic recovery: the largest ``share`` of the required distances a manoeuvre found keeps, its
    answer, and the model (distances times ``share``) it was solved on."""

    share: float
    answer: Answer
    model: DynamicModel


def _pair_starts(problem: Problem, a: int, b: int):
    """The analytic nearest points of one pair (both passing sides), other UAVs holding."""
    enc = problem.encounter
    pair = enc.pair(a, b)
    ua, ub = enc.uavs[a], enc.uavs[b]
    fa, fb = enc.forbidden_courses(a), enc.forbidden_courses(b)
    label = f"{ua.name}-{ub.name}"
    q = problem.structure.pairs.index((a, b) if a < b else (b, a))
    produced = False
    for side in (1, 2):
        theta, speed = np.zeros(len(enc.uavs)), problem.speed0.copy()
        if ua.can_turn and ub.can_turn:
            r = nearest_safe_courses(pair, fa, fb, side=side)
            theta[a] = math.radians(wrap_pm180_deg(r.course1_deg - pair.course1_deg))
            theta[b] = math.radians(wrap_pm180_deg(r.course2_deg - pair.course2_deg))
        elif ua.can_turn and ub.can_change_speed:
            r = nearest_safe_course_speed(pair, max(pair.speed2, 1e-3) / 30.0, fa, side=side)
            theta[a], speed[b] = math.radians(wrap_pm180_deg(r.course1_deg - pair.course1_deg)), r.speed2
        elif ub.can_turn and ua.can_change_speed:
            r = nearest_safe_course_speed(pair.swapped(), max(pair.speed1, 1e-3) / 30.0, fb, side=side)
            theta[b], speed[a] = math.radians(wrap_pm180_deg(r.course1_deg - pair.course2_deg)), r.speed2
        elif ua.can_change_speed or ub.can_change_speed:
            r = nearest_safe_speeds(pair, problem.speed_lo[a] if ua.can_change_speed else pair.speed1,
                                    problem.speed_lo[b] if ub.can_change_speed else pair.speed2, side=side)
            speed[a], speed[b] = r.speed1, r.speed2
        else:
            continue
        if r.status is Status.OPTIMAL:
            produced = True
            yield Start(f"analytic side {side} of {label}", theta, speed, {q: side})
    for i, uav in ((a, ua), (b, ub)) if not produced else ():  # one UAV alone: its band edges
        if uav.can_turn:
            own = course_bands(pair, 1 if i == a else 2)
            for lo, hi in own:
                if arcs_contain(((lo, hi),), uav.course_deg):
                    for edge in (lo, hi):
                        theta = np.zeros(len(enc.uavs))
                        theta[i] = math.radians(wrap_pm180_deg(edge - uav.course_deg))
                        # two edges of one band can lie on the same boundary: distinct local optima
                        yield Start(f"course band edge of {uav.name} ({label})", theta, problem.speed0.copy(), {}, True)


def analytic_starts(problem: Problem):
    """Motions from the analytic method, for every dangerous pair (worst first, at most MAX_PAIR_STARTS),
    and the uniform turns of all UAVs to either side (a roundabout, for symmetric encounters)."""
    starts = []
    conflicts = disturbance_matrix(problem.encounter).conflicts()
    for a_name, b_name, _, _ in conflicts[:MAX_PAIR_STARTS]:
        starts += _pair_starts(problem, problem.encounter.index(a_name), problem.encounter.index(b_name))
    turns = [abs(t) for start in starts for t in start.theta if t != 0.0]
    if turns and sum(problem.structure.turn) > 2:
        step = float(np.median(turns))
        for sign, side in ((1.0, "right"), (-1.0, "left")):
            theta = np.where(problem.structure.turn, sign * step, 0.0)
            starts.append(Start(f"all turn {side} {math.degrees(step):.3g}°", theta, problem.speed0.copy()))
    return starts


def _worst_pair_index(problem: Problem) -> int:
    """Index (in the structure's pair order) of the pair with the smallest closest approach now."""
    d, _ = problem.separations(problem.course0, problem.speed0)
    return int(np.argmin([d[a, b] for a, b in problem.structure.pairs]))


def guess_start(problem: Problem, guess) -> Start:
    """A user's warm start: a previous Resolution or a mapping name -> (course_deg, speed)."""
    if isinstance(guess, Resolution):
        guess = {m.uav: (m.course_deg, m.speed) for m in guess.manoeuvres}
    if not isinstance(guess, Mapping):
        raise InvalidTypeError(f"warm_start must be a Resolution or a mapping name -> (course_deg, speed), got {guess!r}")
    theta, speed = np.zeros(len(problem.names)), problem.speed0.copy()
    for name, (course_deg, v) in guess.items():
        i = problem.encounter.index(name)
        theta[i] = wrap_pi(math.radians(course_deg) - problem.course0[i])
        speed[i] = float(v)
    return Start("warm start", theta, speed, {}, True)


def _resolution(problem, status, reason, k, speed, objective, stats, alternatives, warm=None) -> Resolution:
    enc = problem.encounter
    d, t = problem.separations(k, speed)
    manoeuvres = []
    for i, u in enumerate(enc.uavs):
        changed = not speed_unchanged(float(speed[i]), u.speed)
        course = u.course_deg if k[i] == problem.course0[i] else float(math.degrees(k[i]) % 360.0)
        manoeuvres.append(Manoeuvre(u.name, course, float(speed[i]), 0.0, 0.0, "instant" if changed else "none",
                                    math.inf, float(wrap_pm180_deg(course - u.course_deg))))
    seps = tuple(PairSeparation(enc.uavs[a].name, enc.uavs[b].name, float(d[a, b]), float(t[a, b]))
                 for a, b in problem.structure.pairs)
    zd, zt = problem.zone_clearances(k, speed)
    zones = tuple(PairSeparation(u.name, z.name, float(zd[i, j]), float(zt[i, j]))
                  for j, z in enumerate(problem.zones) for i, u in enumerate(enc.uavs))
    return Resolution(status=status, reason=reason, encounter=enc, manoeuvres=tuple(manoeuvres), separations=seps,
                      time_loss={u.name: 0.0 for u in enc.uavs}, objective=float(objective), stats=stats,
                      alternatives=tuple(alternatives), speed_bounds=problem.speed_bounds,
                      max_course_change_deg=problem.limits.max_course_change_deg, zone_clearances=zones,
                      warm=warm)


def solve(encounter: Encounter, method: str | Method = Method.IPOPT, weights: Weights | None = None,
          limits: Limits | None = None, warm_start=None, qp_solver: str = "osqp", keep_choice: bool = False,
          time_limit: float | None = None, progress=None, should_stop=None,
          solver_options: SolverOptions | None = None) -> Resolution:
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

    Returns
    -------
    Resolution
        Checked by the closest-approach formula; ``Resolution.verify()`` flies it independently.
    """
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    method = _method(method)
    _checks.text("qp_solver", qp_solver)
    if method is Method.SQP:  # (the only method that uses it; qpsolvers takes a while to import)
        from .backends.sqp import installed_qp_solver
        installed_qp_solver(qp_solver)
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
            return _resolution(problem, Status.LOSS_OF_SEPARATION,
                               f"{name} already {pair.distance:.6g} m apart (required {pair.d_min:.6g} m) at t = 0",
                               course0, speed0, 0.0, stats0, ())
    if problem.separated(course0, speed0):
        return _resolution(problem, Status.NO_CONFLICT, "every pair and zone keeps its distance on the programme", course0,
                           speed0, 0.0, stats0, ())
    free = [turn or (change and hi > lo) for turn, change, lo, hi in
            zip(problem.structure.turn, problem.structure.speed, problem.speed_lo, problem.speed_hi)]
    if not any(free):  # (a hovering UAV that may only brake has nothing to change either)
        return _resolution(problem, Status.INFEASIBLE, "no UAV may turn or change speed", course0, speed0, 0.0,
                           stats0, ())
    boxed = [name for name, turn, w in zip(problem.names, problem.structure.turn, problem.windows) if turn and not w]
    if boxed:
        return _resolution(problem, Status.INFEASIBLE, f"every course within ±{limits.max_course_change_deg:g}° is "
                           f"forbidden to {', '.join(boxed)} (hazard sectors)", course0, speed0, 0.0, stats0, ())
    t_build = time.perf_counter()
    nlp, built = nlp_for(problem.structure)  # the dynamic model uses it for its recovery motion
    build_time = time.perf_counter() - t_build
    warm = warm_start.warm if isinstance(warm_start, Resolution) else None
    if keep_choice and (warm is None or warm.x is None):
        raise InvalidInputError(f"keep_choice needs warm_start = an optimal Resolution, got {warm_start!r}")
    model = DynamicModel(problem, weights) if problem.dynamic else None
    backend = _backend(method, qp_solver, solver_options)
    search = (_DynamicSearch(problem, nlp, backend, warm, budget, model) if model
              else _Search(problem, nlp, backend, warm, budget))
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
        return _cut_short(problem, search, best, stats, budget)
    if best is None and model and search.recovered is not None:
        return _recovery_resolution(problem, search.recovered, stats, tried)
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
        return _resolution(problem, status, reason, k, sp, float(nlp.objective(
            nlp.decision(wrap_pi(k - course0), sp), problem.parameters(tried[0].sides))), stats, tried)
    return _answer_resolution(problem, search, best, stats)


def _answer_resolution(problem: Problem, search: _Search, best: Answer, stats: SolverStats,
                       status: Status = Status.OPTIMAL, reason: str = "") -> Resolution:
    """The Resolution of the search's best answer, with its warm data (for re-planning)."""
    objective, motion, res, sides, setup = best.objective, best.motion, best.result, best.sides, best.setup
    model = search.model if isinstance(search, _DynamicSearch) else None
    warm = SolverStart(key=(sides, setup.key), x=res.x, p=setup.p, lam_g=res.lam_g, lam_x=res.lam_x,
                       hessian=res.hessian, sides=sides, laws=setup.laws, exit_lag=setup.key[-1] if model else 1.0)
    if model:
        motion = dataclasses.replace(motion, closest=model.closest(setup, motion))
        return dynamic_resolution(problem, motion, objective, stats, search.tried, warm, status, reason)
    k, sp = motion
    return _resolution(problem, status, reason, k, sp, objective, stats, search.tried, warm)


def _cut_short(problem: Problem, search: _Search, best: Answer | None, stats: SolverStats, budget: Budget) -> Resolution:
    """The best answer so far of a search its budget ended, with the status that says why; the programme
    when there is none yet."""
    reason = budget.reason(len(search.tried))
    if best is not None:
        return _answer_resolution(problem, search, best, stats, budget.stopped, reason)
    return _resolution(problem, budget.stopped, reason.split(":")[0] + ": no answer yet (the programme)",
                       problem.course0, problem.speed0, 0.0, stats, search.tried)


def _recovery_resolution(problem: Problem, recovered: Recovery, stats: SolverStats, tried) -> Resolution:
    """``infeasible``, with the recovery's manoeuvre (flown by the vehicles' dynamics) and why."""
    answer = recovered.answer
    motion = dataclasses.replace(answer.motion, closest=recovered.model.closest(answer.setup, answer.motion))
    distance = motion.closest.distance
    required = np.array([pair.d_min for pair in problem.pair_objects])
    row = int(np.argmin(distance / required))
    reason = (f"no manoeuvre found within the vehicles' dynamics and limits keeps the required distances (no "
              f"start or continuation converged): the one found keeping the most keeps {recovered.share:.4g} of "
              f"them, {distance[row]:.6g} m (required {required[row]:.6g} m) for {problem.row_names[row]}")
    return dynamic_resolution(problem, motion, answer.objective, stats, tried, status=Status.INFEASIBLE,
                              reason=reason)


def dynamic_resolution(problem, motion, objective, stats, alternatives, warm=None, status=Status.OPTIMAL,
                       reason="") -> Resolution:
    """The Resolution of a dynamic answer (``motion``: a :class:`.PlannedMotion` whose ``closest`` approaches
    :meth:`.DynamicModel.closest` refined); separations as planned (``verify()`` flies
    them independently)."""
    enc = problem.encounter
    manoeuvres = []
    for i, u in enumerate(enc.uavs):
        theta = float(motion.theta[i])
        course = u.course_deg if theta == 0.0 else float((u.course_deg + math.degrees(theta)) % 360.0)
        manoeuvres.append(Manoeuvre(u.name, course, float(motion.v_e[i]), float(motion.t_turn[i]),
                                    float(motion.t_brake[i]), motion.laws[i].braking,
                                    float(motion.t_exit[i]), float(wrap_pm180_deg(math.degrees(theta)))))
    names = problem.names
    distance, when = motion.closest.distance, motion.closest.time
    rows = [PairSeparation(names[a], names[b] if b >= 0 else zone.name, float(d), float(t))
            for (a, b), zone, d, t in zip(problem.structure.rows, problem.row_zones, distance, when)]
    pairs = len(problem.structure.pairs)
    return Resolution(status=status, reason=reason, encounter=enc, manoeuvres=tuple(manoeuvres),
                      separations=tuple(rows[:pairs]), time_loss=dict(zip(names, motion.time_loss.tolist())),
                      objective=float(objective), stats=stats, alternatives=tuple(alternatives),
                      speed_bounds=problem.speed_bounds, max_course_change_deg=problem.limits.max_course_change_deg,
                      zone_clearances=tuple(rows[pairs:]), warm=warm,
                      offset=dict(zip(names, motion.offset.tolist())), dynamic=True)


class _Search:
    """The enumeration of discrete choices: one NLP solve per (passing sides, course windows, ...).

    This class solves the instantaneous model; :class:`_DynamicSearch` the dynamic one. They differ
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
        worst = _worst_pair_index(problem)
        for side in (1, 2):  # both passing sides of the worst pair, whatever the starts gave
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
                         previous=SolverStart(key=(best.sides, best.setup.key), x=best.result.x, p=p))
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
        self.recovery = _recovery(problem, self.nlp, self.boxes)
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
        sides = tuple(forced.get(q, side) for q, side in enumerate(problem.sides_at(theta, speed)))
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
        if backend is not None:
            res = backend(setup.nlp, setup.x0, setup.p, setup.lbx, setup.ubx, 0.0)
        else:
            res = self.backend(setup.nlp, setup.x0, setup.p, setup.lbx, setup.ubx, 0.0, mult.lam_g, mult.lam_x,
                               hessian0=mult.hessian)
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


class _DynamicSearch(_Search):
    """The same enumeration on the dynamic model (:mod:`.dynamic_problem`), plus the braking modes."""

    def __init__(self, problem: Problem, nlp, backend, warm: SolverStart | None, budget: Budget,
                 model: DynamicModel) -> None:
        super().__init__(problem, nlp, backend, warm, budget)
        self.model = model
        self.recovered: Recovery | None = None
        """When no manoeuvre keeps the required distances: the largest share of them one kept (:meth:`continuation`)."""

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
        """Every discrete choice (:meth:`.DynamicModel.every_choice`, when there are at most :data:`MAX_SCREEN_CHOICES`)
        solved by SLSQP (:mod:`.backends.slsqp`) from its nearest start (the answer's speeds made to fit it)
        and from :data:`SCREEN_RANDOM_STARTS` random ones (:meth:`.DynamicModel.random_start`):
        a choice's NLP is not convex, and the refinements reach only the choices near the best answer's.
        The cheapest screened choices below the best answer are then solved by the chosen method from
        the screen's points (:data:`POLISHED_CHOICES`)."""
        from .backends import slsqp

        best, rng = self.best(), np.random.default_rng(SCREEN_SEED)
        choices = self.model.every_choice(best.motion)
        if len(choices) > MAX_SCREEN_CHOICES:
            return
        self.limit, first = math.inf, len(self.answers)
        names, turns = self.problem.names, self.problem.structure.turn
        for choice in choices:
            directions = [f"{name} {'left' if t < 0.0 else 'right'}" for name, t, may in zip(names, choice.theta, turns) if may]
            label = f"screen: sides {choice.sides}, {', '.join(directions) or 'no turns'}, laws {law_names(choice.laws)}"
            starts = [(choice, "nearest", 1.0)] + [(self.model.random_start(choice, rng, SCREEN_MAX_TURN),
                                                    f"random {k + 1}", float(rng.uniform(0.5, 2.0)))
                                                   for k in range(SCREEN_RANDOM_STARTS)]
            for start, kind, lag in starts:
                self.attempt(f"{label}, {kind}", start.theta, start.speed, dict(enumerate(start.sides)), True,
                             start.laws, lag, backend=slsqp.solve)
        screened = [a for a in self.answers[first:] if a.objective < best.objective * (1.0 - RESTART_GAIN)]
        for answer in _cheapest_by_choice(screened)[:POLISHED_CHOICES]:
            a_setup = answer.setup
            self.attempt(f"choice {answer.sides}, polished from the screen", answer.motion.theta, answer.motion.v_e,
                         dict(enumerate(answer.sides)), True, a_setup.laws, a_setup.key[-1],
                         previous=SolverStart(key=(answer.sides, a_setup.key), x=answer.motion.x, p=a_setup.p))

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
            search = _DynamicSearch(self.problem, self.nlp, self.backend, None, self.budget,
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

    def absorb(self, search: _Search) -> None:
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
            for sides in itertools.product((1, 2), repeat=rows):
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
            motion, res, sides, setup = answer.motion, answer.result, answer.sides, answer.setup
            theta = motion.theta if theta is None else theta
            self.attempt(f"choice {sides}, {label}", theta, motion.v_e, dict(enumerate(sides)), True,
                         setup.laws, setup.key[-1], previous=SolverStart(key=(sides, setup.key), x=x, p=setup.p,
                                                                  lam_g=res.lam_g, lam_x=res.lam_x))

    def cheapest_choices(self, count: int) -> list:
        """The best answer of each of the ``count`` cheapest discrete choices (passing sides, speed laws,
        course windows and turn directions)."""
        return _cheapest_by_choice(self.answers)[:count]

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


def _cheapest_by_choice(answers: list[Answer]) -> list[Answer]:
    """The cheapest answer of each discrete choice, cheapest first."""
    best: dict = {}
    for answer in sorted(answers, key=lambda a: a.objective):
        best.setdefault(answer.choice, answer)
    return list(best.values())


def _recovery(problem: Problem, nlp, boxes) -> tuple[np.ndarray, np.ndarray, str]:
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


def _backend(method: Method, qp_solver: str, options: SolverOptions):
    """``(nlp, x0, p, lbx, ubx, ubg, lam_g0, lam_x0, hessian0=None) -> BackendResult`` of a method
    (a previous Hessian serves the SQP method only: the others build theirs)."""
    if method is Method.IPOPT:
        from .backends import ipopt
        return lambda *args, hessian0=None: ipopt.solve(*args, options=options)
    if method is Method.SQPMETHOD:
        from .backends import ipopt, sqpmethod

        def fast_then_robust(*args, hessian0=None):
            """sqpmethod first; IPOPT from the same start where it fails (its qrqp is less robust),
            and straight away for larger problems, where its dense QPs lose to IPOPT."""
            if args[1].size > SQPMETHOD_MAX_VARS:
                return ipopt.solve(*args, options=options)
            first = sqpmethod.solve(*args, options=options)
            if first.status is Status.OPTIMAL:
                return first
            second = ipopt.solve(*args, options=options)
            return dataclasses.replace(second, iterations=first.iterations + second.iterations,
                                       solve_time=first.solve_time + second.solve_time,
                                       reason=f"sqpmethod: {first.reason}; ipopt: {second.reason}")
        return fast_then_robust
    from .backends import sqp
    return lambda *args, hessian0=None: sqp.solve(*args, qp_solver=qp_solver, hessian0=hessian0, options=options)
