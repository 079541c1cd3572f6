"""The fault campaign of studies: serially, on a process pool and on a real Dask cluster (a scheduler and
two workers, each a process of its own), kill a worker, kill the study (SIGINT, SIGTERM, SIGKILL), kill
or freeze the scheduler, corrupt a chunk; the table in the end equals the serial run's, sample by sample.

The study is small and of ideal vehicles (milliseconds a solve): the runs last seconds, and each fault
strikes as soon as the first chunk is on disk, with some 29 chunks to go.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

from deconflict_opt.study import StudyError, StudyInterrupted, load_results, load_study, run_study
from deconflict_opt.study import run as study_run
from deconflict_opt.study import engines
from signals import interruptible
from test_study import _files, _same_results, _study, _truncate

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)

pd = pytest.importorskip("pandas")
psutil = pytest.importorskip("psutil")  # a dependency of distributed: with the study extra

SAMPLES = 240
FAULT_STUDY = f"""
[study]
encounter = "enc.toml"
sampler = "lhs"
samples = {SAMPLES}
seed = 3
outputs = ["objective"]
chunk_size = 8

[[parameter]]
name = "d_min"
target = "d_min"
low = {{ value = 0.8, unit = "NM" }}
high = {{ value = 1.2, unit = "NM" }}

[[parameter]]
name = "speed2"
target = "uav[1].speed"
low = {{ value = 16, unit = "kn" }}
high = {{ value = 24, unit = "kn" }}
"""
EXIT_WITHIN = 10.0
"""Seconds a run has to end after its signal, and its processes after it."""
INTERRUPTED = "interrupted: {} of 240 samples saved; rerun to resume"


@pytest.fixture(scope="module")
def study_file(tmp_path_factory) -> Path:
    return _files(tmp_path_factory.mktemp("faults"), FAULT_STUDY)


@pytest.fixture(scope="module")
def serial(study_file):
    """The serial run's table, which every run below must end with."""
    out = study_file.parent / "serial"
    run_study(load_study(study_file), out)
    return load_results(out)


@dataclass(frozen=True)
class Ended:
    """How a study run in a subprocess ended."""

    code: int
    stderr: str
    seconds: float
    """From the fault to its end."""


class Cli:
    """``deconflict study`` in a subprocess (this interpreter, this environment: the same package)."""

    def __init__(self, study_file: Path, out: Path, *args: str) -> None:
        self.out = out
        self.proc = subprocess.Popen([sys.executable, "-m", "deconflict_opt.cli", "study", str(study_file),
                                      "--out", str(out), *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True, preexec_fn=interruptible)

    def first_chunk(self, timeout: float = 120.0) -> None:
        """Wait until a chunk is saved (the workers are up and busy, most chunks still to go)."""
        deadline = time.monotonic() + timeout
        while not _recorded(self.out):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"no chunk written (exit code {self.proc.poll()}): {self.proc.communicate()[1]}")
            time.sleep(0.01)

    def descendants(self) -> list:
        return psutil.Process(self.proc.pid).children(recursive=True)

    def end(self, timeout: float = 120.0) -> Ended:
        t = time.monotonic()
        _, err = self.proc.communicate(timeout=timeout)
        return Ended(self.proc.returncode, err, time.monotonic() - t)


@pytest.fixture
def cli():
    """Start ``deconflict study`` runs; any still running at the end (a test that failed) is killed."""
    started = []

    def start(study_file: Path, out: Path, *args: str) -> Cli:
        started.append(Cli(study_file, out, *args))
        return started[-1]

    yield start
    for run in started:
        if run.proc.poll() is None:
            run.proc.kill()
            run.proc.communicate()


def _recorded(out: Path) -> list[str]:
    """The chunks the manifest records (a chunk file is on disk a moment before)."""
    try:
        return sorted(json.loads((out / "study.json").read_text())["chunks"])
    except FileNotFoundError:
        return []


def _saved(out: Path) -> int:
    return len(load_results(out))


def _all_gone(processes: list, timeout: float = EXIT_WITHIN) -> None:
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    assert not alive, [p.cmdline() for p in alive]


def _repaired_equals_serial(study_file: Path, out: Path, serial, **engine) -> None:
    """Corrupt a saved chunk, rerun on the engine: the resume solves it and the rest again, and the
    table equals the serial run's."""
    saved = _saved(out)
    assert 0 < saved < SAMPLES
    first = _recorded(out)[0]  # chunks finish in any order
    _truncate(out, first)
    run = run_study(load_study(study_file), out, **engine)
    assert first in [b.file for b in run.bad_chunks]  # (with a chunk written but not recorded by a kill -9)
    assert (run.resumed, run.solved) == (saved - 8, SAMPLES - saved + 8)
    _same_results(load_results(out), serial)


