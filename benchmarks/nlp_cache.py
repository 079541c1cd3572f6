"""The first solve of a fresh process with the NLP cache off, cold and warm (:mod:`deconflict_opt.optimiser.nlp_cache`).

``python -m benchmarks.nlp_cache [--quick]`` prints the table and writes it to
``benchmarks/results/nlp_cache.txt``. Each figure is the median over :data:`REPS` fresh processes of
``solve(..., method="sqp", qp_solver="daqp")`` on a multirotor encounter of 2 and of 3 UAVs:

- *off*: the cache disabled (every structure built, as before the cache);
- *cold*: an empty cache (every structure built, and stored);
- *warm*: the cache the cold process filled (every structure loaded).

The library's modules (scipy, qpsolvers) are imported before the clock starts: their import is
reported apart, since no cache saves it. The second solve in the same process is the floor (nothing
left to build or load).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from benchmarks.analytic import record
from deconflict_opt.optimiser import nlp_cache

RESULTS = Path(__file__).with_name("results") / "nlp_cache.txt"
ROOT = Path(__file__).resolve().parents[1]
REPS = 3
TARGET = 0.3
"""Seconds: a fresh process's first solve of cached structures."""
ENCOUNTERS = {
    2: 'Encounter((UAV("U0", -603.203, -160.028, 74.7655, 10.7991, M), '
       'UAV("U1", -422.118, -370.606, 48.9311, 9.8233, M)), d_min=20.0)',
    3: "validation.dynamic.encounter(1)",  # (three multirotors, d_min 20 m)
}
CHILD = """
import json, sys, time
t0 = time.perf_counter()
import validation.dynamic
from deconflict_opt import UAV, Encounter, Vehicle, solve
from deconflict_opt.optimiser import formulation
import deconflict_opt.optimiser.backends.sqp, deconflict_opt.optimiser.dynamic.model, deconflict_opt.optimiser.solver
M = Vehicle.load("multirotor")
enc = {encounter}
t1 = time.perf_counter()
first = solve(enc, method="sqp", qp_solver="daqp")
t2 = time.perf_counter()
second = solve(enc, method="sqp", qp_solver="daqp")
t3 = time.perf_counter()
assert first.status.name == "OPTIMAL" and first.objective == second.objective
print(json.dumps(dict(imports=t1 - t0, first=t2 - t1, build=first.stats.build_time, second=t3 - t2,
                      structures=len(formulation._BUILT), objective=first.objective)))
"""


def child(n: int, cache: str) -> dict:
    """A fresh process's figures (:data:`CHILD`) with the cache folder ``cache`` ("off": disabled)."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), **{nlp_cache.ENV: cache})
    done = subprocess.run([sys.executable, "-c", CHILD.format(encounter=ENCOUNTERS[n])], env=env, cwd=ROOT,
                          capture_output=True, text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def measure(n: int, reps: int) -> dict[str, list[dict]]:
    """Figures of ``reps`` processes per mode: off, cold (a new empty folder each) and warm (after it)."""
    runs = {"off": [], "cold": [], "warm": []}
    for _ in range(reps):
        runs["off"].append(child(n, "off"))
        with tempfile.TemporaryDirectory() as folder:
            runs["cold"].append(child(n, folder))
            runs["warm"].append(child(n, folder))
            runs["warm"][-1]["size"] = sum(p.stat().st_size for p in Path(folder).rglob("*") if p.is_file())
    return runs


def rows(n: int, runs: dict[str, list[dict]]) -> list[tuple[str, str, str]]:
    def median(mode, key):
        return statistics.median(run[key] for run in runs[mode])

    objectives = {run["objective"] for mode in runs for run in runs[mode]}
    out = []
    for mode in runs:
        note = (f"of which build/load {1e3 * median(mode, 'build'):.0f} ms; second solve "
                f"{1e3 * median(mode, 'second'):.0f} ms; imports before {1e3 * median(mode, 'imports'):.0f} ms; "
                f"{runs[mode][0]['structures']} structures")
        if mode == "warm":
            note += (f"; target {1e3 * TARGET:.0f} ms; cache {median(mode, 'size') / 1e6:.0f} MB; "
                     f"{len(objectives)} distinct objective(s) over all runs")
        out.append((f"{n} UAVs: first solve, cache {mode}", f"{1e3 * median(mode, 'first'):.0f} ms", note))
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one process per mode, 2 UAVs; nothing written")
    args = parser.parse_args(argv)
    reps, table = 1 if args.quick else REPS, []
    for n in (2,) if args.quick else (2, 3):
        table += rows(n, measure(n, reps))
    record(f"NLP cache: a fresh process's first solve (sqp/daqp, multirotor), medians of {reps} processes",
           table, args.quick, RESULTS)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
