"""The optimiser's answer, and its independent check by fine simulation."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .angles import arcs_contain
from .dynamics import SpeedLaw
from .optimiser.formulation import SolverStart
from .encounter import UAV, Encounter
from .status import Status

VERIFY_RTOL = 1e-9
"""``verify`` accepts a pair at ``d_min (1 - VERIFY_RTOL)``: optima lie exactly on the boundary."""
VERIFY_RTOL_DYNAMIC = 1e-6
"""The same for dynamic manoeuvres, whose flown and planned motions agree to ~1e-8 relative (the plan's
quadrature and settling cut-off, the simulation's integration tolerance)."""
VERIFY_SAMPLES = 4001
"""Samples per pair over its closest-approach window before the local polish."""
SPEED_RTOL = 1e-12
"""A commanded speed within this (relative, of at least 1 m/s) of the programme speed is no speed change."""


def speed_unchanged(speed: float, programme: float) -> bool:
    """Whether a commanded speed is the programme speed (to rounding): no braking mode then."""
    return abs(speed - programme) <= SPEED_RTOL * max(1.0, programme)


def _unsigned(x: float) -> float:
    """``x`` with a negative zero made positive (-0.0 + 0.0 is 0.0): "-0.00" in a table means nothing."""
    return x + 0.0


@dataclass(frozen=True)
class Manoeuvre:
    """What one UAV is told to do.

    Attributes
    ----------
    uav : str
    course_deg, speed : float
        Evasion course (deg) and speed (m/s).
    turn_onset, brake_onset : float
        When the turn and the speed change start (s; 0 in the instantaneous model).
    braking : str
        "instant" in the instantaneous model (the dynamic model adds "active" / "passive"),
        "none" when the speed is unchanged.
    return_time : float
        Start of the exit section back to the programme track (s); ``inf`` when the
        evasion motion is held (the instantaneous model).
    course_change_deg : float
        Signed course change, degrees in (-180, 180].
    """

    uav: str
    course_deg: float
    speed: float
    turn_onset: float
    brake_onset: float
    braking: str
    return_time: float
    course_change_deg: float

    def __post_init__(self) -> None:
        for name in ("course_deg", "speed", "turn_onset", "brake_onset", "return_time", "course_change_deg"):
            object.__setattr__(self, name, _unsigned(getattr(self, name)))

    def holding_speed(self, programme_speed: float) -> Manoeuvre:
        """This manoeuvre, without a braking mode (and onset) when its speed is the programme speed.

        (The dynamic model can end on a braking law whose speed stays at the programme's: its bound.)
        """
        if self.braking == "none" or not speed_unchanged(self.speed, programme_speed):
            return self
        return replace(self, braking="none", brake_onset=0.0)


@dataclass(frozen=True)
class PairSeparation:
    """Smallest distance of a pair over the horizon and when it happens."""

    first: str
    second: str
    distance: float
    time: float


@dataclass(frozen=True)
class SolverStats:
    """Cost of a solve: build time is the one-off compilation of the NLP for this structure."""

    method: str
    iterations: int
    build_time: float
    solve_time: float
    starts: int


@dataclass(frozen=True)
class Alternative:
    """One enumerated discrete choice: the passing side of every pair, and what it gave.

    Attributes
    ----------
    label : str
        What was tried (the choice and the kind of start).
    sides : tuple of int
        Passing side of every pair and zone row (1 or 2).
    objective : float
        The solve's objective (``inf`` when it failed).
    status : Status
        The solve's status, after the search's own checks of the answer.
    speed_laws : tuple of SpeedLaw
        Speed law of every UAV in the dynamic model (empty in the instantaneous one).
    """

    label: str
    sides: tuple[int, ...]
    objective: float
    status: Status
    speed_laws: tuple[SpeedLaw, ...] = ()


@dataclass(frozen=True)
class Trajectory:
    """Sampled motion: arrays of shape (n_uav, len(t))."""

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    course_deg: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True)
class Verification:
    """Result of the independent fine simulation.

    Attributes
    ----------
    ok : bool
        Every pair keeps ``d_min (1 - VERIFY_RTOL)`` and no limit is violated.
    separations : tuple of PairSeparation
        True minimum separation of each pair (dense sampling, then local polish).
    violations : tuple of str
        Limits found violated, in words.
    """

    ok: bool
    separations: tuple[PairSeparation, ...]
    violations: tuple[str, ...]

    @property
    def min_separation(self) -> float:
        return min((s.distance for s in self.separations), default=math.inf)


