"""Geography: WGS84 points, the local east-north frame (pymap3d) and encounter files placed by latitude and longitude."""

import math
from pathlib import Path

import pytest

from deconflict_opt import InvalidInputError
from deconflict_opt.geography import GeoPoint, LocalFrame
from deconflict_opt.scenario import load_scenario, parse_scenario, to_toml

EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"
WGS84_A = 6378137.0
"""The WGS84 ellipsoid's semi-major axis (m)."""


@pytest.mark.parametrize("field, args, value", [
    ("lat_deg", (91.0, 0.0), "91.0"), ("lat_deg", (-90.5, 0.0), "-90.5"), ("lon_deg", (0.0, 181.0), "181.0"),
    ("lat_deg", (math.nan, 0.0), "nan"), ("lon_deg", (0.0, math.inf), "inf"), ("alt_m", (0.0, 0.0, math.nan), "nan"),
])
def test_a_bad_point_names_the_field_and_the_value(field, args, value):
    with pytest.raises(InvalidInputError) as exc:
        GeoPoint(*args)
    assert f"GeoPoint.{field}" in str(exc.value) and value in str(exc.value), str(exc.value)


def test_the_poles_and_the_antimeridian_are_points():
    assert GeoPoint(90.0, 180.0).lat_deg == 90.0 and GeoPoint(-90.0, -180.0).lon_deg == -180.0


def test_east_on_the_equator_is_the_arc_of_longitude():
    # on the equator at height 0 the tangent plane's east is a sin(Δλ): independent of pymap3d
    frame = LocalFrame(GeoPoint(0.0, 0.0))
    local = frame.to_local(GeoPoint(0.0, 0.01))
    assert local.east == pytest.approx(WGS84_A * math.sin(math.radians(0.01)), abs=1e-6)
    assert abs(local.north) < 1e-9


def test_north_is_north_and_east_is_east():
    frame = LocalFrame(GeoPoint(52.0, 4.36, 120.0))
    north = frame.to_local(GeoPoint(52.001, 4.36, 120.0))
    east = frame.to_local(GeoPoint(52.0, 4.361, 120.0))
    assert north.north == pytest.approx(111.26, abs=0.05) and abs(north.east) < 1e-6  # 0.001° of latitude at 52°N
    assert east.east == pytest.approx(68.6, abs=0.1) and abs(east.north) < 0.001


@pytest.mark.parametrize("origin", [GeoPoint(52.0, 4.36, 120.0), GeoPoint(-33.9, 151.2), GeoPoint(0.0, 179.99),
                                    GeoPoint(89.9, 10.0, 30.0)])
@pytest.mark.parametrize("east, north", [(0.0, 0.0), (150.0, -40.0), (-5000.0, 3000.0), (40000.0, 70000.0)])
def test_to_geodetic_inverts_to_local(origin, east, north):
    frame = LocalFrame(origin)
    point = frame.to_geodetic(east, north)
    assert point.alt_m == origin.alt_m and -180.0 <= point.lon_deg <= 180.0
    back = frame.to_local(point)
    assert back.east == pytest.approx(east, abs=1e-6) and back.north == pytest.approx(north, abs=1e-6)


def test_a_point_at_another_altitude_keeps_its_east_and_north():
    frame = LocalFrame(GeoPoint(52.0, 4.36, 0.0))
    high = frame.to_geodetic(2000.0, 1000.0, alt_m=500.0)
    assert high.alt_m == 500.0
    local = frame.to_local(high)
    assert (local.east, local.north) == pytest.approx((2000.0, 1000.0), abs=1e-6)


def test_distance_in_the_frame():
    frame = LocalFrame(GeoPoint(52.0, 4.36))
    a, b = frame.to_geodetic(0.0, 0.0), frame.to_geodetic(300.0, 400.0)
    assert frame.distance(a, b) == pytest.approx(500.0, abs=1e-6)


# ------------------------------------------------------------------ encounter files

GEO = """
[encounter]
d_min = 50

[[uav]]
name = "A"
lat_deg = 52.0
lon_deg = 4.36
course_deg = 90
speed = 10

[[uav]]
name = "B"
lat_deg = 52.0
lon_deg = 4.365
course_deg = 270
speed = 10
"""


