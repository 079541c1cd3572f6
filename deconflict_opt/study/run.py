"""Running a study: one task per chunk of samples (serially, on a process pool or on Dask), chunk files
written atomically as they come and recorded with their checksums in the manifest, resuming from the
ones that check out; reading them back, checked alike."""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..encounter import Encounter
from .. import _checks
from ..errors import InvalidInputError, InvalidTypeError
from ._optional import require
from .engines import (StudyError, StudyInterrupted, Task, dask_client, interruptible, run_dask, run_processes,
                      run_serial, signal_of, slots, uninterrupted)
from .spec import SUMMARY_OUTPUTS, UAV_OUTPUTS, Study, count, sample_seed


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
        with uninterrupted():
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
MAX_CHUNK_SIZE = 500
"""Largest default chunk: what a crash can lose, and the memory a worker's result table takes."""
TASKS_PER_WORKER = 4
"""Default chunks per worker at least: every worker gets work, and the progress bar moves."""
CHUNK_SECONDS = 10.0
"""A default chunk's solves take about this long at most (measured cost): the bar moves every few seconds."""
PROBE_SAMPLES = 3
"""Samples a new run solves first, timed (their median), to size its chunks and estimate its duration."""
MAX_HOURS = 24.0
"""A new run estimated to take longer than this is refused unless ``max_hours`` allows it."""


class ChunkError(InvalidInputError):
    """A chunk file is missing, unreadable, or not what the manifest recorded when it was written.

    Attributes
    ----------
    path : Path
        The chunk file.
    reason : str
        What is wrong with it.
    """

    def __init__(self, path: Path, reason: str) -> None:
        super().__init__(f"{path}: {reason}; run the study again to solve its samples again")
        self.path = path
        self.reason = reason


@dataclass(frozen=True)
class BadChunk:
    """A chunk :func:`run_study` found damaged and solved again: its file name and what was wrong."""

    file: str
    reason: str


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
    chunk_size : int
        Samples per chunk.
    bad_chunks : tuple of BadChunk
        Chunk files found damaged (or not recorded in the manifest) and solved again.
    """

    out_dir: Path
    samples: int
    chunks: int
    solved: int
    resumed: int
    seconds: float
    engine: str
    chunk_size: int
    bad_chunks: tuple[BadChunk, ...] = ()


def default_chunk_size(samples: int, workers: int, seconds_per_solve: float = 0.0) -> int:
    """Samples per chunk when none is given: at least :data:`TASKS_PER_WORKER` chunks per worker (so
    that none idles and the progress bar moves), no more than :data:`CHUNK_SECONDS` of solves at the
    measured cost, at most :data:`MAX_CHUNK_SIZE`, at least 1."""
    by_time = math.floor(CHUNK_SECONDS / seconds_per_solve) if seconds_per_solve > 0.0 else MAX_CHUNK_SIZE
    return max(1, min(MAX_CHUNK_SIZE, by_time, math.ceil(samples / (TASKS_PER_WORKER * workers))))


@dataclass(frozen=True)
class SolveCost:
    """What a new run measured before it starts: the median seconds of its first samples' solves."""

    seconds_per_solve: float
    timed: int

    def hours(self, samples: int, workers: int) -> float:
        """Estimated duration of ``samples`` solves on ``workers``."""
        return self.seconds_per_solve * samples / max(1, workers) / 3600.0


def measure_cost(study: Study, values: np.ndarray) -> SolveCost:
    """Solve the first :data:`PROBE_SAMPLES` samples here, timed (their results are not kept: their chunk
    solves them again, so that every chunk is solved the same way)."""
    times = []
    for k, v in enumerate(np.asarray(values[:PROBE_SAMPLES], dtype=float)):
        t = time.perf_counter()
        _solve_sample(study, k, v)
        times.append(time.perf_counter() - t)
    return SolveCost(float(np.median(times)) if times else 0.0, len(times))


def _guard_duration(study: Study, cost: SolveCost, workers: int, max_hours: float) -> None:
    """Refuse a run estimated to take longer than ``max_hours``, before it starts."""
    hours = cost.hours(study.size, workers)
    if hours > max_hours:
        raise InvalidInputError(
            f"study {study.name!r}: {study.size} samples would take about {hours:.3g} h ({cost.seconds_per_solve:.3g} s a "
            f"solve, median of {cost.timed} timed, on {workers} worker(s)), more than max_hours = {max_hours:g}; "
            f"allow it with max_hours (--max-hours), or use fewer samples or more workers")


