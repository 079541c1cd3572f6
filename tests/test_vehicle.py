"""Vehicle parameter sets and model files (deconflict_opt.vehicle, models/*.toml)."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import pytest

from deconflict_opt.errors import InvalidInputError, InvalidTypeError, ModelFileError
from deconflict_opt.units import G0, KNOT
from deconflict_opt.vehicle import Braking, Vehicle, available_models

# ------------------------------------------------------------------ tolerances (with reasons)

REL_TOL = 1e-12
"""Unit conversion is one multiplication by a constant: exact to a few ulps."""

SOURCE_ARITHMETIC_REL = 0.05
"""The model files' provenance notes quote rounded figures ('about 13 N', '1.1 N'): 5 %."""

MODELS_DIR = Path(__file__).resolve().parents[1] / "models"
SHIPPED = ("fixed_wing", "multirotor", "paper")

# Independent of vehicle._UNITS: the SI factor of every unit the format documents.
UNIT_TO_SI = {
    "m/s": 1.0, "kn": 1852.0 / 3600.0, "km/h": 1000.0 / 3600.0,
    "deg/s": 1.0, "rad/s": 180.0 / math.pi,  # turn rates are stored in deg/s
    "s": 1.0, "m/s^2": 1.0, "kg": 1.0, "kg/m": 1.0,
}
FIELD = {"min_speed": "min_speed", "max_speed": "max_speed", "max_turn_rate": "max_turn_rate_deg_s",
         "turn_lag": "turn_lag", "max_accel": "max_accel"}


def raw_parameters(name: str) -> dict:
    with open(MODELS_DIR / f"{name}.toml", "rb") as f:
        return tomllib.load(f)["parameters"]


def si(entry: dict) -> float:
    return entry["value"] * UNIT_TO_SI[entry["unit"]]


# ------------------------------------------------------------------ shipped models


def test_available_models():
    names = available_models()
    assert isinstance(names, tuple)
    assert set(SHIPPED) <= set(names)
    assert list(names) == sorted(names)
    assert set(names) == {p.stem for p in MODELS_DIR.glob("*.toml")}


@pytest.mark.parametrize("name", SHIPPED)
def test_load_every_shipped_model(name):
    v = Vehicle.load(name)
    assert isinstance(v, Vehicle)
    assert v.name == name  # the identifier is the file's stem
    assert not v.is_ideal
    assert isinstance(v.braking, Braking)
    assert 0.0 <= v.min_speed < v.max_speed < math.inf
    assert 0.0 < v.max_turn_rate_deg_s < math.inf
    assert v.turn_lag >= 0.0 and 0.0 < v.max_accel < math.inf
    assert v == Vehicle.from_toml(MODELS_DIR / f"{name}.toml")


@pytest.mark.parametrize("name", sorted(set(SHIPPED) | set(available_models())))
def test_loaded_values_are_the_files_values_in_si(name):
    v, raw = Vehicle.load(name), raw_parameters(name)
    for key, attr in FIELD.items():
        assert getattr(v, attr) == pytest.approx(si(raw[key]), rel=REL_TOL), key
    assert v.braking.mass == pytest.approx(si(raw["mass"]), rel=REL_TOL)
    assert v.braking.mu == pytest.approx(si(raw["mu"]), rel=REL_TOL)
    assert v.braking.v_p == pytest.approx(si(raw["v_p"]), rel=REL_TOL)


def test_paper_model_in_si():
    v = Vehicle.load("paper")
    assert v.max_speed == pytest.approx(25 * 1852 / 3600, rel=REL_TOL)  # 25 kn
    assert v.max_speed == pytest.approx(25 * KNOT, rel=REL_TOL)
    assert v.min_speed == 0.0
    assert v.max_turn_rate_deg_s == 3.0
    assert v.turn_lag == 2.0
    assert v.max_accel == 0.5
    assert (v.braking.mass, v.braking.mu, v.braking.v_p) == (25.0, 0.1, 5.0)


def test_paper_model_admits_every_speed_of_the_papers_examples():
    v = Vehicle.load("paper")
    for knots in (15, 20, 17, 22, 18, 21, 14.5, 6.5):  # Figures 3-10, eq. (19)
        assert v.min_speed <= knots * KNOT <= v.max_speed


