"""The Resolution's independent check (``verify``) and the values it reports."""

import math

from deconflict_opt import CourseSector, Encounter, Pair, Status, Vehicle
from deconflict_opt.resolution import Manoeuvre, Resolution, SolverStats
from deconflict_opt.units import KNOT, NMI

IDEAL = Vehicle.ideal()
FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)


def _held(enc: Encounter, changes: dict[str, float], max_change_deg: float = 180.0) -> Resolution:
    """A hand-made instantaneous Resolution: the named UAVs turn by the given degrees, the others hold."""
    manoeuvres = tuple(Manoeuvre(u.name, (u.course_deg + changes.get(u.name, 0.0)) % 360.0, u.speed, 0.0, 0.0,
                                 "none", math.inf, changes.get(u.name, 0.0)) for u in enc.uavs)
    return Resolution(Status.OPTIMAL, "", enc, manoeuvres, (), {u.name: 0.0 for u in enc.uavs}, 0.0,
                      SolverStats("ipopt", 0, 0.0, 0.0, 0), (), tuple((u.speed, u.speed) for u in enc.uavs),
                      max_change_deg)


def test_verify_checks_the_course_change_limit_of_every_uav():
    # the first UAV turns beyond the limit; only the last one used to be checked
    check = _held(Encounter.from_pair(FIG7, IDEAL), {"UAV1": 80.0}, max_change_deg=30.0).verify()
    assert not check.ok
    assert any(v.startswith("UAV1: course change 80°") for v in check.violations), check.violations


def test_verify_checks_the_forbidden_sectors_of_every_uav():
    enc = Encounter.from_pair(FIG7, IDEAL, hazards=(CourseSector("UAV1", 100.0, 140.0),))
    check = _held(enc, {"UAV1": 80.0}).verify()  # 45° + 80° = 125°: inside UAV1's sector
    assert not check.ok
    assert any(v.startswith("UAV1: course 125° inside a forbidden sector") for v in check.violations), \
        check.violations


def test_verify_accepts_turns_within_the_limits():
    enc = Encounter.from_pair(FIG7, IDEAL, hazards=(CourseSector("UAV1", 100.0, 140.0),))
    check = _held(enc, {"UAV1": 20.0, "UAV2": -20.0}, max_change_deg=30.0).verify()
    assert not [v for v in check.violations if "course" in v], check.violations
