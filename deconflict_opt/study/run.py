"""Running a study: one task per chunk of samples (serially, on a process pool or on Dask), chunk files
written whole as they come, resuming from them; reading them back."""

from __future__ import annotations

import json
import math
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..encounter import Encounter
from ..errors import InvalidInputError, InvalidTypeError
from ._optional import require
from .spec import Study, count, sample_seed


SUMMARY_OUTPUTS = ("objective", "min_separation", "clearance_ratio", "max_course_change_deg", "max_speed_change",
                   "time_loss")
"""Numeric outputs of every sample (NaN for one the library refused)."""
UAV_OUTPUTS = ("course_change_deg", "speed", "speed_change", "turn_onset", "brake_onset", "braking", "time_loss")
"""Per UAV: column ``<name>.<output>``."""


def _outputs(study: Study, enc: Encounter, res, seconds: float, cpu: float) -> dict:
    """One result row's outputs from a Resolution."""
    pairs = [s.distance for s in res.separations]
    radius = {z.name: z.radius for z in enc.zones}
    ratios = [d / enc.d_min for d in pairs] + [s.distance / radius[s.second] for s in res.zone_clearances]
    speed_change = [m.speed - u.speed for m, u in zip(res.manoeuvres, enc.uavs)]
    row = {"status": res.status.value, "reason": res.reason, "objective": float(res.objective),
           "min_separation": min(pairs), "clearance_ratio": min(ratios),
           "max_course_change_deg": max(abs(m.course_change_deg) for m in res.manoeuvres),
           "max_speed_change": max(abs(dv) for dv in speed_change), "time_loss": float(sum(res.time_loss.values()))}
    for m, dv in zip(res.manoeuvres, speed_change):
        values = (m.course_change_deg, m.speed, dv, m.turn_onset, m.brake_onset, m.braking,
                  float(res.time_loss.get(m.uav, 0.0)))
        row.update({f"{m.uav}.{k}": v for k, v in zip(UAV_OUTPUTS, values)})
    row.update(iterations=res.stats.iterations, starts=res.stats.starts, solve_time=seconds, cpu_time=cpu,
               build_time=res.stats.build_time, nlp_built=res.stats.build_time > 0.0)
    if study.verify:
        check = res.verify()
        row.update(verified=check.ok, verified_separation=check.min_separation)
    return row


def _invalid(study: Study, reason: str) -> dict:
    """The row of a sample whose quantities the library refuses: the same columns, outputs NaN, the reason kept."""
    row = {"status": "invalid_input", "reason": reason, **dict.fromkeys(SUMMARY_OUTPUTS, math.nan)}
    for u in study.encounter.uavs:
        row.update({f"{u.name}.{k}": "" if k == "braking" else math.nan for k in UAV_OUTPUTS})
    row.update(iterations=0, starts=0, solve_time=0.0, cpu_time=0.0, build_time=0.0, nlp_built=False)
    if study.verify:
        row.update(verified=False, verified_separation=math.nan)
    return row


def _solve_sample(study: Study, index: int, values: np.ndarray) -> dict:
    from ..optimiser import solve

    row = {"sample": index, "seed": sample_seed(study.seed, index)}
    row.update(zip((p.name for p in study.parameters), values.tolist()))
    try:
        enc = study.encounter_at(values)
        t, cpu = time.perf_counter(), time.process_time()
        res = solve(enc, method=study.method, weights=study.weights, limits=study.limits)
        seconds, cpu = time.perf_counter() - t, time.process_time() - cpu
    except InvalidInputError as exc:  # a combination of bounds the library refuses: recorded, not dropped
        row.update(_invalid(study, str(exc)))
    else:
        row.update(_outputs(study, enc, res, seconds, cpu))
    row["pid"] = os.getpid()
    return row


def solve_chunk(study: Study, start: int, values: np.ndarray):
    """Solve samples ``start, start + 1, ...`` with parameter values ``values`` (one row each): the task
    each worker runs. Returns their result rows as a DataFrame."""
    pd = require("pandas")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the solvers' convergence chatter: the status columns say it
        rows = [_solve_sample(study, start + k, v) for k, v in enumerate(np.asarray(values, dtype=float))]
    return pd.DataFrame(rows)


# ----------------------------------------------------------------- running, chunk files, resuming

MANIFEST = "study.json"
FORMATS = ("parquet", "csv")


@dataclass(frozen=True)
class StudyRun:
    """What :func:`run_study` did.

    Attributes
    ----------
    out_dir : Path
    samples, chunks : int
        Of the whole study.
    solved : int
        Samples solved by this run.
    resumed : int
        Samples found already done in chunk files (not solved again).
    seconds : float
        Wall time of this run.
    engine : str
        ``serial``, ``processes`` or ``dask``.
    """

    out_dir: Path
    samples: int
    chunks: int
    solved: int
    resumed: int
    seconds: float
    engine: str


def _chunk_path(out: Path, j: int, fmt: str) -> Path:
    return out / f"chunk-{j:06d}.{fmt}"


