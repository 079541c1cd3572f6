"""Sensitivity studies: samplers, targets, chunk files and resuming, serial = process pool = Dask,
Sobol and Morris indices against known answers, study files."""

import dataclasses
import hashlib
import json
import math
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from deconflict_opt import KNOT, NMI, Encounter, InvalidInputError, KeepOutZone, Pair, Status, Vehicle, Weights, solve
from deconflict_opt.study import (Parameter, Sampler, Study, load_results, load_study, local_cluster, morris_indices,
                                  plot_indices, plot_scatter, run_study, sample_seed, sobol_indices, study_main)
from deconflict_opt.study import run as study_run
from independent import d_min_of

pd = pytest.importorskip("pandas")

FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)
BASE = Encounter.from_pair(FIG7, Vehicle.ideal())
SEPARATION_RTOL = 1e-9   # the optimum lies on the boundary (resolution.VERIFY_RTOL)
TIMING = ["solve_time", "cpu_time", "build_time", "nlp_built", "pid"]  # differ between runs by nature
D_MIN = Parameter("d_min", "d_min", 0.8 * NMI, 1.2 * NMI)
IRRELEVANT = Parameter("vmax", "vehicle.max_speed", 15.0, 30.0)
"""Above both programme speeds, and speeds may only decrease (Limits' default): no effect at all."""


def _study(**kw) -> Study:
    kw.setdefault("parameters", (D_MIN, Parameter("speed2", "uav[1].speed", 16 * KNOT, 24 * KNOT)))
    return Study(BASE, **kw)


def _same_results(a, b) -> None:
    pd.testing.assert_frame_equal(a.drop(columns=TIMING), b.drop(columns=TIMING), check_exact=True)


# ----------------------------------------------------------------- samplers


def test_sample_counts_and_bounds():
    d = 2
    assert _study(sampler="grid", levels=3).sample_values().shape == (9, d)
    grid = Study(BASE, (dataclasses.replace(D_MIN, low=None, high=None, values=(1500.0, 1852.0)),
                        Parameter("speed2", "uav[1].speed", 8.0, 12.0)), sampler="grid", levels=4).sample_values()
    assert grid.shape == (8, 2) and set(grid[:, 0]) == {1500.0, 1852.0}
    np.testing.assert_array_equal(sorted(set(grid[:, 1])), np.linspace(8.0, 12.0, 4))
    for sampler, n, size in (("lhs", 50, 50), ("random", 50, 50), ("saltelli", 16, 16 * (d + 2)),
                             ("morris", 10, 10 * (d + 1))):
        s = _study(sampler=sampler, samples=n, seed=7)
        values = s.sample_values()
        assert s.size == size and values.shape == (size, d), sampler
        for j, p in enumerate(s.parameters):
            assert p.low <= values[:, j].min() and values[:, j].max() <= p.high, (sampler, p.name)
        np.testing.assert_array_equal(values, _study(sampler=sampler, samples=n, seed=7).sample_values())
        assert not np.array_equal(values, _study(sampler=sampler, samples=n, seed=8).sample_values())


def test_latin_hypercube_has_one_sample_per_stratum():
    u = _study(sampler="lhs", samples=40, seed=3).unit_samples()
    for j in range(u.shape[1]):
        assert sorted(np.floor(u[:, j] * 40).astype(int)) == list(range(40))


def test_random_sampler_draws_sample_i_from_its_own_seed():
    u = _study(sampler="random", samples=5, seed=11).unit_samples()
    np.testing.assert_array_equal(u[3], np.random.default_rng(np.random.SeedSequence([11, 3])).random(2))
    assert sample_seed(11, 3) == int(np.random.SeedSequence([11, 3]).generate_state(1)[0])


def test_distributions_stay_in_their_bounds():
    u = np.linspace(0.0, 1.0, 1001)
    log = Parameter("mu", "vehicle.max_speed", 12.0, 1200.0, distribution="loguniform").from_unit(u)
    assert log[0] == pytest.approx(12.0) and log[-1] == pytest.approx(1200.0) and log[500] == pytest.approx(120.0)
    normal = Parameter("d", "d_min", 1000.0, 3000.0, distribution="normal", mean=1852.0, std=200.0)
    assert normal.from_unit(u).min() == 1000.0 and normal.from_unit(u).max() == 3000.0
    wide = dataclasses.replace(normal, low=852.0, high=2852.0)   # ±5σ: the truncation is negligible
    phi = 0.5 * (1 + math.erf(1 / math.sqrt(2)))                 # one σ above the mean
    np.testing.assert_allclose(wide.from_unit([0.5, phi, 1 - phi]), [1852.0, 2052.0, 1652.0], rtol=1e-6)


# ----------------------------------------------------------------- targets


