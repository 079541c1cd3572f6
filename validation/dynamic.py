"""Validation of the dynamic model on seeded random encounters of 2 and 3 UAVs, over every vehicle model.

Each encounter is dangerous by construction: the UAVs converge on a common point, each missing it by
less than the separation, from far enough apart that the separation is not lost at t = 0. It is
solved with IPOPT and with the SQP method (OSQP subproblems), and checked:

- every ``optimal`` result passes ``verify()`` — the independent ODE flight — with a minimum
  separation of at least ``d_min (1 - 1e-4)``;
- its cost is not below the instantaneous optimum of the same encounter with ideal vehicles
  (transients can only cost);
- IPOPT and SQP agree to 1e-6 relative in objective when both are optimal.

``python -m validation.dynamic [--count 1000] [--workers 2] [--out FILE.csv]`` prints the summary
table and the counts of each check; ``--out`` writes one row per case.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

from deconflict_opt import UAV, Encounter, Status, Vehicle, solve
from deconflict_opt.units import KNOT, NMI

SCALES = {  # d_min (m), programme speeds (m/s), time to the conflict point (s)
    "paper": (1.0 * NMI, (10 * KNOT, 22 * KNOT), (300.0, 900.0)),
    "multirotor": (20.0, (5.0, 12.0), (15.0, 60.0)),
    "fixed_wing": (150.0, (16.0, 28.0), (40.0, 120.0)),
}
SEPARATION_RTOL = 1e-4
AGREEMENT_RTOL = 1e-6


def encounter(seed: int) -> Encounter:
    """A dangerous encounter of 2 or 3 UAVs of one vehicle model, by seed."""
    rng = np.random.default_rng(seed)
    model = sorted(SCALES)[seed % len(SCALES)]
    d, (v_lo, v_hi), (t_lo, t_hi) = SCALES[model]
    vehicle = Vehicle.load(model)
    n = 2 + seed % 2
    while True:
        t_c = rng.uniform(t_lo, t_hi)
        uavs = []
        for i in range(n):
            course, speed = rng.uniform(0.0, 360.0), rng.uniform(v_lo, v_hi)
            miss = rng.uniform(0.0, 0.45 * d, 2)
            k = math.radians(course)
            x, y = miss[0] - speed * math.sin(k) * t_c, miss[1] - speed * math.cos(k) * t_c
            uavs.append(UAV(f"U{i}", x, y, course, speed, vehicle))
        gaps = [math.hypot(a.x - b.x, a.y - b.y) for j, a in enumerate(uavs) for b in uavs[j + 1:]]
        if min(gaps) > 3.0 * d:
            return Encounter(tuple(uavs), d_min=d)


def ideal(enc: Encounter) -> Encounter:
    """The same encounter with ideal vehicles of the same speed range (the instantaneous model)."""
    uavs = tuple(UAV(u.name, u.x, u.y, u.course_deg, u.speed, Vehicle.ideal(u.vehicle.min_speed, u.vehicle.max_speed))
                 for u in enc.uavs)
    return Encounter(uavs, d_min=enc.d_min)


@dataclass(frozen=True)
class Case:
    seed: int
    model: str
    n: int
    status: dict
    objective: dict
    separation: dict
    verified: dict
    instantaneous: float
    seconds: dict

    @property
    def both_optimal(self) -> bool:
        return all(s is Status.OPTIMAL for s in self.status.values())

    @property
    def agreement(self) -> float:
        a, b = self.objective["ipopt"], self.objective["sqp"]
        return abs(a - b) / max(abs(a), 1e-12)

    def problems(self, agreement: bool = True) -> list[str]:
        """What fails the campaign's checks (the IPOPT/SQP agreement only when ``agreement``)."""
        out = []
        for method, status in self.status.items():
            if status is Status.OPTIMAL:
                if not self.verified[method] or self.separation[method] < 1.0 - SEPARATION_RTOL:
                    out.append(f"{method}: flown separation {self.separation[method]:.9f} d_min")
                if self.objective[method] < self.instantaneous * (1.0 - 1e-9):
                    out.append(f"{method}: cost {self.objective[method]:.9g} below the instantaneous "
                               f"{self.instantaneous:.9g}")
        if agreement and self.both_optimal and self.agreement > AGREEMENT_RTOL:
            out.append(f"IPOPT and SQP differ by {self.agreement:.2e} relative")
        return out


def run(seed: int) -> Case:
    enc = encounter(seed)
    status, objective, separation, verified, seconds = {}, {}, {}, {}, {}
    for method in ("ipopt", "sqp"):
        t = time.perf_counter()
        res = solve(enc, method=method)
        seconds[method] = time.perf_counter() - t
        status[method], objective[method] = res.status, res.objective
        if res.status is Status.OPTIMAL:
            v = res.verify()
            verified[method], separation[method] = v.ok, v.min_separation / enc.d_min
    instant = solve(ideal(enc))
    return Case(seed, enc.uavs[0].vehicle.name, len(enc.uavs), status, objective, separation, verified,
                instant.objective if instant.status is Status.OPTIMAL else 0.0, seconds)


def campaign(count: int, workers: int = 1, first_seed: int = 0) -> list[Case]:
    return run_seeds(run, count, workers, first_seed)


