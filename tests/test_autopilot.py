"""Autopilot models and design (deconflict_opt.flight.autopilot) and the [autopilot] section of the model files."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from deconflict_opt import Vehicle
from deconflict_opt.flight import autopilot
from deconflict_opt.braking import active
from deconflict_opt.errors import InvalidInputError, InvalidTypeError, ModelFileError
from deconflict_opt.units import G0

MODELS = ("paper", "multirotor", "fixed_wing")

LINEAR_REL = 1e-6
"""python-control's linearize differentiates numerically (central differences): ~1e-8 relative, with room."""
POLE_REL = 1e-6
"""Eigenvalues of a (nearly) triple pole are sensitive: a 1e-12 perturbation moves them by ~1e-4 of the
pole — compared through the characteristic polynomial's coefficients instead, to this tolerance."""
BRAKING_ABS = 1e-5
"""m/s: the speed plant integrated at rtol 1e-10 against the closed-form braking law."""


@pytest.fixture(scope="module", params=MODELS)
def model(request):
    v = Vehicle.load(request.param)
    return v, autopilot.design(v)


def test_linear_model_is_the_closed_form_jacobian(model):
    v, _ = model
    speed = 0.6 * v.max_speed
    lin = autopilot.linearise(v, speed)
    b, ap = v.braking, v.autopilot
    a = np.asarray(lin.A)
    # states: course, turn rate (or bank), speed, thrust, x, y; flying north
    if ap.max_bank_deg is None:
        assert a[0, 1] == pytest.approx(1.0) and a[1, 1] == pytest.approx(-1.0 / v.turn_lag, rel=LINEAR_REL)
    else:  # K' = g tan(phi) / V
        assert a[0, 1] == pytest.approx(G0 / speed, rel=LINEAR_REL)
        assert a[1, 1] == pytest.approx(-1.0 / v.turn_lag, rel=LINEAR_REL)
    assert a[2, 2] == pytest.approx(-2.0 * b.mu * speed / b.mass, rel=LINEAR_REL)
    assert a[2, 3] == pytest.approx(1.0 / b.mass, rel=LINEAR_REL)
    assert a[3, 3] == pytest.approx(-1.0 / ap.thrust_lag, rel=LINEAR_REL)
    assert a[4, 0] == pytest.approx(speed, rel=LINEAR_REL)  # east speed per radian of course
    assert a[5, 2] == pytest.approx(1.0, rel=LINEAR_REL)


def test_design_is_aperiodic_and_fastest_for_its_pole_sum(model):
    """All poles real (damping 1), their sum the open loop's (the gains cannot move it), the double pole at
    the factor times a third of it — with factor 1 the triple pole, the fastest all-real placement."""
    v, d = model
    for ch, total in ((d.heading, lambda s: -1.0 / v.turn_lag),
                      (d.speed, lambda s: -(2.0 * v.braking.mu * s / v.braking.mass + 1.0 / v.autopilot.thrust_lag))):
        assert ch.damping >= 1.0 - 1e-9
        assert 0.0 < ch.factor <= 1.0
        for s, poles in zip(ch.speeds, ch.poles):
            p = ch.factor * total(s) / 3.0
            want = np.poly([p, p, total(s) - 2.0 * p])
            assert np.allclose(np.poly(poles), want, rtol=POLE_REL, atol=POLE_REL * abs(want[-1])), (ch.name, s)


def test_interconnected_closed_loop_has_the_designed_poles(model):
    """Linearising the whole closed loop (python-control's interconnection of the six blocks) gives the
    poles the design placed on each channel: the named-signal wiring realises the design."""
    v, d = model
    speed = d.speed.speeds[3]
    sys = autopilot.uav_system(d)
    x0 = np.zeros(sys.nstates)
    labels = list(sys.state_labels)
    thrust = v.braking.mu * speed ** 2
    x0[labels.index("speed_plant_speed")], x0[labels.index("speed_plant_thrust")] = speed, thrust
    u0 = np.array([0.0, 0.0, 0.0, 0.0, speed, thrust])
    lin = sys.linearize(x0, u0)
    got = np.poly(np.asarray(lin.A))
    want = np.polymul(np.poly(d.heading.poles[3]), np.poly(d.speed.poles[3]))
    assert np.allclose(got, want, rtol=1e-5, atol=1e-5 * abs(want[-1]))