def test_targets_set_the_quantities_they_name():
    paper = Vehicle.load("paper")
    base = Encounter.from_pair(FIG7, paper, hazards=(KeepOutZone("tower", 0.0, 9000.0, 500.0),))
    params = (Parameter("D", "pair.distance", 2 * NMI, 4 * NMI), Parameter("v2", "uav[UAV2].speed", 5.0, 6.0),
              Parameter("mu", "vehicle.mu", 0.01, 0.1), Parameter("rate", "uav[0].vehicle.max_turn_rate_deg_s", 1.0, 5.0),
              Parameter("r", "zone[tower].radius", 100.0, 900.0))
    enc = Study(base, params, samples=2).encounter_at([2.5 * NMI, 5.5, 0.05, 2.0, 300.0])
    expected = Encounter.from_pair(dataclasses.replace(FIG7, distance=2.5 * NMI, speed2=5.5), paper)
    assert enc.pair(0, 1).distance == pytest.approx(2.5 * NMI) and enc.pair(0, 1).bearing_deg == pytest.approx(90.0)
    assert (enc.uavs[1].x, enc.uavs[1].y) == pytest.approx((expected.uavs[1].x, expected.uavs[1].y))
    assert enc.uavs[1].speed == 5.5 and enc.uavs[0].speed == FIG7.speed1
    assert [u.vehicle.braking.mu for u in enc.uavs] == [0.05, 0.05]
    assert [u.vehicle.max_turn_rate_deg_s for u in enc.uavs] == [2.0, paper.max_turn_rate_deg_s]
    assert enc.zones[0].radius == 300.0 and enc.zones[0].x == 0.0


@pytest.mark.parametrize("target,message", [
    ("uav[1].altitude", "'uav[1].altitude' is not a known quantity"),
    ("pair.sideways", "'pair.sideways' is not a known quantity"),
    ("zone.radius", "'zone.radius' is not a known quantity"),   # which zone?
    ("uav[7].speed", "UAV index 7 out of range"),
    ("vehicle.mu", "no braking law"),                           # ideal vehicles have none
])
def test_bad_targets_fail_when_the_study_is_made(target, message):
    with pytest.raises(InvalidInputError) as exc:
        Study(BASE, (Parameter("p", target, 0.5, 1.0),))
    assert message in str(exc.value)


def test_two_parameters_setting_one_quantity_are_refused():
    with pytest.raises(InvalidInputError, match=r"'a' \(uav\[1\].speed\) and 'b' \(uav\[UAV2\].speed\) set the same"):
        Study(BASE, (Parameter("a", "uav[1].speed", 8.0, 9.0), Parameter("b", "uav[UAV2].speed", 9.0, 10.0)))
    Study(BASE, (Parameter("a", "uav[1].speed", 8.0, 9.0), Parameter("b", "uav[0].speed", 7.0, 8.0)))


def test_a_bound_the_library_refuses_fails_when_the_study_is_made():
    base = Encounter.from_pair(FIG7, Vehicle.ideal(max_speed=20.0))
    with pytest.raises(InvalidInputError) as exc:
        Study(base, (Parameter("v2", "uav[1].speed", 5.0, 40.0 * KNOT),))
    assert f"parameter 'v2' (uav[1].speed = {40.0 * KNOT!r})" in str(exc.value) and "outside the range" in str(exc.value)


def test_invalid_combination_is_recorded_with_its_reason(tmp_path):
    """Each bound alone is valid, the combination is not (the library refuses it): a row says so."""
    base = Encounter.from_pair(FIG7, Vehicle.ideal(max_speed=12.0))
    study = Study(base, (Parameter("v2", "uav[1].speed", 10.0, 12.0), Parameter("vmax", "vehicle.max_speed", 10.5, 20.0)),
                  sampler="grid", levels=2)
    run_study(study, tmp_path)
    rows = load_results(tmp_path)
    bad = rows[rows.status == "invalid_input"]
    assert len(bad) == 1 and (bad.v2.iloc[0], bad.vmax.iloc[0]) == (12.0, 10.5)
    assert "vmax" in bad.reason.iloc[0] and "10.5" in bad.reason.iloc[0] and np.isnan(bad.objective.iloc[0])
    only_bad = Study(base, (Parameter("v2", "uav[1].speed", 11.0, 12.0), Parameter("vmax", "vehicle.max_speed", 10.5, 11.5)),
                     sampler="grid", levels=2)
    run_study(only_bad, tmp_path / "bad", chunk_size=1)  # a chunk of refused samples has the same columns
    assert list(load_results(tmp_path / "bad").columns) == list(rows.columns)


# ----------------------------------------------------------------- running


def test_results_agree_with_solves_of_hand_built_encounters(tmp_path):
    """Each row: the solve of the encounter built by hand from its inputs; the manoeuvre keeps d_min by
    the test suite's own closest-approach formula."""
    study = _study(sampler="lhs", samples=6, seed=2, chunk_size=4)
    run = run_study(study, tmp_path)
    assert (run.samples, run.chunks, run.solved, run.resumed) == (6, 2, 6, 0)
    rows = load_results(tmp_path)
    assert list(rows["sample"]) == list(range(6)) and sorted(p.name for p in tmp_path.glob("chunk-*")) == \
        ["chunk-000000.parquet", "chunk-000001.parquet"]
    for row in rows.itertuples():
        pair = dataclasses.replace(FIG7, d_min=row.d_min, speed2=row.speed2)
        res = solve(Encounter.from_pair(pair, Vehicle.ideal()))
        assert row.status == res.status.value == Status.OPTIMAL.value
        assert row.objective == res.objective
        k1 = FIG7.course1_deg + rows.loc[row.Index, "UAV1.course_change_deg"]
        k2 = FIG7.course2_deg + rows.loc[row.Index, "UAV2.course_change_deg"]
        d = d_min_of(FIG7.bearing_deg, FIG7.distance, k1, rows.loc[row.Index, "UAV1.speed"], k2,
                     rows.loc[row.Index, "UAV2.speed"])
        assert d >= row.d_min * (1 - SEPARATION_RTOL) and d == pytest.approx(row.min_separation, rel=1e-9)