def test_the_default_origin_is_the_first_uav():
    scenario = parse_scenario(GEO)
    a, b = scenario.encounter.uavs
    assert scenario.frame == LocalFrame(GeoPoint(52.0, 4.36, 0.0))
    assert (a.x, a.y) == (0.0, 0.0)
    expected = scenario.frame.to_local(GeoPoint(52.0, 4.365))
    assert (b.x, b.y) == (expected.east, expected.north) and b.x == pytest.approx(343.39, abs=0.01)  # N(φ) cos φ Δλ


def test_an_origin_table_sets_the_plane():
    scenario = parse_scenario(GEO.replace("d_min = 50", "d_min = 50\n[origin]\nlat_deg = 52.0\nlon_deg = 4.3625\n"
                                                       "alt_m = 120"))
    a, b = scenario.encounter.uavs
    assert scenario.frame.origin == GeoPoint(52.0, 4.3625, 120.0)
    assert a.x == pytest.approx(-b.x, abs=1e-6) and a.x < 0.0


def test_x_y_and_bearings_mix_with_geography_across_uavs():
    text = GEO + '\n[[uav]]\nname = "C"\nbearing_deg = 0\ndistance = 100\nfrom = "B"\ncourse_deg = 180\nspeed = 5\n' \
                 '\n[[uav]]\nname = "D"\nx = 10\ny = 20\ncourse_deg = 0\nspeed = 5\n' \
                 '\n[[zone]]\nname = "mast"\nlat_deg = 52.001\nlon_deg = 4.3625\nradius = 20\n'
    scenario = parse_scenario(text)
    b, c, d = scenario.encounter.uavs[1:]
    assert (c.x, c.y) == pytest.approx((b.x, b.y + 100.0)) and (d.x, d.y) == (10.0, 20.0)
    zone = scenario.encounter.zones[0]
    assert zone.y == pytest.approx(111.26, abs=0.05)


def test_the_example_file_is_figure_7_at_uav_scale():
    scenario = load_scenario(EXAMPLES_DIR / "delft_pair.toml")
    a, b = scenario.encounter.uavs
    assert (a.x, b.x) == pytest.approx((-150.0, 150.0), abs=1e-6) and abs(a.y) < 1e-6 and abs(b.y) < 1e-6


def test_to_toml_keeps_the_geography():
    for scenario in (parse_scenario(GEO), load_scenario(EXAMPLES_DIR / "delft_pair.toml")):
        again = parse_scenario(to_toml(scenario))
        assert again == scenario and again.frame == scenario.frame


def test_without_geography_there_is_no_frame():
    assert load_scenario(EXAMPLES_DIR / "fig7.toml").frame is None


@pytest.mark.parametrize("old, new, field, value", [
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = 91\nlon_deg = 4.365", "uav[1].lat_deg", "91"),
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = 52.0\nlon_deg = 400", "uav[1].lon_deg", "400"),
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = nan\nlon_deg = 4.365", "uav[1].lat_deg", "nan"),
    ("lat_deg = 52.0\nlon_deg = 4.365", 'lat_deg = "52N"\nlon_deg = 4.365', "uav[1].lat_deg", "52N"),
    ("lat_deg = 52.0\nlon_deg = 4.36", "lat_deg = -95.0\nlon_deg = 4.36", "uav[0].lat_deg", "-95.0"),
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = 52.0\nlon_deg = 4.365\nx = 3", "uav[1]", "'x'"),
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = 52.0\nlon_deg = 4.365\nbearing_deg = 3", "uav[1]", "'bearing_deg'"),
    ("lat_deg = 52.0\nlon_deg = 4.365", "lat_deg = 52.0", "uav[1]", "lat_deg"),
    ("lat_deg = 52.0\nlon_deg = 4.36", "x = 0\ny = 0", "uav[1]", "[origin]"),
    ("d_min = 50", "d_min = 50\n[origin]\nlat_deg = 52", "origin", "lon_deg"),
    ("d_min = 50", "d_min = 50\n[origin]\nlat_deg = 52\nlon_deg = 4\nalt_m = inf", "origin.alt_m", "inf"),
    ("d_min = 50", "d_min = 50\n[origin]\nlat = 52\nlon_deg = 4", "origin", "lat"),
])
def test_errors_name_the_field_and_the_value(old, new, field, value):
    assert old in GEO
    with pytest.raises(InvalidInputError) as exc:
        parse_scenario(GEO.replace(old, new, 1), "bad.toml")
    message = str(exc.value)
    assert message.startswith(f"bad.toml: {field}") and value in message, message