def test_every_parameter_states_its_source():
    for name in SHIPPED:
        for key, entry in raw_parameters(name).items():
            assert isinstance(entry.get("source"), str) and entry["source"].strip(), (name, key)


# The provenance notes contain arithmetic; check it, so that a retuned value that contradicts its
# stated source is noticed.


def test_multirotor_sources_consistent():
    v = Vehicle.load("multirotor")
    assert v.braking.mu * 15.0 ** 2 == pytest.approx(4.5, rel=SOURCE_ARITHMETIC_REL)  # "drag 4.5 N at 15 m/s"
    assert v.braking.mu * v.braking.v_p ** 2 == pytest.approx(8.0, rel=SOURCE_ARITHMETIC_REL)  # "8 N braking"
    assert v.max_accel == pytest.approx(G0 * math.tan(math.radians(17.0)), rel=SOURCE_ARITHMETIC_REL)


def test_fixed_wing_sources_consistent():
    v = Vehicle.load("fixed_wing")
    assert v.braking.mu * 25.0 ** 2 == pytest.approx(18.75, rel=SOURCE_ARITHMETIC_REL)  # "18.75 N at 25 m/s"
    assert v.braking.mu * v.braking.v_p ** 2 == pytest.approx(1.1, rel=SOURCE_ARITHMETIC_REL)  # "adds 1.1 N"
    bank_limited = math.degrees(G0 * math.tan(math.radians(30.0)) / 20.0)  # "g tan(30 deg) / 20 m/s"
    assert v.max_turn_rate_deg_s <= bank_limited
    assert v.max_turn_rate_deg_s == pytest.approx(bank_limited, rel=SOURCE_ARITHMETIC_REL)


# Regression test, was a bug in models/fixed_wing.toml (fixed): min_speed = 14.0 m/s but
# its source says '1.2 x stall speed of 12 m/s' = 14.4 m/s; 14.0 is only 1.17 x stall
def test_fixed_wing_min_speed_matches_its_source():
    assert Vehicle.load("fixed_wing").min_speed == pytest.approx(1.2 * 12.0, rel=REL_TOL)


def test_paper_sources_consistent():
    v = Vehicle.load("paper")
    assert v.braking.mu * (22 * KNOT) ** 2 == pytest.approx(13.0, rel=SOURCE_ARITHMETIC_REL)  # "about 13 N at 22 kn"
    assert v.braking.mu * v.braking.v_p ** 2 == pytest.approx(2.5, rel=SOURCE_ARITHMETIC_REL)  # "(2.5 N)"
    assert v.max_speed > 22 * KNOT  # "above the paper's largest example speed (22 kn)"


# ------------------------------------------------------------------ load: names


def test_load_unknown_name_lists_available():
    with pytest.raises(ModelFileError) as info:
        Vehicle.load("zeppelin")
    message = str(info.value)
    assert "'zeppelin'" in message
    for name in available_models():
        assert name in message
    assert isinstance(info.value, InvalidInputError) and isinstance(info.value, ValueError)


@pytest.mark.parametrize("bad", ["paper.toml", "Paper", "paper ", "fixed-wing"])
def test_load_near_miss_names_are_unknown(bad):
    with pytest.raises(ModelFileError, match="unknown vehicle name"):
        Vehicle.load(bad)


@pytest.mark.parametrize("bad", ["", None, 3, Path("paper")])
def test_load_rejects_non_string_name(bad):
    with pytest.raises(InvalidTypeError, match="vehicle name"):
        Vehicle.load(bad)


# ------------------------------------------------------------------ ideal and direct construction


def test_ideal_vehicle():
    v = Vehicle.ideal()
    assert v.is_ideal
    assert v.name == "ideal"
    assert (v.min_speed, v.max_speed) == (0.0, math.inf)
    assert v.max_turn_rate_deg_s == math.inf and v.turn_lag == 0.0 and v.braking is None
    assert v.max_accel == math.inf
    w = Vehicle.ideal(min_speed=2.0, max_speed=30.0)
    assert w.is_ideal and (w.min_speed, w.max_speed) == (2.0, 30.0)


