"""The description of a study: parameters, samplers, the study itself."""

from __future__ import annotations

import hashlib
import math
import os
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from .. import _checks
from ..encounter import Encounter
from ..errors import InvalidInputError, InvalidTypeError
from ..options import Limits, Weights
from ._optional import require
from .targets import apply, parse_target, quantity_key


class Distribution(str, Enum):
    """How a parameter's values are distributed between its bounds."""

    UNIFORM = "uniform"
    LOGUNIFORM = "loguniform"
    """Uniform in log (needs ``low > 0``)."""
    NORMAL = "normal"
    """Normal with ``mean`` and ``std``, truncated to ``[low, high]``."""


class Sampler(str, Enum):
    """How the samples are drawn. Counts: ``n`` = ``Study.samples``, ``d`` = number of parameters."""

    GRID = "grid"
    """Full factorial over each parameter's grid (``values``, or ``Study.levels`` points from low to high)."""
    LHS = "lhs"
    """Latin hypercube, ``n`` samples."""
    RANDOM = "random"
    """Plain Monte Carlo, ``n`` samples; sample i drawn from its own seed."""
    SALTELLI = "saltelli"
    """Saltelli's scheme on a scrambled Sobol sequence (SALib), ``n (d + 2)`` samples, n a power of 2:
    first- and total-order Sobol indices."""
    MORRIS = "morris"
    """Morris trajectories (SALib, 4 levels), ``n (d + 1)`` samples: elementary-effect indices."""


def enum(kind, field_name: str, value):
    try:
        return kind(value)
    except ValueError:
        raise InvalidInputError(f"{field_name} must be one of {[k.value for k in kind]}, got {value!r}") from None


@dataclass(frozen=True)
class Parameter:
    """One varied quantity.

    Attributes
    ----------
    name : str
        Its column in the results (an identifier).
    target : str
        What it sets (module docstring), e.g. ``"pair.distance"``, ``"uav[1].speed"``, ``"vehicle.mu"``.
    low, high : float
        Bounds (``low < high``), SI units.
    values : tuple of float, optional
        An explicit grid instead of the bounds; the non-grid samplers draw from it uniformly.
    distribution : Distribution
        Between the bounds (default uniform).
    mean, std : float, optional
        Of the (truncated) normal distribution.
    """

    name: str
    target: str
    low: float | None = None
    high: float | None = None
    values: tuple[float, ...] | None = None
    distribution: Distribution = Distribution.UNIFORM
    mean: float | None = None
    std: float | None = None

    def __post_init__(self) -> None:
        name = _checks.text("Parameter.name", self.name)
        if not name.isidentifier():
            raise InvalidInputError(f"Parameter.name must be an identifier (a column name), got {name!r}")
        parse_target(_checks.text(f"Parameter {name!r}: target", self.target))
        dist = enum(Distribution, f"Parameter {name!r}: distribution", self.distribution)
        object.__setattr__(self, "distribution", dist)
        if self.values is not None:
            self._check_values()
        else:
            self._check_bounds()

    def _check_values(self) -> None:
        where = f"Parameter {self.name!r}"
        if isinstance(self.values, (str, bytes)) or not hasattr(self.values, "__len__") or not len(self.values):
            raise InvalidInputError(f"{where}: values must be a non-empty sequence of numbers, got {self.values!r}")
        values = tuple(_checks.real(f"{where}: values[{i}]", v) for i, v in enumerate(self.values))
        given = [k for k in ("low", "high", "mean", "std") if getattr(self, k) is not None]
        if given or self.distribution is not Distribution.UNIFORM:
            raise InvalidInputError(f"{where}: values is a grid; it takes no {given or 'distribution'}")
        object.__setattr__(self, "values", values)

    def _check_bounds(self) -> None:
        where = f"Parameter {self.name!r}"
        if self.low is None or self.high is None:
            raise InvalidInputError(f"{where}: needs low and high (or values), got low={self.low!r}, high={self.high!r}")
        low, high = _checks.real(f"{where}: low", self.low), _checks.real(f"{where}: high", self.high)
        if not low < high:
            raise InvalidInputError(f"{where}: low ({low!r}) must be below high ({high!r})")
        object.__setattr__(self, "low", low)
        object.__setattr__(self, "high", high)
        normal = self.distribution is Distribution.NORMAL
        if self.distribution is Distribution.LOGUNIFORM and low <= 0.0:
            raise InvalidInputError(f"{where}: a loguniform distribution needs low > 0, got {low!r}")
        if normal:
            mean = _checks.real(f"{where}: mean", self.mean)
            if not low <= mean <= high:  # truncated there, every sample would lie on (or by) a bound
                raise InvalidInputError(f"{where}: the normal distribution's mean ({mean!r}) must lie within "
                                        f"[low, high] = [{low!r}, {high!r}] (SI units: a mean in other units?)")
            object.__setattr__(self, "mean", mean)
            object.__setattr__(self, "std", _checks.positive(f"{where}: std", self.std))
        elif self.mean is not None or self.std is not None:
            raise InvalidInputError(f"{where}: mean and std are for the normal distribution, not {self.distribution.value}")

    @property
    def bounds(self) -> tuple[float, float]:
        """The smallest and largest value it can take."""
        return (min(self.values), max(self.values)) if self.values is not None else (self.low, self.high)

    def grid_size(self, levels: int) -> int:
        """Number of points of its grid (without making it)."""
        return len(self.values) if self.values is not None else levels

    def grid(self, levels: int) -> np.ndarray:
        """Its grid: ``values``, or ``levels`` evenly spaced points from low to high."""
        return np.array(self.values) if self.values is not None else np.linspace(self.low, self.high, levels)

    def from_unit(self, u: np.ndarray) -> np.ndarray:
        """Values at quantiles ``u`` in [0, 1] (the inverse distribution function)."""
        u = np.asarray(u, dtype=float)
        if self.values is not None:
            return np.array(self.values)[np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)]
        if self.distribution is Distribution.UNIFORM:
            return self.low + u * (self.high - self.low)
        if self.distribution is Distribution.LOGUNIFORM:
            return np.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.std, (self.high - self.mean) / self.std
        return np.clip(truncnorm.ppf(u, a, b, loc=self.mean, scale=self.std), self.low, self.high)