# ----------------------------------------------------------------- serial and a process pool


@pytest.fixture
def default_sigint():
    """SIGINT handled as in an interactive Python (a suite started in the background has it ignored)."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, previous)


def test_a_signal_during_a_solve_is_raised_when_the_solve_ends(default_sigint):
    """CasADi would turn it into a solve stopped early, recorded as the sample's result."""
    finished = []
    with pytest.raises(KeyboardInterrupt) as caught, engines.interruptible():
        with engines.uninterrupted():
            signal.raise_signal(signal.SIGTERM)
            finished.append(True)
    assert finished and engines.signal_of(caught.value) == signal.SIGTERM
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler


def test_a_signal_while_a_chunk_is_recorded_says_what_the_folder_holds(tmp_path, monkeypatch, default_sigint):
    """The signal arrives between a chunk's record in the manifest and the manifest's write: the run
    finishes the write first, so that the saved count it reports is what load_results reads back."""
    study = _study(sampler="lhs", samples=8, seed=3, chunk_size=4)
    write = study_run._write_manifest

    def signalled_first(out, manifest):
        if manifest["chunks"] and not signalled:  # (the first chunk's record; not the run's first manifest)
            signalled.append(True)
            signal.raise_signal(signal.SIGTERM)  # (the handler runs here, before the write)
        write(out, manifest)

    signalled: list = []
    monkeypatch.setattr(study_run, "_write_manifest", signalled_first)
    monkeypatch.setattr(study_run, "measure_cost", lambda study, values: study_run.SolveCost(0.0, 0))
    with pytest.raises(StudyInterrupted) as caught:
        run_study(study, tmp_path)
    assert caught.value.saved == len(load_results(tmp_path)) == 4


def test_a_run_leaves_its_callers_sigterm_handler_alone():
    def mine(signum, frame):
        pass

    previous = signal.signal(signal.SIGTERM, mine)
    try:
        with engines.interruptible():
            assert signal.getsignal(signal.SIGTERM) is mine  # theirs, not the run's
            assert signal.getsignal(signal.SIGINT) is not signal.default_int_handler
        assert signal.getsignal(signal.SIGTERM) is mine
    finally:
        signal.signal(signal.SIGTERM, previous)



@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_a_signal_stops_a_pool_run_keeping_its_chunks_and_no_worker(study_file, serial, tmp_path, cli, signum):
    run = cli(study_file, tmp_path / "out", "--workers", "2")
    run.first_chunk()
    children = run.descendants()
    assert len(children) >= 2  # the two workers (and multiprocessing's resource tracker)
    run.proc.send_signal(signum)
    ended = run.end()
    assert ended.code == 128 + signum and ended.seconds < EXIT_WITHIN
    assert ended.stderr.strip().splitlines()[-1] == INTERRUPTED.format(_saved(tmp_path / "out"))
    assert "Traceback" not in ended.stderr
    _all_gone(children)
    _repaired_equals_serial(study_file, tmp_path / "out", serial, workers=2)


def test_kill_9_of_a_pool_run_leaves_no_worker(study_file, serial, tmp_path, cli):
    run = cli(study_file, tmp_path / "out", "--workers", "2")
    run.first_chunk()
    children = run.descendants()
    run.proc.kill()
    assert run.end().code == -signal.SIGKILL
    _all_gone(children)  # the workers see their parent's sentinel close
    _repaired_equals_serial(study_file, tmp_path / "out", serial, workers=2)


def test_a_killed_pool_worker_is_replaced_and_its_chunks_solved_again(study_file, serial, tmp_path, cli):
    run = cli(study_file, tmp_path / "out", "--workers", "2")
    run.first_chunk()
    worker = next(p for p in run.descendants() if "spawn_main" in " ".join(p.cmdline()))
    worker.kill()
    ended = run.end()
    assert ended.code == 0, ended.stderr
    assert "a worker process died" in ended.stderr
    _same_results(load_results(tmp_path / "out"), serial)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_a_killed_serial_run_resumes(study_file, serial, tmp_path, cli, signum):
    run = cli(study_file, tmp_path / "out")
    run.first_chunk()
    run.proc.send_signal(signum)
    ended = run.end()
    assert ended.code == (143 if signum == signal.SIGTERM else -signal.SIGKILL) and ended.seconds < EXIT_WITHIN
    _repaired_equals_serial(study_file, tmp_path / "out", serial)


