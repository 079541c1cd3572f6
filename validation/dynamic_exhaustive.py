"""An exhaustive reference for the dynamic optimiser: every discrete choice, several starts each, by SLSQP and IPOPT.

``solve(encounter, method=...)`` claims ``optimal`` over the discrete choices of the dynamic model. This
campaign takes **every combination** of

- a passing side per constraint row (pair of UAVs or UAV and keep-out zone),
- a course interval per UAV that may turn (:meth:`.DynamicModel.course_intervals`: turn direction and
  hazard window; one "interval" for a UAV that may not turn),
- a speed law per UAV that may change speed (:meth:`.DynamicModel.speed_laws`: active or passive braking,
  or a ramp down, and a ramp up when its range allows; holding is the case ``V_e = V0`` of each),

builds that combination's NLP of the library's dynamic model (:meth:`.DynamicModel.setup`: the same
model, not the same search) and solves it by two paths of this module's own, each from ``1 + K`` starts:
scipy's SLSQP (exact first derivatives of the model, its own quasi-Newton Hessian and QP) and IPOPT with a
limited-memory Hessian, built here on the NLP's expressions (``solve``'s IPOPT uses the exact Hessian
and other options; its screen runs SLSQP from other starts, its own nearest point and random ones of
another generator). The starts: the interval's point nearest no turn and the law's speed nearest the
programme's, then ``K`` random ones (course change uniform in the interval's part within
:data:`MAX_START_TURN_DEG`, speed uniform in the law's range, exit guess × uniform [0.5, 2]; a seeded
generator of this campaign's own). Both meet their constraints only to their tolerances, so they are
given them tightened by :data:`CONSTRAINT_MARGIN` (in the NLP's scaled units): their points are strictly
feasible and the price of the margin is far below :data:`OBJECTIVE_RTOL`. A point counts when every constraint of the model holds
at it (re-evaluated) **and** its Resolution passes ``verify()`` (a fine simulation of the flight that shares
no code with the NLP; flown only when it would be the cheapest so far). The reference is the cheapest
counted point over all combinations.

A case (encounter, method) passes when ``solve``'s answer is verified and its objective is at most the
reference's times ``1 + OBJECTIVE_RTOL``. The encounters and permission variants are those of
:mod:`validation.dynamic_reference`.

``python -m validation.dynamic_exhaustive [--count 12] [--first 0 | --seeds S ...] [--starts 1] [--workers 2]
[--out CSV] [--summary TXT]`` writes one row per case as its encounter is done and rewrites the summary after each.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, replace
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.optimize import minimize

from deconflict_opt import Encounter, Limits, Weights
from deconflict_opt.optimiser.dynamic.model import DynamicModel, PlannedMotion
from deconflict_opt.dynamics import PASSIVE_FLOOR, SpeedLaw, law_names
from deconflict_opt.optimiser.problem import Problem
from deconflict_opt.optimiser.resolutions import dynamic_resolution
from deconflict_opt.resolution import SolverStats
from validation.dynamic_reference import (METHODS, Answer, answer, case_encounter, no_dearer,
                                         objective_ratio, variant)

RANDOM_STARTS = 1
"""Default number of random starts per combination (``K``)."""
MAX_START_TURN_DEG = 60.0
"""Random starts turn by at most this (the interval's part nearest no turn)."""
CONSTRAINT_MARGIN = 1e-8
"""SLSQP is given ``g <= -CONSTRAINT_MARGIN`` (scaled units: separation rows in d², times over the time scale)."""
SLSQP_OPTIONS = {"ftol": 1e-12, "maxiter": 400}
IPOPT_OPTIONS = {"ipopt.hessian_approximation": "limited-memory", "ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-10,
                 "ipopt.max_iter": 500, "ipopt.bound_relax_factor": 0.0, "ipopt.print_level": 0, "print_time": False,
                 "ipopt.sb": "yes"}
REFERENCE_SEED = 0xE4A5
"""Mixed with the encounter's seed for the random starts."""
SUMMARY = Path(__file__).parent / "results" / "dynamic_exhaustive.txt"


@dataclass(frozen=True)
class Choice:
    """One combination of discrete choices: a side per row, a course interval per UAV (None: it may not
    turn), a speed law per UAV."""

    sides: tuple[int, ...]
    intervals: tuple[tuple[float, float] | None, ...]
    laws: tuple[SpeedLaw, ...]

    def label(self, names: list[str]) -> str:
        turns = ", ".join(f"{n} {'left' if c[1] <= 0.0 else 'right'}" for n, c in zip(names, self.intervals) if c)
        return f"sides {self.sides}; {turns or 'no turns'}; laws {law_names(self.laws)}"


@dataclass(frozen=True)
class Point:
    """A counted SLSQP point: its combination, objective and what gave it."""

    choice: Choice
    objective: float
    start: str
    separation: float
    manoeuvre: str


@dataclass(frozen=True)
class Reference:
    """The exhaustive reference of one encounter."""

    best: Point | None
    combinations: int
    solves: int
    counted: int
    seconds: float


def choices(model: DynamicModel) -> list[Choice]:
    """Every combination of sides, course intervals and speed laws (the module's docstring)."""
    n, rows = model.n, len(model.problem.structure.rows)
    intervals = [model.course_intervals(i) or (None,) for i in range(n)]
    laws = [model.speed_laws(i) for i in range(n)]
    return [Choice(sides, chosen, law) for sides in itertools.product((1, 2), repeat=rows)
            for chosen in itertools.product(*intervals) for law in itertools.product(*laws)]


def law_range(model: DynamicModel, i: int, law: SpeedLaw) -> tuple[float, float]:
    """The evasion speeds UAV i may reach by a speed law."""
    problem = model.problem
    v0, lo, hi = problem.speed0[i], problem.speed_lo[i], problem.speed_hi[i]
    if law is SpeedLaw.RAMP_UP:
        return v0, hi
    if law is SpeedLaw.PASSIVE:
        return max(lo, PASSIVE_FLOOR * v0), v0
    if law is SpeedLaw.HOLD:
        return v0, v0
    return lo, v0


def start_motion(model: DynamicModel, choice: Choice, rng: np.random.Generator | None):
    """Course changes and speeds of a start: nearest no change (``rng`` None), else random."""
    theta, speed = np.zeros(model.n), model.problem.speed0.copy()
    cap = math.radians(MAX_START_TURN_DEG)
    for i, (interval, law) in enumerate(zip(choice.intervals, choice.laws)):
        lo_v, hi_v = law_range(model, i, law)
        if rng is None:  # (a braking law at V_e = V0 has a transient of no length: start just below)
            speed[i] = hi_v if law is SpeedLaw.RAMP_UP else max(lo_v, min(hi_v, 0.98 * speed[i]))
        else:
            speed[i] = rng.uniform(lo_v, hi_v)
        if interval is not None:
            lo, hi = interval
            left = hi <= 0.0 and lo < 0.0
            near = (hi if hi < 0.0 else -1e-300) if left else lo
            if rng is None:
                theta[i] = near
            else:
                span = (max(lo, near - cap), near) if left else (near, min(hi, near + cap))
                theta[i] = rng.uniform(*span)
    return theta, speed


def slsqp(setup):
    """SLSQP on a setup's NLP with its constraints tightened by :data:`CONSTRAINT_MARGIN`; the point."""
    first_order, p = setup.nlp.first_order, setup.p
    last: dict[bytes, list] = {}

    def evaluate(x):
        key = x.tobytes()
        if key not in last:
            last.clear()
            last[key] = first_order(x, p)
        return last[key]

    result = minimize(lambda x: float(evaluate(x)[0].ravel()[0]), setup.x0, jac=lambda x: evaluate(x)[1].ravel(),
                      method="SLSQP", bounds=list(zip(setup.lbx, setup.ubx)), options=SLSQP_OPTIONS,
                      constraints=[{"type": "ineq", "fun": lambda x: -evaluate(x)[2].ravel() - CONSTRAINT_MARGIN,
                                    "jac": lambda x: -evaluate(x)[3]}])
    return np.clip(result.x, setup.lbx, setup.ubx)


def ipopt(setup, solvers: dict):
    """IPOPT (a limited-memory Hessian: first derivatives, as SLSQP) on a setup's NLP, built here on the NLP's
    expressions (one solver per NLP, kept in ``solvers``), constraints tightened as SLSQP's; the point."""
    nlp = setup.nlp
    if nlp not in solvers:
        solvers[nlp] = ca.nlpsol("reference", "ipopt", nlp.expressions.nlpsol_problem(), IPOPT_OPTIONS)
    out = solvers[nlp](x0=setup.x0, p=setup.p, lbx=setup.lbx, ubx=setup.ubx, lbg=-np.inf, ubg=-CONSTRAINT_MARGIN)
    return np.clip(np.array(out["x"]).ravel(), setup.lbx, setup.ubx)


def feasible(model: DynamicModel, setup, x) -> PlannedMotion | None:
    """The model's reading of x when every constraint of the model holds there (re-evaluated), else None."""
    ok, motion = model.motion(setup, x)
    return motion if ok else None


def verified(model: DynamicModel, problem: Problem, setup, motion: PlannedMotion, choice: Choice, start: str) -> Point | None:
    """The point, when its Resolution passes ``verify()`` (the fine simulation), else None."""
    motion = replace(motion, closest=model.closest(setup, motion))
    objective = float(setup.nlp.objective(motion.x, setup.p))
    res = dynamic_resolution(problem, motion, objective, SolverStats("slsqp", 0, 0.0, 0.0, 1), ())
    check = res.verify()
    if not check.ok:
        return None
    manoeuvre = "; ".join(f"{m.uav} {m.course_deg:.3f} deg {m.speed:.4f} m/s {m.braking}" for m in res.manoeuvres)
    return Point(choice, objective, start, check.min_separation / problem.encounter.d_min, manoeuvre)


def reference(enc: Encounter, seed: int, count: int = RANDOM_STARTS) -> Reference:
    """The cheapest counted point over every combination × ``1 + count`` starts (a feasible point is
    flown by ``verify()`` only when it would be the cheapest so far: the others cannot be the reference)."""
    t = time.perf_counter()
    problem = Problem(enc, Weights(), Limits())
    model = DynamicModel(problem, Weights())
    rng = np.random.default_rng([REFERENCE_SEED, seed])
    every = choices(model)
    best, solves, points, solvers = None, 0, 0, {}
    paths = {"slsqp": slsqp, "ipopt": lambda setup: ipopt(setup, solvers)}
    for choice in every:
        for k in range(1 + count):
            theta, speed = start_motion(model, choice, rng if k else None)
            lag = 1.0 if k == 0 else float(rng.uniform(0.5, 2.0))
            setup = model.setup(theta, speed, choice.sides, choice.laws, lag)
            for path, solver in paths.items():
                solves += 1
                x = solver(setup)
                motion = feasible(model, setup, x)
                if motion is None:
                    continue
                points += 1
                if best is None or float(setup.nlp.objective(x, setup.p)) < best.objective:
                    start = f"{'nearest' if k == 0 else f'random {k}'} by {path}"
                    point = verified(model, problem, setup, motion, choice, start)
                    best = point if point is not None else best
    return Reference(best, len(every), solves, points, time.perf_counter() - t)


@dataclass(frozen=True)
class Case:
    """One encounter solved by one method, against the exhaustive reference."""

    seed: int
    n: int
    vehicle: str
    variant: str
    method: str
    solved: Answer
    reference: Reference

    @property
    def best_objective(self) -> float | None:
        """The reference's objective (None when no point counted)."""
        return None if self.reference.best is None else self.reference.best.objective

    @property
    def ratio(self) -> float:
        return objective_ratio(self.solved, self.best_objective)

    @property
    def passed(self) -> bool:
        return no_dearer(self.solved, self.best_objective)


def run(seed: int, count: int = RANDOM_STARTS) -> list[Case]:
    """Both methods on seed's encounter, against its exhaustive reference."""
    enc = case_encounter(seed)
    ref = reference(enc, seed, count)
    return [Case(seed, len(enc.uavs), enc.uavs[0].vehicle.name, variant(seed), method, answer(enc, method, "solve"), ref)
            for method in METHODS]


HEADER = ["seed", "n", "vehicle", "variant", "method", "status", "objective", "verified", "seconds",
          "reference_objective", "reference_choice", "reference_start", "combinations", "solves", "counted",
          "reference_seconds", "ratio", "passed", "manoeuvre", "reference_manoeuvre"]


def row(case: Case) -> list:
    s, r = case.solved, case.reference
    b = r.best
    return [case.seed, case.n, case.vehicle, case.variant, case.method, s.status.value, f"{s.objective:.12g}",
            s.verified, f"{s.seconds:.2f}", "" if b is None else f"{b.objective:.12g}",
            "" if b is None else f"{b.choice.sides} {law_names(b.choice.laws)} {b.choice.intervals}", "" if b is None else b.start,
            r.combinations, r.solves, r.counted, f"{r.seconds:.2f}", f"{case.ratio:.9g}", case.passed, s.manoeuvre,
            "" if b is None else b.manoeuvre]


def summary(cases: list[Case]) -> str:
    """Pass counts per method and the worst ratios."""
    lines = [f"Exhaustive reference (every combination x 1+K starts x SLSQP and IPOPT): {len({c.seed for c in cases})} encounters"]
    for method in METHODS:
        mine = [c for c in cases if c.method == method]
        if not mine:
            continue
        worst = max(mine, key=lambda c: -math.inf if math.isnan(c.ratio) else c.ratio)
        lines.append(f"  {method}: {sum(c.passed for c in mine)}/{len(mine)} passed; largest ratio "
                     f"{worst.ratio:.9g} (seed {worst.seed})")
        lines += [_failure(c) for c in mine if not c.passed]
    return "\n".join(lines) + "\n"


def _failure(case: Case) -> str:
    """A failed case in one line: solve's objective against the reference's, and its combination."""
    best = case.reference.best
    versus = f"{best.objective:.9g} ({best.choice.label([f'U{i}' for i in range(case.n)])})" if best else "none"
    return f"    FAILED seed {case.seed} ({case.n} {case.vehicle}, {case.variant}): {case.solved.objective:.9g} vs {versus}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m validation.dynamic_exhaustive", description=__doc__.split("\n")[0])
    parser.add_argument("--count", type=int, default=12, help="encounters (seeds first .. first + count - 1)")
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--seeds", type=int, nargs="+", help="these seeds instead of --first/--count")
    parser.add_argument("--starts", type=int, default=RANDOM_STARTS, help="random starts per combination")
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--out", type=Path, help="CSV, one row per case")
    parser.add_argument("--summary", type=Path, default=SUMMARY)
    args = parser.parse_args(argv)
    seeds = args.seeds or range(args.first, args.first + args.count)
    cases: list[Case] = []
    writer = None
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        handle = args.out.open("w", newline="")
        writer = csv.writer(handle)
        writer.writerow(HEADER)
    with ProcessPoolExecutor(args.workers) as pool:
        futures = [pool.submit(run, seed, args.starts) for seed in seeds]
        for future in as_completed(futures):
            done = future.result()
            cases += done
            if writer:
                writer.writerows(row(c) for c in done)
                handle.flush()
            args.summary.write_text(summary(sorted(cases, key=lambda c: c.seed)))
            print(f"seed {done[0].seed}: " + ", ".join(f"{c.method} {'pass' if c.passed else 'FAIL'} {c.ratio:.6g}"
                                                       for c in done), flush=True)
    text = summary(sorted(cases, key=lambda c: c.seed))
    print(text, end="")
    return 0 if all(c.passed for c in cases) else 1


if __name__ == "__main__":
    sys.exit(main())
