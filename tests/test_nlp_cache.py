"""The NLP cache across processes (:mod:`deconflict_opt.optimiser.nlp_cache`)."""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from deconflict_opt.optimiser import formulation, nlp_cache
from deconflict_opt.optimiser.dynamic.formulation import DynamicNLP, DynamicStructure
from deconflict_opt.dynamics import MotionKind
from deconflict_opt.optimiser.formulation import CompiledNLP, InstantaneousNLP, Structure

ROOT = Path(__file__).resolve().parents[1]
SMALL = Structure(turn=(True, True), speed=(False, True))
"""An instantaneous structure: built in milliseconds."""

CHILD = """
import hashlib
import json
import numpy as np
from deconflict_opt import UAV, Encounter, Vehicle, solve
from deconflict_opt.optimiser import formulation

builds = []
compile_ = formulation.CompiledNLP._compile
formulation.CompiledNLP._compile = lambda self, *a, **k: (builds.append(type(self).__name__), compile_(self, *a, **k))
quad = Vehicle.load("multirotor")
enc = Encounter((UAV("A", 0, -300, 0, 10, quad, can_turn=False, can_change_speed=False),
                 UAV("B", -266, 0, 90, 9, quad, can_change_speed=False)), d_min=20)
out = {"builds": builds}
for method, options in (("ipopt", {}), ("sqp", {"qp_solver": "daqp"}), ("sqpmethod", {})):
    res = solve(enc, method=method, **options)
    out[method] = [res.status.name, res.objective, [(m.course_deg, m.speed) for m in res.manoeuvres],
                   res.stats.iterations]
rng = np.random.default_rng(1)
for structure, nlp in formulation._BUILT.items():
    functions = dict(nlp.functions, derivatives=nlp.derivatives.function, first_order=nlp.first_order.function)
    for name, f in functions.items():  # every Function of the NLP at random inputs
        args = [rng.uniform(0.1, 1.0, f.nnz_in(k)) for k in range(f.n_in())]
        out[f"{structure!r} {name}"] = [np.asarray(v).ravel().tolist() for v in f.call(args)]
print(json.dumps(out))
"""