def _chunk_path(out: Path, j: int, fmt: str) -> Path:
    return out / f"chunk-{j:06d}.{fmt}"


def _chunk_range(manifest: dict, j: int) -> range:
    """The samples chunk ``j`` holds, from the manifest's study size and chunk size."""
    size = manifest["chunk_size"]
    return range(j * size, min((j + 1) * size, manifest["samples"]))


def _read_manifest(out: Path) -> dict | None:
    path = out / MANIFEST
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read the study manifest: {exc}") from exc
    if not isinstance(manifest, dict) or not {"samples", "chunk_size", "format"} <= set(manifest):
        raise InvalidInputError(f"{path}: not a study manifest (needs samples, chunk_size and format)")
    manifest.setdefault("chunks", {})  # a manifest of an older version records none: each is solved again
    return manifest


def _open_manifest(study: Study, out: Path, values: np.ndarray, chunk_size: int | None, fmt: str, workers: int,
                   max_hours: float) -> dict:
    """The manifest of ``out``: the one there (checked to be of the same study and chunking), or a new
    one, written before any solve. A new run first times a few solves (:func:`measure_cost`): its
    estimated duration is guarded (``max_hours``), and with ``chunk_size`` None its chunks sized for the
    workers and that cost (:func:`default_chunk_size`); a resumed run keeps its chunking."""
    old = _read_manifest(out)
    if old is None:
        cost = measure_cost(study, values)
        _guard_duration(study, cost, workers, max_hours)
        if chunk_size is None:
            chunk_size = default_chunk_size(study.size, workers, cost.seconds_per_solve)
    elif chunk_size is None:
        chunk_size = old["chunk_size"]
    info = {"name": study.name, "fingerprint": study.fingerprint(), "samples": study.size, "chunk_size": chunk_size,
            "format": fmt, "sampler": study.sampler.value, "parameters": [p.name for p in study.parameters],
            "chunks": {}}
    if old is None:
        _write_manifest(out, info)
        return info
    for key in ("fingerprint", "chunk_size", "format"):
        if old.get(key) != info[key]:
            raise InvalidInputError(f"{out}: holds results of another study or chunking ({MANIFEST}: {key} = "
                                    f"{old.get(key)!r}, this run: {info[key]!r}); use another out_dir")
    return old


def _write_manifest(out: Path, manifest: dict) -> None:
    _atomic_write(out / MANIFEST, (json.dumps(manifest, indent=1) + "\n").encode("utf-8"))


def _atomic_write(path: Path, data: bytes) -> None:
    """Write ``data`` as ``path`` whole or not at all.

    A temporary file in the same folder (a rename is atomic only within one file system; its name
    matches no chunk) is flushed and fsynced before it is renamed into place, and the folder after the
    rename, so that neither a crash nor a power cut leaves a partial file under the final name.
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    _fsync_dir(path.parent)


def _fsync_dir(folder: Path) -> None:
    """Make a rename in ``folder`` durable (POSIX; elsewhere folders cannot be opened, and need not be)."""
    if not hasattr(os, "O_DIRECTORY"):
        return
    fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _chunk_bytes(frame, fmt: str) -> bytes:
    """A chunk's file contents: serialised in memory, so that the checksum is of exactly what is written."""
    return frame.to_parquet(None, index=False) if fmt == "parquet" else frame.to_csv(index=False).encode("utf-8")


def _write_chunk(out: Path, manifest: dict, j: int, frame) -> None:
    """Write chunk ``j``, then record it (samples, rows, sha256) in the manifest: a chunk file the
    manifest does not record (a crash between the two) is not trusted."""
    path = _chunk_path(out, j, manifest["format"])
    data = _chunk_bytes(frame, manifest["format"])
    _atomic_write(path, data)
    samples = frame["sample"].to_numpy()
    manifest["chunks"][path.name] = {"start": int(samples[0]), "rows": len(frame),
                                     "sha256": hashlib.sha256(data).hexdigest()}
    _write_manifest(out, manifest)