# ----------------------------------------------------------------- a real Dask cluster


WORKER_ENV = {"DASK_DISTRIBUTED__NANNY__PRE_SPAWN_ENVIRON__MALLOC_TRIM_THRESHOLD_": "None"}
"""The worker configuration of docs/running_on_a_cluster.md."""


class DaskCluster:
    """``dask scheduler`` and ``dask worker`` s (each with its nanny), processes of their own."""

    def __init__(self, folder: Path, workers: int = 2) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self.folder = folder
        self.env = {**os.environ, **WORKER_ENV}
        address_file = folder / "scheduler.json"
        address_file.unlink(missing_ok=True)
        self.scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host",
                                           "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
                                           str(address_file)], env=self.env, stderr=subprocess.DEVNULL)
        self.workers: list[subprocess.Popen] = []
        try:
            self.address = _address(address_file, self.scheduler)
            for _ in range(workers):
                self.add_worker()
            if workers:
                distributed = pytest.importorskip("distributed")
                with distributed.Client(self.address, timeout=30) as client:
                    client.wait_for_workers(workers, timeout=60)
        except BaseException:  # not yet in a fixture's hands: nothing else would stop them
            self.stop()
            raise

    def add_worker(self) -> None:
        self.workers.append(subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", self.address,
                                              "--nthreads", "1", "--no-dashboard", "--local-directory",
                                              str(self.folder)], env=self.env, stderr=subprocess.DEVNULL))

    def worker_processes(self) -> list:
        """The processes that run the tasks (the nannies' children)."""
        return [child for w in self.workers for child in psutil.Process(w.pid).children()]

    def stop(self) -> None:
        """Kill every process of the cluster (woken first, if frozen)."""
        for p in (self.scheduler, *self.workers):
            with contextlib.suppress(psutil.NoSuchProcess):
                family = [psutil.Process(p.pid), *psutil.Process(p.pid).children(recursive=True)]
                for q in family:
                    q.send_signal(signal.SIGCONT)
                    q.kill()
            p.wait(30)


def _address(address_file: Path, scheduler: subprocess.Popen, timeout: float = 60.0) -> str:
    deadline = time.monotonic() + timeout
    while True:
        try:
            return json.loads(address_file.read_text())["address"]
        except (OSError, ValueError, KeyError):
            if scheduler.poll() is not None or time.monotonic() > deadline:
                pytest.fail(f"dask scheduler did not start (exit code {scheduler.poll()})")
            time.sleep(0.05)


@pytest.fixture
def clusters(tmp_path):
    """Start Dask clusters of a test's own (to kill or freeze), each stopped at the end."""
    pytest.importorskip("distributed")  # in the dev extra: there it runs
    started = []

    def start(workers: int = 2) -> DaskCluster:
        started.append(DaskCluster(tmp_path / f"cluster-{len(started)}", workers))
        return started[-1]

    yield start
    for c in started:
        c.stop()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    """The cluster the tests share: its workers may be killed (their nannies start new ones), not its scheduler."""
    pytest.importorskip("distributed")
    shared = DaskCluster(tmp_path_factory.mktemp("cluster"))
    yield shared
    shared.stop()


def test_the_documented_worker_configuration_leaves_malloc_trim_unset(cluster):
    distributed = pytest.importorskip("distributed")
    with distributed.Client(cluster.address) as client:
        values = client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_")
    assert list(values.values()) == [None, None]


def test_every_dask_worker_killed_at_once_the_tasks_run_again(study_file, serial, tmp_path, cli, cluster):
    run = cli(study_file, tmp_path / "out", "--scheduler", cluster.address)
    run.first_chunk()
    for worker in cluster.worker_processes():  # the nannies start new ones
        worker.kill()
    ended = run.end()
    assert ended.code == 0, ended.stderr
    _same_results(load_results(tmp_path / "out"), serial)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGKILL], ids=lambda s: s.name)
def test_a_killed_dask_study_resumes_on_the_same_cluster(study_file, serial, tmp_path, cli, cluster, signum):
    run = cli(study_file, tmp_path / "out", "--scheduler", cluster.address)
    run.first_chunk()
    run.proc.send_signal(signum)
    ended = run.end()
    if signum == signal.SIGTERM:
        assert ended.code == 143 and ended.seconds < EXIT_WITHIN
        assert ended.stderr.strip().splitlines()[-1] == INTERRUPTED.format(_saved(tmp_path / "out"))
    _repaired_equals_serial(study_file, tmp_path / "out", serial, scheduler=cluster.address)


