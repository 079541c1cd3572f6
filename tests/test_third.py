"""The third UAV: the pair's chosen manoeuvre checked against every other UAV; the whole procedure."""

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from deconflict_opt import UAV, CourseSector, Encounter, InvalidInputError, KeepOutZone, Limits, Status, Vehicle
from deconflict_opt.analytic import (ManoeuvreKind, check_joint_manoeuvre, nearest_safe_courses, nearest_safe_speeds,
                                     resolve_analytic)
from deconflict_opt.angles import wrap_pm180_deg
from deconflict_opt.scenario import load_encounter
from independent import d_min_of

IDEAL = Vehicle.ideal()


def _encounter(third_course):
    return Encounter((UAV("A", 0, 0, 90, 10, IDEAL), UAV("B", 4000, 500, 270, 10, IDEAL),
                      UAV("C", 2000, -2500, third_course, 8, IDEAL)), d_min=500.0)


def test_pair_manoeuvre_checked_against_the_third():
    enc = _encounter(third_course=180)  # C flies away: harmless
    pair = enc.pair("A", "B")
    fix = nearest_safe_courses(pair)
    check = check_joint_manoeuvre(enc, {"A": fix.course1_deg, "B": fix.course2_deg})
    approaches = dict((o, (d, t)) for o, d, t in check.approaches_of("C"))
    assert set(approaches) == {"A", "B"}
    assert check.after.distance[0, 1] == pytest.approx(fix.d_cpa, rel=1e-9)
    assert check.acceptable == all(d >= 500.0 * (1 - 1e-12) for d, _ in approaches.values())
    for name, (d, _) in approaches.items():  # against the first-principles formula
        a, c = enc.uavs[enc.index(name)], enc.uavs[2]
        course = fix.course1_deg if name == "A" else fix.course2_deg
        ref = d_min_of(np.degrees(np.arctan2(c.x - a.x, c.y - a.y)), np.hypot(c.x - a.x, c.y - a.y),
                       course, a.speed, c.course_deg, c.speed)
        assert d == pytest.approx(float(ref), rel=1e-9)


def test_third_uav_can_make_the_pair_manoeuvre_unacceptable():
    # head-on pair; a hovering third UAV sits on A's evasion path 150 s ahead
    a, b = UAV("A", 0, 0, 90, 10, IDEAL), UAV("B", 4000, 0, 270, 10, IDEAL)
    pair_only = Encounter((a, b, UAV("C", 0, -1e5, 0, 0, IDEAL)), d_min=500.0)
    fix = nearest_safe_courses(pair_only.pair("A", "B"))
    k = np.radians(fix.course1_deg)
    c = UAV("C", 1500 * np.sin(k), 1500 * np.cos(k), 0, 0, IDEAL)
    enc = Encounter((a, b, c), d_min=500.0)
    alone = check_joint_manoeuvre(pair_only, {"A": fix.course1_deg, "B": fix.course2_deg})
    check = check_joint_manoeuvre(enc, {"A": fix.course1_deg, "B": fix.course2_deg})
    assert alone.acceptable and not check.acceptable
    to_a = dict((o, d) for o, d, _ in check.approaches_of("C"))["A"]
    assert to_a == pytest.approx(0.0, abs=1e-6)
    assert check.after.dangerous[0, 2] and not check.after.dangerous[0, 1]


def test_unknown_names_are_refused():
    enc = _encounter(0)
    with pytest.raises(InvalidInputError, match="courses_deg"):
        check_joint_manoeuvre(enc, {"Z": 10.0})
    with pytest.raises(InvalidInputError, match="no UAV named"):
        check_joint_manoeuvre(enc).approaches_of("Z")


# ------------------------------------------------------------ the procedure: resolve_analytic

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
FIG7 = load_encounter(EXAMPLES_DIR / "fig7.toml")


def _flown_d_min(enc, res, a=0, b=1):
    """D_min of two UAVs at the returned motions, from first principles (no library code)."""
    u, v = enc.uavs[a], enc.uavs[b]
    m, n = res.motions[a], res.motions[b]
    return float(d_min_of(np.degrees(np.arctan2(v.x - u.x, v.y - u.y)), np.hypot(v.x - u.x, v.y - u.y),
                          m.course_deg, m.speed, n.course_deg, n.speed))


@pytest.mark.parametrize("flags", list(itertools.product((False, True), repeat=4)),
                         ids=lambda f: "turn1={},speed1={},turn2={},speed2={}".format(*f))
def test_each_uav_does_only_what_it_may(flags):
    # Figure 7 is resolvable by any one freedom; a UAV that may not turn keeps its course, one that
    # may not change speed keeps its speed, and one that may do neither (non-cooperative) holds
    turn1, speed1, turn2, speed2 = flags
    enc = replace(FIG7, uavs=(replace(FIG7.uavs[0], can_turn=turn1, can_change_speed=speed1),
                              replace(FIG7.uavs[1], can_turn=turn2, can_change_speed=speed2)))
    res = resolve_analytic(enc)
    for u, m, turn, speed in zip(enc.uavs, res.motions, (turn1, turn2), (speed1, speed2)):
        assert turn or m.course_deg == u.course_deg, (u.name, m)
        assert speed or m.speed == u.speed, (u.name, m)
        assert m.speed <= u.speed  # braking only
    if not any(flags):
        assert res.status is Status.INFEASIBLE and "may turn or change speed" in res.reason
        return
    assert res.status is Status.OPTIMAL and res.joint.acceptable, res.reason
    assert _flown_d_min(enc, res) >= enc.d_min * (1 - 1e-9)
    expected = (ManoeuvreKind.COURSES if turn1 and turn2 else
                ManoeuvreKind.COURSE_SPEED if turn1 or turn2 else ManoeuvreKind.SPEEDS)
    assert res.kind is expected