def test_step_responses_have_no_overshoot(model):
    """step_info of the saturated nonlinear responses, and an independent check: the response is monotone."""
    v, d = model
    for ch in (d.heading, d.speed):
        assert len(ch.steps) == 2
        for _speed, info in ch.steps:
            assert info.overshoot <= autopilot.OVERSHOOT_TOL and info.undershoot <= autopilot.OVERSHOOT_TOL
            assert 0.0 < info.rise_time < info.settling_time < math.inf
        t, y = autopilot.step_response(d, ch.name, ch.steps[0][0])
        step = v.autopilot.design_step
        assert y[0] == pytest.approx(0.0, abs=1e-9) and y[-1] == pytest.approx(step, rel=1e-3)
        assert np.all(np.diff(y) >= -1e-6 * step), ch.name
        assert y.max() <= step * (1.0 + autopilot.OVERSHOOT_TOL / 100.0)


def test_a_faster_design_would_overshoot_or_is_already_the_triple_pole(model):
    """The factor chosen is the largest on the grid: the next larger one overshoots under the limits."""
    v, d = model
    for ch in (d.heading, d.speed):
        if ch.factor == 1.0:
            continue
        faster = autopilot.FACTORS[autopilot.FACTORS.index(ch.factor) - 1]
        gains, poles = autopilot._table(v, ch.name, faster)
        trial = {"heading": d.heading, "speed": d.speed}
        trial[ch.name] = autopilot.ChannelDesign(ch.name, ch.speeds, gains, faster, poles, 1.0, ())
        t, y = autopilot.step_response(autopilot.Design(v, trial["heading"], trial["speed"]), ch.name, ch.speeds[0])
        assert control.step_info(y, t, yfinal=v.autopilot.design_step)["Overshoot"] > autopilot.OVERSHOOT_TOL


def _simulate(sys, t, u, x0):
    return control.input_output_response(sys, t, u, x0, solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-10})


def test_turn_rate_saturates_at_the_vehicles_limit():
    for name in MODELS:
        v = Vehicle.load(name)
        plant = autopilot.heading_plant(v)
        speed = v.max_speed
        t = np.linspace(0.0, 30.0 * v.turn_lag, 301)
        resp = _simulate(plant, t, np.vstack([np.full_like(t, 10.0), np.full_like(t, speed)]), [0.0, 0.0])
        rate = resp.outputs[1]
        omega = math.radians(v.max_turn_rate_deg_s)
        assert rate.max() <= omega * (1 + 1e-7) and rate[-1] == pytest.approx(omega, rel=1e-6)
        assert np.all(np.diff(rate) >= -1e-9 * omega)  # the lag: monotone, no overshoot


def test_bank_limit_caps_the_turn_rate_of_a_fixed_wing():
    v = Vehicle.load("fixed_wing")
    plant = autopilot.heading_plant(v)
    t = np.linspace(0.0, 30.0 * v.turn_lag, 301)
    # inside the speed range the turn-rate limit binds first (checked on loading); beyond it, the bank limit
    speed = 50.0
    resp = _simulate(plant, t, np.vstack([np.full_like(t, 10.0), np.full_like(t, speed)]), [0.0, 0.0])
    limit = G0 * math.tan(math.radians(v.autopilot.max_bank_deg)) / speed
    assert limit < math.radians(v.max_turn_rate_deg_s)
    assert resp.outputs[1][-1] == pytest.approx(limit, rel=1e-6)
    assert resp.states[1][-1] == pytest.approx(math.radians(v.autopilot.max_bank_deg), rel=1e-6)


