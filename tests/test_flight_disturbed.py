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