def test_both_free_is_the_papers_nearest_safe_courses():
    res = resolve_analytic(FIG7)
    best = nearest_safe_courses(FIG7.pair())
    assert res.kind is ManoeuvreKind.COURSES and res.status is Status.OPTIMAL
    assert [m.course_deg for m in res.motions] == [best.course1_deg, best.course2_deg]
    assert res.cost == best.cost and (res.pair.first, res.pair.second) == ("UAV1", "UAV2")


def test_braking_only_figure9():
    enc = load_encounter(EXAMPLES_DIR / "fig9.toml")  # can_turn = false for both
    res = resolve_analytic(enc)
    best = nearest_safe_speeds(enc.pair())
    assert res.status is Status.OPTIMAL and res.kind is ManoeuvreKind.SPEEDS
    assert [(m.course_deg, m.speed) for m in res.motions] == [(90.0, best.speed1), (180.0, best.speed2)]
    assert _flown_d_min(enc, res) == pytest.approx(enc.d_min, rel=1e-9)


@pytest.mark.parametrize("sector", [(50.0, 60.0), (30.0, 60.0), (320.0, 340.0)])
def test_forbidden_sectors_are_kept(sector):
    # each sector covers a course of the unrestricted answer (52.11° for UAV1, 328.63° for UAV2)
    uav = "UAV2" if sector[0] > 180 else "UAV1"
    enc = replace(FIG7, hazards=(CourseSector(uav, *sector),))
    res = resolve_analytic(enc)
    assert res.status is Status.OPTIMAL and _flown_d_min(enc, res) >= enc.d_min * (1 - 1e-9)
    course = res.motions[enc.index(uav)].course_deg
    assert not sector[0] + 1e-6 < course < sector[1] - 1e-6, course


def test_a_uav_that_may_turn_does_not_hold_a_forbidden_course():
    # every course of UAV1 is forbidden: no kind of manoeuvre may leave it on its programme course either
    res = resolve_analytic(replace(FIG7, hazards=(CourseSector("UAV1", 0.0, 360.0),)))
    assert res.status is Status.INFEASIBLE and "forbidden" in res.reason
    assert res.kind is ManoeuvreKind.NONE


def test_largest_course_change_is_a_limit():
    res = resolve_analytic(FIG7, Limits(max_course_change_deg=5.0))
    assert res.status is Status.OPTIMAL and _flown_d_min(FIG7, res) >= FIG7.d_min * (1 - 1e-9)
    for u, m in zip(FIG7.uavs, res.motions):
        assert abs(wrap_pm180_deg(m.course_deg - u.course_deg)) <= 5.0 + 1e-9


def test_an_unacceptable_joint_manoeuvre_is_infeasible():
    # the three-UAV example: the worst pair's manoeuvre leaves UAV1 and UAV2 0.261 mi apart
    enc = load_encounter(EXAMPLES_DIR / "three_uav.toml")
    res = resolve_analytic(enc)
    assert res.status is Status.INFEASIBLE and not res.status.solved and not res.joint.acceptable
    assert (res.pair.first, res.pair.second) == ("UAV1", "UAV3") and res.kind is ManoeuvreKind.COURSES
    assert "UAV1-UAV2" in res.reason and "482.6" in res.reason
    assert res.motions[1].course_deg == enc.uavs[1].course_deg  # the other UAV held: the manoeuvre is shown


def test_a_zone_on_the_evasion_course_is_infeasible():
    # a small zone 3 km out on UAV1's evasion course (52.11°); the programme (45°) passes 370 m from it
    k = np.radians(nearest_safe_courses(FIG7.pair()).course1_deg)
    zone = KeepOutZone("mast", 3000 * np.sin(k), 3000 * np.cos(k), 100.0)
    assert resolve_analytic(FIG7).status is Status.OPTIMAL
    res = resolve_analytic(replace(FIG7, hazards=(zone,)))
    assert res.status is Status.INFEASIBLE and "zone 'mast'" in res.reason and not res.joint.acceptable
    assert [(z.first, z.second) for z in res.joint.zones] == [("UAV1", "mast"), ("UAV2", "mast")]


def test_no_conflict_and_lost_separation():
    apart = replace(FIG7, uavs=(FIG7.uavs[0], replace(FIG7.uavs[1], course_deg=90.0)))
    res = resolve_analytic(apart)
    assert res.status is Status.NO_CONFLICT and res.kind is ManoeuvreKind.NONE and res.joint.acceptable
    close = replace(FIG7, uavs=(FIG7.uavs[0], replace(FIG7.uavs[1], x=100.0, y=0.0)))
    assert resolve_analytic(close).status is Status.LOSS_OF_SEPARATION
