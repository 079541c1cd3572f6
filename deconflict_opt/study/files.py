"""Study files (TOML), and the command line's entry :func:`study_main`."""

from __future__ import annotations

import json
import math
import os
import sys
from pathlib import Path

import numpy as np

from .. import _checks
from ..errors import DeconflictError, InvalidInputError, InvalidTypeError
from .analysis import morris_indices, plot_indices, plot_scatter, sobol_indices
from .engines import StudyError, StudyInterrupted
from .run import MAX_HOURS, StudyRun, load_results, run_study
from .spec import Parameter, Sampler, Study, check_outputs, count, enum
from .targets import parse_target


_STUDY_KEYS = {"name", "encounter", "sampler", "samples", "levels", "seed", "method", "verify", "outputs", "chunk_size"}
_PARAMETER_KEYS = {"name", "target", "low", "high", "values", "distribution", "mean", "std"}
_LENGTH_FIELDS = {"d_min", "distance", "x", "y", "radius"}
_SPEED_FIELDS = {"speed1", "speed2", "speed", "min_speed", "max_speed", "v_p"}


def load_study(path) -> Study:
    """Read a study file (TOML).

    Schema (SI units, degrees where a name ends in ``_deg``; unknown keys are errors)::

        [study]
        name = "fig7-d_min"            # default: the file's stem
        encounter = "fig7.toml"        # an encounter file (deconflict_opt.scenario), relative to
                                       # this file; its weights and limits are the study's. Or leave
                                       # it out and write the encounter file's tables ([encounter],
                                       # [[uav]], [[sector]], [[zone]], [weights], [limits]) here.
        sampler = "saltelli"           # grid | lhs | random | saltelli | morris (default lhs)
        samples = 64                   # n of the sampler (Sampler); saltelli: a power of 2
        levels = 5                     # grid points of a parameter without values
        seed = 0
        method = "ipopt"               # ipopt | sqp | sqpmethod
        verify = false                 # also fly every answer
        outputs = ["objective"]        # numeric result columns whose indices the summary reports
        chunk_size = 500               # samples per chunk file (default: a few chunks per worker)

        [[parameter]]                  # one or more
        name = "d_min"                 # required: its result column
        target = "d_min"               # required: the quantity it sets (module docstring)
        low = { value = 0.8, unit = "NM" }     # lengths and speeds may carry units
        high = { value = 1.2, unit = "NM" }    # (as in encounter files); other quantities are SI
        distribution = "uniform"       # uniform | loguniform | normal (with mean in [low, high] and std,
                                       # with units if a bound has one)
        # values = [1500.0, 1852.0]    # an explicit grid instead of low and high

    The whole file is checked here, before any solve (a study too big for memory too). Every error is
    an :class:`~deconflict_opt.errors.InvalidInputError` naming the file, the field and the value.
    """
    from ..scenario import _TOP, _File

    if not isinstance(path, (str, os.PathLike)):
        raise InvalidTypeError(f"study file path must be a str or path, got {path!r}")
    path = Path(path)
    f = _File(str(path))
    data = _read_toml(path)
    f.table("(top level)", data, {"study", "parameter"} | _TOP, ("study", "parameter"))
    head = f.table("study", data["study"], _STUDY_KEYS)
    scenario = _scenario(f, path, head, {k: v for k, v in data.items() if k in _TOP})
    params = [_parameter(f, f"parameter[{i}]", entry)
              for i, entry in enumerate(f.tables("parameter", data["parameter"], _PARAMETER_KEYS, ("name", "target")))]
    options = {k: head[k] for k in sorted(_STUDY_KEYS - {"encounter", "outputs"}) if k in head}
    options.setdefault("name", path.stem)
    for key, value in options.items():  # each alone first, so that an error names its field
        _check_option(f, key, value)
    if "outputs" in head:
        if not isinstance(head["outputs"], list):
            raise f.error("study.outputs", f"must be a list of result columns, got {head['outputs']!r}")
        options["outputs"] = f.build("study.outputs", check_outputs, head["outputs"], scenario.encounter,
                                     options.get("verify", False))
    return f.build("study", Study, scenario.encounter, tuple(params), weights=scenario.weights,
                   limits=scenario.limits, **options)