def _manifest(study: Study, out: Path, chunk_size: int, fmt: str) -> None:
    """Write the manifest, or check that the one there is of the same study and chunking."""
    info = {"name": study.name, "fingerprint": study.fingerprint(), "samples": study.size, "chunk_size": chunk_size,
            "format": fmt, "sampler": study.sampler.value, "parameters": [p.name for p in study.parameters]}
    path = out / MANIFEST
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
        for key in ("fingerprint", "chunk_size", "format"):
            if old.get(key) != info[key]:
                raise InvalidInputError(f"{out}: holds results of another study or chunking ({MANIFEST}: {key} = "
                                        f"{old.get(key)!r}, this run: {info[key]!r}); use another out_dir")
        return
    out.mkdir(parents=True, exist_ok=True)
    _atomic_write(path, lambda p: p.write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8"))


def _atomic_write(path: Path, write) -> None:
    """Write through a temporary file renamed into place: a chunk file is whole or absent."""
    tmp = path.with_name(path.name + ".tmp")
    write(tmp)
    os.replace(tmp, path)


def _write_chunk(frame, path: Path, fmt: str) -> None:
    if fmt == "parquet":
        _atomic_write(path, lambda p: frame.to_parquet(p, index=False))
    else:
        _atomic_write(path, lambda p: frame.to_csv(p, index=False))


def run_study(study: Study, out_dir, workers: int | None = None, scheduler: str | None = None, client=None,
              chunk_size: int | None = None, fmt: str = "parquet", progress: bool | None = None) -> StudyRun:
    """Solve every sample of a study, writing chunk files in ``out_dir``; resume where a run stopped.

    Parameters
    ----------
    study : Study
    out_dir : str or path
        Gets ``study.json`` (the manifest) and ``chunk-NNNNNN.<fmt>`` files, each written whole once
        its samples are solved. Chunks already there are not solved again; a directory holding another
        study's results is refused.
    workers : int, optional
        Local worker processes (None or 1: this process). They are spawned, not forked (a clean
        interpreter each): a script that uses them needs the ``if __name__ == "__main__":`` guard.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``): the samples run on its workers.
    client : distributed.Client, optional
        A Dask client to use instead (not closed here).
    chunk_size : int, optional
        Samples per chunk (default ``study.chunk_size``).
    fmt : {"parquet", "csv"}
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).

    Returns
    -------
    StudyRun
    """
    if not isinstance(study, Study):
        raise InvalidTypeError(f"study must be a Study, got {study!r}")
    chunk_size = study.chunk_size if chunk_size is None else count("chunk_size", chunk_size)
    if fmt not in FORMATS:
        raise InvalidInputError(f"fmt must be one of {FORMATS}, got {fmt!r}")
    engines = [name for name, given in (("workers", workers not in (None, 1)), ("scheduler", scheduler is not None),
                                        ("client", client is not None)) if given]
    if len(engines) > 1:
        raise InvalidInputError(f"give one of workers, scheduler and client, got {engines}")
    if workers is not None:
        count("workers", workers)
    require("pandas")
    if fmt == "parquet":
        require("pyarrow")
    t0 = time.perf_counter()
    out = Path(out_dir)
    _manifest(study, out, chunk_size, fmt)
    values = study.sample_values()
    starts = range(0, len(values), chunk_size)
    pending = [j for j in range(len(starts)) if not _chunk_path(out, j, fmt).exists()]
    tasks = [(j, starts[j], values[starts[j]:starts[j] + chunk_size]) for j in pending]
    todo = sum(len(v) for _, _, v in tasks)
    tqdm = require("tqdm").tqdm
    bar = tqdm(total=todo, unit="sample", desc=study.name,
               disable=not (sys.stderr.isatty() if progress is None else progress))
    engine = "dask" if scheduler is not None or client is not None else "processes" if engines else "serial"
    run = {"serial": _run_serial, "processes": _run_processes, "dask": _run_dask}[engine]
    try:
        for j, frame in run(study, tasks, workers=workers, scheduler=scheduler, client=client):
            _write_chunk(frame, _chunk_path(out, j, fmt), fmt)
            bar.update(len(frame))
    finally:
        bar.close()
    return StudyRun(out, len(values), len(starts), todo, len(values) - todo, time.perf_counter() - t0, engine)


def _run_serial(study, tasks, **_):
    for j, start, values in tasks:
        yield j, solve_chunk(study, start, values)


def _run_processes(study, tasks, workers, **_):
    """A local process pool; spawned (not forked) workers, so each starts clean and builds its own NLPs."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
    try:
        futures = {pool.submit(solve_chunk, study, start, values): j for j, start, values in tasks}
        for future in as_completed(futures):
            yield futures[future], future.result()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _run_dask(study, tasks, scheduler, client, **_):
    """On a Dask cluster: the study scattered to every worker once, one task per chunk."""
    distributed = require("distributed")
    own = client is None
    client = distributed.Client(scheduler) if own else client
    try:
        # a key of its own (hash=False): the content-hashed key is shared with any other client that
        # scattered the same study, and its release by that client loses this run's tasks' data
        shared = client.scatter(study, broadcast=True, hash=False)
        futures = {client.submit(solve_chunk, shared, start, values, pure=False): j for j, start, values in tasks}
        for future in distributed.as_completed(futures):
            yield futures[future], future.result()
    finally:
        if own:
            client.close()


def load_results(out_dir):
    """The results written by :func:`run_study` so far, one row per sample in sample order (a DataFrame)."""
    pd = require("pandas")
    out = Path(out_dir)
    path = out / MANIFEST
    if not path.exists():
        raise InvalidInputError(f"out_dir {str(out)!r} holds no study results (no {MANIFEST})")
    fmt = json.loads(path.read_text(encoding="utf-8"))["format"]
    files = sorted(out.glob(f"chunk-*.{fmt}"))
    read = pd.read_parquet if fmt == "parquet" else pd.read_csv
    if not files:
        return pd.DataFrame()
    frame = pd.concat([read(f) for f in files], ignore_index=True)
    return frame.sort_values("sample", kind="stable").reset_index(drop=True)
