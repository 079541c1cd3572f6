"""Command line: ``deconflict example fig7`` resolves one of the paper's encounters analytically."""

from __future__ import annotations

import argparse
import sys

from .encounter import Pair
from .units import KNOT, NMI

EXAMPLES = {
    "fig7": ("Figure 7: α = 90°, D = 3 mi, d_d = 1 mi, K1 = 45°, V1 = 15 kn, K2 = 315°, V2 = 20 kn",
             Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)),
    "fig8": ("Figure 8: α = 45°, D = 3 mi, d_d = 1 mi, K1 = 90°, V1 = 18 kn, K2 = 180°, V2 = 21 kn",
             Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)),
    "fig9": ("Figure 9: as Figure 8 with V1 = 17 kn, V2 = 22 kn",
             Pair(45, 3 * NMI, 90, 17 * KNOT, 180, 22 * KNOT, NMI)),
}


def _arcs(arcs) -> str:
    return ", ".join(f"[{lo:.2f}°, {hi:.2f}°]" for lo, hi in arcs) or "none"


def _intervals(bands) -> str:
    return ", ".join(f"[{lo / KNOT:.2f}, {hi / KNOT:.2f}] kn" for lo, hi in bands) or "none"


def describe(pair: Pair, speed_per_degree: float = 0.1 * KNOT) -> str:
    """A readable report of the analytic resolution of a pair (miles and knots)."""
    from .analytic import (closest_approach, course_bands, nearest_safe_course_speed, nearest_safe_courses,
                           nearest_safe_speeds, speed_bands)

    cpa = closest_approach(pair)
    lines = [f"closest approach {cpa.distance / NMI:.3f} mi in {cpa.time:.1f} s "
             f"(permitted {pair.d_min / NMI:.3f} mi)", "",
             "conflict bands (the other UAV holding):",
             f"  UAV 1 courses {_arcs(course_bands(pair, 1))}   speeds {_intervals(speed_bands(pair, 1))}",
             f"  UAV 2 courses {_arcs(course_bands(pair, 2))}   speeds {_intervals(speed_bands(pair, 2))}", "",
             f"{'manoeuvre':<24}{'status':<14}{'UAV 1':<22}{'UAV 2':<22}{'D_min':>10}{'cost':>12}"]
    c = nearest_safe_courses(pair)
    s = nearest_safe_speeds(pair)
    k = nearest_safe_course_speed(pair, speed_per_degree)
    rows = [("courses", c, f"K1 {c.course1_deg:7.2f}°", f"K2 {c.course2_deg:7.2f}°", f"{c.cost:.2f}°"),
            ("speeds (braking)", s, f"V1 {s.speed1 / KNOT:6.2f} kn", f"V2 {s.speed2 / KNOT:6.2f} kn",
             f"{s.cost / KNOT:.2f} kn"),
            ("course 1 + speed 2", k, f"K1 {k.course1_deg:7.2f}°", f"V2 {k.speed2 / KNOT:6.2f} kn",
             f"{k.cost:.2f}°")]
    for name, r, one, two, cost in rows:
        lines.append(f"{name:<24}{r.status.value:<14}{one:<22}{two:<22}{r.d_cpa / NMI:>7.3f} mi{cost:>12}")
        if r.reason:
            lines.append(f"{'':<24}{r.reason}")
    lines.append(f"\ncourse-speed metric: {speed_per_degree / KNOT:.2f} kn per degree")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="deconflict", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    ex = sub.add_parser("example", help="resolve one of the paper's encounters analytically")
    ex.add_argument("name", nargs="?", default="fig7", choices=sorted(EXAMPLES))
    args = parser.parse_args(argv)
    title, pair = EXAMPLES[args.name]
    print(title)
    print(describe(pair))
    return 0


if __name__ == "__main__":
    sys.exit(main())