@pytest.mark.slow
def test_verified_dynamic_study(tmp_path):
    """The paper vehicle (turn rate with lag, braking laws): a flown manoeuvre per sample, checked by the
    independent simulation, and the turn-rate parameter really reaches the vehicle."""
    base = Encounter.from_pair(FIG7, Vehicle.load("paper"))
    study = Study(base, (Parameter("rate", "vehicle.max_turn_rate_deg_s", 1.0, 3.0),), sampler="grid", levels=2,
                  verify=True, method="sqp")
    run_study(study, tmp_path)
    rows = load_results(tmp_path)
    assert list(rows.status) == ["optimal", "optimal"] and rows.verified.all()
    assert (rows.verified_separation >= NMI * (1 - 1e-6)).all()
    assert (rows["UAV1.time_loss"] + rows["UAV2.time_loss"] == rows.time_loss).all() and (rows.time_loss > 0).all()
    assert rows.objective[0] > rows.objective[1]  # a slower turn costs more


SOLVE_SAMPLE = study_run._solve_sample


def _counting(monkeypatch, crash_after=None):
    """Record which samples get solved; optionally crash the run (like a killed process) after some."""
    solved = []
    real = SOLVE_SAMPLE

    def counted(study, index, values):
        if crash_after is not None and len(solved) == crash_after:
            raise KeyboardInterrupt("simulated crash")
        solved.append(index)
        return real(study, index, values)

    monkeypatch.setattr(study_run, "_solve_sample", counted)
    return solved


def test_resume_after_a_crash_solves_each_remaining_sample_once(tmp_path, monkeypatch):
    study = _study(sampler="lhs", samples=16, seed=5, chunk_size=4)
    monkeypatch.setattr(study_run, "measure_cost", lambda study, values: study_run.SolveCost(0.0, 0))  # (not counted)
    first = _counting(monkeypatch, crash_after=9)   # chunks 0 and 1 written, chunk 2 cut short
    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path / "crashed")
    assert first == list(range(9)) and len(list((tmp_path / "crashed").glob("chunk-*.parquet"))) == 2
    again = _counting(monkeypatch)
    run = run_study(study, tmp_path / "crashed")
    assert again == list(range(8, 16)) and (run.solved, run.resumed) == (8, 8)  # nothing of chunks 0-1 re-solved
    nothing = _counting(monkeypatch)
    assert run_study(study, tmp_path / "crashed").solved == 0 and nothing == []
    run_study(study, tmp_path / "whole")
    _same_results(load_results(tmp_path / "crashed"), load_results(tmp_path / "whole"))


def _manifest(out):
    return json.loads((out / "study.json").read_text())


def _set_manifest(out, manifest):
    (out / "study.json").write_text(json.dumps(manifest))


