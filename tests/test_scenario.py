"""Encounter files: the schema, units, the example files, round trips and errors naming file/field/value."""

import math
import sys
from pathlib import Path

import pytest

from deconflict_opt import UAV, CourseSector, Encounter, InvalidInputError, KeepOutZone, Vehicle
from deconflict_opt.cli import EXAMPLES
from deconflict_opt.scenario import Scenario, dump, load_encounter, load_scenario, parse_scenario, to_toml
from deconflict_opt.units import KNOT, NMI

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
sys.path.insert(0, str(EXAMPLES_DIR))
from generate import column_scenarios  # noqa: E402

FULL = """
[encounter]
name = "full"
description = "every key"
d_min = { value = 500, unit = "m" }
vehicle = "multirotor"

[[uav]]
name = "A"
x = { value = 1, unit = "km" }
y = -200
course_deg = -10
speed = { value = 18, unit = "km/h" }
responsibility = 2.0

[[uav]]
name = "B"
bearing_deg = 90
distance = { value = 1, unit = "NM" }
from = "A"
course_deg = 270
speed = 4
cooperative = false
vehicle = "ideal"

[[uav]]
name = "C"
x = 0
y = 3000
course_deg = 180
speed = { value = 10, unit = "kn" }
can_change_speed = false
[uav.vehicle]
name = "mine"
[uav.vehicle.parameters]
min_speed = { value = 0, unit = "m/s", source = "test" }
max_speed = { value = 12, unit = "m/s", source = "test" }
max_turn_rate = { value = 10, unit = "deg/s", source = "test" }
turn_lag = { value = 0.5, unit = "s", source = "test" }
max_accel = { value = 2, unit = "m/s^2", source = "test" }

[[sector]]
uav = "A"
from_deg = 90
to_deg = 180

[[zone]]
name = "tower"
x = { value = 2, unit = "km" }
y = 0
radius = { value = 300, unit = "m" }

[weights]
time = 0.001

[limits]
max_course_change_deg = 60
"""


def test_every_key_is_read_in_si_units():
    s = parse_scenario(FULL, "full.toml")
    enc = s.encounter
    a, b, c = enc.uavs
    assert (a.x, a.y, a.course_deg, a.speed) == (1000.0, -200.0, 350.0, 5.0)
    assert a.vehicle == Vehicle.load("multirotor")
    assert math.isclose(b.x, 1000.0 + NMI) and math.isclose(b.y, -200.0, abs_tol=1e-9)
    assert b.vehicle == Vehicle.ideal() and not b.can_turn and not b.can_change_speed
    assert c.speed == 10 * KNOT and c.can_turn and not c.can_change_speed
    assert (c.vehicle.name, c.vehicle.max_speed, c.vehicle.turn_lag, c.vehicle.braking) == ("mine", 12.0, 0.5, None)
    assert enc.d_min == 500.0
    assert enc.hazards == (CourseSector("A", 90, 180), KeepOutZone("tower", 2000.0, 0.0, 300.0))
    assert dict(s.weights.responsibility) == {"A": 2.0} and s.weights.time == 0.001
    assert s.limits.max_course_change_deg == 60.0


def test_round_trip_is_exact():
    s = parse_scenario(FULL, "full.toml")
    assert parse_scenario(to_toml(s), "again.toml") == s


def test_dump_and_load(tmp_path):
    s = parse_scenario(FULL, "full.toml")
    dump(s, tmp_path / "x.toml")
    assert load_scenario(tmp_path / "x.toml") == s
    assert load_encounter(tmp_path / "x.toml") == s.encounter


@pytest.mark.parametrize("name", ["fig7", "fig8", "fig9"])
def test_figure_files_are_the_papers_pairs(name):
    ours, paper = load_encounter(EXAMPLES_DIR / f"{name}.toml").pair(), EXAMPLES[name][1]
    for field in ("distance", "course1_deg", "speed1", "course2_deg", "speed2", "d_min"):
        assert math.isclose(getattr(ours, field), getattr(paper, field), rel_tol=1e-12), field
    assert math.isclose(ours.bearing_deg, paper.bearing_deg, rel_tol=1e-12)


def test_column_files_are_the_campaigns_encounters():
    # the files are generated from validation.column; stale files fail here
    for stem, scenario in column_scenarios().items():
        assert load_scenario(EXAMPLES_DIR / f"{stem}.toml") == scenario


def test_three_uav_example_needs_all_three():
    from deconflict_opt.analytic import nearest_safe_courses
    from deconflict_opt.analytic.third import check_joint_manoeuvre

    enc = load_encounter(EXAMPLES_DIR / "three_uav.toml")
    assert [u.name for u in enc.uavs] == ["UAV1", "UAV2", "UAV3"]
    best = nearest_safe_courses(enc.pair(0, 1))  # the pair's own answer, blind to UAV3
    assert not check_joint_manoeuvre(enc, {"UAV1": best.course1_deg, "UAV2": best.course2_deg}).acceptable


