"""Checking a chosen manoeuvre against every other UAV (the paper's third UAV).

After the pair's manoeuvre is chosen, the closest approaches of the third UAV
(and of any other) to both during the divergence decide whether the joint
manoeuvre is acceptable: it is when every pair stays at least ``d_min`` apart.
Manoeuvres are instantaneous here, as in the analytic method.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, replace

from .. import _checks
from ..encounter import Encounter
from ..errors import InvalidInputError
from .cpa import DisturbanceMatrix, disturbance_matrix


@dataclass(frozen=True)
class JointCheck:
    """Situation after a joint manoeuvre.

    Attributes
    ----------
    acceptable : bool
        Every pair keeps ``D_min >= d_min``.
    after : DisturbanceMatrix
        Pairwise closest approaches with the new courses and speeds.
    """

    acceptable: bool
    after: DisturbanceMatrix

    def approaches_of(self, name: str) -> tuple[tuple[str, float, float], ...]:
        """``(other, D_min, t_cpa)`` of one UAV (the third) to every other UAV."""
        names = self.after.names
        if name not in names:
            raise InvalidInputError(f"no UAV named {name!r}; have {list(names)}")
        i = names.index(name)
        return tuple((other, float(self.after.distance[i, j]), float(self.after.time[i, j]))
                     for j, other in enumerate(names) if j != i)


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
    after = disturbance_matrix(replace(encounter, uavs=uavs))
    return JointCheck(not bool(after.dangerous.any()), after)
