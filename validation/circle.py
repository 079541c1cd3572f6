"""The circle problem, a standard benchmark of optimal conflict resolution.

n aircraft evenly spaced on a circle of radius 200 NM, all at 500 kt flying to its centre,
separation 5 NM; one manoeuvre each at t = 0, then straight lines; heading change within ±30°,
speed factor q in [0.94, 1.03]; objective Σ ½θ² + ½(1 - q)² (θ in radians). The reference is the
symmetric roundabout: every aircraft turns by θ with sin θ = d / (2 R sin(π/n)), objective n·½θ².

``python -m validation.circle [--n 3 20]`` prints, per n and method, the objective against the
roundabout, whether the independent fine simulation accepts the result, and the solve time.
"""

from __future__ import annotations

import argparse
import math
import time
import warnings
from dataclasses import dataclass

from deconflict_opt import UAV, Encounter, Limits, Status, Vehicle, Weights, solve
from deconflict_opt.units import KNOT, NMI

RADIUS, SPEED, SEPARATION = 200 * NMI, 500 * KNOT, 5 * NMI
WEIGHTS = Weights(course=0.5, speed=0.5)          # ½θ² + ½(1 - q)²: speed changes relative
LIMITS = Limits(max_course_change_deg=30.0, min_speed_factor=0.94, max_speed_factor=1.03)


def circle(n: int) -> Encounter:
    """n aircraft on the circle, aircraft i at polar angle 2πi/n, flying to the centre."""
    uavs = tuple(UAV(f"A{i}", RADIUS * math.sin(2 * math.pi * i / n), RADIUS * math.cos(2 * math.pi * i / n),
                     math.degrees(2 * math.pi * i / n) + 180.0, SPEED, Vehicle.ideal()) for i in range(n))
    return Encounter(uavs, d_min=SEPARATION)


def roundabout(n: int) -> tuple[float, dict]:
    """Objective of the symmetric roundabout and its motion (a warm start)."""
    theta = math.asin(SEPARATION / (2 * RADIUS * math.sin(math.pi / n)))
    enc = circle(n)
    return n * 0.5 * theta ** 2, {u.name: (u.course_deg + math.degrees(theta), u.speed) for u in enc.uavs}


@dataclass(frozen=True)
class Row:
    n: int
    method: str
    status: Status
    objective: float
    roundabout: float
    verified: bool
    min_separation_nm: float
    seconds: float

    @property
    def ok(self) -> bool:
        return self.status is Status.OPTIMAL and self.verified and self.objective <= self.roundabout * (1 + 1e-9)


def run(n: int, method: str) -> Row:
    reference, start = roundabout(n)
    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = solve(circle(n), method=method, weights=WEIGHTS, limits=LIMITS, warm_start=start)
    seconds = time.perf_counter() - t
    check = r.verify()
    return Row(n, method, r.status, r.objective, reference, check.ok, check.min_separation / NMI, seconds)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", nargs=2, type=int, default=(3, 20), metavar=("FROM", "TO"))
    parser.add_argument("--methods", nargs="+", default=["ipopt", "sqp"])
    args = parser.parse_args(argv)
    print(f"{'n':>3} {'method':<7} {'status':<10} {'objective':>12} {'roundabout':>12} {'min sep NM':>11} "
          f"{'verified':>8} {'time':>9}")
    rows = [run(n, m) for n in range(args.n[0], args.n[1] + 1) for m in args.methods]
    for r in rows:
        print(f"{r.n:>3} {r.method:<7} {r.status.value:<10} {r.objective:>12.7g} {r.roundabout:>12.7g} "
              f"{r.min_separation_nm:>11.6f} {str(r.verified):>8} {1e3 * r.seconds:>7.0f} ms")
    failed = sum(not r.ok for r in rows)
    print(f"\n{len(rows) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
