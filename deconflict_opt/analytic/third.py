"""The paper's procedure for several UAVs: the most dangerous pair, then the third UAV.

The pair with the smallest closest approach takes its nearest safe manoeuvre (:mod:`.nearest`),
chosen by what each of its two UAVs may do; then the closest approaches of the third UAV (and of
any other) to both during the divergence, and of every UAV to every keep-out zone, decide whether
the joint manoeuvre is acceptable: it is when every pair stays at least ``d_min`` apart and every
UAV outside every zone. Manoeuvres are instantaneous here, as in the analytic method.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace
from enum import Enum

import numpy as np

from .. import _checks
from ..angles import EMPTY, ArcSet, arcs_complement, arcs_contain, arcs_union
from ..encounter import UAV, Encounter, Pair
from ..errors import InvalidInputError, InvalidTypeError
from ..options import Limits
from ..status import Status
from ..units import KNOT
from .cpa import DisturbanceMatrix, below_separation, closest_approach, disturbance_matrix
from .nearest import (LIMIT_TOL, NearestSafe, nearest_safe_course_speed, nearest_safe_courses,
                      nearest_safe_speeds)

SPEED_PER_DEGREE = 0.1 * KNOT
"""Default metric of a course-and-speed manoeuvre: this speed change (m/s) is worth one degree."""


@dataclass(frozen=True)
class PairApproach:
    """Closest approach of two UAVs (or of a UAV, ``first``, to a keep-out zone, ``second``)."""

    first: str
    second: str
    distance: float
    time: float


@dataclass(frozen=True)
class JointCheck:
    """Situation after a joint manoeuvre.

    Attributes
    ----------
    acceptable : bool
        Every pair keeps ``D_min >= d_min`` and every UAV its distance from every zone's centre.
    after : DisturbanceMatrix
        Pairwise closest approaches with the new courses and speeds.
    zones : tuple of PairApproach
        Closest approach of each UAV (``first``) to each zone's centre (``second``: the zone's name).
    """

    acceptable: bool
    after: DisturbanceMatrix
    zones: tuple[PairApproach, ...] = ()

    def approaches_of(self, name: str) -> tuple[tuple[str, float, float], ...]:
        """``(other, D_min, t_cpa)`` of one UAV (the third) to every other UAV."""
        names = self.after.names
        if name not in names:
            raise InvalidInputError(f"no UAV named {name!r}; have {list(names)}")
        i = names.index(name)
        return tuple((other, float(self.after.distance[i, j]), float(self.after.time[i, j]))
                     for j, other in enumerate(names) if j != i)


def _zone_approaches(encounter: Encounter) -> tuple[PairApproach, ...]:
    """Closest approach of every UAV to every keep-out zone (the zone as a motionless UAV)."""
    out = []
    for z in encounter.zones:
        for u in encounter.uavs:
            cpa = closest_approach(encounter.zone_pair(u.name, z))
            out.append(PairApproach(u.name, z.name, cpa.distance, cpa.time))
    return tuple(out)


def check_joint_manoeuvre(encounter: Encounter, courses_deg: Mapping[str, float] | None = None,
                          speeds: Mapping[str, float] | None = None) -> JointCheck:
    """Closest approaches of all UAVs after some of them take new courses/speeds at t = 0.

    Parameters
    ----------
    encounter : Encounter
        The situation before the manoeuvre.
    courses_deg, speeds : mapping of UAV name to value, optional
        The new courses (deg) and speeds (m/s); UAVs not named hold their programme.
    """
    courses_deg, speeds = dict(courses_deg or {}), dict(speeds or {})
    names = [u.name for u in encounter.uavs]
    for field, values in (("courses_deg", courses_deg), ("speeds", speeds)):
        unknown = sorted(set(values) - set(names))
        if unknown:
            raise InvalidInputError(f"{field}: no UAV named {unknown}; have {names}")
    uavs = tuple(
        replace(u, course_deg=_checks.real(f"courses_deg[{u.name!r}]", courses_deg.get(u.name, u.course_deg)),
                speed=_checks.non_negative(f"speeds[{u.name!r}]", speeds.get(u.name, u.speed)))
        for u in encounter.uavs)
    moved = replace(encounter, uavs=uavs)
    after = disturbance_matrix(moved)
    radius = {z.name: z.radius for z in encounter.zones}
    zones = _zone_approaches(moved)
    inside = any(below_separation(z.distance, radius[z.second]) for z in zones)
    return JointCheck(not bool(after.dangerous.any()) and not inside, after, zones)


# ------------------------------------------------------------ the procedure


class ManoeuvreKind(str, Enum):
    """Which nearest safe point of the most dangerous pair the analytic method flies."""

    COURSES = "courses"
    """Both UAVs turn (:func:`~.nearest.nearest_safe_courses`; cost in degrees)."""
    COURSE_SPEED = "course_speed"
    """One UAV turns, the other brakes or holds (:func:`~.nearest.nearest_safe_course_speed`; cost in
    degrees under the speed-per-degree metric)."""
    SPEEDS = "speeds"
    """Braking only (:func:`~.nearest.nearest_safe_speeds`; cost in m/s)."""
    NONE = "none"
    """No manoeuvre: none is needed, or none of the kinds the pair may fly keeps ``d_min``."""


@dataclass(frozen=True)
class Motion:
    """The course (deg) and speed (m/s) a UAV flies after the instantaneous manoeuvre."""

    uav: str
    course_deg: float
    speed: float


@dataclass(frozen=True)
class AnalyticResolution:
    """The analytic method's answer for an encounter.

    Attributes
    ----------
    status : Status
        ``OPTIMAL`` (the pair's nearest safe manoeuvre, acceptable for every UAV and zone),
        ``NO_CONFLICT``, ``LOSS_OF_SEPARATION``, or ``INFEASIBLE``: no kind of manoeuvre the pair may fly
        keeps ``d_min``, or the one found loses separation elsewhere (the motions are then still that
        manoeuvre, for inspection: not one to fly).
    reason : str
        Why, in words (empty for a plain optimum).
    pair : PairApproach
        The most dangerous pair on the programme: the one that manoeuvres.
    kind : ManoeuvreKind
        The nearest safe point flown.
    cost : float
        Its distance from the programme in the kind's metric (see :class:`ManoeuvreKind`).
    motions : tuple of Motion
        Every UAV's course and speed after the manoeuvre, in the encounter's order.
    joint : JointCheck
        Every pair and zone after it.
    """

    status: Status
    reason: str
    pair: PairApproach
    kind: ManoeuvreKind
    cost: float
    motions: tuple[Motion, ...]
    joint: JointCheck


@dataclass(frozen=True)
class _Freedom:
    """What one UAV of the pair may do: turn (outside its forbidden courses), brake down to ``min_speed``."""

    turn: bool
    min_speed: float
    forbidden: ArcSet


@dataclass(frozen=True)
class _Option:
    """One kind's nearest safe point of the pair, as the courses and speeds of its two UAVs."""

    kind: ManoeuvreKind
    result: NearestSafe
    first: Motion
    second: Motion


def most_dangerous_pair(encounter: Encounter) -> PairApproach:
    """The pair with the smallest closest approach on the programme (the analytic method's pair)."""
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    d = disturbance_matrix(encounter)
    a, b = sorted(int(i) for i in np.unravel_index(int(np.argmin(d.distance)), d.distance.shape))
    return PairApproach(d.names[a], d.names[b], float(d.distance[a, b]), float(d.time[a, b]))


def _freedom(encounter: Encounter, u: UAV, limits: Limits) -> _Freedom:
    """A UAV's restrictions, as the optimiser reads them: its flags, the vehicle's and the limits' lowest
    speed, its hazard sectors and the largest course change (the courses beyond it are forbidden)."""
    lowest = max(u.vehicle.min_speed, limits.min_speed_factor * u.speed) if u.can_change_speed else u.speed
    reach = limits.max_course_change_deg
    beyond = ((u.course_deg + reach, u.course_deg - reach),) if reach < 180.0 else EMPTY
    return _Freedom(u.can_turn, lowest, arcs_union(encounter.forbidden_courses(u.name), beyond))


def _course_speed(pair: Pair, names: tuple[str, str], turner: _Freedom, other: _Freedom, flipped: bool,
                  speed_per_degree: float) -> _Option:
    """The turner (UAV 1 of ``pair``) turns, the other brakes as far as it may (or holds)."""
    r = nearest_safe_course_speed(pair, speed_per_degree, turner.forbidden, min_speed2=other.min_speed)
    turning = Motion(names[0], r.course1_deg, pair.speed1)
    braking = Motion(names[1], pair.course2_deg, float(r.speed2))
    return _Option(ManoeuvreKind.COURSE_SPEED, r, *((braking, turning) if flipped else (turning, braking)))


def _options(pair: Pair, names: tuple[str, str], one: _Freedom, two: _Freedom, speed_per_degree: float
             ) -> list[list[_Option]]:
    """The nearest safe points the pair may fly, by kind in the order tried: courses, one course and one
    speed (either UAV turning), speeds."""
    kinds: list[list[_Option]] = []
    if one.turn and two.turn:
        r = nearest_safe_courses(pair, one.forbidden, two.forbidden)
        kinds.append([_Option(ManoeuvreKind.COURSES, r, Motion(names[0], r.course1_deg, pair.speed1),
                              Motion(names[1], r.course2_deg, pair.speed2))])
    turning = [_course_speed(pair, names, one, two, False, speed_per_degree)] if one.turn else []
    if two.turn:
        turning.append(_course_speed(pair.swapped(), names[::-1], two, one, True, speed_per_degree))
    if turning:
        kinds.append(turning)
    if one.min_speed < pair.speed1 or two.min_speed < pair.speed2:
        r = nearest_safe_speeds(pair, one.min_speed, two.min_speed)
        kinds.append([_Option(ManoeuvreKind.SPEEDS, r, Motion(names[0], pair.course1_deg, float(r.speed1)),
                              Motion(names[1], pair.course2_deg, float(r.speed2)))])
    return kinds


def _objection(option: _Option, one: _Freedom, two: _Freedom) -> str:
    """Why the pair may not fly an option ("" when it may): no safe point of its kind, or a UAV that may
    turn left on a forbidden course (the optimiser keeps such a UAV's course within its allowed windows)."""
    if option.result.status is not Status.OPTIMAL:
        return option.result.reason
    bad = [f"{m.uav} would fly {m.course_deg:.2f}°, a forbidden course" for m, f in
           ((option.first, one), (option.second, two))
           if f.turn and not arcs_contain(arcs_complement(f.forbidden), m.course_deg, LIMIT_TOL)]
    return "; ".join(bad)


def _best(kinds: list[list[_Option]], one: _Freedom, two: _Freedom) -> tuple[_Option | None, str]:
    """The cheapest point the pair may fly of the first kind that has one, or None and why not."""
    why = []
    for options in kinds:
        objections = [_objection(o, one, two) for o in options]
        found = [o for o, no in zip(options, objections) if not no]
        if found:
            return min(found, key=lambda o: o.result.cost), ""
        why += [f"{o.kind.value}: {no}" for o, no in zip(options, objections)]
    return None, "; ".join(why)


def _losses(joint: JointCheck, encounter: Encounter) -> str:
    """The pairs and zones a joint manoeuvre loses separation with, in words."""
    radius = {z.name: z.radius for z in encounter.zones}
    lost = [f"{a}-{b} {d:.6g} m apart at {t:.1f} s" for a, b, d, t in joint.after.conflicts()]
    lost += [f"{z.first} {z.distance:.6g} m from the centre of zone {z.second!r} (radius {radius[z.second]:.6g} m)"
             for z in joint.zones if below_separation(z.distance, radius[z.second])]
    return f"{'; '.join(lost)} (d_min {encounter.d_min:.6g} m)"


def _lost_pairs(encounter: Encounter) -> list[str]:
    """The pairs already within ``d_min`` at t = 0 (no manoeuvre can undo that)."""
    return [f"{a.name}-{b.name}" for i, a in enumerate(encounter.uavs) for b in encounter.uavs[i + 1:]
            if encounter.pair(a.name, b.name).separation_lost]


def _programme(encounter: Encounter) -> tuple[Motion, ...]:
    return tuple(Motion(u.name, u.course_deg, u.speed) for u in encounter.uavs)


def resolve_analytic(encounter: Encounter, limits: Limits | None = None,
                     speed_per_degree: float = SPEED_PER_DEGREE) -> AnalyticResolution:
    """The paper's procedure: the nearest safe manoeuvre of the most dangerous pair, checked against
    every other UAV and zone (instantaneous manoeuvres; the other UAVs hold).

    The pair flies the first kind of manoeuvre that its two UAVs may fly and that keeps ``d_min``:
    both courses (both may turn), one course and the other's speed (one may turn; the other brakes if
    it may, else holds; the cheaper turner when both may), then speeds (braking, a UAV that may not
    change speed holding). What the optimiser honours is honoured: ``can_turn``, ``can_change_speed``
    (a non-cooperative UAV does neither), hazard sectors, the vehicle's lowest speed and ``limits``
    (the largest course change, the lowest speed factor; speeds only decrease here).

    Parameters
    ----------
    encounter : Encounter
        Two or more UAVs.
    limits : Limits, optional
        The manoeuvre limits (default: any course, braking to the vehicle's minimum).
    speed_per_degree : float
        Metric of a course-and-speed manoeuvre, m/s worth one degree.

    Returns
    -------
    AnalyticResolution
        ``INFEASIBLE`` with the reason when no manoeuvre of the pair keeps ``d_min`` or the one found
        loses separation with another UAV or a zone.
    """
    worst = most_dangerous_pair(encounter)
    limits = Limits() if limits is None else limits
    if not isinstance(limits, Limits):
        raise InvalidTypeError(f"limits must be a Limits, got {limits!r}")
    speed_per_degree = _checks.positive("speed_per_degree", speed_per_degree)
    programme = _programme(encounter)

    def answer(status: Status, reason: str, kind: ManoeuvreKind = ManoeuvreKind.NONE, cost: float = 0.0,
               motions: tuple[Motion, ...] = programme) -> AnalyticResolution:
        joint = check_joint_manoeuvre(encounter, {m.uav: m.course_deg for m in motions},
                                      {m.uav: m.speed for m in motions})
        if status is not Status.LOSS_OF_SEPARATION and not joint.acceptable:
            what = "the programme" if kind is ManoeuvreKind.NONE else f"the pair's manoeuvre ({kind.value})"
            status, reason = Status.INFEASIBLE, reason or f"{what} loses separation: {_losses(joint, encounter)}"
        return AnalyticResolution(status, reason, worst, kind, cost, motions, joint)

    lost = _lost_pairs(encounter)
    if lost:
        return answer(Status.LOSS_OF_SEPARATION, f"{', '.join(lost)} already within d_min "
                      f"{encounter.d_min:.6g} m at t = 0: separation already lost")
    if not below_separation(worst.distance, encounter.d_min):
        return answer(Status.NO_CONFLICT, "")
    names = (worst.first, worst.second)
    one, two = (_freedom(encounter, encounter.uavs[encounter.index(n)], limits) for n in names)
    kinds = _options(encounter.pair(*names), names, one, two, speed_per_degree)
    if not kinds:
        return answer(Status.INFEASIBLE, f"neither {names[0]} nor {names[1]} (the most dangerous pair) may "
                      "turn or change speed")
    best, why = _best(kinds, one, two)
    if best is None:
        return answer(Status.INFEASIBLE, f"no manoeuvre that {names[0]}-{names[1]} may fly keeps d_min ({why})")
    moved = {best.first.uav: best.first, best.second.uav: best.second}
    return answer(Status.OPTIMAL, "", best.kind, best.result.cost,
                  tuple(moved.get(m.uav, m) for m in programme))
