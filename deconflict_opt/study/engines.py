"""Where a study's chunks are solved — this process, a local process pool or a Dask cluster — and how
each one stops on a fault or a signal without losing a finished chunk or leaving a process behind.

* SIGINT and SIGTERM (what batch schedulers send) interrupt the run alike (:func:`interruptible`),
  a solve in this process being finished first (:func:`uninterrupted`): the pool's workers are terminated, the Dask tasks released, and :func:`~.run.run_study` raises
  :class:`StudyInterrupted` saying how much is saved.
* Pool workers ignore SIGINT (Ctrl-C reaches the whole process group; the parent stops them) and exit
  when their parent dies, even by ``kill -9`` (:func:`_worker_init`).
* A pool whose worker dies is replaced, the unfinished chunks solved again (:data:`POOL_RESTARTS`).
* Dask: every task carries the study itself (nothing scattered), so the scheduler recomputes the tasks
  of workers that die, even all of them at once. A scheduler that is lost (at once), frozen
  (:data:`HEARTBEAT` + :data:`SCHEDULER_TIMEOUT`) or unreachable (:data:`CONNECT_TIMEOUT`) ends the
  run with a :class:`StudyError`.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
from collections.abc import Iterator
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DeconflictError, InvalidInputError
from ._optional import require

if TYPE_CHECKING:
    import pandas

HEARTBEAT = 5.0
"""Seconds without a finished chunk after which the Dask scheduler is asked whether it is alive."""
SCHEDULER_TIMEOUT = 10.0
"""Seconds the Dask scheduler has to answer: a frozen one ends the run this long after a heartbeat."""
CONNECT_TIMEOUT = 10.0
"""Seconds to connect to a Dask scheduler before the run gives up."""
CLOSE_TIMEOUT = 5.0
"""Seconds to close a Dask client (a frozen scheduler would otherwise hold the exit)."""
POOL_RESTARTS = 3
"""New process pools after worker deaths before the run gives up (a chunk that kills its worker
every time would otherwise loop for ever)."""
MALLOC_TRIM = "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"
"""The Dask setting by which the nanny starts its workers with ``MALLOC_TRIM_THRESHOLD_=65536``, which
makes IPOPT solves cost about 40 % more CPU; None leaves glibc's adaptive default."""


class StudyInterrupted(KeyboardInterrupt):
    """A study run stopped by SIGINT or SIGTERM; the chunks finished before it are kept.

    A KeyboardInterrupt, so that ``except Exception`` does not swallow it.

    Attributes
    ----------
    saved, samples : int
        Samples whose results are on disk; samples of the whole study.
    signal : int
        The signal's number (``signal.SIGINT`` for a plain KeyboardInterrupt).
    """

    def __init__(self, saved: int, samples: int, signum: int) -> None:
        super().__init__(f"interrupted: {saved} of {samples} samples saved; rerun to resume")
        self.saved, self.samples, self.signal = saved, samples, signum


class StudyError(DeconflictError):
    """A study run that could not go on (its Dask scheduler lost, frozen or unreachable; its worker
    processes dying again and again); the chunks finished before it are kept.

    Attributes
    ----------
    reason : str
        What happened.
    saved, samples : int or None
        Samples whose results are on disk and of the whole study (None before the run had started).
    """

    def __init__(self, reason: str, saved: int | None = None, samples: int | None = None) -> None:
        tail = "" if saved is None else f"; {saved} of {samples} samples saved; rerun to resume"
        super().__init__(reason + tail)
        self.reason, self.saved, self.samples = reason, saved, samples


class _Signalled(KeyboardInterrupt):
    """Raised by the run's signal handler: SIGTERM unwinds the run as Ctrl-C does, and says which it was."""

    def __init__(self, signum: int) -> None:
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


def signal_of(exc: KeyboardInterrupt) -> int:
    """The signal a KeyboardInterrupt stands for."""
    return exc.signum if isinstance(exc, _Signalled) else signal.SIGINT


class _Handler:
    """The SIGINT and SIGTERM handler of a run: it raises :class:`_Signalled`, but not inside a solve
    (:func:`uninterrupted`), whose end it waits for. CasADi turns an exception raised in a solve into a
    solve stopped early (a warning and a status), which would be recorded as the sample's result and
    the interrupt lost."""

    def __init__(self) -> None:
        self.solving = False
        self.pending: int | None = None

    def __call__(self, signum: int, frame) -> None:
        if self.solving:
            self.pending = signum
        else:
            raise _Signalled(signum)


_HANDLER: _Handler | None = None
"""The handler while :func:`interruptible` is on in this process."""
_DEFAULTS = {signal.SIGINT: signal.default_int_handler, signal.SIGTERM: signal.SIG_DFL}


