"""Throughput of sensitivity studies: serial against 2 workers, and a 10^4-sample study.

``python -m benchmarks.study [--quick]`` prints the table and writes it to ``benchmarks/results/study.txt``.
The study: Figure 7's encounter with ideal vehicles, course changes only (speeds held), method
``sqpmethod``; Latin hypercube over d_min, the distance and UAV 2's speed. Every figure is a median
over repeats of whole :func:`run_study` calls into fresh directories (chunk files written), measured in
one run, so the ratios compare like with like:

* serial: this process, its NLP already built (as in a long study);
* 2 local processes: including the start-up of the spawned pool (each worker imports the library and
  builds its NLP once);
* 2 Dask workers (``LocalCluster(n_workers=2, processes=True, threads_per_worker=1)``, started once):
  the steady state of a cluster.

Parallel efficiency = serial time / (2 × parallel time); the target is >= 80 %. On a machine whose
cores are busy with other work the parallel figures are lower bounds: the header says how loaded it was.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import tempfile
import time
import warnings
from pathlib import Path

from benchmarks.analytic import median_time, record
from deconflict_opt import KNOT, NMI, Encounter, Pair, Vehicle
from deconflict_opt.study import Parameter, Study, run_study

RESULTS = Path(__file__).with_name("results") / "study.txt"
FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)


def course_study(samples: int, chunk_size: int) -> Study:
    """Figure 7, ideal vehicles turning only, LHS over three quantities."""
    enc = Encounter.from_pair(FIG7, Vehicle.ideal())
    enc = dataclasses.replace(enc, uavs=tuple(dataclasses.replace(u, can_change_speed=False) for u in enc.uavs))
    params = (Parameter("d_min", "d_min", 0.8 * NMI, 1.2 * NMI),
              Parameter("distance", "pair.distance", 2.5 * NMI, 4.0 * NMI),
              Parameter("speed2", "uav[1].speed", 16 * KNOT, 24 * KNOT))
    return Study(enc, params, sampler="lhs", samples=samples, seed=1, method="sqpmethod", chunk_size=chunk_size)


def one_run(study: Study, **engine):
    """A callable running the whole study once into a fresh directory (removed after)."""
    def once():
        out = tempfile.mkdtemp(prefix="study-bench-")
        try:
            run_study(study, out, progress=False, **engine)
        finally:
            shutil.rmtree(out)
    return once


def run(quick: bool) -> list[tuple[str, str, str]]:
    from distributed import Client, LocalCluster

    warnings.simplefilter("ignore")
    n, reps, big = (200, 1, 1000) if quick else (2000, 3, 10_000)
    study = course_study(n, chunk_size=max(n // 20, 1))
    rows = [("machine load (1-min load average, 2 cores) at start", f"{os.getloadavg()[0]:.2f}",
             "other work on the machine: parallel figures are lower bounds")]
    serial = median_time(one_run(study), reps)
    rows.append((f"{n}-sample study, serial", f"{serial:.2f} s ({n / serial:.0f} encounters/s)",
                 f"{1e3 * serial / n:.2f} ms per encounter"))
    pool = median_time(one_run(study, workers=2), reps)
    rows.append((f"{n}-sample study, 2 local processes", f"{pool:.2f} s ({n / pool:.0f} encounters/s)",
                 f"parallel efficiency {100 * serial / (2 * pool):.0f} % (pool start-up included; target >= 80 %)"))
    with LocalCluster(n_workers=2, processes=True, threads_per_worker=1, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        dask = median_time(one_run(study, client=client), reps)
        rows.append((f"{n}-sample study, 2 Dask workers", f"{dask:.2f} s ({n / dask:.0f} encounters/s)",
                     f"parallel efficiency {100 * serial / (2 * dask):.0f} % (cluster running; target >= 80 %)"))
        large = course_study(big, chunk_size=500)
        for label, engine in (("2 Dask workers", {"client": client}), ("2 local processes", {"workers": 2})):
            t = time.perf_counter()
            one_run(large, **engine)()
            seconds = time.perf_counter() - t
            rows.append((f"{big}-sample study, {label}", f"{seconds:.1f} s",
                         f"{big / seconds:.0f} encounters/s (one run, 500-sample chunks)"))
    rows.append(("machine load at end", f"{os.getloadavg()[0]:.2f}", ""))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    record("study benchmarks", run(args.quick), args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