def _scenario(f, path: Path, head: dict, inline: dict):
    """The study's encounter: the file ``study.encounter`` names, or the encounter tables of the study file."""
    from ..scenario import load_scenario, parse_scenario

    for key, value in inline.items():
        if not (isinstance(value, dict) or isinstance(value, list) and all(isinstance(v, dict) for v in value)):
            raise f.error(key, f"must be a table or an array of tables, got {value!r}")
    if "encounter" not in head:
        if "encounter" not in inline:
            raise f.error("study.encounter", "missing: name an encounter file, or write its tables ([encounter], "
                                             "[[uav]], ...) in this file")
        return parse_scenario(_toml_document(inline), f.where, default_name=path.stem)
    if inline:
        raise f.error("study.encounter", f"names a file but this file has encounter tables too ({sorted(inline)})")
    if not isinstance(head["encounter"], str):
        raise f.error("study.encounter", f"must be the path of an encounter file, got {head['encounter']!r}")
    encounter_file = path.parent / head["encounter"]
    if not encounter_file.is_file():
        raise f.error("study.encounter", f"no encounter file {head['encounter']!r} (looked for {encounter_file})")
    return load_scenario(encounter_file)


def _toml_document(data: dict) -> str:
    """TOML text of parsed TOML tables (what ``tomllib`` returns): the inline encounter goes through the
    encounter files' own parser, so both forms are read, checked and reported alike."""
    lines = []
    for key, value in data.items():
        tables = value if isinstance(value, list) else [value]
        for table in tables:
            lines.append(f"[[{key}]]" if isinstance(value, list) else f"[{key}]")
            lines += [f"{_toml_key(k)} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


def _toml_key(key: str) -> str:
    return key if key and all(c.isalnum() or c in "_-" for c in key) and key.isascii() else json.dumps(key)


def _toml_value(value) -> str:
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{_toml_key(k)} = {_toml_value(v)}" for k, v in value.items()) + " }"
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)  # inf, nan, 1e+100: TOML spells them alike
    if isinstance(value, str):
        return json.dumps(value)  # JSON's escapes are TOML's basic-string escapes
    raise InvalidTypeError(f"cannot carry {value!r} ({type(value).__name__}) into an encounter")