@contextlib.contextmanager
def interruptible() -> Iterator[None]:
    """SIGINT and SIGTERM raise a KeyboardInterrupt in this block (after the solve under way, if any:
    :func:`uninterrupted`); the handlers before are restored after. Only in the main thread (the only
    one that may set handlers), and only for a signal whose handler is Python's default."""
    global _HANDLER
    ours = [s for s, default in _DEFAULTS.items() if signal.getsignal(s) is default]
    if threading.current_thread() is not threading.main_thread() or not ours or _HANDLER is not None:
        yield
        return
    _HANDLER = _Handler()
    for s in ours:
        signal.signal(s, _HANDLER)
    try:
        yield
    finally:
        for s in ours:
            signal.signal(s, _DEFAULTS[s])
        _HANDLER = None


@contextlib.contextmanager
def uninterrupted() -> Iterator[None]:
    """A block that a signal does not cut short, the interrupt raised when it ends: a solve (CasADi would
    swallow it), a chunk's write with its manifest record (so that what the run says it saved is what
    the folder holds)."""
    handler = _HANDLER
    if handler is None:  # no run of this process (a pool worker) or not interruptible
        yield
        return
    handler.solving = True
    try:
        yield
    finally:
        handler.solving = False
        if handler.pending is not None:
            raise _Signalled(handler.pending)


@dataclass(frozen=True)
class Task:
    """One chunk to solve: its number, its first sample and the samples' parameter values (a row each)."""

    chunk: int
    start: int
    values: np.ndarray


@dataclass(frozen=True)
class Solved:
    """A chunk's result rows (a DataFrame), as an engine hands them back."""

    chunk: int
    frame: pandas.DataFrame


def run_serial(study, tasks: list[Task], solve) -> Iterator[Solved]:
    """In this process, in order."""
    for task in tasks:
        yield Solved(task.chunk, solve(study, task.start, task.values))


# ----------------------------------------------------------------- a local process pool


def run_processes(study, tasks: list[Task], solve, workers: int) -> Iterator[Solved]:
    """On a pool of ``workers`` spawned processes (each starts clean and builds its own NLPs). When a
    worker dies the pool breaks: a new one solves the chunks not finished, up to :data:`POOL_RESTARTS` times."""
    left = {task.chunk: task for task in tasks}
    for restart in range(POOL_RESTARTS + 1):
        if restart:
            print(f"a worker process died; a new pool solves the unfinished chunks ({len(left)})", file=sys.stderr)
        yield from _pool_round(study, left, solve, workers)
        if not left:
            return
    raise StudyError(f"worker processes died {POOL_RESTARTS + 1} times (killed, or out of memory?)")


def _pool_round(study, left: dict[int, Task], solve, workers: int) -> Iterator[Solved]:
    """Solve the chunks of ``left`` on one pool, removing each from it once solved, until all are or
    a worker dies."""
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    with _pool(workers) as pool:
        futures = {pool.submit(solve, study, task.start, task.values): task for task in left.values()}
        for future in as_completed(futures):
            if isinstance(future.exception(), BrokenProcessPool):
                continue  # solved again on the next pool
            task = futures[future]
            solved = Solved(task.chunk, future.result())  # a solver's own error: raised, not retried
            del left[task.chunk]
            yield solved