@pytest.mark.parametrize("name", MODELS)
def test_speed_plant_at_full_reverse_thrust_is_the_active_braking_law(name):
    """The speed channel's plant is the braking laws' plant: at full reverse thrust it brakes exactly
    like the closed form of eq. (54)-(59) (independent: braking.active)."""
    v = Vehicle.load(name)
    b = v.braking
    law = active(v.max_speed, 0.3 * v.max_speed, b.mass, b.mu, b.v_p)
    t = np.linspace(0.0, law.duration, 201)
    resp = _simulate(autopilot.speed_plant(v), t, np.full((1, t.size), -1e9), [v.max_speed, -b.mu * b.v_p ** 2])
    assert np.allclose(resp.outputs[0], law.speed(t), atol=BRAKING_ABS)
    assert np.allclose(resp.outputs[1], -b.mu * b.v_p ** 2)  # saturated at the reverse-thrust limit


def test_design_refuses_vehicles_without_autopilot():
    with pytest.raises(InvalidInputError, match="ideal"):
        autopilot.design(Vehicle.ideal())
    with pytest.raises(InvalidTypeError, match="vehicle"):
        autopilot.design("paper")
    with pytest.raises(InvalidInputError, match="speed"):
        autopilot.linearise(Vehicle.load("paper"), -1.0)
    with pytest.raises(InvalidInputError, match="channel"):
        autopilot.step_response(autopilot.design(Vehicle.load("multirotor")), "roll", 5.0)


# ------------------------------------------------------------- model files


def _write(tmp_path, parameters: dict, autopilot_table: dict | None) -> str:
    lines = ['[vehicle]', 'name = "t"', '', '[parameters]']
    lines += [f'{k} = {{ value = {val}, unit = "{unit}", source = "test" }}' for k, (val, unit) in parameters.items()]
    if autopilot_table is not None:
        lines += ['', '[autopilot]']
        lines += [f'{k} = {{ value = {val}, unit = "{unit}", source = "test" }}' for k, (val, unit) in
                  autopilot_table.items()]
    path = tmp_path / "t.toml"
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


PARAMS = {"min_speed": (14.4, "m/s"), "max_speed": (30.0, "m/s"), "max_turn_rate": (16.0, "deg/s"),
          "turn_lag": (0.8, "s"), "max_accel": (1.5, "m/s^2"), "mass": (12.0, "kg"), "mu": (0.03, "kg/m"),
          "v_p": (6.0, "m/s")}
AUTOPILOT = {"thrust_lag": (0.5, "s"), "max_thrust": (55.0, "N"), "max_bank": (45.0, "deg"),
             "design_step": (30.0, "m"), "planning_margin": (0.0, "m")}


def test_a_valid_file_loads_with_its_autopilot(tmp_path):
    v = Vehicle.from_toml(_write(tmp_path, PARAMS, AUTOPILOT))
    assert v.autopilot.max_bank_deg == 45.0 and v.autopilot.thrust_lag == 0.5
    assert Vehicle.from_toml(_write(tmp_path, PARAMS, None)).autopilot is None


@pytest.mark.parametrize(("table", "key", "value", "field"), [
    ("parameters", "mass", -1.0, "mass"),
    ("parameters", "mu", -0.1, "mu"),
    ("parameters", "max_turn_rate", 0.0, "max_turn_rate"),
    ("parameters", "max_speed", 10.0, "max_speed"),  # below min_speed: inverted range
    ("autopilot", "thrust_lag", 0.0, "thrust_lag"),
    ("autopilot", "thrust_lag", -0.5, "thrust_lag"),
    ("autopilot", "max_thrust", 30.0, "max_thrust"),  # cannot hold max_speed while accelerating
    ("autopilot", "max_bank", 30.0, "max_turn_rate"),  # g tan(30)/30 m/s < 16 deg/s
    ("autopilot", "max_bank", 95.0, "max_bank"),
    ("autopilot", "design_step", -1.0, "design_step"),
    ("autopilot", "planning_margin", -1.0, "planning_margin"),
])
def test_unphysical_values_name_the_field_and_the_file(tmp_path, table, key, value, field):
    params, ap = dict(PARAMS), dict(AUTOPILOT)
    target = params if table == "parameters" else ap
    target[key] = (value, target[key][1])
    path = _write(tmp_path, params, ap)
    with pytest.raises(ModelFileError) as err:
        Vehicle.from_toml(path)
    assert path in str(err.value) and field in str(err.value)


