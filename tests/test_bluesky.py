"""BlueSky scenario files: reading CRE lines as an encounter, writing a resolution, round trips, malformed
lines, and (with the optional bluesky-simulator package) the exported scenario flown in BlueSky."""

import math
from pathlib import Path

import pytest

from deconflict_opt import UAV, Encounter, InvalidInputError, Vehicle
from deconflict_opt.bluesky import (FOOT, format_time, load_scn, manoeuvre_commands, parse_scn, scn_lines, to_scn,
                                    write_scn)
from deconflict_opt.geography import GeoPoint, LocalFrame
from deconflict_opt.resolution import Manoeuvre
from deconflict_opt.scenario import load_scenario
from deconflict_opt.units import KNOT

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
FRAME = LocalFrame(GeoPoint(52.0, 4.36, 120.0))


def _encounter() -> Encounter:
    ideal = Vehicle.ideal()
    return Encounter((UAV("UAV1", -150.0, 0.0, 45.0, 15 * KNOT, ideal),
                      UAV("UAV2", 150.0, 0.0, 315.0, 20 * KNOT, ideal),
                      UAV("uav-3", 1234.5678, -987.654321, 190.123456789, 7.3, ideal),
                      UAV("HOVER", 20.0, 2500.0, 0.0, 0.0, ideal)), 50.0)


def test_round_trip_keeps_positions_courses_and_speeds():
    enc = _encounter()
    back = parse_scn(to_scn(enc, FRAME), enc.d_min, origin=FRAME.origin)
    assert back.frame == FRAME and back.encounter.names == enc.names
    for u, v in zip(enc.uavs, back.encounter.uavs):
        assert math.hypot(u.x - v.x, u.y - v.y) < 1e-6, u.name
        assert v.course_deg == pytest.approx(u.course_deg, abs=1e-9) and v.speed == pytest.approx(u.speed, abs=1e-9)


def test_the_default_origin_is_the_first_aircraft():
    enc = _encounter()
    back = parse_scn(to_scn(enc, FRAME), enc.d_min).encounter
    first = FRAME.to_geodetic(enc.uavs[0].x, enc.uavs[0].y)
    assert (back.uavs[0].x, back.uavs[0].y) == pytest.approx((0.0, 0.0), abs=1e-6)
    for u, v in zip(enc.uavs, back.uavs):  # another tangent plane: the same to its curvature (mm over km)
        expected = LocalFrame(first).to_local(FRAME.to_geodetic(u.x, u.y))
        assert (v.x, v.y) == pytest.approx((expected.east, expected.north), abs=1e-6)
        d = math.hypot(u.x - enc.uavs[0].x, u.y - enc.uavs[0].y)
        assert math.hypot(v.x - (u.x - enc.uavs[0].x), v.y - (u.y - enc.uavs[0].y)) <= d ** 2 / 6.371e6


def test_reading_a_hand_written_scenario(tmp_path):
    text = """# two drones
00:00:00.00>ASAS ON
00:00:00.00>CRE DR1 M600 52.0 4.36 90T FL4 30   # a comment
00:00:00.00>CRE DR2, M600, 52.0, 4.37, 270, 400, \\
   25.5
00:00:10.00>HDG DR1,120
"""
    (tmp_path / "pair.scn").write_text(text, encoding="utf-8")
    scenario = load_scn(tmp_path / "pair.scn", 100.0)
    a, b = scenario.encounter.uavs
    assert scenario.name == "pair" and scenario.encounter.d_min == 100.0
    assert scenario.frame.origin == GeoPoint(52.0, 4.36, 400 * FOOT)
    assert (a.x, a.y, a.course_deg, a.speed) == (0.0, 0.0, 90.0, 30 * KNOT)
    assert b.course_deg == 270.0 and b.speed == 25.5 * KNOT and b.x == pytest.approx(686.8, abs=0.1)
    assert "ASAS ×1" in scenario.description and "HDG ×1" in scenario.description


def test_scn_lines_numbers_and_splits():
    lines = scn_lines("\n# x\n0:1:2.5>hdg A,90\n00:00:00.00>CRE a,,b\n")
    assert [(ln.number, ln.time, ln.command, ln.args) for ln in lines] == [
        (3, 62.5, "HDG", ("A", "90")), (4, 0.0, "CRE", ("a", "", "b"))]