def sample_seed(seed: int, index: int) -> int:
    """The seed of sample ``index`` of a study seeded ``seed`` (independent of chunks and workers)."""
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


# ----------------------------------------------------------------- the study


@dataclass(frozen=True)
class Study:
    """A sensitivity study.

    Attributes
    ----------
    encounter : Encounter
        The base encounter the parameters modify.
    parameters : tuple of Parameter
        With distinct names.
    sampler : Sampler
        Default Latin hypercube.
    samples : int
        ``n`` of the sampler (:class:`Sampler` gives the counts); ignored by the grid.
    levels : int
        Grid points of a parameter without explicit values.
    seed : int
        Of every random draw (>= 0).
    method : str
        Of :func:`deconflict_opt.solve` (``"ipopt"``, ``"sqp"``, ``"sqpmethod"``).
    weights, limits : Weights, Limits
        Of every solve.
    verify : bool
        Also fly every answer (``Resolution.verify()``): columns ``verified``, ``verified_separation``.
    outputs : tuple of str
        Result columns whose indices :func:`study_main` reports.
    name : str
    chunk_size : int, optional
        Samples per chunk file (the default of :func:`run_study`); None: chosen from the workers
        (:func:`~deconflict_opt.study.run.default_chunk_size`).
    """

    encounter: Encounter
    parameters: tuple[Parameter, ...]
    sampler: Sampler = Sampler.LHS
    samples: int = 64
    levels: int = 5
    seed: int = 0
    method: str = "ipopt"
    weights: Weights = field(default_factory=Weights)
    limits: Limits = field(default_factory=Limits)
    verify: bool = False
    outputs: tuple[str, ...] = ("objective",)
    name: str = "study"
    chunk_size: int | None = None

    def __post_init__(self) -> None:
        from ..optimiser.solver import method_of

        if not isinstance(self.encounter, Encounter):
            raise InvalidTypeError(f"Study.encounter must be an Encounter, got {self.encounter!r}")
        params = tuple(self.parameters) if isinstance(self.parameters, (list, tuple)) else None
        if not params or not all(isinstance(p, Parameter) for p in params):
            raise InvalidTypeError(f"Study.parameters must be a non-empty sequence of Parameter, got {self.parameters!r}")
        names = [p.name for p in params]
        clash = sorted({n for n in names if names.count(n) > 1} | (set(names) & set(_RESERVED)))
        if clash:
            raise InvalidInputError(f"Study.parameters: duplicate or reserved names {clash}")
        object.__setattr__(self, "parameters", params)
        object.__setattr__(self, "sampler", enum(Sampler, "Study.sampler", self.sampler))
        for name in ("samples", "levels"):
            object.__setattr__(self, name, count(f"Study.{name}", getattr(self, name)))
        if self.chunk_size is not None:
            object.__setattr__(self, "chunk_size", count("Study.chunk_size", self.chunk_size))
        object.__setattr__(self, "seed", count("Study.seed", self.seed, minimum=0))
        object.__setattr__(self, "method", method_of(self.method).value)
        for name, kind in (("weights", Weights), ("limits", Limits)):
            if not isinstance(getattr(self, name), kind):
                raise InvalidTypeError(f"Study.{name} must be a {kind.__name__}, got {getattr(self, name)!r}")
        object.__setattr__(self, "verify", _checks.boolean("Study.verify", self.verify))
        object.__setattr__(self, "outputs", check_outputs(self.outputs, self.encounter, self.verify))
        _checks.text("Study.name", self.name)
        if self.sampler is Sampler.SALTELLI and self.samples & (self.samples - 1):
            raise InvalidInputError(f"Study.samples must be a power of 2 for the Saltelli sampler, got {self.samples}")
        self._check_size()
        self._probe()
        self._check_distinct_targets()

    def _check_distinct_targets(self) -> None:
        """Two parameters setting one quantity: the later overrides the earlier, which silently does nothing."""
        seen: dict[tuple, Parameter] = {}
        for p in self.parameters:
            key = quantity_key(self.encounter, parse_target(p.target))
            if key in seen:
                raise InvalidInputError(f"Study.parameters: {seen[key].name!r} ({seen[key].target}) and {p.name!r} "
                                        f"({p.target}) set the same quantity: the first would have no effect")
            seen[key] = p

    def _check_size(self) -> None:
        """Refuse a study whose samples and results would not fit in memory: now, not in a MemoryError
        mid-run (a grid's size is the product of its parameters' levels: it grows fast)."""
        memory = physical_memory()
        need = study_bytes(self)
        if memory is None or need <= MAX_MEMORY_SHARE * memory:
            return
        what = ("levels / parameter values: a grid of " + " x ".join(str(p.grid_size(self.levels))
                                                                     for p in self.parameters)
                if self.sampler is Sampler.GRID else f"samples = {self.samples}")
        raise InvalidInputError(f"Study: {self.size} samples ({what}) would need about {need / 1e9:.3g} GB for their "
                                f"values and results, more than half this machine's memory ({memory / 1e9:.3g} GB); "
                                "make it smaller or split it into several studies")

    def _probe(self) -> None:
        """Each parameter alone at each bound must give a valid encounter: fail now, not mid-study."""
        from ..optimiser.dynamic.model import needs_dynamics

        for p in self.parameters:
            for value in p.bounds:
                values = [value if q is p else None for q in self.parameters]
                needs_dynamics(self.encounter_at(values))

    @property
    def size(self) -> int:
        """Number of samples."""
        d = len(self.parameters)
        return {Sampler.GRID: math.prod(p.grid_size(self.levels) for p in self.parameters),
                Sampler.SALTELLI: self.samples * (d + 2), Sampler.MORRIS: self.samples * (d + 1)
                }.get(self.sampler, self.samples)

    def encounter_at(self, values) -> Encounter:
        """The base encounter with each parameter set to its value (None: left as it is)."""
        enc = self.encounter
        for p, value in zip(self.parameters, values):
            if value is None:
                continue
            try:
                enc = apply(enc, parse_target(p.target), float(value))
            except (ValueError, TypeError) as exc:
                raise InvalidInputError(f"parameter {p.name!r} ({p.target} = {float(value)!r}): {exc}") from exc
        return enc

    def unit_samples(self) -> np.ndarray:
        """The samples as quantiles in [0, 1], shape (size, number of parameters); not for the grid."""
        d = len(self.parameters)
        problem = unit_problem(self)
        if self.sampler is Sampler.SALTELLI:
            sobol = require("SALib.sample.sobol")
            return sobol.sample(problem, self.samples, calc_second_order=False, seed=self.seed)
        if self.sampler is Sampler.MORRIS:
            morris = require("SALib.sample.morris")
            return morris.sample(problem, self.samples, num_levels=MORRIS_LEVELS, seed=self.seed)
        if self.sampler is Sampler.RANDOM:
            return np.array([np.random.default_rng(np.random.SeedSequence([self.seed, i])).random(d)
                             for i in range(self.samples)]).reshape(self.samples, d)
        if self.sampler is Sampler.LHS:
            rng = np.random.default_rng(self.seed)
            strata = np.array([rng.permutation(self.samples) for _ in range(d)]).T
            return (strata + rng.random((self.samples, d))) / self.samples
        raise InvalidInputError("Study.unit_samples: the grid sampler has no quantiles (use Study.sample_values)")

    def sample_values(self) -> np.ndarray:
        """Every sample's parameter values, shape (size, number of parameters)."""
        if self.sampler is Sampler.GRID:
            grids = np.meshgrid(*(p.grid(self.levels) for p in self.parameters), indexing="ij")
            return np.stack([g.ravel() for g in grids], axis=1)
        u = self.unit_samples()
        return np.stack([p.from_unit(u[:, j]) for j, p in enumerate(self.parameters)], axis=1)

    def fingerprint(self) -> str:
        """Identifies what the results depend on (not the chunking): a rerun must match it to resume."""
        key = repr((self.encounter, self.parameters, self.sampler.value, self.samples, self.levels, self.seed,
                    self.method, self.weights, self.limits, self.verify))
        return hashlib.sha256(key.encode()).hexdigest()


