"""What a resolution comes to, in a few lines however many UAVs it has.

The status and objective, the smallest separation, the UAVs that manoeuvre and the pairs that come
close: what ``deconflict solve`` prints first (every pair stays in its ``--json``) and what the
figures of :mod:`deconflict_opt.figures` label. Of 50 UAVs' 1225 pairs, a handful matter.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol, TypeVar

from . import _checks
from .encounter import UAV, Encounter
from .errors import InvalidTypeError
from .options import Weights
from .status import Status
from .units import KNOT

if TYPE_CHECKING:
    from .analytic import AnalyticResolution, PairApproach
    from .resolution import Resolution

CLOSE_FACTOR = 1.5
"""A pair whose closest approach is within this many ``d_min`` is *close*: listed and drawn."""
COURSE_TOL_DEG = 0.01
"""A course change up to this (deg) is no manoeuvre: below the tables' resolution, above what the
solvers leave on UAVs that hold (IPOPT: about 1e-4°)."""
SPEED_TOL = 0.01 * KNOT
"""The same for a speed change (m/s)."""


class Approach(Protocol):
    """A closest approach: :class:`~deconflict_opt.resolution.PairSeparation` and the analytic
    method's :class:`~deconflict_opt.analytic.PairApproach` both are."""

    first: str
    second: str
    distance: float
    time: float


A = TypeVar("A", bound=Approach)


@dataclass(frozen=True)
class Summary:
    """The head of a resolution's report.

    Attributes
    ----------
    status : Status
    objective : float
        As the method reports it (see :func:`objective_terms` for the optimiser's unit).
    d_min : float
        The permitted distance (m).
    factor : float
        Pairs within ``factor d_min`` are in ``close``.
    pairs : int
        How many pairs the encounter has.
    closest : Approach or None
        The pair that comes nearest (None: no pairs).
    close : tuple of Approach
        The pairs within ``factor d_min``, in the encounter's order.
    manoeuvring : tuple of str
        The UAVs whose course or speed changes (beyond :data:`COURSE_TOL_DEG`, :data:`SPEED_TOL`).
    uavs : int
        How many UAVs the encounter has.
    """

    status: Status
    objective: float
    d_min: float
    factor: float
    pairs: int
    closest: Approach | None
    close: tuple[Approach, ...]
    manoeuvring: tuple[str, ...]
    uavs: int


def close_pairs(approaches: Iterable[A], d_min: float, factor: float = CLOSE_FACTOR) -> tuple[A, ...]:
    """The approaches nearer than ``factor d_min``, in their order."""
    limit = _checks.positive("factor", factor) * _checks.positive("d_min", d_min)
    return tuple(a for a in approaches if a.distance < limit)


def closest(approaches: Iterable[A]) -> A | None:
    """The approach of the smallest distance (the first of equals; None when there are none)."""
    return min(approaches, key=lambda a: a.distance, default=None)


def is_manoeuvre(uav: UAV, course_deg: float, speed: float) -> bool:
    """Whether flying ``course_deg`` at ``speed`` (m/s) is a manoeuvre of ``uav``, to the tolerances."""
    change = (course_deg - uav.course_deg + 180.0) % 360.0 - 180.0
    return abs(change) > COURSE_TOL_DEG or abs(speed - uav.speed) > SPEED_TOL


def summarise(res: Resolution, factor: float = CLOSE_FACTOR) -> Summary:
    """The summary of an optimiser's :class:`~deconflict_opt.resolution.Resolution` (planned separations)."""
    enc = res.encounter
    moving = tuple(m.uav for m, u in zip(res.manoeuvres, enc.uavs) if is_manoeuvre(u, m.course_deg, m.speed))
    return _summary(res.status, res.objective, enc.d_min, factor, res.separations, moving, len(enc.uavs))


def summarise_analytic(res: AnalyticResolution, encounter: Encounter, factor: float = CLOSE_FACTOR) -> Summary:
    """The summary of the analytic method's answer (:class:`~deconflict_opt.analytic.AnalyticResolution`)
    for ``encounter``."""
    moving = tuple(m.uav for m, u in zip(res.motions, encounter.uavs) if is_manoeuvre(u, m.course_deg, m.speed))
    return _summary(res.status, res.cost, encounter.d_min, factor, analytic_separations(res), moving,
                    len(encounter.uavs))


def _summary(status: Status, objective: float, d_min: float, factor: float, approaches: Sequence[Approach],
             moving: tuple[str, ...], uavs: int) -> Summary:
    return Summary(status, objective, d_min, factor, len(approaches), closest(approaches),
                   close_pairs(approaches, d_min, factor), moving, uavs)


def analytic_separations(res: AnalyticResolution) -> tuple[PairApproach, ...]:
    """Every pair's closest approach after the analytic manoeuvre, in the encounter's order
    (:class:`~deconflict_opt.analytic.PairApproach`)."""
    from .analytic import PairApproach

    after, n = res.joint.after, len(res.motions)
    return tuple(PairApproach(after.names[i], after.names[j], float(after.distance[i, j]), float(after.time[i, j]))
                 for i in range(n) for j in range(i + 1, n))


def objective_terms(weights: Weights, dynamic: bool) -> str:
    """The optimiser's objective in words, with its units: what one unit of it costs.

    Parameters
    ----------
    weights : Weights
    dynamic : bool
        Whether the time-loss term applies (the dynamic model only).
    """
    if not isinstance(weights, Weights):
        raise InvalidTypeError(f"weights must be a Weights, got {weights!r}")
    scale = "programme speed" if weights.speed_scale is None else f"{weights.speed_scale:g} m/s"
    terms = [(weights.course, "(course change in rad)²"), (weights.speed, f"(speed change / {scale})²"),
             (weights.time if dynamic else 0.0, "(time loss in s)²")]
    said = " + ".join(text if w == 1.0 else f"{w:g} × {text}" for w, text in terms if w > 0.0)
    per = ", each UAV's divided by its responsibility" if weights.responsibility else ""
    return f"Σ over the UAVs of {said}{per} (dimensionless)"
