"""Closed-loop flight of planned manoeuvres (deconflict_opt.flight.closed_loop)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from deconflict_opt import UAV, Encounter, Status, Vehicle
from deconflict_opt.flight.closed_loop import ClosedLoopFlight, plan, simulate
from deconflict_opt.errors import InvalidInputError, InvalidTypeError

pytestmark = pytest.mark.slow  # (make test-fast leaves it out)

TARGET = 1.0 - 1e-3
"""The issue's bound on the realised minimum separation over d_min."""


def crossing(vehicle: Vehicle, d_min: float, speed: float, time_to_conflict: float) -> Encounter:
    """Two UAVs converging at right angles on nearly the same point; the first may only change speed
    (so that a braking law is flown as well as a turn)."""
    a = UAV("A", 0.0, -speed * time_to_conflict, 0.0, speed, vehicle, can_turn=False)
    b = UAV("B", -0.9 * speed * time_to_conflict + 0.2 * d_min, 0.0, 90.0, 0.9 * speed, vehicle)
    return Encounter((a, b), d_min=d_min)


@pytest.fixture(scope="module")
def multirotor():
    enc = crossing(Vehicle.load("multirotor"), 20.0, 10.0, 30.0)
    res = plan(enc)
    assert res.status is Status.OPTIMAL
    return enc, res, simulate(enc, res)


def test_realised_separation_holds(multirotor):
    enc, res, flight = multirotor
    assert isinstance(flight, ClosedLoopFlight)
    assert {m.braking for m in res.manoeuvres} & {"active", "passive"}, "the case must fly a braking law"
    assert flight.ratio >= TARGET
    assert flight.ratio >= 1.0  # the margin covers the drift
    assert not flight.violations


def test_separation_agrees_with_the_sampled_distance(multirotor):
    """The reported minimum is at most the smallest sample and at least it minus the chord error."""
    enc, _, flight = multirotor
    tr = flight.flown
    d = np.hypot(tr.x[1] - tr.x[0], tr.y[1] - tr.y[0])
    sep = flight.separations[0]
    step = np.max(np.diff(tr.t))
    assert sep.distance <= d.min() + 1e-12
    assert sep.distance >= d.min() - (2 * enc.uavs[0].vehicle.max_speed * step) ** 2 / enc.d_min
    assert (sep.first, sep.second) == ("A", "B")


def test_the_reference_is_the_verified_plan(multirotor):
    _, res, flight = multirotor
    planned = res.trajectory(flight.planned.t)
    np.testing.assert_array_equal(flight.planned.x, planned.x)
    np.testing.assert_array_equal(flight.planned.speed, planned.speed)


def test_drift_is_small_within_the_margin_and_removed_at_the_end(multirotor):
    enc, _, flight = multirotor
    for i, (u, drift) in enumerate(zip(enc.uavs, flight.drift)):
        assert drift.position <= u.vehicle.autopilot.planning_margin
        end = math.hypot(flight.flown.x[i, -1] - flight.planned.x[i, -1], flight.flown.y[i, -1] - flight.planned.y[i, -1])
        assert end <= 1e-2 * drift.position + 1e-3  # the track loops bring the UAV back onto its plan
        assert flight.flown.speed[i, -1] == pytest.approx(u.speed, rel=1e-4)


def test_drift_comes_from_the_thrust_lag(multirotor):
    """With a three times faster thrust actuator the flown motion comes closer to the plan (the
    feedforward is the plan's own model): the drift of the braking UAV falls by at least two times."""
    enc, res, flight = multirotor
    v = enc.uavs[0].vehicle
    fast = replace(v, autopilot=replace(v.autopilot, thrust_lag=v.autopilot.thrust_lag / 3.0))
    enc_fast = replace(enc, uavs=tuple(replace(u, vehicle=fast) for u in enc.uavs))
    flight_fast = simulate(enc_fast, replace(res, encounter=replace(res.encounter, uavs=tuple(
        replace(u, vehicle=fast) for u in res.encounter.uavs))))
    assert flight.drift[0].position > 0.0
    assert flight_fast.drift[0].position <= flight.drift[0].position / 2.0