def unit_problem(study: Study) -> dict:
    """SALib's description of the study: its parameters as quantiles in [0, 1] (mapped to values by
    :meth:`Parameter.from_unit`, so any distribution samples alike)."""
    d = len(study.parameters)
    return {"num_vars": d, "names": [p.name for p in study.parameters], "bounds": [[0.0, 1.0]] * d}


MORRIS_LEVELS = 4
"""Grid levels of the Morris sampler (SALib's default)."""
SUMMARY_OUTPUTS = ("objective", "min_separation", "clearance_ratio", "max_course_change_deg", "max_speed_change",
                   "time_loss")
"""Numeric outputs of every sample (NaN for one the library refused)."""
UAV_OUTPUTS = ("course_change_deg", "speed", "speed_change", "turn_onset", "brake_onset", "braking", "time_loss")
"""Per UAV: column ``<name>.<output>`` (``braking`` is text: the braking mode)."""
SOLVE_STATS = ("iterations", "starts", "solve_time", "cpu_time", "build_time")
"""Numbers about each solve."""
_RESERVED = ("sample", "seed", "status", "reason") + SUMMARY_OUTPUTS + SOLVE_STATS + \
    ("nlp_built", "pid", "verified", "verified_separation")
"""Result columns that are not per UAV (a parameter may not take their names)."""