def test_a_cluster_without_workers_is_waited_for(study_file, serial, tmp_path, clusters, monkeypatch, capsys):
    monkeypatch.setattr(engines, "HEARTBEAT", 0.2)
    own = clusters(workers=0)
    joins = threading.Timer(1.0, own.add_worker)  # after the run has found none
    joins.start()
    try:
        run_study(load_study(study_file), tmp_path / "out", scheduler=own.address)
    finally:
        joins.join()  # before the fixture stops the cluster's processes
    assert "the Dask cluster has no workers: waiting for some to join" in capsys.readouterr().err
    _same_results(load_results(tmp_path / "out"), serial)


def test_a_killed_scheduler_ends_the_run_at_once_with_what_is_saved(study_file, serial, tmp_path, cli, clusters,
                                                                     cluster):
    own = clusters(workers=1)  # one is enough to be busy when the scheduler goes
    run = cli(study_file, tmp_path / "out", "--scheduler", own.address)
    run.first_chunk()
    own.scheduler.kill()
    ended = run.end()
    assert ended.code == 1 and ended.seconds < EXIT_WITHIN and "Traceback" not in ended.stderr
    last = ended.stderr.strip().splitlines()[-1]
    assert last == (f"deconflict study: error: lost the connection to the Dask scheduler at {own.address} (it stopped, "
                    f"or its machine or the network went down); {_saved(tmp_path / 'out')} of 240 samples saved; "
                    "rerun to resume")
    _repaired_equals_serial(study_file, tmp_path / "out", serial, scheduler=cluster.address)  # any cluster will do


def test_a_frozen_scheduler_ends_the_run_after_the_heartbeat_timeout(study_file, serial, tmp_path, clusters, cluster,
                                                                      monkeypatch):
    own = clusters(workers=1)  # one is enough to be busy when the scheduler goes
    monkeypatch.setattr(engines, "HEARTBEAT", 0.5)
    monkeypatch.setattr(engines, "SCHEDULER_TIMEOUT", 1.0)
    monkeypatch.setattr(engines, "CLOSE_TIMEOUT", 1.0)
    out = tmp_path / "out"
    frozen = []

    def freeze_after_the_first_chunk():
        while not _recorded(out):
            time.sleep(0.01)
        own.scheduler.send_signal(signal.SIGSTOP)
        frozen.append(time.monotonic())

    threading.Thread(target=freeze_after_the_first_chunk, daemon=True).start()
    with pytest.raises(StudyError, match="did not answer within 1 s .*samples saved; rerun to resume") as caught:
        run_study(load_study(study_file), out, scheduler=own.address)
    # a heartbeat, or a result's fetch; the answer; the client's close; slack
    assert time.monotonic() - frozen[0] < 1.0 + 1.0 + 1.0 + 2.0
    assert caught.value.saved == _saved(out)
    _repaired_equals_serial(study_file, out, serial, scheduler=cluster.address)


def test_an_unreachable_scheduler_ends_the_run_within_the_connect_timeout(study_file, tmp_path, monkeypatch):
    pytest.importorskip("distributed")
    monkeypatch.setattr(engines, "CONNECT_TIMEOUT", 1.0)
    t = time.monotonic()
    with pytest.raises(StudyError, match="cannot reach the Dask scheduler at tcp://127.0.0.1:9 within 1 s"):
        run_study(load_study(study_file), tmp_path / "out", scheduler="tcp://127.0.0.1:9")
    assert time.monotonic() - t < 5.0 and not (tmp_path / "out" / "study.json").exists()


def _exit_at_once(study, start, values):
    """A chunk that kills the worker process solving it (run in a pool worker)."""
    os._exit(3)


def test_a_chunk_that_kills_every_worker_ends_the_run(study_file, monkeypatch, capsys):
    monkeypatch.setattr(engines, "POOL_RESTARTS", 1)
    study = load_study(study_file)
    tasks = [engines.Task(0, 0, study.sample_values()[:8])]
    with pytest.raises(StudyError, match=r"worker processes died 2 times"):
        list(engines.run_processes(study, tasks, _exit_at_once, workers=1))
    assert "a worker process died; a new pool solves the unfinished chunks (1)" in capsys.readouterr().err
