"""The disturbed flight's integrator (deconflict_opt.flight.disturbed) against closed forms, autopilot off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deconflict_opt import Vehicle
from deconflict_opt.flight import disturbed
from deconflict_opt.flight.disturbances import Wind

SPEED = 10.0
DURATION = 60.0


def _straight(vehicle: Vehicle, wind: Wind | None, times: np.ndarray, law=None, sampled=None, delay=0.0,
              speed=SPEED):
    """Flight north at ``speed`` from the origin with the autopilot off: the trim thrust, no turn command."""
    b = vehicle.braking
    trim = b.mu * speed * speed
    steps = times.size - 1
    zeros = np.zeros((steps, disturbed.STAGES))
    air = disturbed.Air(wind.east if wind else 0.0, wind.north if wind else 0.0, zeros, zeros)
    quiet = disturbed.Sensor(*(np.zeros(steps) for _ in range(4)))
    sampling = disturbed.Sampling(np.zeros(steps, bool) if sampled is None else sampled, delay)
    start = disturbed.State(0.0, 0.0, speed, trim, 0.0, 0.0)
    return disturbed.fly(vehicle, law or (lambda n, j, x, y, course, speed: (0.0, trim)), start, times, air, quiet,
                         sampling)


@pytest.mark.parametrize("name", ["multirotor", "fixed_wing", "paper"])
@pytest.mark.parametrize("speed, from_deg", [(5.0, 0.0), (3.0, 90.0), (7.0, 225.0)])
def test_without_feedback_a_uav_drifts_by_exactly_w_t(name, speed, from_deg):
    vehicle = Vehicle.load(name)
    v = 0.5 * (vehicle.min_speed + vehicle.max_speed)
    times = np.linspace(0.0, DURATION, 601)
    wind = Wind(speed, from_deg)
    still, blown = _straight(vehicle, None, times, speed=v), _straight(vehicle, wind, times, speed=v)
    np.testing.assert_allclose(still.y, v * times, atol=1e-9)  # the trim holds the airspeed
    np.testing.assert_allclose(blown.x - still.x, wind.east * times, atol=1e-9)
    np.testing.assert_allclose(blown.y - still.y, wind.north * times, atol=1e-9)
    np.testing.assert_allclose(blown.airspeed, v, atol=1e-9)
    np.testing.assert_allclose(blown.speed, np.hypot(wind.east, v + wind.north), atol=1e-9)
    np.testing.assert_allclose(blown.course, math.atan2(wind.east, v + wind.north), atol=1e-12)


def test_a_wind_from_the_north_pushes_the_uav_south():
    times = np.linspace(0.0, 10.0, 101)
    flown = _straight(Vehicle.load("multirotor"), Wind(4.0, 0.0), times)
    assert flown.y[-1] == pytest.approx((SPEED - 4.0) * 10.0, abs=1e-9)
    assert flown.x[-1] == pytest.approx(0.0, abs=1e-9)


def test_sampled_law_is_held_and_its_output_arrives_after_the_delay():
    """A law that commands full thrust from t = 1 s, sampled at 4 Hz with 0.1 s of delay: evaluated only
    at the samples, and the thrust starts to rise at the first sample at or after 1 s plus 0.1 s."""
    vehicle = Vehicle.load("multirotor")
    trim = vehicle.braking.mu * SPEED * SPEED
    samples = np.arange(13) / 4.0
    times = np.unique(np.concatenate([np.linspace(0.0, 3.0, 301), samples, samples + 0.1]))
    times = times[times <= 3.0]
    calls = []

    def law(n, j, x, y, course, speed):
        calls.append(float(times[n]) if j == 0 else math.nan)
        return 0.0, vehicle.autopilot.max_thrust if times[n] >= 1.0 else trim

    flown = _straight(vehicle, None, times, law, np.isin(times[:-1], samples), delay=0.1)
    assert calls == pytest.approx(list(samples[samples < 3.0]))
    rising = times[np.argmax(flown.airspeed > SPEED + 1e-12)]
    assert rising == pytest.approx(1.1 + 0.01, abs=1e-9)  # (the first boundary after the thrust starts)


@pytest.mark.parametrize("name, speed, offset", [("multirotor", 8.0, 50.0), ("fixed_wing", 20.0, 300.0),
                                                 ("paper", 8.0, 200.0)])
def test_the_autopilot_captures_a_far_track_in_a_steady_crosswind_and_holds_it_without_error(name, speed, offset):
    """The heading and speed autopilots, course and speed fed back from the ground navigation, started
    ``offset`` m right of a track north in a 5 m/s wind from the east (across it): the bounded guidance
    turns toward the track without circling (overshooting it by at most 0.5 % of the offset), and the UAV
    then holds it with the heading crabbed into the wind and no steady cross-track error (a loop closed
    on heading left 9τ·w)."""
    from deconflict_opt.flight import autopilot

    vehicle = Vehicle.load(name)
    design = autopilot.design(vehicle)
    laws = [(s.outfcn, list(s.input_labels)) for s in (autopilot.heading_autopilot(design),
                                                      autopilot.speed_autopilot(design))]
    trim = vehicle.braking.mu * speed * speed
    duration = 4.0 * offset / speed + 200.0
    times = np.arange(0.0, duration, min(vehicle.turn_lag, vehicle.autopilot.thrust_lag) / 10.0)
    stage = np.stack([times[:-1], 0.5 * (times[:-1] + times[1:]), times[1:]], axis=1)

    def law(n, j, x, y, course, ground_speed):
        values = dict(x=x, y=y, x_ref=0.0, y_ref=speed * stage[n, j], course_ref=0.0, rate_ff=0.0,
                      speed_ref=speed, thrust_ff=trim, course=course, speed=ground_speed)
        return tuple(f(0.0, None, [values[k] for k in labels], {})[0] for f, labels in laws)

    wind = Wind(5.0, 90.0)
    steps = times.size - 1
    zeros = np.zeros((steps, disturbed.STAGES))
    flown = disturbed.fly(vehicle, law, disturbed.State(0.0, 0.0, speed, trim, offset, 0.0), times,
                          disturbed.Air(wind.east, wind.north, zeros, zeros),
                          disturbed.Sensor(*(np.zeros(steps) for _ in range(4))),
                          disturbed.Sampling(np.zeros(steps, bool), 0.0))
    reached = flown.x <= 0.0  # toward the track all the way until it reaches it (if it does: or from one side)
    first = int(np.argmax(reached)) if reached.any() else flown.x.size
    assert first > 0 and np.all(np.diff(flown.x[:first]) < 0.0)
    assert flown.x.min() >= -5e-3 * offset
    late = times >= duration - 20.0
    assert np.abs(flown.x[late]).max() < 1e-3  # m: no steady cross-track error
    assert np.abs(flown.course[late]).max() < 1e-6  # the ground course is the track's ...
    crab = math.asin(wind.east / flown.airspeed[-1])  # ... with the heading into the wind
    assert flown.heading[-1] == pytest.approx(-crab, abs=1e-6)