def test_fixed_wing_flies_by_banking_and_keeps_separation():
    enc = crossing(Vehicle.load("fixed_wing"), 150.0, 25.0, 40.0)
    res = plan(enc)
    assert res.status is Status.OPTIMAL
    flight = simulate(enc, res)
    assert flight.ratio >= 1.0
    assert flight.drift[1].course_deg > 0.0  # bank dynamics differ from the planned turn-rate lag
    assert flight.drift[1].position <= enc.uavs[1].vehicle.autopilot.planning_margin


def test_plan_leaves_the_autopilot_authority_and_the_flown_turn_overshoots_less():
    enc = crossing(Vehicle.load("fixed_wing"), 150.0, 25.0, 40.0)
    turner = enc.uavs[1]

    def flown(authority):
        res = plan(enc, authority=authority)
        assert res.status is Status.OPTIMAL
        assert [u.vehicle for u in res.encounter.uavs] == [u.vehicle.with_authority(authority) for u in enc.uavs]
        flight = simulate(enc, res)  # the encounter's own vehicles, at their full limits
        change = (res.manoeuvres[1].course_deg - turner.course_deg + 180.0) % 360.0 - 180.0
        course = (flight.flown.course_deg[1] - turner.course_deg + 180.0) % 360.0 - 180.0
        before_exit = flight.flown.t < res.manoeuvres[1].return_time
        overshoot = (np.abs(course[before_exit]).max() - abs(change)) / abs(change)
        return flight, overshoot

    (full, over_full), (reserved, over_reserved) = flown(1.0), flown(0.8)
    assert reserved.ratio >= 1.0 and full.ratio >= 1.0
    assert 0.0 <= over_reserved < 0.8 * over_full  # (the bank loop has room to stop the turn)
    assert reserved.drift[1].position < full.drift[1].position


def test_a_plan_for_a_more_capable_vehicle_is_refused(multirotor):
    enc, _, _ = multirotor
    agile = tuple(replace(u, vehicle=replace(u.vehicle, max_turn_rate_deg_s=2 * u.vehicle.max_turn_rate_deg_s))
                  for u in enc.uavs)
    res = plan(replace(enc, uavs=agile), authority=1.0)
    with pytest.raises(InvalidInputError, match="cannot fly what the plan"):
        simulate(enc, res)


def test_plan_adds_the_margins(multirotor):
    enc, res, _ = multirotor
    margin = enc.uavs[0].vehicle.autopilot.planning_margin
    assert res.encounter.d_min == pytest.approx(20.0 + 2 * margin)
    assert plan(enc, margin=3.0).encounter.d_min == 23.0
    with pytest.raises(InvalidInputError, match="margin"):
        plan(enc, margin=-1.0)
    with pytest.raises(InvalidTypeError, match="encounter"):
        plan("encounter")


def test_bad_input(multirotor):
    enc, res, _ = multirotor
    with pytest.raises(InvalidTypeError, match="encounter"):
        simulate(None, res)
    with pytest.raises(InvalidTypeError, match="resolution"):
        simulate(enc, None)
    other = replace(enc, uavs=(replace(enc.uavs[0], x=1.0), enc.uavs[1]))
    with pytest.raises(InvalidInputError, match="other UAVs"):
        simulate(other, res)
    too_fast = replace(res, manoeuvres=(replace(res.manoeuvres[0], speed=99.0), res.manoeuvres[1]))
    with pytest.raises(InvalidInputError, match=r"Manoeuvre\(A\).speed = 99.0"):
        simulate(enc, too_fast)
    bare = Vehicle.load("multirotor")
    bare = replace(bare, autopilot=None)
    enc_bare = replace(enc, uavs=tuple(replace(u, vehicle=bare) for u in enc.uavs))
    res_bare = replace(res, encounter=replace(res.encounter, uavs=enc_bare.uavs))
    with pytest.raises(InvalidInputError, match="'A'.*no \\[autopilot\\]"):
        simulate(enc_bare, res_bare)
    ideal = Encounter(tuple(replace(u, vehicle=Vehicle.ideal()) for u in enc.uavs), d_min=enc.d_min)
    from deconflict_opt import solve

    with pytest.raises(InvalidInputError, match="instantaneous"):
        simulate(ideal, solve(ideal))


