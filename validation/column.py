"""The paper's setting: three UAVs following each other in a column, with a fourth UAV or a crossing
pair converging on them (the paper's scale: knots and nautical miles, d_d = 1 mi).

Each scenario is solved with the instantaneous model (ideal vehicles) and with the dynamic model
(the ``paper`` vehicle: turn rate 3°/s with a 2 s lag, active or passive braking), by IPOPT and by the
SQP method, and every answer is flown by the independent simulation. ``python -m validation.column
[--plot DIR]`` prints the table and writes one figure per scenario (trajectories flown, with the
separation circles at each pair's closest approach, and separation against time).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from deconflict_opt import UAV, Encounter, Status, Vehicle, solve
from deconflict_opt.figures import resolution_figure
from deconflict_opt.units import KNOT, NMI

SPACING = 1.5 * NMI
"""Distance between consecutive UAVs of the column."""


def _column(vehicle: Vehicle) -> list[UAV]:
    """Three UAVs in a column flying east at 15 kn, the leader at the origin."""
    return [UAV(f"C{i + 1}", -i * SPACING, 0.0, 90.0, 15 * KNOT, vehicle) for i in range(3)]


def scenarios(vehicle: Vehicle) -> dict[str, Encounter]:
    """The fourth UAV crossing the column from the south, and a crossing pair converging from the
    north-east; both timed to reach the column's middle UAV."""
    column = _column(vehicle)
    t_meet = 900.0
    middle = np.array([column[1].x, column[1].y]) + 15 * KNOT * t_meet * np.array([1.0, 0.0])
    fourth = UAV("X", middle[0] + 200.0, middle[1] - 20 * KNOT * t_meet, 0.0, 20 * KNOT, vehicle)
    k = math.radians(225.0)
    lead = middle - 18 * KNOT * t_meet * np.array([math.sin(k), math.cos(k)])
    side = 0.9 * NMI * np.array([math.cos(k), -math.sin(k)])
    pair = [UAV("P1", *(lead + side), 225.0, 18 * KNOT, vehicle), UAV("P2", *(lead - side), 225.0, 18 * KNOT, vehicle)]
    return {"column + crossing UAV": Encounter(tuple(column + [fourth]), d_min=NMI),
            "column + crossing pair": Encounter(tuple(column + pair), d_min=NMI)}


@dataclass(frozen=True)
class Row:
    scenario: str
    model: str
    method: str
    status: Status
    objective: float
    flown_min_nm: float
    verified: bool
    seconds: float
    manoeuvres: str


MODELS = {"instantaneous": Vehicle.ideal, "dynamic": lambda: Vehicle.load("paper")}
"""Model name -> the vehicle of every UAV."""


def run(plot_dir: Path | None = None, models: tuple[str, ...] = tuple(MODELS)) -> list[Row]:
    rows = []
    for model in models:
        vehicle = MODELS[model]()
        for name, enc in scenarios(vehicle).items():
            for method in ("ipopt", "sqp"):
                t = time.perf_counter()
                res = solve(enc, method=method)
                seconds = time.perf_counter() - t
                check = res.verify()
                moves = ", ".join(f"{m.uav} {m.course_change_deg:+.2f}°" + (f" {m.speed / KNOT:.2f} kn" if m.speed != u.speed
                                  else "") for m, u in zip(res.manoeuvres, enc.uavs) if m.course_change_deg or m.speed != u.speed)
                rows.append(Row(name, model, method, res.status, res.objective, check.min_separation / NMI, check.ok,
                                seconds, moves))
                if plot_dir is not None and method == "ipopt":
                    figure(res, plot_dir / f"column_{model}_{name.split('+ ')[1].replace(' ', '_')}.png")
    return rows


def figure(res, path: Path) -> None:
    """Flown trajectories with the separation circles, and the separation of every pair against time."""
    fig = resolution_figure(res)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def table(rows: list[Row]) -> str:
    lines = [f"{'scenario':<24} {'model':<13} {'method':<6} {'status':<8} {'objective':>11} {'flown min (mi)':>14} "
             f"{'ok':>3} {'s':>6}  manoeuvres"]
    for r in rows:
        lines.append(f"{r.scenario:<24} {r.model:<13} {r.method:<6} {r.status.value:<8} {r.objective:>11.6g} "
                     f"{r.flown_min_nm:>14.6f} {'yes' if r.verified else 'NO':>3} {r.seconds:>6.2f}  {r.manoeuvres}")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path, default=None, help="folder for the figures")
    parser.add_argument("--models", nargs="+", choices=list(MODELS), default=list(MODELS))
    args = parser.parse_args(argv)
    rows = run(args.plot, tuple(args.models))
    print(table(rows))
    return 0 if all(r.status is Status.OPTIMAL and r.verified for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