def _edit(old: str, new: str) -> str:
    assert old in FULL
    return FULL.replace(old, new, 1)


@pytest.mark.parametrize("text, field, value", [
    (_edit('unit = "km/h"', 'unit = "furlong/fortnight"'), "uav[0].speed.unit", "furlong/fortnight"),
    (_edit("responsibility = 2.0", "responsibilty = 2.0"), "uav[0]", "responsibilty"),
    (_edit("course_deg = 270", 'course_deg = "west"'), "uav[1].course_deg", "west"),
    (_edit("course_deg = 270", "course_deg = nan"), "uav[1].course_deg", "nan"),
    (_edit("course_deg = 270", f"course_deg = {10 ** 400}"), "uav[1].course_deg", "1e+400 (an int)"),  # beyond floats
    (_edit("d_min = { value = 500,", f"d_min = {{ value = 5{'0' * 400},"), "encounter.d_min.value", "5e+400"),
    (_edit('from = "A"', 'from = "Z"'), "uav[1].from", "Z"),
    (_edit('vehicle = "multirotor"', 'vehicle = "jumbo"'), "encounter.vehicle", "jumbo"),
    (_edit("can_change_speed = false", 'can_change_speed = "no"'), "uav[2].can_change_speed", "no"),
    (_edit("cooperative = false", "cooperative = false\ncan_turn = true"), "uav[1]", "can_turn"),
    (_edit('value = 10, unit = "kn"', 'value = 40, unit = "kn"'), "uav[2]", "'value': 40"),  # beyond its vehicle
    (_edit('uav = "A"', 'uav = "Q"'), "encounter", "Q"),
    (_edit("radius = { value = 300, unit = \"m\" }", "radius = -3"), "zone[0]", "-3"),
    (_edit("max_course_change_deg = 60", "max_course_change_deg = 200"), "limits", "200"),
    (_edit("time = 0.001", "tim = 0.001"), "weights", "tim"),
    (_edit("d_min = { value = 500, unit = \"m\" }", "d_min = 0"), "encounter", "0"),
    (_edit('max_speed = { value = 12, unit = "m/s", source = "test" }', 'max_speed = { value = 12, unit = "m/s" }'),
     "uav[2].vehicle", "max_speed"),
    (_edit("[[zone]]", "[[zones]]"), "(top level)", "zones"),
    (_edit('name = "mine"', "name = 3"), "uav[2].vehicle: vehicle.name", "3"),
    (_edit("turn_lag = { value = 0.5,", "turn_lag = { value = -0.5,"), "uav[2].vehicle", "-0.5"),
    (_edit("responsibility = 2.0", "responsibility = -2.0"), "uav[0].responsibility", "-2.0"),
    ("[encounter\n", "malformed TOML", ""),
])
def test_errors_name_the_file_the_field_and_the_value(text, field, value):
    with pytest.raises(InvalidInputError) as exc:
        parse_scenario(text, "bad.toml")
    message = str(exc.value)
    assert message.startswith("bad.toml: ") and field in message and value in message, message
    assert message.count("bad.toml") == 1, message


def test_missing_file_names_it(tmp_path):
    with pytest.raises(InvalidInputError, match="nowhere.toml"):
        load_encounter(tmp_path / "nowhere.toml")


def test_position_needs_one_form():
    for old, new in (("x = 0\ny = 3000", "x = 0"), ("x = 0\ny = 3000", "x = 0\ny = 1\nbearing_deg = 3"),
                     ("x = 0\ny = 3000", "")):
        with pytest.raises(InvalidInputError, match=r"uav\[2\]"):
            parse_scenario(_edit(old, new), "bad.toml")


def test_scenario_checks_its_parts():
    enc = Encounter((UAV("a", 0, 0, 0, 1, Vehicle.ideal()), UAV("b", 0, 10, 180, 1, Vehicle.ideal())), 1.0)
    with pytest.raises(TypeError):
        Scenario("x", "", encounter="not an encounter")
    assert Scenario("x", "", enc).weights.course == 1.0


@pytest.mark.parametrize("name", ['""', "3"])
def test_a_bad_uav_name_is_reported_against_the_name(name):
    # an empty name was reported against the whole entry, with its speed as the value in the file
    with pytest.raises(InvalidInputError) as exc:
        parse_scenario(_edit('name = "B"', f"name = {name}"), "bad.toml")
    message = str(exc.value)
    assert message.startswith("bad.toml: uav[1].name: ") and name.strip('"') in message, message
    assert "speed" not in message, message