def _truncate(out, name):
    path = out / name
    path.write_bytes(path.read_bytes()[:path.stat().st_size // 2])


def _swap_in_chunk_0(out, name):
    """Chunk 0's bytes under another chunk's name, its checksum recorded too: only the sample range tells."""
    (out / name).write_bytes(next(out.glob("chunk-000000.*")).read_bytes())
    _record_checksum(out, name)


def _garble(out, name):
    """Bytes no parser reads, with a matching checksum recorded."""
    (out / name).write_bytes(b"PAR1\x00garbage" if name.endswith("parquet") else b"\xff\xfe\x00")
    _record_checksum(out, name)


def _record_checksum(out, name):
    manifest = _manifest(out)
    manifest["chunks"][name]["sha256"] = hashlib.sha256((out / name).read_bytes()).hexdigest()
    _set_manifest(out, manifest)


def _unrecord(out, name):
    """The chunk written, the crash before the manifest recorded it."""
    manifest = _manifest(out)
    del manifest["chunks"][name]
    _set_manifest(out, manifest)


DAMAGES = {"truncated": (_truncate, "sha256"), "other samples": (_swap_in_chunk_0, "does not hold samples 2 to 3"),
           "unreadable": (_garble, "unreadable as"), "unrecorded": (_unrecord, "not recorded in study.json"),
           "deleted": (lambda out, name: (out / name).unlink(), "cannot be read")}


@pytest.mark.parametrize("damage", sorted(DAMAGES))
@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_a_damaged_chunk_is_solved_again_and_loading_it_is_refused(tmp_path, monkeypatch, capsys, fmt, damage):
    """Each check of a chunk (recorded, checksum, readable, its samples): loading names the chunk instead of
    returning partial data; a rerun solves that chunk alone again, says so, and the table is then the one
    of an untouched run, sample by sample."""
    study = _study(sampler="lhs", samples=6, seed=3, chunk_size=2)
    out, name = tmp_path / "damaged", f"chunk-000001.{fmt}"
    run_study(study, out, fmt=fmt)
    run_study(study, tmp_path / "whole", fmt=fmt)
    hurt, reason = DAMAGES[damage]
    hurt(out, name)
    if damage != "unrecorded":   # an unrecorded chunk is not a result yet: loading leaves it out
        with pytest.raises(study_run.ChunkError, match=f"{name}: .*{reason}") as exc:
            load_results(out)
        assert exc.value.path == out / name and isinstance(exc.value, InvalidInputError)
    solved = _counting(monkeypatch)
    run = run_study(study, out, fmt=fmt)
    assert solved == [2, 3] and (run.solved, run.resumed) == (2, 4)
    assert [b.file for b in run.bad_chunks] == [name] and reason in run.bad_chunks[0].reason
    assert f"{name} solved again: " in capsys.readouterr().err
    _same_results(load_results(out), load_results(tmp_path / "whole"))
    assert run_study(study, out, fmt=fmt).bad_chunks == ()


def test_a_crash_while_a_chunk_is_written_leaves_nothing_that_looks_finished(tmp_path, monkeypatch):
    """Killed with chunk 1's bytes written and fsynced but not yet renamed into place: no chunk 1, and the
    manifest records chunk 0 alone. A temporary file a hard kill would leave behind is no chunk either."""
    study = _study(sampler="lhs", samples=4, seed=3, chunk_size=2)
    replace = study_run.os.replace

    def crash_before_chunk_1_is_in_place(src, dst):
        if Path(dst).name == "chunk-000001.parquet":
            raise KeyboardInterrupt("simulated crash")
        replace(src, dst)

    monkeypatch.setattr(study_run.os, "replace", crash_before_chunk_1_is_in_place)
    with pytest.raises(KeyboardInterrupt):
        run_study(study, tmp_path)
    monkeypatch.setattr(study_run.os, "replace", replace)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["chunk-000000.parquet", "study.json"]
    assert list(_manifest(tmp_path)["chunks"]) == ["chunk-000000.parquet"] and len(load_results(tmp_path)) == 2
    (tmp_path / ".chunk-000001.parquet.k1ll3d.tmp").write_bytes(b"half a chunk")
    run = run_study(study, tmp_path)
    assert (run.solved, run.resumed, run.bad_chunks) == (2, 2, ())
    assert list(load_results(tmp_path)["sample"]) == [0, 1, 2, 3]


def test_the_manifest_records_each_chunk_with_its_checksum(tmp_path):
    run_study(_study(sampler="lhs", samples=3, seed=1, chunk_size=2), tmp_path, fmt="csv")
    chunks = _manifest(tmp_path)["chunks"]
    assert sorted(chunks) == ["chunk-000000.csv", "chunk-000001.csv"]
    assert [(c["start"], c["rows"]) for c in chunks.values()] == [(0, 2), (2, 1)]
    for name, c in chunks.items():
        assert c["sha256"] == hashlib.sha256((tmp_path / name).read_bytes()).hexdigest()


def test_progress_bar_on_request(tmp_path, capsys):
    run_study(_study(sampler="lhs", samples=3), tmp_path / "a", progress=True)
    assert "3/3" in capsys.readouterr().err
    run_study(_study(sampler="lhs", samples=3), tmp_path / "b", progress=False)
    assert capsys.readouterr().err == ""


def test_a_different_study_is_not_mixed_into_old_results(tmp_path):
    run_study(_study(sampler="lhs", samples=2, seed=1), tmp_path)
    with pytest.raises(InvalidInputError, match="fingerprint"):
        run_study(_study(sampler="lhs", samples=2, seed=2), tmp_path)
    with pytest.raises(InvalidInputError, match="chunk_size"):   # the default chunked it by 1
        run_study(_study(sampler="lhs", samples=2, seed=1), tmp_path, chunk_size=2)


def test_default_chunk_size_gives_each_worker_several_chunks():
    assert [study_run.default_chunk_size(n, w) for n, w in ((20, 2), (20, 1), (3, 4), (1, 8), (10**6, 2))] == \
        [3, 5, 1, 1, study_run.MAX_CHUNK_SIZE]


def test_default_chunk_size_holds_a_few_seconds_of_solves():
    """At a measured 1 s a solve, 10**6 samples on 2 workers are chunked by 10 (was 500: the bar still for
    500 s at a time); at 1 ms the other bounds decide."""
    assert study_run.default_chunk_size(10**6, 2, 1.0) == int(study_run.CHUNK_SECONDS)
    assert study_run.default_chunk_size(10**6, 2, 1e-3) == study_run.MAX_CHUNK_SIZE
    assert study_run.default_chunk_size(20, 2, 1e-3) == 3 and study_run.default_chunk_size(20, 2, 60.0) == 1


def test_a_new_run_sizes_its_chunks_from_timed_solves_and_refuses_one_too_long(tmp_path, monkeypatch):
    """The first samples are solved, timed, before anything is written: a run estimated beyond max_hours
    is refused (naming the estimate and how to allow it), leaves no results, and runs when allowed."""
    study = _study(sampler="lhs", samples=20, seed=6)
    monkeypatch.setattr(study_run, "measure_cost", lambda study, values: study_run.SolveCost(4000.0, 3))
    with pytest.raises(InvalidInputError, match=r"about 22.2 h .*max_hours = 10"):
        run_study(study, tmp_path / "long", max_hours=10.0)
    assert not (tmp_path / "long" / study_run.MANIFEST).exists()
    run = run_study(study, tmp_path / "long", max_hours=30.0)
    assert (run.chunk_size, run.solved) == (1, 20)  # 4000 s a solve: one sample a chunk
    monkeypatch.undo()
    cost = study_run.measure_cost(study, study.sample_values())
    assert cost.timed == study_run.PROBE_SAMPLES and 0.0 < cost.seconds_per_solve < 10.0
    for bad in (0, -1.0, "2", True):
        with pytest.raises(InvalidInputError, match="max_hours"):
            run_study(study, tmp_path / "bad", max_hours=bad)


def test_cli_max_hours_allows_a_long_study(tmp_path, monkeypatch, capsys):
    from deconflict_opt.cli import main

    path = _files(tmp_path)
    monkeypatch.setattr(study_run, "measure_cost", lambda study, values: study_run.SolveCost(1e5, 3))
    assert main(["study", str(path), "--out", str(tmp_path / "refused")]) == 2
    assert "--max-hours" in capsys.readouterr().err
    assert main(["study", str(path), "--out", str(tmp_path / "allowed"), "--max-hours", "1000"]) == 0


def test_default_chunks_give_both_workers_work_and_move_the_bar(tmp_path, monkeypatch):
    """20 samples on 2 workers: 7 chunks of at most 3 (was one chunk of 20: one busy process, the bar at
    0/20 until the end), the bar moved once per chunk; a rerun on another number of workers keeps the
    chunking it finds, and an explicit chunk size overrides the default."""
    tqdm = pytest.importorskip("tqdm")
    moves = []
    monkeypatch.setattr(tqdm.tqdm, "update", lambda bar, n=1: moves.append(n))
    study = _study(sampler="lhs", samples=20, seed=6)
    run = run_study(study, tmp_path / "pool", workers=2, progress=False)
    assert (run.chunk_size, run.chunks, run.solved) == (3, 7, 20)
    assert sorted(moves) == [2, 3, 3, 3, 3, 3, 3] and len(list((tmp_path / "pool").glob("chunk-*"))) == 7
    again = run_study(study, tmp_path / "pool")
    assert (again.chunk_size, again.solved, again.resumed) == (3, 0, 20)
    assert run_study(study, tmp_path / "ten", chunk_size=10).chunks == 2
    assert run_study(dataclasses.replace(study, chunk_size=20), tmp_path / "one").chunks == 1
    _same_results(load_results(tmp_path / "pool"), load_results(tmp_path / "ten"))


def test_cli_chunk_size_overrides_the_study_file(tmp_path, capsys):
    from deconflict_opt.cli import main

    path = _files(tmp_path)   # chunk_size = 8: 16 samples in 2 chunks
    assert main(["study", str(path), "--out", str(tmp_path / "out"), "--chunk-size", "5"]) == 0
    assert "16 samples (saltelli, 2 parameters, ipopt) in 4 chunks" in capsys.readouterr().out
    assert _manifest(tmp_path / "out")["chunk_size"] == 5
    assert main(["study", str(path), "--out", str(tmp_path / "bad"), "--chunk-size", "0"]) == 2
    assert "chunk_size must be >= 1, got 0" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_csv_chunks_read_back_as_parquet_ones(tmp_path):
    study = _study(sampler="lhs", samples=3, seed=4)
    run_study(study, tmp_path / "p")
    run_study(study, tmp_path / "c", fmt="csv")
    a, b = load_results(tmp_path / "p"), load_results(tmp_path / "c")
    numbers = [c for c in a.columns if a[c].dtype.kind == "f" and c not in TIMING]
    pd.testing.assert_frame_equal(a[numbers], b[numbers], check_exact=True)


def test_serial_process_pool_and_dask_give_the_same_results_and_build_once_per_worker(tmp_path):
    pytest.importorskip("distributed")
    study = _study(sampler="saltelli", samples=4, seed=9, chunk_size=2)  # 16 samples in 8 chunks
    run_study(study, tmp_path / "serial")
    assert run_study(study, tmp_path / "pool", workers=2).engine == "processes"
    with local_cluster(2) as client:
        # the workers without the nanny's malloc trim (40 % more CPU per IPOPT solve)
        assert list(client.run(os.environ.get, "MALLOC_TRIM_THRESHOLD_").values()) == [None, None]
        assert run_study(study, tmp_path / "dask", client=client).engine == "dask"
        assert run_study(study, tmp_path / "address", scheduler=client.scheduler.address).engine == "dask"
    serial = load_results(tmp_path / "serial")
    # each worker process compiled the NLP once, for its first sample, whatever number of chunks it ran;
    # the same Dask workers, given the study again, compiled nothing
    for name, built in (("pool", 1), ("dask", 1), ("address", 0)):
        rows = load_results(tmp_path / name)
        _same_results(serial, rows)
        builds = rows.groupby("pid")["nlp_built"].sum()
        assert 1 <= len(builds) <= 2 and (builds == built).all(), (name, builds.to_dict())
        assert rows.groupby("pid").size().sum() == 16


# ----------------------------------------------------------------- indices


def test_sobol_indices_of_a_study_whose_output_depends_on_one_input(tmp_path):
    study = Study(BASE, (D_MIN, IRRELEVANT), sampler="saltelli", samples=64, seed=1, method="sqpmethod")
    run_study(study, tmp_path)
    rows = load_results(tmp_path)
    assert (rows.status == "optimal").all()
    s = sobol_indices(study, rows, ["objective", "max_course_change_deg"])
    for output in ("objective", "max_course_change_deg"):
        assert s.loc[(output, "d_min"), "S1"] == pytest.approx(1.0, abs=0.1)
        assert s.loc[(output, "d_min"), "ST"] == pytest.approx(1.0, abs=0.1)
        assert s.loc[(output, "vmax"), "S1"] == 0.0 and s.loc[(output, "vmax"), "ST"] == 0.0
    assert np.isnan(sobol_indices(study, rows, "time_loss").to_numpy()).all()  # constant: nothing to apportion
    fig = plot_indices(s, tmp_path / "sobol.png")
    assert len(fig.axes) == 2 and (tmp_path / "sobol.png").stat().st_size > 0
    fig = plot_scatter(study, rows, "objective", tmp_path / "scatter.png")
    assert len(fig.axes) == 2 and (tmp_path / "scatter.png").stat().st_size > 0


def _synthetic(study: Study, f):
    """A results table of a study whose output is a known function of its parameter values."""
    x = study.sample_values()
    return pd.DataFrame({"sample": np.arange(len(x)), "status": "optimal", "y": f(*x.T)})


def test_sobol_indices_of_the_ishigami_function():
    """S1 and ST of Ishigami (a = 7, b = 0.1, inputs uniform on [-π, π]) in closed form."""
    a, b = 7.0, 0.1
    v1 = 0.5 * (1 + b * math.pi ** 4 / 5) ** 2
    v2, v13 = a ** 2 / 8, b ** 2 * math.pi ** 8 * (1 / 18 - 1 / 50)
    var = v1 + v2 + v13
    params = tuple(Parameter(f"x{i}", t, -math.pi, math.pi) for i, t in enumerate(("uav[0].x", "uav[0].y", "uav[1].x")))
    study = Study(BASE, params, sampler="saltelli", samples=4096, seed=2)
    s = sobol_indices(study, _synthetic(study, lambda x1, x2, x3: np.sin(x1) + a * np.sin(x2) ** 2
                                        + b * x3 ** 4 * np.sin(x1)), "y")
    np.testing.assert_allclose(s["S1"], [v1 / var, v2 / var, 0.0], atol=0.03)
    np.testing.assert_allclose(s["ST"], [(v1 + v13) / var, v2 / var, v13 / var], atol=0.03)


def test_morris_indices_of_a_linear_function():
    params = (Parameter("x", "uav[0].x", -10.0, 30.0), Parameter("z", "uav[0].y", 0.0, 5.0))
    study = Study(BASE, params, sampler="morris", samples=20, seed=3)
    m = morris_indices(study, _synthetic(study, lambda x, z: 2.0 * x + 0.0 * z), "y")
    assert m.loc[("y", "x"), "mu_star"] == pytest.approx(2.0 * 40.0) and m.loc[("y", "x"), "sigma"] == pytest.approx(0.0, abs=1e-9)
    assert m.loc[("y", "z"), "mu_star"] == 0.0


def test_indices_need_the_matching_sampler_and_every_sample():
    study = Study(BASE, (D_MIN,), sampler="lhs", samples=4)
    with pytest.raises(InvalidInputError, match="saltelli"):
        sobol_indices(study, _synthetic(study, lambda x: x), "y")
    salt = Study(BASE, (D_MIN,), sampler="saltelli", samples=4)
    rows = _synthetic(salt, lambda x: x)
    with pytest.raises(InvalidInputError, match="every sample: have 11 of 12"):
        sobol_indices(salt, rows.iloc[:-1], "y")
    rows.loc[3, "y"] = np.nan
    with pytest.raises(InvalidInputError, match="not finite in 1 samples"):
        sobol_indices(salt, rows, "y")
    with pytest.raises(InvalidInputError, match="no outputs"):   # was pandas' 'No objects to concatenate'
        sobol_indices(salt, rows, [])


# ----------------------------------------------------------------- study files

STUDY_FILE = """
[study]
encounter = "enc.toml"
sampler = "saltelli"
samples = 4
seed = 1
outputs = ["objective"]
chunk_size = 8

[[parameter]]
name = "d_min"
target = "d_min"
low = { value = 0.8, unit = "NM" }
high = { value = 1.2, unit = "NM" }

[[parameter]]
name = "speed2"
target = "uav[1].speed"
low = { value = 16, unit = "kn" }
high = 12.3
"""

ENCOUNTER_FILE = """
[encounter]
d_min = { value = 1, unit = "NM" }
[[uav]]
name = "UAV1"
x = 0
y = 0
course_deg = 45
speed = { value = 15, unit = "kn" }
[[uav]]
name = "UAV2"
bearing_deg = 90
distance = { value = 3, unit = "NM" }
course_deg = 315
speed = { value = 20, unit = "kn" }
"""


NORMAL = 'high = {{ value = 1.2, unit = "NM" }}\ndistribution = "normal"\nmean = {mean}\nstd = {std}'
"""Parameter 0 of STUDY_FILE as a truncated normal."""


def _files(tmp_path, text=STUDY_FILE):
    (tmp_path / "enc.toml").write_text(ENCOUNTER_FILE)
    path = tmp_path / "s.toml"
    path.write_text(text)
    return path


def test_study_file_is_read_with_units(tmp_path):
    study = load_study(_files(tmp_path))
    assert study.name == "s" and study.sampler is Sampler.SALTELLI and study.size == 16 and study.chunk_size == 8
    assert study.parameters[0].low == pytest.approx(0.8 * NMI) and study.parameters[1].low == pytest.approx(16 * KNOT)
    assert study.parameters[1].high == 12.3 and study.encounter.pair().distance == pytest.approx(3 * NMI)


def test_study_main_runs_and_resumes(tmp_path, capsys):
    path = _files(tmp_path)
    assert study_main(path, tmp_path / "out") == 0
    out = capsys.readouterr().out
    assert "16 samples (saltelli, 2 parameters, ipopt) in 2 chunks; 16 solved now" in out and "Sobol indices" in out
    assert (tmp_path / "out" / "sobol.png").exists() and (tmp_path / "out" / "scatter_objective.png").exists()
    assert study_main(path, tmp_path / "out") == 0
    assert "0 solved now, 16 resumed" in capsys.readouterr().out


def test_study_file_with_the_encounter_inline_reads_as_with_a_file(tmp_path):
    inline = tmp_path / "inline.toml"
    inline.write_text(STUDY_FILE.replace('encounter = "enc.toml"\n', "") + ENCOUNTER_FILE)
    assert dataclasses.replace(load_study(inline), name="s") == load_study(_files(tmp_path))
    inline.write_text(STUDY_FILE.replace('encounter = "enc.toml"\n', "") + ENCOUNTER_FILE.replace('"kn"', '"mph"', 1))
    with pytest.raises(InvalidInputError, match=f"{inline}: uav\\[0\\].speed.unit: unknown unit 'mph'"):
        load_study(inline)
    inline.write_text(STUDY_FILE + ENCOUNTER_FILE)   # both: which one?
    with pytest.raises(InvalidInputError, match="study.encounter: names a file but this file has encounter tables"):
        load_study(inline)
    inline.write_text(STUDY_FILE.replace('encounter = "enc.toml"\n', ""))
    with pytest.raises(InvalidInputError, match="study.encounter: missing"):
        load_study(inline)


@pytest.mark.parametrize("old,new,field,value", [
    ('sampler = "saltelli"', 'sampler = "sobolish"', "study.sampler", "'sobolish'"),
    ("samples = 4", "samples = -3", "study.samples", "-3"),
    ("samples = 4", "samples = 5", "study", "5"),  # Saltelli needs a power of 2
    ("chunk_size = 8", "chunk_size = 8\nworkers = 2", "study", "workers"),
    ('encounter = "enc.toml"', 'encounter = "missing.toml"', "study.encounter", "'missing.toml'"),
    ('encounter = "enc.toml"', "encounter = 3", "study.encounter", "3"),
    ('target = "d_min"', 'target = "uav[1].fuel"', "parameter[0].target", "uav[1].fuel"),
    ('unit = "kn" }', 'unit = "NM" }', "parameter[1].low.unit", "'NM'"),  # a length for a speed
    ("high = 12.3", "high = 5.0", "parameter[1]", "5.0"),                  # below low
    ("high = 12.3", 'high = "fast"', "parameter[1].high", "'fast'"),
    ("[[parameter]]", "[[parameters]]", "(top level)", "parameters"),
    ("seed = 1", "seed = = 1", "malformed TOML", "line"),
    ('outputs = ["objective"]', 'outputs = ["objectve"]', "study.outputs", "'objectve'"),
    ('outputs = ["objective"]', 'outputs = ["UAV2.braking"]', "study.outputs", "'UAV2.braking'"),  # text
    ('outputs = ["objective"]', 'outputs = ["verified_separation"]', "study.outputs", "verified"),  # verify off
    ('outputs = ["objective"]', 'outputs = "objective"', "study.outputs", "'objective'"),
    ('high = { value = 1.2, unit = "NM" }', NORMAL.format(mean="1.0", std='{ value = 0.1, unit = "NM" }'),
     "parameter[0].mean", "1.0"),                      # metres beside NM bounds: every sample on a bound
    ('high = { value = 1.2, unit = "NM" }', NORMAL.format(mean='{ value = 1, unit = "NM" }', std="0.1"),
     "parameter[0].std", "0.1"),
    ('high = { value = 1.2, unit = "NM" }', NORMAL.format(mean='{ value = 1.5, unit = "NM" }',
                                                          std='{ value = 0.1, unit = "NM" }'), "parameter[0]", "mean"),
    ('sampler = "saltelli"', 'sampler = "grid"\nlevels = 1000000', "study", "1000000000000 samples"),
])
def test_malformed_study_file_names_file_field_and_value(tmp_path, old, new, field, value):
    assert old in STUDY_FILE
    path = _files(tmp_path, STUDY_FILE.replace(old, new, 1))
    with pytest.raises(InvalidInputError) as exc:
        load_study(path)
    message = str(exc.value)
    assert str(tmp_path) in message and field in message and value in message, message


def test_a_normal_parameter_in_a_file_with_units_throughout(tmp_path):
    text = STUDY_FILE.replace('high = { value = 1.2, unit = "NM" }', NORMAL.format(
        mean='{ value = 1, unit = "NM" }', std='{ value = 0.1, unit = "NM" }'), 1)
    p = load_study(_files(tmp_path, text)).parameters[0]
    assert (p.distribution.value, p.mean, p.std) == ("normal", pytest.approx(NMI), pytest.approx(0.1 * NMI))


@pytest.mark.parametrize("outputs", [["objectve"], ["objectve", "max_course_chnage_deg"]])
def test_misspelt_outputs_are_refused_before_any_solve(tmp_path, monkeypatch, capsys, outputs):
    """Were checked only in the summary, after every solve (exit code 0), and all of them misspelt ended
    in pandas' 'No objects to concatenate'."""
    path = _files(tmp_path, STUDY_FILE.replace('outputs = ["objective"]', f"outputs = {json.dumps(outputs)}"))
    solved = _counting(monkeypatch)
    assert study_main(path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert f"{path}: study.outputs: " in err and f"{outputs!r} not numeric result columns" in err
    assert "'UAV1.speed'" in err   # and the columns it may name
    assert solved == [] and not (tmp_path / "out").exists()


def test_a_study_too_big_for_memory_is_refused_when_it_is_made():
    """A 10^9-point grid ended in a MemoryError; the size is now known without making the grids."""
    params = (D_MIN, Parameter("v2", "uav[1].speed", 8.0, 12.0), Parameter("x", "uav[0].x", 0.0, 10.0))
    with pytest.raises(InvalidInputError, match=r"Study: 1000000000 samples \(levels / parameter values: a grid "
                                                r"of 1000 x 1000 x 1000\) would need about .* GB"):
        Study(BASE, params, sampler="grid", levels=1000)
    with pytest.raises(InvalidInputError, match=r"1000000000 samples \(samples = 1000000000\)"):
        Study(BASE, params, sampler="lhs", samples=10**9)
    assert Study(BASE, params, sampler="grid", levels=100).size == 10**6   # fits: made, not sampled


def test_a_normal_mean_outside_its_bounds_is_refused():
    with pytest.raises(InvalidInputError, match=r"mean \(1.0\) must lie within \[low, high\] = \[1481.6"):
        Parameter("d", "d_min", 0.8 * NMI, 1.2 * NMI, distribution="normal", mean=1.0, std=100.0)


def test_study_main_reports_a_bad_file_with_exit_code_2(tmp_path, capsys):
    path = _files(tmp_path, STUDY_FILE.replace("samples = 4", "samples = -3"))
    assert study_main(path, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert "study.samples" in err and "-3" in err and str(path) in err


# ----------------------------------------------------------------- plumbing


def test_weights_travel_to_workers():
    w = Weights(course=2.0, responsibility={"UAV1": 3.0})
    assert pickle.loads(pickle.dumps(w)) == w
    study = _study(weights=w)
    assert pickle.loads(pickle.dumps(study)) == study


def test_without_the_extra_a_study_samples_and_running_it_says_what_to_install(tmp_path):
    code = ("import sys\n"
            "for m in ('pandas', 'SALib', 'distributed', 'pyarrow', 'tqdm'): sys.modules[m] = None  # not installed\n"
            "from deconflict_opt import NMI, Encounter, Pair, Vehicle\n"
            "from deconflict_opt.study import Parameter, Study, run_study\n"
            "enc = Encounter.from_pair(Pair(90, 3 * NMI, 45, 8, 315, 10, NMI), Vehicle.ideal())\n"
            "study = Study(enc, (Parameter('d', 'd_min', 1500.0, 2000.0),), samples=3)\n"
            "print(study.sample_values().shape)\n"
            f"run_study(study, {str(tmp_path)!r})\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "(3, 1)" and out.returncode == 1
    assert "ImportError: deconflict_opt.study needs 'pandas': pip install 'deconflict_opt[study]'" in out.stderr


def test_a_missing_optional_dependency_says_what_to_install():
    from deconflict_opt.study._optional import require

    with pytest.raises(ImportError, match=r"pip install 'deconflict_opt\[study\]'"):
        require("no_such_module_of_the_study_extra")
