"""An independent reference for the dynamic optimiser: warm-started solves from starts it does not make.

``solve(encounter, method=...)`` claims ``optimal``: the cheapest answer over its own enumeration of
discrete choices (passing side per pair, turn direction per UAV, speed law per UAV). This campaign
checks that claim against a reference: the cheapest *verified* answer (``Status.OPTIMAL`` and
``verify().ok``) of ``solve`` warm-started (``warm_start=`` a mapping name -> (course_deg, speed)) from

- ``instantaneous``: the instantaneous optimum (ideal vehicles, same permissions) of the encounter;
- ``random i``: ``K`` random motions of a seeded generator of this campaign's own — each UAV that may
  turn changes course uniformly in ±45°, each UAV that may change speed takes a speed uniform in
  ``[vehicle.min_speed, programme speed]``;
- ``other method``: the answer of the other method (IPOPT for the SQP method and vice versa).

A case (one encounter, one method) passes when ``solve``'s answer is verified and its objective is at
most the reference's times ``1 + 1e-6``.

The encounters are :func:`validation.dynamic.encounter`'s, with the UAVs' permissions varied by blocks
of six seeds (each block covers every vehicle model with 2 and 3 UAVs): as generated, the first UAV
speed-only, the first UAV turn-only, the last UAV non-cooperative (it neither turns nor changes speed).

``python -m validation.dynamic_reference [--count 12] [--first 0] [--workers 2] [--starts 4]
[--out CSV] [--summary TXT]`` prints the summary and writes it (default
``validation/results/dynamic_reference.txt``); ``--out`` writes one row per case as its encounter is done (in any order), and the summary is
rewritten after each encounter, so that an interrupted campaign keeps what it has.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from deconflict_opt import Encounter, Resolution, Status, solve
from validation.dynamic import encounter, ideal

METHODS = {"ipopt": {}, "sqp": {"qp_solver": "daqp"}}
"""The methods under test and their options."""
OBJECTIVE_RTOL = 1e-6
"""A case passes when solve's objective is at most the reference's times ``1 + OBJECTIVE_RTOL``."""
RANDOM_STARTS = 4
"""Default number of random starts (``K``)."""
MAX_COURSE_CHANGE_DEG = 45.0
"""Random starts change course uniformly within ± this."""
VARIANTS = ("as generated", "first speed-only", "first turn-only", "last non-cooperative")
"""The permissions of the UAVs, one per block of :data:`BLOCK` seeds, in turn."""
BLOCK = 6
"""Seeds per block: ``validation.dynamic.encounter`` cycles through 3 models x (2, 3) UAVs."""
SUMMARY = Path(__file__).parent / "results" / "dynamic_reference.txt"
REFERENCE_SEED = 0x5EED
"""Mixed with the encounter's seed for the random starts (independent of the encounter's generator)."""


@dataclass(frozen=True)
class Answer:
    """One solve's answer, as the campaign keeps it.

    Attributes
    ----------
    start : str
        Which warm start gave it ("solve" for the cold solve under test).
    status : Status
    objective : float
    verified : bool
        ``verify().ok`` (False when the status is not optimal).
    separation : float
        ``verify().min_separation / d_min`` (nan when not optimal).
    manoeuvre : str
        Course, speed and braking mode of every UAV, in words.
    seconds : float
    motion : mapping of UAV name to (course_deg, speed)
        The answer's courses and speeds, a warm start for the other method.
    """

    start: str
    status: Status
    objective: float
    verified: bool
    separation: float
    manoeuvre: str
    seconds: float
    motion: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def accepted(self) -> bool:
        """Optimal and verified: an answer the reference may use."""
        return self.status is Status.OPTIMAL and self.verified


@dataclass(frozen=True)
class Case:
    """One encounter solved by one method, against the reference.

    Attributes
    ----------
    seed, n, vehicle, variant, method : identify the case
    solved : Answer
        ``solve(encounter, method=...)``, cold.
    reference : Answer or None
        The cheapest accepted warm-started answer; None when no start gave one.
    """

    seed: int
    n: int
    vehicle: str
    variant: str
    method: str
    solved: Answer
    reference: Answer | None

    @property
    def ratio(self) -> float:
        """Solve's objective over the reference's (nan without both)."""
        return objective_ratio(self.solved, None if self.reference is None else self.reference.objective)

    @property
    def passed(self) -> bool:
        """Solve's answer verified and no dearer than the reference's, to ``OBJECTIVE_RTOL``."""
        return no_dearer(self.solved, None if self.reference is None else self.reference.objective)


def objective_ratio(solved: Answer, reference: float | None) -> float:
    """Solve's objective over a reference objective (nan without a reference or an accepted answer)."""
    if reference is None or not solved.accepted:
        return math.nan
    return solved.objective / reference