@pytest.mark.parametrize(
    "changes",
    [dict(max_turn_rate_deg_s=10.0), dict(turn_lag=0.5), dict(braking=Braking(1.0, 0.1, 1.0)), dict(max_accel=2.0)],
)
def test_any_finite_dynamics_is_not_ideal(changes):
    base = dict(name="v", min_speed=0.0, max_speed=10.0, max_turn_rate_deg_s=math.inf, turn_lag=0.0,
                braking=None, max_accel=math.inf)
    assert Vehicle(**base).is_ideal
    assert not Vehicle(**{**base, **changes}).is_ideal


@pytest.mark.parametrize(
    ("changes", "error", "pattern"),
    [
        (dict(name=""), InvalidTypeError, "Vehicle.name"),
        (dict(min_speed=-1.0), InvalidInputError, "Vehicle.min_speed"),
        (dict(min_speed=math.inf), InvalidInputError, "Vehicle.min_speed"),
        (dict(max_speed=0.0), InvalidInputError, "Vehicle.max_speed"),
        (dict(min_speed=10.0, max_speed=10.0), InvalidInputError, "Vehicle.max_speed"),
        (dict(min_speed=12.0, max_speed=10.0), InvalidInputError, "Vehicle.max_speed"),
        (dict(max_turn_rate_deg_s=0.0), InvalidInputError, "Vehicle.max_turn_rate_deg_s"),
        (dict(max_turn_rate_deg_s=math.nan), InvalidInputError, "Vehicle.max_turn_rate_deg_s"),
        (dict(turn_lag=-0.1), InvalidInputError, "Vehicle.turn_lag"),
        (dict(turn_lag=math.inf), InvalidInputError, "Vehicle.turn_lag"),
        (dict(max_accel=-1.0), InvalidInputError, "Vehicle.max_accel"),
        (dict(max_accel="fast"), InvalidTypeError, "Vehicle.max_accel"),
        (dict(braking=(1.0, 0.1, 1.0)), InvalidInputError, "Vehicle.braking"),
    ],
)
def test_vehicle_validation(changes, error, pattern):
    base = dict(name="v", min_speed=0.0, max_speed=10.0, max_turn_rate_deg_s=10.0, turn_lag=0.0,
                braking=None, max_accel=1.0)
    with pytest.raises(error, match=pattern):
        Vehicle(**{**base, **changes})


@pytest.mark.parametrize("field", ["mass", "mu", "v_p"])
@pytest.mark.parametrize(("bad", "error"), [(0.0, InvalidInputError), (-1.0, InvalidInputError),
                                            (math.inf, InvalidInputError), (None, InvalidTypeError)])
def test_braking_validation(field, bad, error):
    good = dict(mass=1.0, mu=0.1, v_p=2.0)
    with pytest.raises(error, match=f"Braking.{field}"):
        Braking(**{**good, field: bad})


# ------------------------------------------------------------------ model files


GOOD_PARAMETERS = {
    "min_speed": '{ value = 2.0, unit = "m/s", source = "test" }',
    "max_speed": '{ value = 36, unit = "km/h", source = "test" }',
    "max_turn_rate": '{ value = 0.5, unit = "rad/s", source = "test" }',
    "turn_lag": '{ value = 0.25, unit = "s", source = "test" }',
    "max_accel": '{ value = 2.0, unit = "m/s^2", source = "test" }',
    "mass": '{ value = 3.0, unit = "kg", source = "test" }',
    "mu": '{ value = 0.05, unit = "kg/m", source = "test" }',
    "v_p": '{ value = 10.0, unit = "kn", source = "test" }',
}


def model_text(parameters: dict | None = None, header: str | None = None, **overrides) -> str:
    params = dict(GOOD_PARAMETERS if parameters is None else parameters)
    for key, value in overrides.items():
        if value is None:
            params.pop(key, None)
        else:
            params[key] = value
    head = '[vehicle]\nname = "testcraft"\ndescription = "for tests"\n' if header is None else header
    return head + "\n[parameters]\n" + "".join(f"{k} = {v}\n" for k, v in params.items())