CRE = "00:00:00.00>CRE B,M600,52.001,4.36,180,400,20"


@pytest.mark.parametrize("line, where", [
    ("CRE A,M600,52,4.36,90,400,20", "line 1: expected 'HH:MM:SS.hh>COMMAND args'"),
    ("00:00>CRE A,M600,52,4.36,90,400,20", "line 1: timestamp: expected HH:MM:SS.hh, got '00:00'"),
    ("00:61:00.00>CRE A,M600,52,4.36,90,400,20", "line 1: timestamp"),
    ("00:00:00.00>", "line 1: no command"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400", "line 1: CRE needs the 7 fields acid,type,lat,lon,hdg,alt,spd, got 6"),
    ("00:00:00.00>CRE A,M600,95,4.36,90,400,20", "line 1: CRE lat: lat must be within [-90, 90] degrees, got 95.0"),
    ("00:00:00.00>CRE A,M600,N52'00'00,4.36,90,400,20", "line 1: CRE lat: expected decimal degrees"),
    ("00:00:00.00>CRE A,M600,52,181,90,400,20", "line 1: CRE lon: lon must be within [-180, 180]"),
    ("00:00:00.00>CRE A,M600,52,4.36,nan,400,20", "line 1: CRE hdg: must be finite, got 'nan'"),
    ("00:00:00.00>CRE A,M600,52,4.36,90M,400,20", "line 1: CRE hdg: magnetic headings are not read"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,FLx,20", "line 1: CRE alt: expected FL and a number, got 'x'"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400,M0.5", "line 1: CRE spd: Mach numbers are not read"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400,0.5", "line 1: CRE spd: Mach numbers are not read"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400,-3", "line 1: CRE spd: must be >= 0 kn, got '-3'"),
    ("00:00:00.00>CRE A,M600,52,4.36,,400,20", "line 1: CRE hdg: empty"),
    ("00:00:00.00>CRE A;1,M600,52,4.36,90,400,20", "line 1: CRE acid: letters, digits"),
    ("00:00:10.00>CRE A,M600,52,4.36,90,400,20", "line 1: CRE A at 00:00:10.00: an encounter is the aircraft created"),
    ("00:00:00.00>CRE b,M600,52,4.36,90,400,20", "line 2: CRE acid: 'b' was created on line 1 already"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400,40", "line 1: CRE A: UAV 'A': speed 20.57777777777778 m/s is outside the range"),
    ("00:00:00.00>CRE A,M600,52,4.36,90,400,20 \\", "line 2: the file ends inside a continued line"),
])
def test_malformed_lines_name_the_line_and_the_field(line, where):
    text = f"{CRE}\n{line}\n" if "line 2" in where or line.endswith("\\") else f"{line}\n{CRE}\n"
    with pytest.raises(InvalidInputError) as exc:
        parse_scn(text, 50.0, "bad.scn", vehicle=Vehicle.load("multirotor"))
    message = str(exc.value)
    assert message.startswith("bad.scn: ") and where in message, message


def test_one_aircraft_is_no_encounter():
    with pytest.raises(InvalidInputError, match="at least 2 aircraft .* got 1"):
        parse_scn(CRE, 50.0)


@pytest.mark.parametrize("d_min", [0.0, -1.0, math.nan])
def test_d_min_is_checked(d_min):
    with pytest.raises(InvalidInputError, match="d_min"):
        parse_scn(CRE, d_min)


def test_manoeuvres_are_timed_hdg_and_spd_commands():
    enc = _encounter()
    u1, u2, u3, u4 = enc.uavs
    manoeuvres = [Manoeuvre("UAV1", 60.0, u1.speed, 3.25, 0.0, "none", 40.5, 15.0),
                  Manoeuvre("UAV2", 315.0, 9.0, 0.0, 5.0, "active", 41.0, 0.0),
                  Manoeuvre("uav-3", u3.course_deg + 1e-4, u3.speed, 0.0, 0.0, "none", math.inf, 1e-4),  # holds
                  Manoeuvre("HOVER", 350.0, 2.0, 0.0, 0.0, "instant", math.inf, -10.0)]
    commands = [(c.time, c.text) for c in manoeuvre_commands(enc, manoeuvres)]
    assert commands == [(0.0, "HDG HOVER,350"), (0.0, f"SPD HOVER,{2.0 / KNOT:.10f}".rstrip("0")),
                        (3.25, "HDG UAV1,60"), (5.0, f"SPD UAV2,{9.0 / KNOT:.10f}".rstrip("0")),
                        (40.5, "HDG UAV1,45"), (41.0, "SPD UAV2,20")]
    text = to_scn(enc, FRAME, manoeuvres, title="test")
    assert "00:00:03.25>HDG UAV1,60\n" in text and "00:00:40.50>HDG UAV1,45\n" in text
    assert text.index(">CRE HOVER") < text.index(">HDG HOVER")


def test_one_manoeuvre_per_uav_in_order():
    enc = _encounter()
    m = Manoeuvre("UAV2", 315.0, 9.0, 0.0, 5.0, "active", 41.0, 0.0)
    with pytest.raises(InvalidInputError, match="one per UAV"):
        manoeuvre_commands(enc, [m])
    with pytest.raises(InvalidInputError, match="the Manoeuvre of 'UAV1'"):
        manoeuvre_commands(enc, [m] * 4)


@pytest.mark.parametrize("names, speed, message", [
    (("UAV 1", "UAV2"), 5.0, "a BlueSky callsign takes letters"),
    (("ab", "AB"), 5.0, "the same BlueSky callsign"),
    (("A", "B"), 0.5 * KNOT, "BlueSky reads as a Mach number"),
])
def test_what_bluesky_cannot_take_is_refused(names, speed, message):
    enc = Encounter((UAV(names[0], 0, 0, 0, speed, Vehicle.ideal()), UAV(names[1], 0, 100, 180, 5, Vehicle.ideal())),
                    10.0)
    with pytest.raises(InvalidInputError, match=message):
        to_scn(enc, FRAME)


@pytest.mark.parametrize("t, text", [(0.0, "00:00:00.00"), (62.5, "00:01:02.50"), (3599.996, "01:00:00.00"),
                                     (90061.234, "25:01:01.23")])
def test_format_time(t, text):
    assert format_time(t) == text


def test_write_scn_refuses_an_unwritable_path(tmp_path):
    with pytest.raises(InvalidInputError, match="cannot write the BlueSky scenario"):
        write_scn(tmp_path / "missing" / "x.scn", _encounter(), FRAME)


# ------------------------------------------------------------------ BlueSky itself (optional)

def _bluesky():
    """BlueSky the simulator (its package is bluesky-simulator: another project's is imported as bluesky too)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        version("bluesky-simulator")
    except PackageNotFoundError:
        pytest.skip("the optional bluesky-simulator package is not installed")
    return pytest.importorskip("bluesky")


def _fly_in_bluesky(path: Path, frame: LocalFrame, seconds: float) -> float:
    """The smallest horizontal distance (m) between BlueSky's first two aircraft over ``seconds`` of
    simulated time, the scenario run headless (BlueSky's files in the scenario's folder)."""
    bs = _bluesky()
    bs.init(mode="sim", detached=True, workdir=str(path.parent))
    bs.stack.stack(f"IC {path}")
    smallest = math.inf
    for _ in range(100000):
        bs.sim.step()
        if bs.traf.ntraf >= 2:
            points = [GeoPoint(float(bs.traf.lat[i]), float(bs.traf.lon[i]), float(bs.traf.alt[i])) for i in (0, 1)]
            smallest = min(smallest, frame.distance(*points))
        if bs.sim.simt >= seconds:
            return smallest
    raise AssertionError("BlueSky did not reach the end of the run")


def test_bluesky_flies_the_exported_resolution(tmp_path):
    _bluesky()
    from deconflict_opt import solve
    from deconflict_opt.analytic import closest_approach

    scenario = load_scenario(EXAMPLES_DIR / "delft_pair.toml")
    res = solve(scenario.encounter, weights=scenario.weights, limits=scenario.limits)
    path = write_scn(tmp_path / "delft_pair.scn", scenario.encounter, scenario.frame, res.manoeuvres)
    flown = _fly_in_bluesky(path, scenario.frame, 60.0)
    unresolved = closest_approach(scenario.encounter.pair()).distance
    # BlueSky's own turn and speed dynamics (its M600 model), not the plan's instantaneous changes
    assert flown > 0.9 * scenario.encounter.d_min and flown > unresolved, (flown, unresolved)