def test_campaign_flies_speed_manoeuvres_in_every_second_block():
    from validation.closed_loop import case_encounter

    assert case_encounter(0).uavs[0].can_turn and case_encounter(5).uavs[0].can_turn
    assert not case_encounter(6).uavs[0].can_turn and not case_encounter(11).uavs[0].can_turn
    assert {case_encounter(s).uavs[0].vehicle.name for s in range(6, 12)} == {"paper", "multirotor", "fixed_wing"}


def test_keep_out_zone_clearance_is_flown_and_measured():
    from deconflict_opt import KeepOutZone

    base = crossing(Vehicle.load("multirotor"), 20.0, 10.0, 30.0)
    zone = KeepOutZone("Z", 40.0, -150.0, 15.0)  # beside A's track before the crossing
    enc = replace(base, hazards=(zone,))
    res = plan(enc)
    assert res.status is Status.OPTIMAL
    flight = simulate(enc, res)
    assert [(c.first, c.second) for c in flight.zone_clearances] == [("A", "Z"), ("B", "Z")]
    a = flight.zone_clearances[0]
    d = np.hypot(flight.flown.x[0] - zone.x, flight.flown.y[0] - zone.y)
    assert a.distance <= d.min() + 1e-12 and a.distance == pytest.approx(40.0, abs=0.5)  # A flies north at x = 0
    assert all(c.distance >= zone.radius * TARGET for c in flight.zone_clearances)


# ------------------------------------------------ disturbed flight (issue 17: a simulator that can disagree)

TODAY_DRIFT_A = 0.10674385060173108
"""The multirotor fixture's drift (m) of UAV A through the adaptive closed loop, as it flew the plan at
the default authority (commit 728f3e6); the still-air flight of the disturbed integrator must match it."""


@pytest.fixture(scope="module")
def still_air(multirotor):
    """The fixture flown in still air through the disturbed flight's integrator (Wind(0, 0))."""
    from deconflict_opt.flight.disturbances import Wind

    enc, res, _ = multirotor
    return simulate(enc, res, wind=Wind(0.0, 0.0))


def test_default_options_fly_todays_closed_loop(multirotor):
    _, _, flight = multirotor
    assert flight.drift[0].position == pytest.approx(TODAY_DRIFT_A, rel=1e-6)
    assert flight.conditions.wind is None and flight.holds_track and flight.conditions.seed == 0


def test_the_disturbed_integrator_reproduces_the_still_air_flight(multirotor, still_air):
    """The fixed-step RK4 flight without any disturbance against the adaptive input_output_response one."""
    _, _, flight = multirotor
    np.testing.assert_allclose(still_air.flown.x, flight.flown.x, atol=2e-4)
    np.testing.assert_allclose(still_air.flown.y, flight.flown.y, atol=2e-4)
    np.testing.assert_allclose(still_air.flown.speed, flight.flown.speed, atol=1e-4)
    assert still_air.drift[0].position == pytest.approx(TODAY_DRIFT_A, abs=2e-4)
    assert still_air.ratio == pytest.approx(flight.ratio, abs=1e-5)


@pytest.fixture(scope="module")
def crosswind(multirotor):
    """The fixture in 5 m/s of wind from the east: across A's track, along B's (a headwind)."""
    from deconflict_opt.flight.disturbances import Wind

    enc, res, _ = multirotor
    return simulate(enc, res, wind=Wind(5.0, 90.0))