@dataclass(frozen=True)
class ChoiceCoverage:
    """How much of the dynamic model's discrete choices the search solved.

    Attributes
    ----------
    combinations : int
        Every combination of a passing side per pair (and UAV-zone row), a course interval (turn
        direction and allowed window) per UAV that may turn and a speed law per UAV that may change speed.
    every_one_solved : bool
        Whether the search solved each of them (the screen: from its nearest start and a random one; a
        combination's NLP is not convex, so each is a multi-start local search). When False, the answer is
        the best of the combinations the starts and refinements reached, not proven best over all.
    """

    combinations: int
    every_one_solved: bool


@dataclass(frozen=True)
class Resolution:
    """Result of :func:`deconflict_opt.solve`.

    Attributes
    ----------
    status : Status
    reason : str
    encounter : Encounter
    manoeuvres : tuple of Manoeuvre
        One per UAV, in the encounter's order (unchanged motion for UAVs that hold).
    separations : tuple of PairSeparation
        Per pair, the closest approach with the manoeuvre.
    time_loss : mapping of UAV name to seconds
        Delay in regaining the programme track; 0 in the instantaneous model, which
        has no return leg.
    objective : float
    stats : SolverStats
    alternatives : tuple of Alternative
        Every discrete choice tried, with its objective.
    speed_bounds : tuple of (lo, hi)
        The speed range each UAV was allowed (for :meth:`verify`).
    max_course_change_deg : float
    zone_clearances : tuple of PairSeparation
        Per UAV and keep-out zone (``second`` is the zone's name), the closest approach to its centre.
    offset : mapping of UAV name to metres
        Cross-track offset of the track flown after the exit section (dynamic model; positive right).
    dynamic : bool
        Whether the manoeuvre is the dynamic one (turn rates, braking laws, exit section) rather than
        instantaneous changes at t = 0.
    warm : SolverStart or None
        The answer's solution, multipliers and discrete choice, where a re-plan starts
        (``solve(..., warm_start=res, keep_choice=True)``); None when no NLP answer was found.
    coverage : ChoiceCoverage or None
        How many combinations of discrete choices the dynamic model has and whether every one was solved
        (None for the instantaneous model and for answers without a search).
    """

    status: Status
    reason: str
    encounter: Encounter
    manoeuvres: tuple[Manoeuvre, ...]
    separations: tuple[PairSeparation, ...]
    time_loss: Mapping[str, float]
    objective: float
    stats: SolverStats
    alternatives: tuple[Alternative, ...]
    speed_bounds: tuple[tuple[float, float], ...]
    max_course_change_deg: float
    zone_clearances: tuple[PairSeparation, ...] = ()
    warm: SolverStart | None = field(default=None, repr=False, compare=False)
    offset: Mapping[str, float] = field(default_factory=dict)
    dynamic: bool = False
    coverage: ChoiceCoverage | None = None

    def __post_init__(self) -> None:
        # normalised here, where every solver's answer passes, so that the objects, tables and JSON agree
        object.__setattr__(self, "manoeuvres", tuple(m.holding_speed(u.speed)
                                                     for m, u in zip(self.manoeuvres, self.encounter.uavs)))
        for name in ("time_loss", "offset"):
            object.__setattr__(self, name, {k: _unsigned(v) for k, v in getattr(self, name).items()})

    def manoeuvre(self, uav: str) -> Manoeuvre:
        """The manoeuvre of one UAV, by name."""
        return self.manoeuvres[self.encounter.index(uav)]

    def trajectory(self, t) -> Trajectory:
        """Positions, courses and speeds at times ``t >= 0`` (s).

        Instantaneous manoeuvres take effect at t = 0; dynamic ones are flown by the independent fine
        simulation (:mod:`deconflict_opt.simulation`).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.dynamic:
            states = [f.state(t) for f in self._flights]
            x, y, k, _, v = (np.array([s[j] for s in states]) for j in range(5))
            return Trajectory(t, x, y, np.degrees(k) % 360.0, v)
        k = np.radians([m.course_deg for m in self.manoeuvres])[:, None]
        v = np.array([m.speed for m in self.manoeuvres])[:, None]
        x0 = np.array([u.x for u in self.encounter.uavs])[:, None]
        y0 = np.array([u.y for u in self.encounter.uavs])[:, None]
        ones = np.ones_like(t)[None, :]
        return Trajectory(t, x0 + v * np.sin(k) * t, y0 + v * np.cos(k) * t,
                          np.degrees(k) * ones, v * ones)

    @property
    def _rtol(self) -> float:
        return VERIFY_RTOL_DYNAMIC if self.dynamic else VERIFY_RTOL

    @cached_property
    def _flights(self):
        from .simulation import fly

        return [fly(u, m) for u, m in zip(self.encounter.uavs, self.manoeuvres)]

    @property
    def horizon(self) -> float:
        """Time (s) after which every UAV flies straight (0 for instantaneous manoeuvres)."""
        return max((f.horizon for f in self._flights), default=0.0) if self.dynamic else 0.0

    def verify(self) -> Verification:
        """Fly the manoeuvre by dense time sampling and report the true separations and limits.

        Shares nothing with the optimiser's formulation (which uses collision-cone margins):
        it samples each pair's distance over a window covering its closest approach and
        polishes the smallest sample with a bounded scalar search.
        """
        seps = []
        names = [u.name for u in self.encounter.uavs]
        d_min = self.encounter.d_min
        for a in range(len(names)):
            for b in range(a + 1, len(names)):
                def dist(t, a=a, b=b):
                    tr = self.trajectory(t)
                    return np.hypot(tr.x[b] - tr.x[a], tr.y[b] - tr.y[a])
                d, t = self._closest_sampled(dist, self._window(a, b))
                seps.append(PairSeparation(names[a], names[b], d, t))
        violations = [f"{s.first}-{s.second}: separation {s.distance:.6g} m < d_min {d_min:.6g} m"
                      for s in seps if s.distance < d_min * (1.0 - self._rtol)]
        for zone in self.encounter.zones:
            for i, u in enumerate(self.encounter.uavs):
                def to_centre(s, i=i, zone=zone):
                    tr = self.trajectory(s)
                    return np.hypot(tr.x[i] - zone.x, tr.y[i] - zone.y)
                d, t = self._closest_sampled(to_centre, self._zone_window(i, zone))
                seps.append(PairSeparation(u.name, zone.name, d, t))
                if d < zone.radius * (1.0 - self._rtol):
                    violations.append(f"{u.name}: {d:.6g} m from the centre of keep-out zone {zone.name} "
                                      f"(radius {zone.radius:.6g} m)")
        for m, u, bounds in zip(self.manoeuvres, self.encounter.uavs, self.speed_bounds):
            violations += self._limit_violations(m, u, bounds)
        if self.dynamic:
            violations += self._flown_speed_violations()
        return Verification(not violations, tuple(seps), tuple(violations))

    def _limit_violations(self, m: Manoeuvre, u: UAV, bounds: tuple[float, float]) -> list[str]:
        """The limits one UAV's commands break: what it may do, its speed range, hazard sectors and the
        largest course change."""
        out = []
        if m.course_change_deg != 0.0 and not u.can_turn:
            out.append(f"{m.uav}: turns by {m.course_change_deg:.6g}° but may not turn")
        if m.speed != u.speed and not u.can_change_speed:
            out.append(f"{m.uav}: speed {m.speed:.6g} m/s but may not change speed")
        lo, hi = bounds
        if not lo * (1 - 1e-12) <= m.speed <= hi * (1 + 1e-12):
            out.append(f"{m.uav}: speed {m.speed:.6g} m/s outside [{lo:.6g}, {hi:.6g}]")
        forbidden = self.encounter.forbidden_courses(m.uav)
        if m.course_change_deg != 0.0 and arcs_contain(forbidden, m.course_deg, tol_deg=-1e-9):
            out.append(f"{m.uav}: course {m.course_deg:.6g}° inside a forbidden sector {forbidden}")
        if abs(m.course_change_deg) > self.max_course_change_deg + 1e-9:
            out.append(f"{m.uav}: course change {m.course_change_deg:.6g}° beyond "
                       f"±{self.max_course_change_deg:.6g}°")
        return out

    @staticmethod
    def _closest_sampled(dist, horizon: float) -> tuple[float, float]:
        """Smallest value of ``dist(t)`` on [0, horizon]: dense samples, then a bounded polish."""
        from scipy.optimize import minimize_scalar

        ts = np.linspace(0.0, horizon, VERIFY_SAMPLES)
        ds = dist(ts)
        i = int(np.argmin(ds))
        lo, hi = ts[max(0, i - 1)], ts[min(len(ts) - 1, i + 1)]
        best_t, best_d = ts[i], ds[i]
        if hi > lo:
            r = minimize_scalar(lambda s: float(dist(s)[0]), bounds=(lo, hi), method="bounded",
                                options={"xatol": 1e-9 * max(1.0, hi)})
            if r.fun < best_d:
                best_t, best_d = r.x, r.fun
        return float(best_d), float(best_t)

    def _flown_speed_violations(self) -> list[str]:
        """Speeds outside the vehicle's range anywhere on the flown trajectory."""
        t = np.linspace(0.0, self.horizon + 1.0, VERIFY_SAMPLES)
        speeds = self.trajectory(t).speed
        out = []
        for u, v in zip(self.encounter.uavs, speeds):
            lo, hi = u.vehicle.min_speed, u.vehicle.max_speed
            tol = 1e-9 * max(hi if math.isfinite(hi) else u.speed, 1.0)  # the ODE's rounding, not a violation
            if v.min() < lo - tol or v.max() > hi + tol:
                out.append(f"{u.name}: flown speed between {v.min():.6g} and {v.max():.6g} m/s, outside the "
                           f"vehicle's [{lo:.6g}, {hi:.6g}]")
        return out

    def _state_after(self, i: int, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Position and velocity of UAV i at time t (straight motion from then on)."""
        tr = self.trajectory(t)
        k = math.radians(float(tr.course_deg[i, 0]))
        return (np.array([tr.x[i, 0], tr.y[i, 0]]),
                float(tr.speed[i, 0]) * np.array([math.sin(k), math.cos(k)]))

    @staticmethod
    def _cpa_window(r: np.ndarray, u: np.ndarray) -> float:
        """A time window containing the closest approach of relative position r moving at u."""
        uu = float(u @ u)
        return 2.0 * max(0.0, -float(r @ u) / uu) + 1.0 if uu > 0 else 1.0

    def _zone_window(self, i: int, zone) -> float:
        """A time window containing UAV i's closest approach to a zone centre."""
        t0 = self.horizon
        p, v = self._state_after(i, t0)
        return t0 + self._cpa_window(np.array([zone.x, zone.y]) - p, -v)

    def _window(self, a: int, b: int) -> float:
        """A time window that contains the pair's closest approach (straight lines after the horizon)."""
        t0 = self.horizon
        (pa, va), (pb, vb) = self._state_after(a, t0), self._state_after(b, t0)
        return t0 + self._cpa_window(pb - pa, vb - va)
