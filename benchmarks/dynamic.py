"""Speed of the dynamic model: medians over repeats, measured in one run.

``python -m benchmarks.dynamic [--quick]`` prints the table and writes it to
``benchmarks/results/dynamic.txt``:

- latency of ``solve`` for 2 and 3 UAVs (the ``paper`` vehicle: turn rate with lag, braking),
  warm-started from the previous Resolution, build excluded (reported apart);
- one NLP (one discrete choice, from the analytic start) solved by IPOPT, by the SQP method and by
  ``scipy.optimize.minimize(method="SLSQP")`` with the same exact gradients;
- iterations with and without the warm start.
"""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

from benchmarks.analytic import median_time, record
from deconflict_opt import Limits, Weights, optimiser, solve
from deconflict_opt.backends import ipopt, sqp
from deconflict_opt.dynamic_problem import DynamicModel
from validation.dynamic import encounter

RESULTS = Path(__file__).with_name("results") / "dynamic.txt"
SEEDS = {2: 2, 3: 5}
"""Seeds of validation.dynamic giving encounters of the paper vehicle with 2 and 3 UAVs."""


def _one_nlp(enc):
    """Setup of the first analytic start's discrete choice."""
    problem = optimiser._Problem(enc, Weights(), Limits())
    model = DynamicModel(problem, Weights())
    label, theta, speed, forced, _ = optimiser._analytic_starts(problem)[0]
    sides = tuple(forced.get(q, s) for q, s in enumerate(problem.sides_at(theta, speed)))
    return model.setup(theta, speed, sides)


def _slsqp(setup):
    from scipy.optimize import minimize

    nlp = setup.nlp
    x, p = nlp._x, nlp._p
    f = nlp.scaled_objective
    grad = ca.Function("grad", [x, p], [ca.gradient(nlp._f, x)])
    g = nlp.constraints
    jac = ca.Function("jac_g", [x, p], [ca.jacobian(nlp._g, x)])
    n = setup.x0.size
    bounds = [(lo if np.isfinite(lo) else None, hi if np.isfinite(hi) else None) for lo, hi in zip(setup.lbx, setup.ubx)]
    cons = {"type": "ineq", "fun": lambda x: -np.array(g(x, setup.p)).ravel(),
            "jac": lambda x: -np.array(jac(x, setup.p)).reshape(-1, n)}
    return minimize(lambda x: float(f(x, setup.p)), setup.x0, jac=lambda x: np.array(grad(x, setup.p)).ravel(),
                    bounds=bounds, constraints=[cons], method="SLSQP", options={"ftol": 1e-12, "maxiter": 500})


def _rows(n: int, seed: int, reps: int) -> list[tuple[str, str, str]]:
    enc = encounter(seed)
    t = time.perf_counter()
    first = solve(enc)
    rows = [(f"{n} UAVs: first solve (builds its NLP structures)", f"{1e3 * (time.perf_counter() - t):.0f} ms",
             f"build {1e3 * first.stats.build_time:.0f} ms")]
    cold = median_time(lambda: solve(enc), reps)
    warm = median_time(lambda: solve(enc, warm_start=first), reps)
    again = solve(enc, warm_start=first)
    rows.append((f"{n} UAVs: solve, ipopt", f"median {1e3 * cold:.0f} ms cold, {1e3 * warm:.0f} ms warm",
                 f"{first.stats.iterations} -> {again.stats.iterations} iterations over "
                 f"{first.stats.starts} -> {again.stats.starts} starts; target 5 ms"))
    rows.append((f"{n} UAVs: solve, sqp/osqp", f"median {1e3 * median_time(lambda: solve(enc, method='sqp'), reps):.0f} ms", ""))
    setup = _one_nlp(enc)
    args = (setup.nlp, setup.x0, setup.p, setup.lbx, setup.ubx, 0.0)
    timings = {"ipopt": median_time(lambda: ipopt.solve(*args), reps),
               "sqp/osqp": median_time(lambda: sqp.solve(*args), reps),
               "sqp/daqp": median_time(lambda: sqp.solve(*args, qp_solver="daqp"), reps),
               "SLSQP": median_time(lambda: _slsqp(setup), reps)}
    best, other = ipopt.solve(*args).objective, float(setup.nlp.objective(_slsqp(setup).x, setup.p))
    rows.append((f"{n} UAVs: one NLP ({setup.x0.size} variables, {setup.nlp.constraints.size1_out(0)} constraints)",
                 ", ".join(f"{k} {1e3 * v:.1f} ms" for k, v in timings.items()),
                 f"SLSQP/ipopt time ratio {timings['SLSQP'] / timings['ipopt']:.2f} (target >= 3); "
                 f"objectives differ by {abs(best - other) / best:.1e}"))
    return rows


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