def _child(cache: Path) -> dict:
    """What a fresh process solves and evaluates (:data:`CHILD`) with the cache in ``cache``."""
    env = dict(os.environ, PYTHONPATH=str(ROOT), **{nlp_cache.ENV: str(cache)})
    done = subprocess.run([sys.executable, "-c", CHILD], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=600, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def test_a_fresh_process_loads_what_another_built(tmp_path):
    cold, warm = _child(tmp_path), _child(tmp_path)
    assert cold.pop("builds") and warm.pop("builds") == []  # the second process built no graph
    assert [cold[method][0] for method in ("ipopt", "sqp", "sqpmethod")] == ["OPTIMAL"] * 3
    assert json.dumps(cold) == json.dumps(warm)  # bit for bit (JSON floats are exact), NaN included


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv(nlp_cache.ENV, str(tmp_path))
    return tmp_path


def _built(structure, kind=InstantaneousNLP) -> tuple[CompiledNLP, bool]:
    """A structure's NLP through the cache, and whether it was built (not loaded)."""
    nlp = kind.cached(structure)
    return nlp, "expressions" in nlp.__dict__  # (set by a build; a loaded NLP recovers it when needed)


def _entry(structure) -> nlp_cache.Entry:
    return nlp_cache.entry(structure, InstantaneousNLP)


def test_stored_then_loaded_alike(cache):
    nlp, built = _built(SMALL)
    nlp.derivatives  # noqa: B018 (stored when first built)
    again, rebuilt = _built(SMALL)
    assert built and not rebuilt
    x, p, lam = [0.1, -0.2, 14.0], [0.3, 1.0, 20.0, 18.0, 1.0, 2.0, 1.0, 1.0, 0.5, 1.0, 2.0], [0.7]
    for name in ("objective", "scaled_objective", "constraints"):
        assert float(getattr(nlp, name)(x, p)) == float(getattr(again, name)(x, p))
    for a, b in zip(nlp.derivatives(x, p, lam), again.derivatives(x, p, lam)):
        assert (a == b).all()
    assert sorted(f.name for f in _entry(SMALL).folder.iterdir()) == ["derivatives.casadi", "graphs.casadi"]


@pytest.mark.parametrize("damage", [b"", b"not a cache file", "truncate", "payload"])
@pytest.mark.parametrize("bundle", ["graphs", "derivatives"])
def test_a_corrupt_file_is_rebuilt(cache, bundle, damage):
    nlp, _ = _built(SMALL)
    nlp.derivatives  # noqa: B018
    path = _entry(SMALL).path(bundle)
    data = path.read_bytes()
    if damage == "truncate":
        damage = data[:len(data) // 2]
    elif damage == "payload":  # a valid checksum of a stream that is not CasADi's
        damage = json.dumps({"format": nlp_cache.FORMAT, "names": [bundle],
                             "sha256": hashlib.sha256(b"x").hexdigest()}).encode() + b"\nx"
    path.write_bytes(damage)
    again, built = _built(SMALL)
    assert built == (bundle == "graphs")
    again.derivatives  # noqa: B018
    assert _entry(SMALL).load(bundle) is not None  # rebuilt and stored again
    assert float(again.objective([0.1, -0.2, 14.0], [0.3] * 11)) == float(nlp.objective([0.1, -0.2, 14.0], [0.3] * 11))


def test_the_key_is_of_the_structure_the_class_and_the_code(monkeypatch):
    key = nlp_cache.key(SMALL, InstantaneousNLP)
    assert key == nlp_cache.key(Structure(turn=(True, True), speed=(False, True)), InstantaneousNLP)
    assert key != nlp_cache.key(Structure(turn=(True, True), speed=(True, True)), InstantaneousNLP)
    assert key != nlp_cache.key(SMALL, DynamicNLP)
    hold = MotionKind(turns=True, lagged=True, speed_law="hold")
    assert nlp_cache.key(DynamicStructure((hold, None)), DynamicNLP) != nlp_cache.key(
        DynamicStructure((hold, None), entry_samples=False), DynamicNLP)
    monkeypatch.setattr(nlp_cache, "fingerprint", lambda: "other code or versions")
    assert nlp_cache.key(SMALL, InstantaneousNLP) != key


def test_the_fingerprint_reads_the_source(monkeypatch):
    fingerprint = nlp_cache.fingerprint()
    monkeypatch.setattr(nlp_cache, "SOURCES", nlp_cache.SOURCES[:-1])
    nlp_cache.fingerprint.cache_clear()
    try:
        assert nlp_cache.fingerprint() != fingerprint
    finally:
        nlp_cache.fingerprint.cache_clear()


@pytest.mark.parametrize("value", ["", "off", "OFF"])
def test_the_cache_can_be_disabled(tmp_path, monkeypatch, value):
    monkeypatch.setenv(nlp_cache.ENV, value)
    monkeypatch.chdir(tmp_path)
    assert nlp_cache.directory() is None and nlp_cache.entry(SMALL, InstantaneousNLP) is None
    nlp, built = _built(SMALL)
    nlp.derivatives  # noqa: B018
    assert built and nlp.store is None and not any(tmp_path.iterdir())


def test_the_default_folder(tmp_path, monkeypatch):
    monkeypatch.delenv(nlp_cache.ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert nlp_cache.directory() == tmp_path / "xdg" / "deconflict_opt"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path))
    assert nlp_cache.directory() == tmp_path / ".cache" / "deconflict_opt"


def test_writes_leave_no_temporary_and_an_unwritable_cache_is_ignored(tmp_path, monkeypatch):
    monkeypatch.setenv(nlp_cache.ENV, str(tmp_path / "cache"))
    _built(SMALL)
    _built(Structure(turn=(True, False), speed=(True, True)))
    assert [p.name for p in (tmp_path / "cache").rglob("*") if p.is_file() and p.suffix != ".casadi"] == []
    (tmp_path / "file").write_text("a file, not a folder")
    monkeypatch.setenv(nlp_cache.ENV, str(tmp_path / "file"))
    nlp, built = _built(SMALL)
    assert built and float(nlp.objective([0.0, 0.0, 1.0], [0.0] * 11)) == 0.0


def test_a_process_keeps_only_the_most_recently_used_nlps(cache, monkeypatch):
    monkeypatch.setattr(formulation, "_BUILT", formulation.OrderedDict())
    monkeypatch.setattr(formulation, "MAX_BUILT", 2)
    a, b, c = SMALL, Structure(turn=(True, False), speed=(True, True)), Structure(turn=(False, True), speed=(True, False))
    first, built = formulation.nlp_for(a)
    assert built and formulation.nlp_for(b)[1] and formulation.nlp_for(a) == (first, False)  # a used last
    assert formulation.nlp_for(c)[1]
    assert list(formulation._BUILT) == [a, c]  # b, least recently used, was dropped
    again, built = formulation.nlp_for(b)
    assert built and again is not None and list(formulation._BUILT) == [c, b]
