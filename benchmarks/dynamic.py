"""Speed of the dynamic model: medians over repeats, measured in one run.

``python -m benchmarks.dynamic [--quick]`` prints the table and writes it to
``benchmarks/results/dynamic.txt``:

- latency of ``solve`` for 2 and 3 UAVs (the ``paper`` vehicle: turn rate with lag, braking), build
  excluded (reported apart): the whole enumeration cold, and the re-planning solve one sensor update
  later (every position moved by about 1% of d_min) warm-started from the previous Resolution with
  ``keep_choice=True``;
- ``solve`` with and without the screen of every discrete choice (its baseline: the search before it);
- one NLP solved by IPOPT, by the SQP method and by scipy's SLSQP (the screen's back-end, on the same
  exact first derivatives), from the same start: cold (the first analytic start's choice) and warm
  (the re-planning NLP, from the previous solution, with its multipliers for IPOPT and the SQP and
  the SQP's last Hessian);
- iterations with and without the warm start.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
import warnings
from pathlib import Path

import numpy as np

from benchmarks.analytic import median_time, record
from deconflict_opt import Limits, Weights, solve
from deconflict_opt.optimiser import search
from deconflict_opt.optimiser.backends import NLPSolve, ipopt, slsqp, sqp
from deconflict_opt.optimiser.dynamic.model import DynamicModel
from deconflict_opt.optimiser.formulation import SolverStart
from deconflict_opt.optimiser.problem import Problem
from deconflict_opt.optimiser.starts import analytic_starts, guess_start
from validation.dynamic import encounter

RESULTS = Path(__file__).with_name("results") / "dynamic.txt"
SEEDS = {2: 2, 3: 5}
"""Seeds of validation.dynamic giving encounters of the paper vehicle with 2 and 3 UAVs."""
REPLAN_REPS = 51
"""Repeats of a re-planning solve (a few ms each: enough for a median the machine's noise barely moves)."""


def _one_nlp(enc):
    """Setup of the first analytic start's discrete choice."""
    problem = Problem(enc, Weights(), Limits())
    model = DynamicModel(problem, Weights())
    start = analytic_starts(problem)[0]
    sides = tuple(start.forced.get(q, s) for q, s in enumerate(problem.sides_at(start.theta, start.speed)))
    return model.setup(start.theta, start.speed, sides)


def _moved(enc, seed: int = 0):
    """The encounter one sensor update later: every position moved by about 1% of d_min."""
    rng = np.random.default_rng(seed)
    step = 0.01 * enc.d_min
    return dataclasses.replace(enc, uavs=tuple(dataclasses.replace(u, x=u.x + rng.normal(0, step),
                                                                   y=u.y + rng.normal(0, step)) for u in enc.uavs))


def _replan_nlp(enc, previous):
    """Setup of the re-planning NLP: the previous Resolution's choice, from its solution."""
    problem = Problem(enc, Weights(), Limits())
    start = guess_start(problem, previous)
    warm = previous.warm
    return DynamicModel(problem, Weights()).setup(start.theta, start.speed, warm.sides, warm.laws,
                                                  warm.exit_lag, warm)


def _unscreened_solve(enc, method: str):
    """``solve`` without the screen of every discrete choice (the search before it): the baseline."""
    kept, search.MAX_SCREEN_CHOICES = search.MAX_SCREEN_CHOICES, 0
    try:
        return solve(enc, method=method)
    finally:
        search.MAX_SCREEN_CHOICES = kept


def _rows(n: int, seed: int, reps: int) -> list[tuple[str, str, str]]:
    enc = encounter(seed)
    t = time.perf_counter()
    first = solve(enc)
    rows = [(f"{n} UAVs: first solve (builds its NLP structures)", f"{1e3 * (time.perf_counter() - t):.0f} ms",
             f"build {1e3 * first.stats.build_time:.0f} ms")]
    for method in ("ipopt", "sqp"):
        screened, unscreened = (median_time(lambda run=run, method=method: run(enc, method), reps)
                                for run in (solve, _unscreened_solve))
        objectives = solve(enc, method=method).objective, _unscreened_solve(enc, method).objective
        rows.append((f"{n} UAVs: solve, cold, {method}" + ("/osqp" if method == "sqp" else ""),
                     f"{1e3 * screened:.0f} ms; without the screen {1e3 * unscreened:.0f} ms (× {screened / unscreened:.2f})",
                     f"objective {objectives[0]:.9g}, without the screen {objectives[1]:.9g}"))
    rows.append((f"{n} UAVs: first solve's work", f"{first.stats.iterations} iterations", f"{first.stats.starts} starts"))
    moved = _moved(enc)
    full = solve(moved)
    rows += [_replan_row(n, enc, moved, full, method, qp, reps)
             for method, qp in (("ipopt", "osqp"), ("sqp", "osqp"), ("sqp", "daqp"))]
    rows += [_nlp_row(n, kind, setup, mult, reps)
             for kind, setup, mult in (("cold", _one_nlp(enc), SolverStart()), ("warm", _replan_nlp(moved, first), first.warm))]
    return rows


def _replan_row(n, enc, moved, full, method, qp, reps):
    """Latency of the re-planning solve of ``moved`` from the same method's Resolution of ``enc``."""
    previous = solve(enc, method=method, qp_solver=qp)

    def replan():
        return solve(moved, method=method, qp_solver=qp, warm_start=previous, keep_choice=True)

    again, latency = replan(), median_time(replan, REPLAN_REPS)
    return (f"{n} UAVs: re-planning solve, {method}" + (f"/{qp}" if method == "sqp" else ""),
            f"median {1e3 * latency:.1f} ms", f"{again.stats.iterations} iterations, {again.stats.starts} start; "
            f"objective / full enumeration's - 1 = {again.objective / full.objective - 1:.1e}; target 5 ms")


def _nlp_row(n, kind, setup, mult, reps):
    """One NLP from one start (with its multipliers when warm) by each solver, SLSQP included."""
    cold = NLPSolve(setup.nlp, setup.x0, setup.p, setup.lbx, setup.ubx)
    warm = dataclasses.replace(cold, lam_g0=mult.lam_g, lam_x0=mult.lam_x)
    with_hessian = dataclasses.replace(warm, hessian0=mult.hessian)  # the SQP's own warm start: its last Hessian
    daqp = sqp.SqpOptions("daqp")
    timings = {"ipopt": median_time(lambda: ipopt.solve(warm), reps),
               "sqp/osqp": median_time(lambda: sqp.solve(with_hessian), reps),
               "sqp/daqp": median_time(lambda: sqp.solve(with_hessian, daqp), reps),
               "SLSQP": median_time(lambda: slsqp.solve(cold), reps)}
    fastest = min((k for k in timings if k != "SLSQP"), key=timings.get)
    ours, theirs = sqp.solve(with_hessian, daqp), slsqp.solve(cold)
    best, other = ours.objective, theirs.objective
    return (f"{n} UAVs: one NLP, {kind} ({setup.x0.size} variables, {setup.nlp.n_constraints} constraints)",
            ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in timings.items()),
            f"SLSQP/{fastest} time ratio {timings['SLSQP'] / timings[fastest]:.2f} (target >= 3); "
            f"objectives differ by {abs(best - other) / best:.1e}; iterations ipopt {ipopt.solve(warm).iterations}, "
            f"sqp {ours.iterations}, SLSQP {theirs.iterations}")


def run(quick: bool) -> list[tuple[str, str, str]]:
    warnings.simplefilter("ignore")
    reps = 3 if quick else 7
    return [row for n, seed in SEEDS.items() for row in _rows(n, seed, reps)]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    record("dynamic-model benchmarks, one process, medians", run(args.quick), args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
