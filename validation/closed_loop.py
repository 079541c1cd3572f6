"""Closed-loop validation: plan with the drift margin, fly every UAV through its autopilot, measure.

The seeded random dangerous encounters of :mod:`validation.dynamic` (2 and 3 UAVs over every vehicle
model); in every second block of six seeds the first UAV may not turn, so that speed manoeuvres (the
braking laws) are flown as well as turns. Each is planned with :func:`deconflict_opt.flight.closed_loop.plan`
(``d_min`` plus the vehicles' ``planning_margin``), flown with
:func:`deconflict_opt.flight.closed_loop.simulate`, and judged by the realised minimum separation over the true
``d_min``. Target: none below ``1 - 1e-3``.

``python -m validation.closed_loop [--count 500] [--workers 2] [--out FILE.csv]`` prints the distribution.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace

import numpy as np

from deconflict_opt import Status
from deconflict_opt.flight.closed_loop import plan, simulate
from validation.dynamic import arguments, encounter, run_seeds, write_rows

TARGET = 1.0 - 1e-3
"""Realised minimum separation over d_min that every flown case must keep."""


def case_encounter(seed: int):
    """The dynamic campaign's encounter of this seed; in odd blocks of six the first UAV may not turn."""
    enc = encounter(seed)
    if (seed // 6) % 2:
        enc = replace(enc, uavs=(replace(enc.uavs[0], can_turn=False),) + enc.uavs[1:])
    return enc


@dataclass(frozen=True)
class Case:
    seed: int
    model: str
    n: int
    speed_only: bool
    status: Status
    planned: float
    flown: float
    drift: float
    course_err_deg: float
    speed_err: float
    violations: int
    solve_s: float
    fly_s: float

    @property
    def failed(self) -> bool:
        return self.status is Status.OPTIMAL and self.flown < TARGET


def run(seed: int) -> Case:
    enc = case_encounter(seed)
    t0 = time.perf_counter()
    res = plan(enc)
    t1 = time.perf_counter()
    if res.status is not Status.OPTIMAL:
        return Case(seed, enc.uavs[0].vehicle.name, len(enc.uavs), not enc.uavs[0].can_turn, res.status,
                    math.nan, math.nan, math.nan, math.nan, math.nan, 0, t1 - t0, 0.0)
    flight = simulate(enc, res)
    t2 = time.perf_counter()
    planned = min(s.distance for s in res.separations) / enc.d_min
    return Case(seed, enc.uavs[0].vehicle.name, len(enc.uavs), not enc.uavs[0].can_turn, res.status, planned,
                flight.ratio, max(d.position for d in flight.drift), max(d.course_deg for d in flight.drift),
                max(d.speed for d in flight.drift), len(flight.violations), t1 - t0, t2 - t1)


def campaign(count: int, workers: int = 1, first_seed: int = 0) -> list[Case]:
    return run_seeds(run, count, workers, first_seed, chunksize=2)


def summary(cases: list[Case]) -> str:
    """Distribution of the realised separation over d_min, by model and number of UAVs."""
    head = (f"{'model':<11} {'n':>2} {'cases':>5} {'flown':>5} {'min':>10} {'p0.1%':>10} {'p1%':>10} {'median':>10} "
            f"{'<target':>7} {'max drift m':>11} {'max dK deg':>10} {'max dV m/s':>10} {'fly s':>6}")
    lines = [head]
    for model, n in sorted({(c.model, c.n) for c in cases}) + [("all", 0)]:
        sel = [c for c in cases if model == "all" or (c.model, c.n) == (model, n)]
        ok = [c for c in sel if c.status is Status.OPTIMAL]
        r = np.array([c.flown for c in ok]) if ok else np.array([math.nan])
        lines.append(
            f"{model:<11} {n or '':>2} {len(sel):>5} {len(ok):>5} {np.min(r):>10.6f} {np.quantile(r, 0.001):>10.6f} "
            f"{np.quantile(r, 0.01):>10.6f} {np.median(r):>10.6f} {sum(c.failed for c in sel):>7} "
            f"{max((c.drift for c in ok), default=math.nan):>11.3f} "
            f"{max((c.course_err_deg for c in ok), default=math.nan):>10.4f} "
            f"{max((c.speed_err for c in ok), default=math.nan):>10.4f} "
            f"{np.median([c.fly_s for c in ok]) if ok else math.nan:>6.2f}")
    statuses: dict[str, int] = {}
    for c in cases:
        statuses[c.status.value] = statuses.get(c.status.value, 0) + 1
    ok = [c for c in cases if c.status is Status.OPTIMAL]
    used = np.array([c.flown / c.planned for c in ok]) if ok else np.array([math.nan])
    lines.append(f"statuses: {statuses}; speed-only first UAV in {sum(c.speed_only for c in cases)} cases; "
                 f"flown with speed-range violations: {sum(c.violations > 0 for c in ok)}")
    lines.append(f"flown / planned separation: min {used.min():.9f}, median {np.median(used):.9f} "
                 f"(the planned one includes the margin)")
    return "\n".join(lines)


def design_table() -> str:
    """Per vehicle model and channel: pole factor, damping, poles, and step_info of the saturated steps."""
    from deconflict_opt import Vehicle, available_models
    from deconflict_opt.flight.autopilot import OVERSHOOT_TOL, design

    lines = [f"autopilot designs (track-offset steps of design_step m; overshoot tolerance {OVERSHOOT_TOL} %)",
             f"{'model':<11} {'channel':<8} {'factor':>6} {'damping':>7} {'slowest pole 1/s':>16} {'step m':>6} "
             f"{'V m/s':>6} {'rise s':>7} {'settle s':>8} {'overshoot %':>11}"]
    for name in available_models():
        d = design(Vehicle.load(name))
        for ch in (d.heading, d.speed):
            for speed, info in ch.steps:
                slowest = max(ch.poles[list(ch.speeds).index(speed)])
                lines.append(f"{name:<11} {ch.name:<8} {ch.factor:>6.2f} {ch.damping:>7.3f} {slowest:>16.4f} "
                             f"{d.vehicle.autopilot.design_step:>6g} {speed:>6.2f} {info.rise_time:>7.2f} "
                             f"{info.settling_time:>8.2f} {info.overshoot:>11.2e}")
    return "\n".join(lines)


def write_csv(cases: list[Case], path) -> None:
    write_rows(path, ["seed", "model", "n", "speed_only", "status", "planned_over_dmin", "flown_over_dmin",
                      "max_drift_m", "max_course_err_deg", "max_speed_err", "speed_violations", "solve_s", "fly_s"],
               ([c.seed, c.model, c.n, int(c.speed_only), c.status.value, f"{c.planned:.9f}", f"{c.flown:.9f}",
                 f"{c.drift:.6f}", f"{c.course_err_deg:.6f}", f"{c.speed_err:.6f}", c.violations,
                 f"{c.solve_s:.3f}", f"{c.fly_s:.3f}"] for c in cases))


def main(argv=None) -> int:
    args = arguments(__doc__, argv)
    cases = campaign(args.count, args.workers, args.first_seed)
    if args.out:
        write_csv(cases, args.out)
    print(design_table())
    print(summary(cases))
    bad = [c for c in cases if c.failed]
    for c in bad[:20]:
        print(f"seed {c.seed}: flown separation {c.flown:.9f} d_min")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