def _read_toml(path: Path) -> dict:
    import tomllib

    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(f"{path}: cannot read study file: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(f"{path}: malformed TOML: {exc}") from exc


def _check_option(f, key: str, value) -> None:
    """One [study] value through the check Study applies to it (errors name study.<key> and the value)."""
    checks = {"samples": count, "levels": count, "chunk_size": count,
              "seed": lambda k, v: count(k, v, minimum=0), "verify": _checks.boolean, "name": _checks.text,
              "sampler": lambda k, v: enum(Sampler, k, v)}
    if key in checks:
        f.build(f"study.{key}", checks[key], f"study.{key}", value)
    elif key == "method":
        from ..optimiser.solver import method_of

        f.build("study.method", method_of, value)


def _parameter(f, where: str, entry: dict) -> Parameter:
    from ..scenario import LENGTH_UNITS, SPEED_UNITS

    if not isinstance(entry["target"], str):
        raise f.error(f"{where}.target", f"must be a string, got {entry['target']!r}")
    target = f.build(f"{where}.target", parse_target, entry["target"])

    units = LENGTH_UNITS if (target.field or target.kind) in _LENGTH_FIELDS else \
        SPEED_UNITS if target.field in _SPEED_FIELDS else {}
    kwargs = {k: entry[k] for k in ("name", "target", "distribution") if k in entry}
    for key in ("low", "high", "mean", "std"):
        if key in entry:
            kwargs[key] = f.quantity(f"{where}.{key}", entry[key], units)
    _check_spread_units(f, where, entry, units)
    if "values" in entry:
        if not isinstance(entry["values"], list) or not entry["values"]:
            raise f.error(f"{where}.values", f"must be a non-empty list, got {entry['values']!r}")
        kwargs["values"] = tuple(f.quantity(f"{where}.values[{i}]", v, units) for i, v in enumerate(entry["values"]))
    return f.build(where, Parameter, **kwargs)


def _check_spread_units(f, where: str, entry: dict, units: dict) -> None:
    """Where a bound carries a unit, the mean and std must too: a bare number is SI (metres, m/s), and
    a mean of 1.0 written beside bounds in NM puts every sample of the truncated normal on a bound."""
    with_unit = [k for k in ("low", "high") if isinstance(entry.get(k), dict)]
    if not units or not with_unit:
        return
    for key in ("mean", "std"):
        if key in entry and not isinstance(entry[key], dict):
            si = next(name for name, factor in units.items() if factor == 1.0)
            raise f.error(f"{where}.{key}", f"a bare number ({entry[key]!r}, read as {si}) while {with_unit[0]} is "
                                            f"in {entry[with_unit[0]]['unit']!r}: write it as "
                                            f"{{ value = {entry[key]!r}, unit = \"...\" }}")


# ----------------------------------------------------------------- the command line's entry


def study_main(path, out_dir, workers: int | None = None, scheduler: str | None = None,
               chunk_size: int | None = None, max_hours: float = MAX_HOURS) -> int:
    """Run a study file to the end (resuming), print a summary and write figures to ``out_dir``.

    What ``deconflict study FILE.toml --out DIR [--workers N | --scheduler tcp://HOST:PORT]
    [--chunk-size N] [--max-hours H]`` runs (``chunk_size`` overrides the file's; a new run estimated to
    take longer than ``max_hours`` is refused). Returns the exit code: 0; 2 after
    printing the error of a bad study file or argument; 1 after a run that could not go on (its Dask
    scheduler lost, ...); 130 after SIGINT, 143 after SIGTERM (128 + the signal, as a shell reports a
    process the signal ended). Both of the last say how many samples are saved: a rerun resumes.
    """
    try:
        study = load_study(path)
        run = run_study(study, out_dir, workers=workers, scheduler=scheduler, chunk_size=chunk_size,
                        max_hours=max_hours)
    except StudyInterrupted as exc:
        print(exc, file=sys.stderr)
        return 128 + exc.signal
    except DeconflictError as exc:
        print(f"deconflict study: error: {exc}", file=sys.stderr)
        return 1 if isinstance(exc, StudyError) else 2
    results = load_results(out_dir)
    for line in summary(study, run, results):
        print(line)
    return 0


def summary(study: Study, run: StudyRun, results) -> list[str]:
    """The lines :func:`study_main` prints; writes the figures it names."""
    out = run.out_dir
    lines = [f"study {study.name!r}: {run.samples} samples ({study.sampler.value}, {len(study.parameters)} parameters, "
             f"{study.method}) in {run.chunks} chunks; {run.solved} solved now, {run.resumed} resumed, "
             f"{run.seconds:.1f} s on {run.engine}",
             "statuses: " + ", ".join(f"{k} {v}" for k, v in results["status"].value_counts().items())]
    for output in study.outputs:  # result columns all (Study checks them when it is made)
        y = results[output].to_numpy(dtype=float)
        q = np.nanpercentile(y, [5, 50, 95]) if np.isfinite(y).any() else [math.nan] * 3
        lines.append(f"{output}: median {q[1]:.6g} (5% {q[0]:.6g}, 95% {q[2]:.6g})")
        plot_scatter(study, results, output, out / f"scatter_{output}.png")
        lines.append(f"  figure {out / f'scatter_{output}.png'}")
    lines.append(f"solve time: median {1e3 * results['solve_time'].median():.2f} ms per sample")
    analyses = {Sampler.SALTELLI: ("Sobol", sobol_indices), Sampler.MORRIS: ("Morris", morris_indices)}
    if study.sampler in analyses and study.outputs:
        title, analyse = analyses[study.sampler]
        try:
            indices = analyse(study, results, study.outputs)
        except InvalidInputError as exc:
            return lines + [f"{title} indices: not computed: {exc}"]
        lines += [f"{title} indices:", indices.to_string(float_format=lambda x: f"{x:.3f}")]
        plot_indices(indices, out / f"{title.lower()}.png", f"{study.name}: {title} indices")
        lines.append(f"  figure {out / f'{title.lower()}.png'}")
    return lines
