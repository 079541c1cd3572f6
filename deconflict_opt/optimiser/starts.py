"""Starts of the search: the analytic method's nearest safe points, uniform turns, a user's guess."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping

import numpy as np

from ..analytic import (course_bands, disturbance_matrix, nearest_safe_course_speed, nearest_safe_courses,
                        nearest_safe_speeds)
from ..angles import arcs_contain, wrap_pi, wrap_pm180_deg
from ..errors import InvalidTypeError
from ..resolution import Resolution
from ..status import Status
from .choices import Side
from .problem import Problem

MAX_PAIR_STARTS = 2
"""Dangerous pairs (worst first) whose analytic nearest points seed the enumeration."""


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


def pair_starts(problem: Problem, a: int, b: int):
    """The analytic nearest points of one pair (both passing sides), other UAVs holding."""
    enc = problem.encounter
    pair = enc.pair(a, b)
    ua, ub = enc.uavs[a], enc.uavs[b]
    fa, fb = enc.forbidden_courses(a), enc.forbidden_courses(b)
    label = f"{ua.name}-{ub.name}"
    q = problem.structure.pairs.index((a, b) if a < b else (b, a))
    produced = False
    for side in Side:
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
        starts += pair_starts(problem, problem.encounter.index(a_name), problem.encounter.index(b_name))
    turns = [abs(t) for start in starts for t in start.theta if t != 0.0]
    if turns and sum(problem.structure.turn) > 2:
        step = float(np.median(turns))
        for sign, side in ((1.0, "right"), (-1.0, "left")):
            theta = np.where(problem.structure.turn, sign * step, 0.0)
            starts.append(Start(f"all turn {side} {math.degrees(step):.3g}°", theta, problem.speed0.copy()))
    return starts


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