def _read_chunk(out: Path, manifest: dict, j: int):
    """Chunk ``j`` as a DataFrame, checked against the manifest: recorded, its checksum, readable, and
    holding exactly its samples. Raises :class:`ChunkError` saying what is wrong."""
    pd = require("pandas")
    fmt = manifest["format"]
    path = _chunk_path(out, j, fmt)
    record = manifest["chunks"].get(path.name)
    expected = _chunk_range(manifest, j)
    if record is None:
        raise ChunkError(path, f"not recorded in {MANIFEST} (its write did not finish)")
    if (record.get("start"), record.get("rows")) != (expected.start, len(expected)):
        raise ChunkError(path, f"{MANIFEST} records samples from {record.get('start')!r}, {record.get('rows')!r} "
                               f"rows; the chunk holds {len(expected)} from {expected.start}")
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ChunkError(path, f"cannot be read ({exc.strerror or exc})") from exc
    digest = hashlib.sha256(data).hexdigest()
    if digest != record.get("sha256"):
        raise ChunkError(path, f"sha256 {digest[:12]}... differs from the one recorded in {MANIFEST} "
                               f"({str(record.get('sha256'))[:12]}...): the file changed after it was written")
    try:
        frame = (pd.read_parquet if fmt == "parquet" else pd.read_csv)(io.BytesIO(data))
    except Exception as exc:  # the parsers' own errors (ArrowInvalid, ParserError, ...): all mean unreadable
        raise ChunkError(path, f"unreadable as {fmt}: {type(exc).__name__}: {exc}") from exc
    if "sample" not in frame.columns or not np.array_equal(frame["sample"].to_numpy(), np.asarray(expected)):
        raise ChunkError(path, f"does not hold samples {expected.start} to {expected.stop - 1} ({len(frame)} rows)")
    return frame


def _bad_chunks(out: Path, manifest: dict, chunks: int) -> tuple[list[int], list[BadChunk]]:
    """Which chunks to solve: those never written, and those damaged (each with its reason)."""
    fmt = manifest["format"]
    pending, bad = [], []
    for j in range(chunks):
        path = _chunk_path(out, j, fmt)
        if path.name not in manifest["chunks"] and not path.exists():
            pending.append(j)
            continue
        try:
            _read_chunk(out, manifest, j)
        except ChunkError as exc:
            pending.append(j)
            bad.append(BadChunk(path.name, exc.reason))
    return pending, bad


def run_study(study: Study, out_dir, workers: int | None = None, scheduler: str | None = None, client=None,
              chunk_size: int | None = None, fmt: str = "parquet", progress: bool | None = None,
              max_hours: float = MAX_HOURS) -> StudyRun:
    """Solve every sample of a study, writing chunk files in ``out_dir``; resume where a run stopped.

    Parameters
    ----------
    study : Study
    out_dir : str or path
        Gets ``study.json`` (the manifest) and ``chunk-NNNNNN.<fmt>`` files, each written atomically
        once its samples are solved and recorded in the manifest with its sha256. On a rerun every
        chunk is checked (recorded, checksum, readable, its samples); good ones are not solved again,
        damaged ones are, each with a line on stderr naming it and why. A directory holding another
        study's results is refused.
    workers : int, optional
        Local worker processes (None or 1: this process). They are spawned, not forked (a clean
        interpreter each): a script that uses them needs the ``if __name__ == "__main__":`` guard.
        A worker that dies is replaced and its chunks solved again; workers exit with this process.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:8786``): the samples run on its workers, which may
        die and be replaced (the scheduler runs their tasks again). Worker configuration:
        docs/running_on_a_cluster.md.
    client : distributed.Client, optional
        A Dask client to use instead (not closed here).
    chunk_size : int, optional
        Samples per chunk. Default ``study.chunk_size``; if that is None too, the chunking of the
        results already in ``out_dir``, or :func:`default_chunk_size` for the workers (Dask: its threads).
    fmt : {"parquet", "csv"}
    progress : bool, optional
        Show a progress bar (default: when stderr is a terminal).
    max_hours : float
        A new run first solves :data:`PROBE_SAMPLES` samples, timed; one estimated to take longer than
        this (median cost × samples / workers) is refused before it starts.

    Returns
    -------
    StudyRun

    Raises
    ------
    StudyInterrupted
        On SIGINT or SIGTERM (a KeyboardInterrupt): the workers stopped, every finished chunk kept.
    StudyError
        The Dask scheduler lost, frozen or unreachable, or worker processes dying again and again
        (:mod:`.engines` gives the times); every finished chunk kept.
    """
    if not isinstance(study, Study):
        raise InvalidTypeError(f"study must be a Study, got {study!r}")
    chunk_size = study.chunk_size if chunk_size is None else count("chunk_size", chunk_size)
    if isinstance(max_hours, bool) or not isinstance(max_hours, (int, float)) or not max_hours > 0:
        raise InvalidInputError(f"max_hours must be a positive number of hours, got {max_hours!r}")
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
    out = _checks.writable_folder("out_dir", out_dir)  # before connecting or solving: a file there ended in a traceback
    t0 = time.perf_counter()
    engine = "dask" if scheduler is not None or client is not None else "processes" if engines else "serial"
    with dask_client(scheduler, client) if engine == "dask" else contextlib.nullcontext() as client:
        values = study.sample_values()
        manifest = _open_manifest(study, out, values, chunk_size, fmt,
                                  slots(client) if engine == "dask" else workers or 1, max_hours)
        chunk_size = manifest["chunk_size"]
        starts = range(0, len(values), chunk_size)
        pending, bad = _bad_chunks(out, manifest, len(starts))
        for b in bad:  # said now, not after the run: the user learns at once that results were damaged
            print(f"study {study.name!r}: {b.file} solved again: {b.reason}", file=sys.stderr)
        tasks = [Task(j, starts[j], values[starts[j]:starts[j] + chunk_size]) for j in pending]
        todo = sum(len(t.values) for t in tasks)
        _solve_tasks(study, out, manifest, tasks, engine, workers, client, progress)
    return StudyRun(out, len(values), len(starts), todo, len(values) - todo, time.perf_counter() - t0, engine,
                    chunk_size, tuple(bad))