def test_wind_degrades_the_flown_separation_and_the_flight_reports_it(still_air, crosswind):
    """A 5 m/s crosswind on A's track (from the east): the pair's flown separation falls from 1.12 d_min
    (the planned d_min + margins) to about 1.06 d_min and the drifts grow several times (no integral
    action: a steady along-track lag behind the plan)."""
    from deconflict_opt.flight.disturbances import Wind

    flight = crosswind
    assert flight.conditions.wind == Wind(5.0, 90.0) and flight.holds_track
    assert flight.ratio < still_air.ratio - 0.03
    assert flight.ratio == pytest.approx(1.062, abs=0.01)
    assert all(w.position > 3.0 * s.position for w, s in zip(flight.drift, still_air.drift))
    # B flies east into it: it starts behind its plan (the thrust its speed law commands is the drag's)
    assert flight.flown.x[1, 0] < flight.planned.x[1, 0] - 0.1


def test_in_steady_wind_no_cross_track_error_and_the_closed_form_along_track_offset(multirotor, crosswind):
    """Closed on the ground track, the heading loop leaves no steady cross-track error in a crosswind; the
    ground-speed hold without integral action lags by e_s = (T_ff - mu V_a^2) / (m k_s), V_a the airspeed
    that gives the planned ground speed in the wind (docs/flight.md). Checked at the end of the flight,
    straight again on the programme, for A (crosswind) and B (headwind)."""
    from deconflict_opt.flight.autopilot import design

    enc, _, _ = multirotor
    flight, wind = crosswind, crosswind.conditions.wind
    v = enc.uavs[0].vehicle
    k_along = design(v).speed.gains_at
    for i in range(2):
        k, speed = math.radians(flight.planned.course_deg[i, -1]), flight.planned.speed[i, -1]
        dx, dy = flight.flown.x[i, -1] - flight.planned.x[i, -1], flight.flown.y[i, -1] - flight.planned.y[i, -1]
        along, cross = dx * math.sin(k) + dy * math.cos(k), dx * math.cos(k) - dy * math.sin(k)
        air2 = (speed * math.sin(k) - wind.east) ** 2 + (speed * math.cos(k) - wind.north) ** 2
        expected = v.braking.mu * (speed ** 2 - air2) / (v.braking.mass * k_along(speed)[1])
        assert abs(cross) < 1e-4
        assert along == pytest.approx(expected, abs=1e-4)
        assert along < -0.4  # behind its plan


def test_a_wind_faster_than_the_vehicle_is_reported_not_a_crash(multirotor):
    from deconflict_opt.flight.disturbances import Wind

    enc, res, _ = multirotor
    flight = simulate(enc, res, wind=Wind(20.0, 0.0))  # the multirotor's top speed is 15 m/s
    assert not flight.holds_track
    assert [m.split(":")[0] for m in flight.cannot_hold] == ["A", "B"]
    assert "needs airspeeds" in flight.cannot_hold[0] and "[0, 15] m/s" in flight.cannot_hold[0]
    assert np.isfinite(flight.flown.x).all() and math.isfinite(flight.ratio)
    slow = replace(enc.uavs[0].vehicle, max_speed=9.0)  # slower than A's programme speed (10 m/s)
    in_still_air = simulate(enc, res, plant={"A": slow})
    assert [m.split(":")[0] for m in in_still_air.cannot_hold] == ["A"]
    assert "in still air needs airspeeds" in in_still_air.cannot_hold[0] and in_still_air.violations


def test_a_heavier_true_plant_changes_the_flight(multirotor, still_air):
    enc, res, _ = multirotor
    v = enc.uavs[0].vehicle
    heavy = replace(v, braking=replace(v.braking, mass=1.2 * v.braking.mass))
    flight = simulate(enc, res, plant={"A": heavy})
    assert flight.conditions.plant == (heavy, v)
    assert flight.drift[0].position > 1.2 * still_air.drift[0].position  # the autopilot knows the plan's mass
    np.testing.assert_allclose(flight.flown.x[1], still_air.flown.x[1], atol=1e-9)  # B flies the plan's