@contextlib.contextmanager
def _pool(workers: int):
    """A process pool; left early (an interrupt, an error, the consumer stopping), its workers are
    terminated, not waited for: a chunk of expensive solves can take minutes."""
    from concurrent.futures import ProcessPoolExecutor

    pool = ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"), initializer=_worker_init)
    try:
        yield pool
    except BaseException:
        _terminate(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _terminate(pool) -> None:
    """Terminate the pool's workers at once: Python 3.14's ``terminate_workers``; before it, through
    the pool's table of its processes (private, the only way there)."""
    if hasattr(pool, "terminate_workers"):
        pool.terminate_workers()
        return
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for p in processes:
        p.terminate()
    for p in processes:
        p.join(CLOSE_TIMEOUT)


def _worker_init() -> None:
    """In each pool worker: leave SIGINT to the parent, and exit when the parent dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    threading.Thread(target=_exit_with_parent, name="exit-with-parent", daemon=True).start()


def _exit_with_parent() -> None:
    """Wait for the parent's end (its sentinel pipe closes, whatever killed it), then exit at once: an
    orphaned worker would otherwise wait on its task queue for ever."""
    from multiprocessing.connection import wait

    parent = multiprocessing.parent_process()
    if parent is None:
        return
    wait([parent.sentinel])
    os._exit(1)


# ----------------------------------------------------------------- Dask


@contextlib.contextmanager
def dask_client(scheduler: str | None, client):
    """The given Dask client, or one of the scheduler's (connected within :data:`CONNECT_TIMEOUT`),
    closed at the end within :data:`CLOSE_TIMEOUT` (only if opened here)."""
    if client is not None:
        yield client
        return
    distributed = require("distributed")
    try:
        own = distributed.Client(scheduler, timeout=CONNECT_TIMEOUT)
    except ValueError as exc:  # a malformed address
        raise InvalidInputError(f"scheduler {scheduler!r}: cannot connect: {exc}") from None
    except (OSError, TimeoutError) as exc:
        raise StudyError(f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s ({exc}); "
                         "nothing was solved: check the address and that the scheduler runs") from exc
    try:
        yield own
    finally:
        with contextlib.suppress(OSError, TimeoutError), _quiet("distributed.client"):
            own.close(timeout=CLOSE_TIMEOUT)


@contextlib.contextmanager
def _quiet(logger: str) -> Iterator[None]:
    """Silence a logger: closing a client whose scheduler is lost logs the traceback of its cancelled
    reconnection, after the run has said what happened."""
    import logging

    log = logging.getLogger(logger)
    level = log.level
    log.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        log.setLevel(level)


def slots(client) -> int:
    """How many tasks a Dask cluster runs at once: its workers' threads."""
    return max(1, sum(client.nthreads().values()))


def run_dask(study, tasks: list[Task], solve, client) -> Iterator[Solved]:
    """On a Dask cluster, one task per chunk. Each task holds the study (a kilobyte) rather than a
    scattered copy: scattered data dies with the workers that hold it, and with it every task that
    needs it, whereas a task the scheduler knows whole it can run again on any worker."""
    futures = {client.submit(solve, study, task.start, task.values, pure=False): task for task in tasks}
    pending = set(futures)
    waiting = False  # said once that the cluster has no workers
    while pending:
        done, pending = _wait_some(client, pending)
        if not done:
            waiting = _check_scheduler(client, waiting)
        for future in done:
            yield Solved(futures[future].chunk, _result(client, future))


def _wait_some(client, pending: set):
    """The futures done within :data:`HEARTBEAT` (none if none) and those still pending."""
    distributed = require("distributed")
    try:
        return distributed.wait(pending, timeout=HEARTBEAT, return_when="FIRST_COMPLETED")
    except TimeoutError:
        return set(), pending
    except distributed.client.CancelledError as exc:  # every future, when the connection is lost
        raise _lost(client) from exc


def _result(client, future):
    """A finished task's result, fetched from its worker through the scheduler: a frozen scheduler
    would hold it for ever, so it is asked whether it is alive every :data:`SCHEDULER_TIMEOUT`."""
    distributed = require("distributed")
    while True:
        try:
            return future.result(timeout=SCHEDULER_TIMEOUT)
        except TimeoutError:
            _check_scheduler(client, waiting=True)
        except (distributed.client.CancelledError, OSError) as exc:  # OSError: the fetch's connection closed
            raise _lost(client) from exc
        except distributed.KilledWorker as exc:
            raise StudyError(f"a chunk's task was on workers that all died while running it: {exc}") from exc


def _lost(client) -> StudyError:
    return StudyError(f"lost the connection to the Dask scheduler at {client.scheduler.address} "
                      "(it stopped, or its machine or the network went down)")


def _check_scheduler(client, waiting: bool) -> bool:
    """Raise :class:`StudyError` if the scheduler does not answer within :data:`SCHEDULER_TIMEOUT`;
    say once when it has no workers. Returns whether it has none."""
    try:
        info = client.sync(client.scheduler.identity, callback_timeout=SCHEDULER_TIMEOUT)
    except (OSError, TimeoutError) as exc:
        raise StudyError(f"the Dask scheduler at {client.scheduler.address} did not answer within "
                         f"{SCHEDULER_TIMEOUT:g} s (frozen, or its machine unreachable)") from exc
    none = info.get("n_workers", 1) == 0
    if none and not waiting:
        print("the Dask cluster has no workers: waiting for some to join (Ctrl-C stops, keeping what is saved)",
              file=sys.stderr)
    return none


@contextlib.contextmanager
def local_cluster(workers: int, **kwargs):
    """A Dask ``LocalCluster`` of ``workers`` processes with one thread each, started with the worker
    configuration of docs/running_on_a_cluster.md (the nanny's malloc trim left unset: solves at serial
    speed), and a client of it. ``kwargs`` go to LocalCluster. Yields the client."""
    distributed = require("distributed")
    import dask

    options = {"n_workers": workers, "processes": True, "threads_per_worker": 1, "dashboard_address": None, **kwargs}
    with dask.config.set({MALLOC_TRIM: None}), distributed.LocalCluster(**options) as cluster, \
            distributed.Client(cluster) as client:
        yield client