def _saved(manifest: dict) -> int:
    """Samples whose chunks the manifest records."""
    return sum(record["rows"] for record in manifest["chunks"].values())


def _solve_tasks(study, out: Path, manifest: dict, tasks: list[Task], engine: str, workers, client,
                 progress) -> None:
    """Run the tasks on the engine, writing each chunk as it comes, with a progress bar in samples.
    An interrupt (SIGINT, SIGTERM) or a lost engine stops it with what is saved, said."""
    tqdm = require("tqdm").tqdm
    bar = tqdm(total=sum(len(t.values) for t in tasks), unit="sample", desc=study.name,
               disable=not (sys.stderr.isatty() if progress is None else progress))
    runs = {"serial": lambda: run_serial(study, tasks, solve_chunk),
            "processes": lambda: run_processes(study, tasks, solve_chunk, workers),
            "dask": lambda: run_dask(study, tasks, solve_chunk, client)}
    samples = study.size
    try:
        with interruptible(), contextlib.closing(runs[engine]()) as solved:
            for chunk in solved:
                with uninterrupted():  # (a signal between the chunk's record and the manifest's write
                    _write_chunk(out, manifest, chunk.chunk, chunk.frame)  # would overstate what is saved)
                bar.update(len(chunk.frame))
    except KeyboardInterrupt as exc:
        raise StudyInterrupted(_saved(manifest), samples, signal_of(exc)) from exc
    except StudyError as exc:
        raise StudyError(exc.reason, _saved(manifest), samples) from exc
    finally:
        bar.close()


def load_results(out_dir):
    """The results written by :func:`run_study` so far, one row per sample in sample order (a DataFrame).

    Only the chunks the manifest records count, and each is checked as on resuming (checksum,
    readable, its samples): a damaged one raises :class:`ChunkError` naming it, rather than returning
    partial data.
    """
    pd = require("pandas")
    out = Path(out_dir)
    manifest = _read_manifest(out)
    if manifest is None:
        raise InvalidInputError(f"out_dir {str(out)!r} holds no study results (no {MANIFEST})")
    chunks = math.ceil(manifest["samples"] / manifest["chunk_size"])
    names = {_chunk_path(out, j, manifest["format"]).name: j for j in range(chunks)}
    unknown = sorted(set(manifest["chunks"]) - set(names))
    if unknown:
        raise ChunkError(out / unknown[0], f"recorded in {MANIFEST} but not a chunk of this study's chunking")
    frames = [_read_chunk(out, manifest, names[name]) for name in sorted(manifest["chunks"])]
    if not frames:
        return pd.DataFrame()
    return pd.concat(frames, ignore_index=True)
