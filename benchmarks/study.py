"""Throughput of sensitivity studies: serial against 2 workers, and a 10^4-sample study.

``python -m benchmarks.study [--quick]`` prints the table and writes it to ``benchmarks/results/study.txt``.
The study: Figure 7's encounter with ideal vehicles, course changes only (speeds held), method
``sqpmethod``; Latin hypercube over d_min, the distance and UAV 2's speed. Every figure is a median
over repeats of whole :func:`run_study` calls into fresh directories (chunk files written), measured in
one run with the engines taking turns in each round, so the ratios compare like with like:

* serial: this process, its NLP already built (as in a long study);
* 2 local processes: including the start-up of the spawned pool (each worker imports the library and
  builds its NLP once; measured alone too);
* 2 Dask workers (:func:`~deconflict_opt.study.local_cluster`: processes of one thread each, without
  the nanny's malloc trim), started once: the steady state of a cluster.

Parallel efficiency = serial time / (2 × parallel time); the target is >= 80 %. On a machine whose
cores are busy with other work the parallel figures are lower bounds: the table says how loaded it
was, and gives the median CPU time of one solve per engine (``cpu_time`` column), which the load
does not change: equal CPU times mean the workers do the serial work and only wait for a core.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import shutil
import statistics
import tempfile
import time
import warnings
from pathlib import Path

from benchmarks.analytic import median_time, record
from deconflict_opt import KNOT, NMI, Encounter, Pair, Vehicle
from deconflict_opt.study import Parameter, Study, load_results, local_cluster, run_study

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
    """A callable running the whole study once into a fresh directory (removed after); it returns the
    median CPU time of one solve in the process that ran it."""
    def once() -> float:
        out = tempfile.mkdtemp(prefix="study-bench-")
        try:
            run_study(study, out, progress=False, **engine)
            return float(load_results(out)["cpu_time"].median())
        finally:
            shutil.rmtree(out)
    return once


def run(quick: bool) -> list[tuple[str, str, str]]:
    warnings.simplefilter("ignore")
    n, reps, big = (200, 1, 1000) if quick else (2000, 3, 10_000)
    study = course_study(n, chunk_size=max(n // 20, 1))
    rows = [("machine load (1-min load average, 2 cores) at start", f"{os.getloadavg()[0]:.2f}",
             "other work on the machine: parallel figures are lower bounds")]
    startup = median_time(one_run(course_study(2, chunk_size=1), workers=2), reps)
    rows.append(("start-up of a 2-process pool (2-sample study)", f"{startup:.2f} s",
                 "spawned workers import the library and build their NLP"))
    with local_cluster(2) as client:
        engines = {"serial": {}, "2 local processes": {"workers": 2}, "2 Dask workers": {"client": client}}
        seconds, cpu = _interleaved(study, engines, reps)
        serial = seconds["serial"]
        for name, t in seconds.items():
            note = (f"{1e3 * t / n:.2f} ms per encounter" if name == "serial" else
                    f"parallel efficiency {100 * serial / (2 * t):.0f} % (target >= 80 %)"
                    + (", pool start-up included" if "processes" in name else ", cluster running"))
            rows.append((f"{n}-sample study, {name}", f"{t:.2f} s ({n / t:.0f} encounters/s)",
                         f"{note}; CPU per solve {1e3 * cpu[name]:.2f} ms"))
        large = course_study(big, chunk_size=500)
        for name in ("2 Dask workers", "2 local processes"):
            t = _interleaved(large, {name: engines[name]}, 1, warm_up=False)[0][name]
            rows.append((f"{big}-sample study, {name}", f"{t:.1f} s ({big / t:.0f} encounters/s)",
                         f"parallel efficiency against the serial rate above {100 * serial / n * big / (2 * t):.0f} %"
                         f" (one run, 500-sample chunks, load average {os.getloadavg()[0]:.2f} after)"))
    rows.append(("machine load at end", f"{os.getloadavg()[0]:.2f}", ""))
    return rows


def _interleaved(study: Study, engines: dict, reps: int, warm_up: bool = True):
    """Median wall time of whole runs per engine, the engines taking turns in each round: on a shared
    machine a change of load then hits all of them alike (median_time would time one after the other).
    Also the median CPU time of one solve per engine: what the work costs whatever the load."""
    times: dict[str, list[float]] = {name: [] for name in engines}
    cpu: dict[str, list[float]] = {name: [] for name in engines}
    for _ in range(reps + warm_up):
        for name, engine in engines.items():
            t = time.perf_counter()
            cpu[name].append(one_run(study, **engine)())
            times[name].append(time.perf_counter() - t)
    return ({name: statistics.median(ts[warm_up:]) for name, ts in times.items()},
            {name: statistics.median(cs[warm_up:]) for name, cs in cpu.items()})


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args(argv)
    record("study benchmarks", run(args.quick), args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