def test_zero_gnss_noise_is_no_noise(multirotor, still_air):
    from deconflict_opt.flight.disturbances import GnssNoise

    enc, res, _ = multirotor
    flight = simulate(enc, res, noise=GnssNoise(0.0, 0.0))
    np.testing.assert_allclose(flight.flown.x, still_air.flown.x, atol=1e-8)
    np.testing.assert_allclose(flight.flown.y, still_air.flown.y, atol=1e-8)


def test_same_seed_same_flight_other_seed_other_flight(multirotor):
    from deconflict_opt.flight.disturbances import GnssNoise

    enc, res, _ = multirotor
    kwargs = dict(turbulence="light", noise=GnssNoise(1.0, 0.1))
    first, again = simulate(enc, res, seed=5, **kwargs), simulate(enc, res, seed=5, **kwargs)
    np.testing.assert_array_equal(first.flown.x, again.flown.x)
    np.testing.assert_array_equal(first.flown.y, again.flown.y)
    assert not np.array_equal(first.flown.x, simulate(enc, res, seed=6, **kwargs).flown.x)
    assert first.conditions.turbulence.sigma_u == pytest.approx(1.2296, abs=1e-4)


def test_a_fast_sampled_autopilot_approaches_the_continuous_one_and_delay_costs(multirotor, still_air):
    enc, res, _ = multirotor
    fast = simulate(enc, res, rate_hz=200.0)
    slow = simulate(enc, res, rate_hz=10.0)
    late = simulate(enc, res, delay=0.1)
    assert abs(fast.drift[1].position - still_air.drift[1].position) < 0.05
    assert slow.drift[1].position > fast.drift[1].position + 0.2
    assert late.drift[1].position > 0.5  # the turn command (feedforward too) arrives 0.1 s late: ~V x 0.1 s
    assert (fast.conditions.rate_hz, late.conditions.delay) == (200.0, 0.1)


@pytest.mark.parametrize("kwargs, error, match", [
    (dict(plant={"Z": None}), InvalidInputError, r"plant: no UAV named 'Z'; have \['A', 'B'\]"),
    (dict(plant=[None]), InvalidTypeError, r"plant must be a mapping of UAV name to Vehicle, got \[None\]"),
    (dict(plant={"A": "multirotor"}), InvalidTypeError, r"plant\['A'\] must be a Vehicle, got 'multirotor'"),
    (dict(rate_hz=0.0), InvalidInputError, r"rate_hz must be > 0, got 0.0"),
    (dict(rate_hz=-5), InvalidInputError, r"rate_hz must be > 0, got -5"),
    (dict(delay=-0.1), InvalidInputError, r"delay must be >= 0, got -0.1"),
    (dict(delay=float("nan")), InvalidInputError, r"delay must be finite, got nan"),
    (dict(wind=(5.0, 90.0)), InvalidTypeError, r"wind must be a Wind or None, got \(5.0, 90.0\)"),
    (dict(turbulence="gusty"), InvalidInputError, r"preset name must be one of .*got 'gusty'"),
    (dict(turbulence=1.5), InvalidTypeError, r"turbulence must be a Turbulence, a preset name or None, got 1.5"),
    (dict(noise=1.0), InvalidTypeError, r"noise must be a GnssNoise or None, got 1.0"),
    (dict(seed=-1), InvalidInputError, r"seed must be >= 0, got -1"),
])
def test_bad_disturbance_input_names_field_and_value(multirotor, kwargs, error, match):
    enc, res, _ = multirotor
    with pytest.raises(error, match=match):
        simulate(enc, res, **kwargs)


def test_the_true_plant_needs_its_actuators(multirotor):
    enc, res, _ = multirotor
    with pytest.raises(InvalidInputError, match=r"plant\['B'\]: vehicle 'multirotor' has no \[autopilot\]"):
        simulate(enc, res, plant={"B": replace(enc.uavs[1].vehicle, autopilot=None)})
