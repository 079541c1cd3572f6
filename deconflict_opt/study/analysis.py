"""Sensitivity indices (SALib: Sobol, Morris) and figures of a study's results."""

from __future__ import annotations

import numpy as np

from ..errors import InvalidInputError
from ._optional import require
from .spec import MORRIS_LEVELS, Sampler, Study, unit_problem


def _output_vector(study: Study, results, output: str) -> np.ndarray:
    """One output of a complete study in sample order; refuses missing samples and NaN."""
    if output not in results.columns:
        raise InvalidInputError(f"output {output!r} is not a result column; have {list(results.columns)}")
    if len(results) != study.size or not np.array_equal(results["sample"].to_numpy(), np.arange(study.size)):
        raise InvalidInputError(f"the indices need every sample: have {len(results)} of {study.size} "
                                "(run the study to the end)")
    y = results[output].to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(y))
    if bad.size:
        raise InvalidInputError(f"output {output!r} is not finite in {bad.size} samples (first: sample {bad[0]}, "
                                f"status {results['status'].iloc[bad[0]]!r})")
    return y


def _indices(study: Study, results, outputs, sampler: Sampler, analyse) -> object:
    pd = require("pandas")
    if study.sampler is not sampler:
        raise InvalidInputError(f"these indices need the {sampler.value} sampler; the study used {study.sampler.value}")
    outputs = study.outputs if outputs is None else (outputs,) if isinstance(outputs, str) else tuple(outputs)
    if not outputs:
        raise InvalidInputError("no outputs to compute indices of: give outputs, or set Study.outputs")
    frames = []
    for output in outputs:
        y = _output_vector(study, results, output)
        if np.ptp(y) == 0.0:  # a constant output has no variance to apportion
            table = {key: np.full(len(study.parameters), np.nan) for key in analyse(None)}
        else:
            table = analyse(y)
        frame = pd.DataFrame(table)
        frame.insert(0, "parameter", [p.name for p in study.parameters])
        frame.insert(0, "output", output)
        frames.append(frame)
    return pd.concat(frames, ignore_index=True).set_index(["output", "parameter"])


def sobol_indices(study: Study, results, outputs=None, num_resamples: int = 100, conf_level: float = 0.95):
    """First- and total-order Sobol indices (SALib) of a complete Saltelli study.

    Parameters
    ----------
    study : Study
        With ``sampler = "saltelli"``.
    results : DataFrame
        :func:`load_results` of the study (every sample).
    outputs : str or sequence of str, optional
        Result columns (default ``study.outputs``).
    num_resamples, conf_level
        Of the bootstrap confidence intervals.

    Returns
    -------
    DataFrame
        Indexed by (output, parameter): ``S1``, ``S1_conf``, ``ST``, ``ST_conf`` (NaN for a constant output).
    """
    def analyse(y):
        keys = ("S1", "S1_conf", "ST", "ST_conf")
        if y is None:
            return keys
        sobol = require("SALib.analyze.sobol")
        r = sobol.analyze(unit_problem(study), y, calc_second_order=False, num_resamples=num_resamples,
                          conf_level=conf_level, seed=study.seed)
        return {k: np.asarray(r[k]) for k in keys}

    return _indices(study, results, outputs, Sampler.SALTELLI, analyse)


def morris_indices(study: Study, results, outputs=None, num_resamples: int = 100, conf_level: float = 0.95):
    """Morris elementary-effect indices (SALib) of a complete Morris study.

    Effects are per unit of each parameter's quantile range (the samples' [0, 1] coordinates).

    Returns
    -------
    DataFrame
        Indexed by (output, parameter): ``mu``, ``mu_star``, ``sigma``, ``mu_star_conf``.
    """
    def analyse(y):
        keys = ("mu", "mu_star", "sigma", "mu_star_conf")
        if y is None:
            return keys
        morris = require("SALib.analyze.morris")
        r = morris.analyze(unit_problem(study), study.unit_samples(), y, num_resamples=num_resamples,
                           conf_level=conf_level, num_levels=MORRIS_LEVELS, seed=study.seed)
        return {k: np.asarray(r[k], dtype=float) for k in keys}

    return _indices(study, results, outputs, Sampler.MORRIS, analyse)


# ----------------------------------------------------------------- plots


def plot_scatter(study: Study, results, output: str, path=None):
    """Scatter of one output against each parameter, coloured by status; saved to ``path`` if given.

    Returns the matplotlib Figure (no pyplot state is touched).
    """
    from matplotlib.figure import Figure

    if output not in results.columns:
        raise InvalidInputError(f"output {output!r} is not a result column; have {list(results.columns)}")
    d = len(study.parameters)
    fig = Figure(figsize=(3.6 * d, 3.2), layout="constrained")
    axes = fig.subplots(1, d, squeeze=False)[0]
    for ax, p in zip(axes, study.parameters):
        for status, group in results.groupby("status"):
            ax.scatter(group[p.name], group[output], s=6, alpha=0.6, label=status)
        ax.set_xlabel(f"{p.name} ({p.target})")
        ax.set_ylabel(output)
    axes[0].legend(fontsize=7, markerscale=2)
    fig.suptitle(f"{study.name}: {output}")
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig


def plot_indices(indices, path=None, title: str = ""):
    """Bar chart of :func:`sobol_indices` (S1, ST) or :func:`morris_indices` (mu*, sigma), one panel per
    output, with the confidence intervals; saved to ``path`` if given. Returns the Figure."""
    from matplotlib.figure import Figure

    pairs = (("S1", "S1_conf"), ("ST", "ST_conf")) if "S1" in indices.columns else \
        (("mu_star", "mu_star_conf"), ("sigma", None))
    outputs = list(dict.fromkeys(indices.index.get_level_values("output")))
    fig = Figure(figsize=(4.0 * len(outputs), 3.4), layout="constrained")
    axes = fig.subplots(1, len(outputs), squeeze=False)[0]
    for ax, output in zip(axes, outputs):
        table = indices.loc[output]
        x = np.arange(len(table))
        for k, (key, conf) in enumerate(pairs):
            ax.bar(x + (k - 0.5) * 0.38, table[key], 0.38, yerr=table[conf] if conf else None, capsize=3, label=key)
        ax.set_xticks(x, table.index, rotation=30, ha="right")
        ax.set_title(output)
    axes[0].legend(fontsize=8)
    if title:
        fig.suptitle(title)
    if path is not None:
        fig.savefig(path, dpi=110)
    return fig