def test_autopilot_table_errors(tmp_path):
    with pytest.raises(ModelFileError, match="unknown autopilot parameter"):
        Vehicle.from_toml(_write(tmp_path, PARAMS, {**AUTOPILOT, "gain": (1.0, "s")}))
    with pytest.raises(ModelFileError, match="missing autopilot parameter 'thrust_lag'"):
        Vehicle.from_toml(_write(tmp_path, PARAMS, {k: x for k, x in AUTOPILOT.items() if k != "thrust_lag"}))
    with pytest.raises(ModelFileError, match="unit"):
        Vehicle.from_toml(_write(tmp_path, PARAMS, {**AUTOPILOT, "max_thrust": (55.0, "kgf")}))
    no_braking = {k: x for k, x in PARAMS.items() if k not in ("mass", "mu", "v_p")}
    with pytest.raises(ModelFileError, match="braking"):
        Vehicle.from_toml(_write(tmp_path, no_braking, AUTOPILOT))


def test_every_shipped_model_has_a_sourced_autopilot():
    import tomllib
    from pathlib import Path

    for name in MODELS:
        v = Vehicle.load(name)
        assert v.autopilot is not None
        path = Path(__file__).resolve().parents[1] / "models" / f"{name}.toml"
        for key, entry in tomllib.loads(path.read_text(encoding="utf-8"))["autopilot"].items():
            assert isinstance(entry.get("source"), str) and entry["source"].strip(), (name, key)


def test_the_guidance_is_the_linear_law_near_the_track_and_bounded_far_from_it():
    """Small cross-track errors get the designed linear feedback; any error at most the intercept angle."""
    bound = math.radians(autopilot.INTERCEPT_DEG)
    gain = 0.05
    for cross in (1e-6, -1e-6, 1e-3):
        assert autopilot.intercept(cross, gain) == pytest.approx(-gain * cross, rel=1e-6)
    for cross in (10.0, 1e3, 1e9, -1e9):
        value = autopilot.intercept(cross, gain)
        assert abs(value) < bound and math.copysign(1.0, value) == -math.copysign(1.0, cross)
    assert autopilot.intercept(1e12, gain) == pytest.approx(-bound, rel=1e-9)
    far = [abs(autopilot.intercept(e, gain)) for e in np.geomspace(1e-3, 1e6, 50)]
    assert np.all(np.diff(far) > 0.0)  # monotone: a farther UAV flies toward its track more steeply


@pytest.mark.parametrize("name", MODELS)
def test_an_offset_of_any_size_is_captured_without_overshoot(name):
    """Offsets from the design step to forty times it, both signs, at the slowest and fastest design speeds:
    each captured (within 1e-3 of the step) with at most 0.5 % overshoot (a linear cross-track law left the
    multirotor circling 50 m off at 3 m/s, and the fixed wing overshooting 300 m by 8 %)."""
    v = Vehicle.load(name)
    d = autopilot.design(v)
    slowest = min(-max(p) for p in d.heading.poles + d.speed.poles)
    for speed in (d.heading.speeds[0], d.heading.speeds[-1]):
        for size in (1.0, 10.0, 40.0):
            for sign in (1.0, -1.0):
                step = sign * size * v.autopilot.design_step
                duration = autopilot.STEP_TIME_CONSTANTS / slowest + 3.0 * abs(step) / speed
                t, y = autopilot.step_response(d, "heading", speed, step, duration)
                y = sign * y  # (toward the track: from 0 up to |step|)
                assert y[-1] == pytest.approx(abs(step), rel=1e-3), (speed, step)
                assert y.max() <= abs(step) * 1.005 and y.min() >= -1e-6 * abs(step), (speed, step)