def write(tmp_path: Path, text: str, name: str = "craft.toml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_good_file_converts_units(tmp_path):
    v = Vehicle.from_toml(write(tmp_path, model_text()))
    assert v.name == "testcraft"
    assert v.min_speed == 2.0
    assert v.max_speed == pytest.approx(10.0, rel=REL_TOL)  # 36 km/h; an integer value is accepted
    assert v.max_turn_rate_deg_s == pytest.approx(math.degrees(0.5), rel=REL_TOL)  # 28.6 deg/s
    assert v.turn_lag == 0.25 and v.max_accel == 2.0
    assert (v.braking.mass, v.braking.mu) == (3.0, 0.05)
    assert v.braking.v_p == pytest.approx(10 * KNOT, rel=REL_TOL)  # 10 kn
    assert not v.is_ideal


def test_file_path_may_be_str_or_path(tmp_path):
    path = write(tmp_path, model_text())
    assert Vehicle.from_toml(str(path)) == Vehicle.from_toml(path)


def test_braking_parameters_are_optional_together(tmp_path):
    v = Vehicle.from_toml(write(tmp_path, model_text(mass=None, mu=None, v_p=None)))
    assert v.braking is None


def test_infinite_max_speed_allowed_in_file(tmp_path):
    v = Vehicle.from_toml(write(tmp_path, model_text(max_speed='{ value = inf, unit = "m/s", source = "t" }')))
    assert v.max_speed == math.inf


def assert_model_error(path: Path, *fragments: str) -> ModelFileError:
    with pytest.raises(ModelFileError) as info:
        Vehicle.from_toml(path)
    message = str(info.value)
    assert str(path) in message, message  # names the file
    for fragment in fragments:
        assert fragment in message, (fragment, message)  # and the field
    assert isinstance(info.value, InvalidInputError) and isinstance(info.value, ValueError)
    return info.value


def test_bad_toml(tmp_path):
    assert_model_error(write(tmp_path, "[vehicle\nname = = 'x'\n"), "malformed TOML")


def test_missing_parameters_table(tmp_path):
    assert_model_error(write(tmp_path, '[vehicle]\nname = "x"\n'), "[parameters]")


def test_missing_vehicle_table(tmp_path):
    text = model_text().replace('[vehicle]\nname = "testcraft"\ndescription = "for tests"\n', "")
    assert_model_error(write(tmp_path, text), "[vehicle]")


def test_parameters_not_a_table(tmp_path):
    assert_model_error(write(tmp_path, '[vehicle]\nname = "x"\nparameters = 3\n'), "[parameters]")


@pytest.mark.parametrize("key", ["min_speed", "max_speed", "max_turn_rate", "turn_lag", "max_accel"])
def test_missing_required_parameter(tmp_path, key):
    assert_model_error(write(tmp_path, model_text(**{key: None})), "missing parameter", repr(key))


def test_unknown_parameter(tmp_path):
    path = write(tmp_path, model_text(max_altitude='{ value = 120.0, unit = "m", source = "t" }'))
    assert_model_error(path, "unknown parameter", "max_altitude")


@pytest.mark.parametrize(("key", "unit"), [("max_speed", "mph"), ("max_turn_rate", "deg"), ("mass", "g"),
                                           ("turn_lag", "ms"), ("v_p", "kg")])
def test_unknown_unit(tmp_path, key, unit):
    path = write(tmp_path, model_text(**{key: f'{{ value = 1.0, unit = "{unit}", source = "t" }}'}))
    assert_model_error(path, repr(key), repr(unit))


@pytest.mark.parametrize("value", ['"12"', "true", "nan", "[1.0]", "{ x = 1 }"])
def test_non_numeric_value(tmp_path, value):
    path = write(tmp_path, model_text(max_speed=f'{{ value = {value}, unit = "m/s", source = "t" }}'))
    assert_model_error(path, "'max_speed'", "value")


@pytest.mark.parametrize("entry", ["12.0", '"12 m/s"', '{ value = 12.0, source = "t" }', '{ unit = "m/s", source = "t" }'])
def test_parameter_not_a_value_unit_source_table(tmp_path, entry):
    assert_model_error(write(tmp_path, model_text(max_speed=entry)), "'max_speed'")


def test_missing_source(tmp_path):
    path = write(tmp_path, model_text(turn_lag='{ value = 0.25, unit = "s" }'))
    assert_model_error(path, "'turn_lag'", "source")


@pytest.mark.parametrize("value", ["-3.0", "0.0", "inf"])
def test_unphysical_mass(tmp_path, value):
    path = write(tmp_path, model_text(mass=f'{{ value = {value}, unit = "kg", source = "t" }}'))
    assert_model_error(path, "mass")


def test_negative_min_speed(tmp_path):
    path = write(tmp_path, model_text(min_speed='{ value = -1.0, unit = "m/s", source = "t" }'))
    assert_model_error(path, "min_speed")


def test_inverted_speed_range(tmp_path):
    path = write(tmp_path, model_text(min_speed='{ value = 20.0, unit = "m/s", source = "t" }',
                                      max_speed='{ value = 10.0, unit = "m/s", source = "t" }'))
    assert_model_error(path, "max_speed", "min_speed")


@pytest.mark.parametrize("missing", [("mu", "v_p"), ("mass",), ("v_p",), ("mass", "mu")])
def test_only_some_braking_parameters(tmp_path, missing):
    path = write(tmp_path, model_text(**{k: None for k in missing}))
    err = assert_model_error(path, "braking", "mass, mu, v_p")
    present = [k for k in ("mass", "mu", "v_p") if k not in missing]
    assert repr(present) in str(err)


@pytest.mark.parametrize("header", ['[vehicle]\ndescription = "no name"\n', '[vehicle]\nname = 5\n',
                                    '[vehicle]\nname = ""\n'])
def test_bad_vehicle_name(tmp_path, header):
    assert_model_error(write(tmp_path, model_text(header=header)), "vehicle.name")


def test_nonexistent_file(tmp_path):
    assert_model_error(tmp_path / "nowhere.toml", "cannot read")


def test_not_utf8(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(model_text().replace("for tests", "f\u00fcr Tests").encode("latin-1"))
    assert_model_error(path)


# Regression test, was a bug (fixed in the library): Vehicle.from_toml(None) (or any non-path) raises
# AttributeError ('NoneType' object has no attribute 'read_text'), not a library error
@pytest.mark.parametrize("bad", [None, 3])
def test_from_toml_rejects_non_path(bad):
    with pytest.raises((InvalidTypeError, ModelFileError)):
        Vehicle.from_toml(bad)


# ------------------------------------------------------------------ the planner's authority


def test_with_authority_derates_turn_rate_acceleration_and_reverse_thrust():
    v = Vehicle.load("multirotor")
    d = v.with_authority(0.8)
    assert d.max_turn_rate_deg_s == pytest.approx(0.8 * v.max_turn_rate_deg_s, rel=REL_TOL)
    assert d.max_accel == pytest.approx(0.8 * v.max_accel, rel=REL_TOL)
    b, db = v.braking, d.braking
    assert db.mu * db.v_p ** 2 == pytest.approx(0.8 * b.mu * b.v_p ** 2, rel=REL_TOL)  # the reverse thrust
    assert (d.min_speed, d.max_speed, d.turn_lag, db.mass, db.mu, d.autopilot) == \
        (v.min_speed, v.max_speed, v.turn_lag, b.mass, b.mu, v.autopilot)
    assert v.with_authority(1.0) == v
    assert v.can_fly_plans_of(d) and v.can_fly_plans_of(v) and not d.can_fly_plans_of(v)
    assert not v.can_fly_plans_of(Vehicle.load("fixed_wing"))


@pytest.mark.parametrize("bad, error", [(0.0, InvalidInputError), (1.2, InvalidInputError), (-0.5, InvalidInputError),
                                        (math.nan, InvalidInputError), ("0.8", InvalidTypeError)])
def test_with_authority_outside_zero_one_is_refused(bad, error):
    with pytest.raises(error, match="authority"):
        Vehicle.load("paper").with_authority(bad)
