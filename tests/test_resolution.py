"""The Resolution's independent check (``verify``) and the values it reports."""

import dataclasses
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
    return Resolution(status=Status.OPTIMAL, reason="", encounter=enc, manoeuvres=manoeuvres, separations=(),
                      time_loss={u.name: 0.0 for u in enc.uavs}, objective=0.0,
                      stats=SolverStats("ipopt", 0, 0.0, 0.0, 0), alternatives=(),
                      speed_bounds=tuple((u.speed, u.speed) for u in enc.uavs), max_course_change_deg=max_change_deg)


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


def test_a_manoeuvre_has_no_negative_zero():
    m = Manoeuvre("UAV1", -0.0, -0.0, -0.0, -0.0, "none", math.inf, -0.0)
    for value in (m.course_deg, m.speed, m.turn_onset, m.brake_onset, m.course_change_deg):
        assert value == 0.0 and math.copysign(1.0, value) == 1.0
    assert m.return_time == math.inf


def test_a_speed_that_does_not_change_has_no_braking_mode():
    enc = Encounter.from_pair(FIG7, IDEAL)
    held = _held(enc, {})
    braked = (Manoeuvre("UAV1", 45.0, 5.0, 0.0, 2.0, "active", 300.0, 0.0),  # brakes: kept as it is
              Manoeuvre("UAV2", 315.0, enc.uavs[1].speed, 0.0, 9.3, "active", 300.0, 0.0))  # at its programme speed
    res = dataclasses.replace(held, manoeuvres=braked, time_loss={"UAV1": 12.0, "UAV2": -0.0},
                              offset={"UAV1": -0.0, "UAV2": -0.0})
    assert res.manoeuvres[0] == braked[0]
    assert (res.manoeuvres[1].braking, res.manoeuvres[1].brake_onset) == ("none", 0.0)
    assert res.manoeuvre("UAV2") == dataclasses.replace(braked[1], braking="none", brake_onset=0.0)
    for value in (*res.time_loss.values(), *res.offset.values()):
        assert math.copysign(1.0, value) == 1.0
