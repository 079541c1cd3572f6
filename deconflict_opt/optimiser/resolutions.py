"""Resolutions from the search's answers: instantaneous, dynamic, cut short, recovered."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from ..angles import wrap_pm180_deg
from ..resolution import ChoiceCoverage, Manoeuvre, PairSeparation, Resolution, SolverStats, speed_unchanged
from ..status import Status
from ..budget import Budget
from .formulation import SolverStart
from .problem import Problem
from .search import Answer, DynamicSearch, Recovery, Search


def instantaneous_resolution(problem, status, reason, k, speed, objective, stats, alternatives, warm=None) -> Resolution:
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



def answer_resolution(problem: Problem, search: Search, best: Answer, stats: SolverStats,
                       status: Status = Status.OPTIMAL, reason: str = "") -> Resolution:
    """The Resolution of the search's best answer, with its warm data (for re-planning)."""
    objective, motion, res, sides, setup = best.objective, best.motion, best.result, best.sides, best.setup
    model = search.model if isinstance(search, DynamicSearch) else None
    warm = SolverStart(key=(sides, setup.key), x=res.x, p=setup.p, lam_g=res.lam_g, lam_x=res.lam_x,
                       hessian=res.hessian, sides=sides, laws=setup.laws, exit_lag=setup.key[-1] if model else 1.0)
    if model:
        motion = dataclasses.replace(motion, closest=model.closest(setup, motion))
        return dynamic_resolution(problem, motion, objective, stats, search.tried, warm, status, reason,
                                  coverage=search.coverage())
    k, sp = motion
    return instantaneous_resolution(problem, status, reason, k, sp, objective, stats, search.tried, warm)


def cut_short(problem: Problem, search: Search, best: Answer | None, stats: SolverStats, budget: Budget) -> Resolution:
    """The best answer so far of a search its budget ended, with the status that says why; the programme
    when there is none yet."""
    reason = budget.reason(len(search.tried))
    if best is not None:
        return answer_resolution(problem, search, best, stats, budget.stopped, reason)
    return instantaneous_resolution(problem, budget.stopped, reason.split(":")[0] + ": no answer yet (the programme)",
                       problem.course0, problem.speed0, 0.0, stats, search.tried)


def recovery_resolution(problem: Problem, recovered: Recovery, stats: SolverStats, tried) -> Resolution:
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
                       reason="", coverage: ChoiceCoverage | None = None) -> Resolution:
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
                      offset=dict(zip(names, motion.offset.tolist())), dynamic=True, coverage=coverage)

