"""Speed of the optimiser: medians over repeats, measured in one run.

``python -m benchmarks.optimiser [--quick]`` prints the table and writes it to
``benchmarks/results/optimiser.txt``. Build time (the one-off compilation of an NLP structure) is
reported apart from solve times.
"""

from __future__ import annotations

import argparse
import dataclasses
import statistics
import time
import warnings
from pathlib import Path

import numpy as np

from benchmarks.analytic import median_time, record
from deconflict_opt import KNOT, NMI, Encounter, Pair, Vehicle, Weights, solve
from deconflict_opt.optimiser.formulation import InstantaneousNLP, Structure
from deconflict_opt.analytic.nearest import _course_stationary_points as memo
from validation import circle

RESULTS = Path(__file__).with_name("results") / "optimiser.txt"
FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)


def _courses_only(pair: Pair) -> Encounter:
    enc = Encounter.from_pair(pair, Vehicle.ideal())
    return dataclasses.replace(enc, uavs=tuple(dataclasses.replace(u, can_change_speed=False) for u in enc.uavs))


def _single_nlp_times(enc: Encounter, weights: Weights, reps: int) -> dict:
    """Median time of one back-end solve of one passing-side choice (no analytic starts, no checks)."""
    from deconflict_opt import Limits
    from deconflict_opt.optimiser.formulation import nlp_for
    from deconflict_opt.optimiser.problem import Problem
    from deconflict_opt.optimiser.backends import NLPSolve, ipopt, sqp, sqpmethod

    problem = Problem(enc, weights, Limits())
    nlp, _ = nlp_for(problem.structure)
    lbx, ubx, _ = problem.bounds_for(np.zeros(2))
    x0 = np.radians([8.1, 14.6])
    p = problem.parameters((2,), float(nlp.objective(x0, problem.parameters((2,)))))
    backends = {"ipopt": ipopt.solve, "sqp/osqp": sqp.solve, "sqpmethod": sqpmethod.solve}
    problem = NLPSolve(nlp, x0, p, lbx, ubx)
    return {name: median_time(lambda f=f: f(problem), reps) for name, f in backends.items()}


def run(quick: bool) -> list[tuple[str, str, str]]:
    warnings.simplefilter("ignore")
    rows = []
    t = time.perf_counter()
    InstantaneousNLP(Structure((True, True), (False, False))).ipopt(False)
    rows.append(("build: 2-UAV course NLP + IPOPT instance", f"{1e3 * (time.perf_counter() - t):.1f} ms", "once per structure"))
    enc = _courses_only(FIG7)
    w = Weights(course=1.0, speed=0.0)
    reps = 5 if quick else 30
    first = solve(enc, weights=w)
    for method, qp in (("ipopt", None), ("sqp", "osqp"), ("sqp", "daqp"), ("sqpmethod", None)):
        kw = {"qp_solver": qp} if qp else {}
        # the analytic starts are memoised per pair: clear them, as a new encounter would
        def fresh(method=method, kw=kw, **extra):
            memo.cache_clear()
            return solve(enc, method=method, weights=w, **kw, **extra)

        cold = median_time(fresh, reps)
        warm = median_time(lambda: fresh(warm_start=first), reps)
        r = solve(enc, method=method, weights=w, **kw)
        label = method + (f"/{qp}" if qp else "")
        rows.append((f"Fig. 7 instantaneous course solve, {label} (both sides, analytic starts)",
                     f"median {1e3 * cold:.2f} ms; with warm start {1e3 * warm:.2f} ms",
                     f"{r.stats.iterations} iterations over {r.stats.starts} starts"))
    ns = (8,) if quick else (10, 20)
    for n in ns:
        times = [circle.run(n, "ipopt").seconds for _ in range(1 if quick else 3)]
        rows.append((f"circle problem n = {n}, ipopt", f"median {1e3 * statistics.median(times):.0f} ms", "target <= 1 s at n = 20"))
    single = _single_nlp_times(enc, w, reps)
    rows.append(("one NLP solve (Fig. 7, side 2, from 1° off the optimum), build excluded",
                 ", ".join(f"{m} {1e3 * t:.3f} ms" for m, t in single.items()), "target 0.2 ms"))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    record("optimiser benchmarks", run(args.quick), args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
