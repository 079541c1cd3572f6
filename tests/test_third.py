"""The third UAV: the pair's chosen manoeuvre checked against every other UAV."""

import numpy as np
import pytest

from deconflict_opt import UAV, Encounter, InvalidInputError, Vehicle
from deconflict_opt.analytic import check_joint_manoeuvre, nearest_safe_courses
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