def no_dearer(solved: Answer, reference: float | None) -> bool:
    """Solve's answer accepted and no dearer than a reference objective (if any), to ``OBJECTIVE_RTOL``."""
    return solved.accepted and (reference is None or solved.objective <= reference * (1 + OBJECTIVE_RTOL))


def variant(seed: int) -> str:
    """The permissions of seed's encounter: one of :data:`VARIANTS`, by block of :data:`BLOCK` seeds."""
    return VARIANTS[(seed // BLOCK) % len(VARIANTS)]


def restricted(enc: Encounter, kind: str) -> Encounter:
    """``enc`` with the permissions of :data:`VARIANTS` entry ``kind``."""
    uavs = list(enc.uavs)
    if kind == "first speed-only":
        uavs[0] = replace(uavs[0], can_turn=False)
    elif kind == "first turn-only":
        uavs[0] = replace(uavs[0], can_change_speed=False)
    elif kind == "last non-cooperative":
        uavs[-1] = replace(uavs[-1], can_turn=False, can_change_speed=False)
    elif kind != "as generated":
        raise ValueError(f"unknown variant {kind!r}; have {VARIANTS}")
    return replace(enc, uavs=tuple(uavs))


def case_encounter(seed: int) -> Encounter:
    """The campaign's encounter of ``seed``: ``validation.dynamic.encounter(seed)``, restricted."""
    return restricted(encounter(seed), variant(seed))


def instantaneous(enc: Encounter) -> Encounter:
    """``validation.dynamic.ideal(enc)`` with each UAV's permissions kept (``ideal`` drops them)."""
    same = ideal(enc)
    uavs = tuple(replace(u, can_turn=o.can_turn, can_change_speed=o.can_change_speed)
                 for u, o in zip(same.uavs, enc.uavs))
    return replace(same, uavs=uavs)


def motions(res: Resolution) -> dict[str, tuple[float, float]]:
    """A Resolution's courses and speeds, as a ``warm_start`` mapping."""
    return {m.uav: (m.course_deg, m.speed) for m in res.manoeuvres}


def random_motions(enc: Encounter, rng: np.random.Generator) -> dict[str, tuple[float, float]]:
    """A random motion within each UAV's permissions (see the module's docstring)."""
    out = {}
    for u in enc.uavs:
        course = u.course_deg + (rng.uniform(-MAX_COURSE_CHANGE_DEG, MAX_COURSE_CHANGE_DEG) if u.can_turn else 0.0)
        speed = rng.uniform(u.vehicle.min_speed, u.speed) if u.can_change_speed else u.speed
        out[u.name] = (course % 360.0, speed)
    return out


def describe(res: Resolution) -> str:
    """Every UAV's course (and change), speed and braking mode, in one line."""
    return "; ".join(f"{m.uav} {m.course_deg:.3f} deg ({m.course_change_deg:+.3f}) {m.speed:.4f} m/s {m.braking}"
                     for m in res.manoeuvres)


def answer(enc: Encounter, method: str, start: str, warm=None) -> Answer:
    """Solve ``enc`` with ``method`` (warm-started from the mapping ``warm``) and check it."""
    t = time.perf_counter()
    res = solve(enc, method=method, warm_start=warm, **METHODS[method])
    seconds = time.perf_counter() - t
    verified, separation = False, math.nan
    if res.status is Status.OPTIMAL:
        check = res.verify()
        verified, separation = check.ok, check.min_separation / enc.d_min
    return Answer(start, res.status, res.objective, verified, separation, describe(res), seconds, motions(res))


def starts(enc: Encounter, seed: int, count: int) -> dict[str, dict]:
    """The method-independent warm starts: the instantaneous optimum (when optimal) and ``count`` random."""
    out = {}
    instant = solve(instantaneous(enc))
    if instant.status is Status.OPTIMAL:
        out["instantaneous"] = motions(instant)
    rng = np.random.default_rng([REFERENCE_SEED, seed])
    for i in range(count):
        out[f"random {i}"] = random_motions(enc, rng)
    return out


def cheapest(answers: list[Answer]) -> Answer | None:
    """The accepted answer of least objective (the first of equals), or None."""
    accepted = [a for a in answers if a.accepted]
    return min(accepted, key=lambda a: a.objective) if accepted else None


def run(seed: int, count: int = RANDOM_STARTS) -> list[Case]:
    """Both methods on seed's encounter, each against its reference from ``count`` random starts and more."""
    enc = case_encounter(seed)
    solved = {m: answer(enc, m, "solve") for m in METHODS}
    shared = starts(enc, seed, count)
    cases = []
    for method in METHODS:
        warm = dict(shared)
        for other in METHODS:
            if other != method and solved[other].status is Status.OPTIMAL:
                warm[f"{other} answer"] = solved[other].motion
        tried = [answer(enc, method, name, motion) for name, motion in warm.items()]
        cases.append(Case(seed, len(enc.uavs), enc.uavs[0].vehicle.name, variant(seed), method,
                          solved[method], cheapest(tried)))
    return cases


HEADER = ["seed", "n", "vehicle", "variant", "method", "status", "objective", "verified", "separation_ratio",
          "seconds", "reference_objective", "reference_start", "reference_seconds", "ratio", "passed",
          "manoeuvre", "reference_manoeuvre"]


def row(case: Case) -> list:
    """A case as a CSV row (:data:`HEADER`)."""
    s, r = case.solved, case.reference
    return [case.seed, case.n, case.vehicle, case.variant, case.method, s.status.value, f"{s.objective:.12g}",
            s.verified, f"{s.separation:.12f}", f"{s.seconds:.3f}",
            "" if r is None else f"{r.objective:.12g}", "" if r is None else r.start,
            "" if r is None else f"{r.seconds:.3f}", f"{case.ratio:.12g}", case.passed, s.manoeuvre,
            "" if r is None else r.manoeuvre]


def campaign(count: int, first: int = 0, workers: int = 1, starts_per_case: int = RANDOM_STARTS,
             out: str | None = None, summary_path: str | None = None) -> list[Case]:
    """Run seeds ``first .. first + count - 1`` on ``workers`` processes, with a progress bar.

    As each seed is done (in any order) its rows are appended to the CSV ``out`` and the summary of
    every case so far is written to ``summary_path``, so that an interrupted campaign keeps its results.
    Returns the cases in seed order.
    """
    from tqdm import tqdm

    cases: list[Case] = []
    handle = open(out, "w", newline="") if out else None
    writer = csv.writer(handle) if handle else None
    if writer:
        writer.writerow(HEADER)
    try:
        with ProcessPoolExecutor(max(1, workers)) as pool:
            jobs = [pool.submit(run, seed, starts_per_case) for seed in range(first, first + count)]
            for job in tqdm(as_completed(jobs), total=count, desc="encounters", file=sys.stderr):
                result = job.result()
                cases.extend(result)
                if writer:
                    writer.writerows(row(c) for c in result)
                    handle.flush()
                if summary_path:
                    Path(summary_path).write_text(summary(_ordered(cases), starts_per_case) + "\n")
    finally:
        if handle:
            handle.close()
    return _ordered(cases)


def _ordered(cases: list[Case]) -> list[Case]:
    """Cases by seed, then by method in :data:`METHODS`' order."""
    order = list(METHODS)
    return sorted(cases, key=lambda c: (c.seed, order.index(c.method)))


def summary(cases: list[Case], starts_per_case: int) -> str:
    """Cases passing, the worst ratio, the cases where solve is not optimal, and every failure."""
    seeds = sorted({c.seed for c in cases})
    ratios = [c for c in cases if not math.isnan(c.ratio)]
    worst = max(ratios, key=lambda c: c.ratio, default=None)
    lines = [f"Dynamic optimiser against the warm-started reference (instantaneous optimum, {starts_per_case} "
             f"random starts, the other method's answer)",
             f"seeds {seeds[0]}..{seeds[-1]} ({len(seeds)} encounters), {len(cases)} cases (encounter x method)"
             if seeds else "no cases",
             f"passing: {sum(c.passed for c in cases)}/{len(cases)} "
             f"(objective <= reference x (1 + {OBJECTIVE_RTOL:g}) and verified)"]
    if worst is not None:
        lines.append(f"worst ratio solve / reference: {worst.ratio:.9f} (seed {worst.seed}, {worst.method})")
    for method in METHODS:
        sel = [c for c in cases if c.method == method]
        lines.append(f"  {method}: {sum(c.passed for c in sel)}/{len(sel)} pass; median solve "
                     f"{np.median([c.solved.seconds for c in sel]) if sel else math.nan:.1f} s")
    for kind in VARIANTS:
        sel = [c for c in cases if c.variant == kind]
        lines.append(f"  {kind}: {sum(c.passed for c in sel)}/{len(sel)} pass")
    not_optimal = [c for c in cases if c.solved.status is not Status.OPTIMAL]
    lines.append(f"solve not optimal: {len(not_optimal)}"
                 + "".join(f"\n  seed {c.seed} {c.method}: {c.solved.status.value}" for c in not_optimal))
    failing = [c for c in cases if not c.passed]
    lines.append(f"failing cases: {len(failing)}")
    for c in failing:
        lines.extend(_failure(c))
    return "\n".join(lines)


def _failure(c: Case) -> list[str]:
    """A failing case in words: solve's answer and the cheaper one."""
    head = (f"  seed {c.seed} ({c.n} UAVs, {c.vehicle}, {c.variant}) {c.method}: {c.solved.status.value}, "
            f"verified {c.solved.verified}, objective {c.solved.objective:.9g}")
    if c.reference is None:
        return [head + "; no reference"]
    return [head + f", reference {c.reference.objective:.9g} from '{c.reference.start}' (ratio {c.ratio:.6f})",
            f"    solve:     {c.solved.manoeuvre}", f"    reference: {c.reference.manoeuvre}"]


def arguments(argv=None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--count", type=int, default=12)
    parser.add_argument("--first", "--first-seed", dest="first", type=int, default=0)
    parser.add_argument("--workers", type=int, default=1)
    parser.add_argument("--starts", type=int, default=RANDOM_STARTS, help="random starts per case (K)")
    parser.add_argument("--out", default=None, help="CSV file of the cases")
    parser.add_argument("--summary", default=str(SUMMARY), help="summary text file")
    return parser.parse_args(argv)


def main(argv=None) -> int:
    args = arguments(argv)
    cases = campaign(args.count, args.first, args.workers, args.starts, args.out, args.summary)
    text = summary(cases, args.starts)
    Path(args.summary).write_text(text + "\n")
    print(text)
    return 0 if all(c.passed for c in cases) else 1


if __name__ == "__main__":
    sys.exit(main())
