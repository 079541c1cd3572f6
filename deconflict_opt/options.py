"""Typed options of the optimiser: objective weights and manoeuvre limits."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from numbers import Integral
from types import MappingProxyType

from . import _checks
from .errors import InvalidInputError, InvalidTypeError


@dataclass(frozen=True)
class Weights:
    """Objective weights.

    The objective is ``Σ_i (1 / r_i) [course θ_i² + speed (ΔV_i / s_i)² + time Δ_i²]`` with ``θ_i`` the
    course change in radians, ``ΔV_i`` the speed change, ``s_i`` = ``speed_scale`` (m/s) or, when
    it is None, UAV i's programme speed (at least 0.01 m/s; the term is the relative speed change), and ``r_i``
    the UAV's responsibility (default 1; a UAV with responsibility 2 manoeuvres "twice as cheaply").
    ``Δ_i`` is the time loss in seconds (:mod:`deconflict_opt.dynamics`): the dynamic model only, since
    instantaneous manoeuvres hold their evasion motion and have no exit section.

    Attributes
    ----------
    course : float
        Weight per rad² of course change (>= 0).
    speed : float
        Weight per squared (scaled) speed change (>= 0).
    speed_scale : float or None
        m/s; None for relative speed changes.
    time : float
        Weight per s² of time loss (>= 0; with the default a 10 s loss costs 0.01, as much as a
        course change of 0.1 rad = 5.7°).
    responsibility : mapping of UAV name to float
        Who should manoeuvre more (> 0; UAVs not named have 1).
    """

    course: float = 1.0
    speed: float = 1.0
    speed_scale: float | None = None
    time: float = 1e-4
    responsibility: Mapping[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "course", _checks.non_negative("Weights.course", self.course))
        object.__setattr__(self, "speed", _checks.non_negative("Weights.speed", self.speed))
        object.__setattr__(self, "time", _checks.non_negative("Weights.time", self.time))
        if self.course == 0.0 and self.speed == 0.0:
            raise InvalidInputError("Weights: course and speed weights are both 0 (nothing to minimise)")
        if self.speed_scale is not None:
            object.__setattr__(self, "speed_scale", _checks.positive("Weights.speed_scale", self.speed_scale))
        if not isinstance(self.responsibility, Mapping):
            raise InvalidTypeError(f"Weights.responsibility must be a mapping, got {self.responsibility!r}")
        checked = {_checks.text("Weights.responsibility key", k):
                   _checks.positive(f"Weights.responsibility[{k!r}]", v) for k, v in self.responsibility.items()}
        object.__setattr__(self, "responsibility", MappingProxyType(checked))

    def __reduce__(self):
        """Pickle through the constructor (the read-only mapping as a dict): Weights travel to workers."""
        return type(self), (self.course, self.speed, self.speed_scale, self.time, dict(self.responsibility))


@dataclass(frozen=True)
class Limits:
    """Limits of the manoeuvre, on top of each vehicle's speed range.

    Attributes
    ----------
    max_course_change_deg : float
        Largest course change of any UAV, degrees in (0, 180].
    min_speed_factor, max_speed_factor : float
        Evasion speed within ``[min_speed_factor, max_speed_factor] × programme speed``
        (default: braking only, down to the vehicle's minimum).
    """

    max_course_change_deg: float = 180.0
    min_speed_factor: float = 0.0
    max_speed_factor: float = 1.0

    def __post_init__(self) -> None:
        k = _checks.positive("Limits.max_course_change_deg", self.max_course_change_deg)
        if k > 180.0:
            raise InvalidInputError(f"Limits.max_course_change_deg must be <= 180, got {k!r}")
        lo = _checks.non_negative("Limits.min_speed_factor", self.min_speed_factor)
        hi = _checks.positive("Limits.max_speed_factor", self.max_speed_factor)
        if lo > 1.0 or hi < 1.0:
            raise InvalidInputError(f"Limits: the programme speed must be allowed: need min_speed_factor <= 1 <= "
                                    f"max_speed_factor, got {lo!r}, {hi!r}")
        for name, v in (("max_course_change_deg", k), ("min_speed_factor", lo), ("max_speed_factor", hi)):
            object.__setattr__(self, name, v)

    @property
    def max_course_change(self) -> float:
        """In radians."""
        return math.radians(self.max_course_change_deg)


@dataclass(frozen=True)
class SolverOptions:
    """Stopping rules of the NLP back-end, for each solve of the search (None: the back-end's own).

    The constraints' tolerance is not among them: a separation must hold to the model's check whatever
    the user asks, so only how exactly the optimum is located and how long a solve may run are theirs.

    Attributes
    ----------
    tol : float or None
        Convergence tolerance (> 0): IPOPT's ``tol`` (default 1e-10), the SQP's step tolerance relative
        to 1 + |x| (default 1e-10), sqpmethod's stationarity tolerance ``tol_du`` (default 1e-12).
    max_iter : int or None
        Iterations per NLP solve (>= 1; defaults: IPOPT 200, SQP 300, sqpmethod 30). A solve that
        reaches it ends ``iteration_limit``, and the search goes on from its other starts.
    """

    tol: float | None = None
    max_iter: int | None = None

    def __post_init__(self) -> None:
        if self.tol is not None:
            object.__setattr__(self, "tol", _checks.positive("SolverOptions.tol", self.tol))
        if self.max_iter is not None:
            if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, Integral):
                raise InvalidTypeError(f"SolverOptions.max_iter must be an integer, got {self.max_iter!r}")
            if self.max_iter < 1:
                raise InvalidInputError(f"SolverOptions.max_iter must be >= 1, got {self.max_iter!r}")
            object.__setattr__(self, "max_iter", int(self.max_iter))

    def over(self, defaults: SolverOptions) -> SolverOptions:
        """These options over a back-end's ``defaults`` (the fields left None take theirs)."""
        return SolverOptions(defaults.tol if self.tol is None else self.tol,
                             defaults.max_iter if self.max_iter is None else self.max_iter)


OWN_RULES = SolverOptions()
"""No option set: every back-end's own stopping rules."""