def numeric_outputs(encounter: Encounter, verify: bool) -> tuple[str, ...]:
    """The result columns that hold a number in every row: what ``Study.outputs`` may name."""
    per_uav = tuple(f"{u.name}.{k}" for u in encounter.uavs for k in UAV_OUTPUTS if k != "braking")
    return SUMMARY_OUTPUTS + per_uav + SOLVE_STATS + (("verified_separation",) if verify else ())


def check_outputs(outputs, encounter: Encounter, verify: bool) -> tuple[str, ...]:
    """``outputs`` as a tuple, each a numeric result column of a study of ``encounter``; checked when the
    study is made, so that a misspelt one fails before any solve, not in the summary after all of them."""
    if isinstance(outputs, str) or not isinstance(outputs, (list, tuple)) or \
            not all(isinstance(o, str) for o in outputs):
        raise InvalidTypeError(f"Study.outputs must be a sequence of column names, got {outputs!r}")
    known = numeric_outputs(encounter, verify)
    unknown = [o for o in outputs if o not in known]
    if unknown:
        raise InvalidInputError(f"Study.outputs: {unknown} not numeric result columns; they are {list(known)}")
    return tuple(outputs)


MAX_MEMORY_SHARE = 0.5
"""Of the machine's memory, what a study's sample values and result table may take (estimated)."""
_CELL_BYTES = 8
_TEXT_BYTES = 64
"""A text cell of a DataFrame (status, reason, braking): a pointer and a small str object."""


def study_bytes(study: Study) -> int:
    """Estimated memory of a study's sample values and its whole result table (what load_results returns)."""
    d, uavs = len(study.parameters), len(study.encounter.uavs)
    numbers = 2 * d + len(_RESERVED) + len(UAV_OUTPUTS) * uavs
    return study.size * (_CELL_BYTES * numbers + _TEXT_BYTES * (2 + uavs))


def physical_memory() -> int | None:
    """This machine's memory in bytes (None where the system does not say)."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):
        return None


def count(field_name: str, value: object, minimum: int = 1) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InvalidTypeError(f"{field_name} must be an integer, got {value!r}")
    if value < minimum:
        raise InvalidInputError(f"{field_name} must be >= {minimum}, got {value!r}")
    return int(value)
