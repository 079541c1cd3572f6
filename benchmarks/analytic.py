"""Speed of the analytic method: medians over repeats, ratios against baselines run alongside.

``python -m benchmarks.analytic [--quick]`` prints the table and writes it to
``benchmarks/results/analytic.txt``. Baselines, measured in the same run:

* the plain (unchunked) vectorised closest-approach kernel, as first written;
* for N UAVs, an all-pairs detector written the way a state-based detector of a
  popular Python ATM simulator is (full N×N temporaries for every quantity);
* for nearest safe courses, the scalar call in a Python loop.
"""

from __future__ import annotations

import argparse
import math
import platform
import statistics
import time
from pathlib import Path

import numpy as np

from deconflict_opt.analytic import (closest_approach_arrays, closest_approach_many, disturbance_matrix,
                                     nearest_safe_courses, nearest_safe_courses_batch, pairwise_closest_approach)
from deconflict_opt import UAV, Encounter, Pair, Vehicle

RESULTS = Path(__file__).with_name("results") / "analytic.txt"


def median_time(fn, repeats: int) -> float:
    fn()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def record(title: str, rows: list[tuple[str, str, str]], quick: bool, path: Path) -> None:
    """Print a benchmark's table under a header naming the machine and date; write it to ``path``
    unless it is a quick (smoke) run."""
    width = max(len(r[0]) for r in rows)
    lines = [f"# {title} ({time.strftime('%Y-%m-%d')}, {platform.machine()}, Python {platform.python_version()}, "
             f"numpy {np.__version__}){' [quick]' if quick else ''}"]
    out = "\n".join(lines + [f"{name.ljust(width)} | {value} | {note}" for name, value, note in rows])
    print(out)
    if not quick:
        path.parent.mkdir(exist_ok=True)
        path.write_text(out + "\n")


def naive_cpa(rx, ry, ux, uy):
    """Baseline: the textbook one-shot kernel (no chunking)."""
    uu = ux * ux + uy * uy
    t = np.maximum(0.0, -(rx * ux + ry * uy) / np.where(uu > 0, uu, 1.0))
    t = np.where(uu > 0, t, 0.0)
    return np.hypot(rx + ux * t, ry + uy * t), t


def naive_all_pairs(x, y, vx, vy):
    """Baseline: all-pairs detection with full N×N temporaries, as state-based ATM detectors do."""
    dx = x[None, :] - x[:, None]
    dy = y[None, :] - y[:, None]
    du = vx[None, :] - vx[:, None]
    dv = vy[None, :] - vy[:, None]
    dist2 = dx * dx + dy * dy
    vrel2 = du * du + dv * dv
    vrel2 = np.where(np.abs(vrel2) < 1e-6, 1e-6, vrel2)
    tcpa = np.maximum(0.0, -(du * dx + dv * dy) / vrel2)
    dcpa2 = np.abs(dist2 - tcpa * tcpa * vrel2)
    return np.sqrt(dcpa2), tcpa


def dangerous_encounters(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    cols = []
    while sum(len(c[0]) for c in cols) < n:
        m = 4 * n
        c = [rng.uniform(0, 360, m), rng.uniform(1.2, 6, m), rng.uniform(0, 360, m), rng.uniform(0.5, 3, m),
             rng.uniform(0, 360, m), rng.uniform(0.5, 3, m), np.ones(m)]
        d, _ = closest_approach_many(*c[:6])
        keep = d < 1.0
        cols.append([a[keep] for a in c])
    return [np.concatenate([c[i] for c in cols])[:n] for i in range(7)]


def run(quick: bool) -> list[tuple[str, str, str]]:
    rng = np.random.default_rng(0)
    rows = []
    n = 10**6
    rx, ry, ux, uy = (rng.normal(size=n) * s for s in (1000, 1000, 10, 10))
    t_ours = median_time(lambda: closest_approach_arrays(rx, ry, ux, uy), 5 if quick else 15)
    t_base = median_time(lambda: naive_cpa(rx, ry, ux, uy), 5 if quick else 15)
    rows.append(("closest_approach_arrays, 10^6 pairs", f"{n / t_ours:.3g} pairs/s (median {1e3 * t_ours:.1f} ms)",
                 f"{t_base / t_ours:.2f}x the unchunked kernel ({n / t_base:.3g} pairs/s)"))
    polar = [rng.uniform(0, 360, n), rng.uniform(0, 5000, n), rng.uniform(0, 360, n), rng.uniform(0, 30, n),
             rng.uniform(0, 360, n), rng.uniform(0, 30, n)]
    t_polar = median_time(lambda: closest_approach_many(*polar), 3 if quick else 9)
    rows.append(("closest_approach_many (bearing/course form, trig included), 10^6 pairs",
                 f"{n / t_polar:.3g} pairs/s (median {1e3 * t_polar:.1f} ms)", ""))

    N = 1000 if quick else 3000
    x, y, vx, vy = (rng.normal(size=N) * s for s in (20000, 20000, 15, 15))
    pairs = N * (N - 1) / 2
    buffers = (np.empty((N, N)), np.empty((N, N)))
    t_mat = median_time(lambda: pairwise_closest_approach(x, y, vx, vy, out=buffers), 3 if quick else 9)
    t_fresh = median_time(lambda: pairwise_closest_approach(x, y, vx, vy), 3 if quick else 9)
    t_naive = median_time(lambda: naive_all_pairs(x, y, vx, vy), 3 if quick else 5)
    rows.append((f"all-pairs closest approach, N = {N} UAVs ({pairs:.3g} pairs), buffers reused",
                 f"{pairs / t_mat:.3g} pairs/s (median {1e3 * t_mat:.0f} ms)",
                 f"{t_naive / t_mat:.2f}x the full-temporaries detector ({pairs / t_naive:.3g} pairs/s)"))
    rows.append(("  same, fresh matrices each call", f"{pairs / t_fresh:.3g} pairs/s (median {1e3 * t_fresh:.0f} ms)",
                 "first touch of 2 x 72 MB"))

    enc = Encounter(tuple(UAV(f"U{i}", float(x[i]), float(y[i]), math.degrees(math.atan2(vx[i], vy[i])),
                              float(math.hypot(vx[i], vy[i])), Vehicle.ideal()) for i in range(N)), d_min=500.0)
    t_dist = median_time(lambda: disturbance_matrix(enc).dangerous, 3 if quick else 7)
    rows.append((f"disturbance_matrix(encounter).dangerous, N = {N}",
                 f"{pairs / t_dist:.3g} pairs/s (median {1e3 * t_dist:.0f} ms)", ""))
    m = 2000 if quick else 20000
    cols = dangerous_encounters(m)
    t_batch = median_time(lambda: nearest_safe_courses_batch(*cols), 3 if quick else 5)
    k = 100 if quick else 300
    pairs_list = [Pair(*(float(c[i]) for c in cols)) for i in range(k)]
    t_loop = median_time(lambda: [nearest_safe_courses(p) for p in pairs_list], 3)
    rows.append((f"nearest_safe_courses_batch, {m} dangerous encounters",
                 f"{m / t_batch:.3g} encounters/s (median {1e3 * t_batch:.0f} ms)",
                 f"{(t_loop / k) / (t_batch / m):.1f}x the scalar call in a loop ({1e3 * t_loop / k:.2f} ms each)"))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="smaller sizes (a smoke run, not for the record)")
    args = parser.parse_args(argv)
    record("analytic benchmarks, one thread", run(args.quick), args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