def run_seeds(run_one, count: int, workers: int = 1, first_seed: int = 0, chunksize: int = 4) -> list:
    """``run_one(seed)`` for ``count`` seeds from ``first_seed``, in this process or a pool, in seed order
    (``run_one`` a module-level function, for the pool), with a progress bar."""
    seeds = range(first_seed, first_seed + count)

    def collect(results) -> list:
        cases = []
        for case in results:
            cases.append(case)
            _progress(len(cases), count)
        return cases

    if workers <= 1:
        return collect(map(run_one, seeds))
    with ProcessPoolExecutor(workers) as pool:
        return collect(pool.map(run_one, seeds, chunksize=chunksize))


def write_rows(path, header: list[str], rows) -> None:
    """A campaign's cases as a CSV file: the header, then one row per case."""
    import csv

    with open(path, "w", newline="") as out:
        w = csv.writer(out)
        w.writerow(header)
        w.writerows(rows)


def arguments(doc: str, argv=None) -> argparse.Namespace:
    """The command line shared by the campaigns: --count, --workers, --first-seed, --out."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("--count", type=int, default=60)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--first-seed", type=int, default=0)
    parser.add_argument("--out", default=None, help="CSV file of the cases")
    return parser.parse_args(argv)


def _progress(done: int, total: int) -> None:
    if sys.stderr.isatty() or done == total:
        bar = "#" * int(30 * done / total)
        print(f"\r[{bar:<30}] {done}/{total}", end="\n" if done == total else "", file=sys.stderr)


def table(cases: list[Case]) -> str:
    lines = [f"{'model':<11} {'n':>2} {'cases':>5} {'ipopt opt':>9} {'sqp opt':>7} {'both':>5} "
             f"{'min flown sep/d':>15} {'max |ΔJ|/J':>10} {'ipopt s':>8} {'sqp s':>7} {'problems':>8}"]
    groups = sorted({(c.model, c.n) for c in cases})
    for model, n in groups + [("all", 0)]:
        sel = [c for c in cases if model == "all" or (c.model, c.n) == (model, n)]
        seps = [s for c in sel for s in c.separation.values()]
        agree = [c.agreement for c in sel if c.both_optimal]
        lines.append(
            f"{model:<11} {n or '':>2} {len(sel):>5} "
            f"{sum(c.status['ipopt'] is Status.OPTIMAL for c in sel):>9} "
            f"{sum(c.status['sqp'] is Status.OPTIMAL for c in sel):>7} {sum(c.both_optimal for c in sel):>5} "
            f"{min(seps, default=math.nan):>15.9f} {max(agree, default=0.0):>10.2e} "
            f"{np.median([c.seconds['ipopt'] for c in sel]):>8.3f} {np.median([c.seconds['sqp'] for c in sel]):>7.3f} "
            f"{sum(bool(c.problems()) for c in sel):>8}")
    return "\n".join(lines)


def counts(cases: list[Case]) -> str:
    """How many cases pass each check, by number of UAVs."""
    lines = []
    for n in (2, 3):
        sel = [c for c in cases if c.n == n]
        both = [c for c in sel if c.both_optimal]
        flown = [c for c in sel for m, s in c.status.items() if s is Status.OPTIMAL]
        clear = sum(not any(p.startswith(m + ": flown") for p in c.problems()) for c in sel
                    for m, s in c.status.items() if s is Status.OPTIMAL)
        above = sum(not any("below the instantaneous" in p and p.startswith(m) for p in c.problems()) for c in sel
                    for m, s in c.status.items() if s is Status.OPTIMAL)
        agree = sum(c.agreement <= AGREEMENT_RTOL for c in both)
        lines.append(f"{n} UAVs: {len(sel)} cases; optimal answers flown clear {clear}/{len(flown)}; not below the "
                     f"instantaneous optimum {above}/{len(flown)}; IPOPT = SQP to 1e-6 in {agree}/{len(both)} "
                     f"cases where both are optimal")
    return "\n".join(lines)


def write_csv(cases: list[Case], path) -> None:
    write_rows(path, ["seed", "model", "n", "status_ipopt", "status_sqp", "objective_ipopt", "objective_sqp",
                      "flown_min_ipopt", "flown_min_sqp", "instantaneous", "seconds_ipopt", "seconds_sqp"],
               ([c.seed, c.model, c.n, c.status["ipopt"].value, c.status["sqp"].value,
                 f"{c.objective['ipopt']:.12g}", f"{c.objective['sqp']:.12g}",
                 f"{c.separation.get('ipopt', math.nan):.12f}", f"{c.separation.get('sqp', math.nan):.12f}",
                 f"{c.instantaneous:.12g}", f"{c.seconds['ipopt']:.3f}", f"{c.seconds['sqp']:.3f}"] for c in cases))


def main(argv=None) -> int:
    args = arguments(__doc__, argv)
    cases = campaign(args.count, args.workers, args.first_seed)
    if args.out:
        write_csv(cases, args.out)
    print(table(cases))
    print(counts(cases))
    statuses = {}
    for c in cases:
        for m, s in c.status.items():
            statuses.setdefault(m, {}).setdefault(s.value, 0)
            statuses[m][s.value] += 1
    print("statuses:", statuses)
    bad = [(c.seed, p) for c in cases for p in c.problems()]
    for seed, problem in bad[:20]:
        print(f"seed {seed}: {problem}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
