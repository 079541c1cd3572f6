"""Disturbance models of the closed loop (deconflict_opt.flight.disturbances), checked against closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from deconflict_opt.errors import InvalidInputError, InvalidTypeError
from deconflict_opt.flight.disturbances import (PRESET_ALTITUDE, GnssNoise, Turbulence, Wind, seed_value,
                                                streams)
from deconflict_opt.units import FOOT, KNOT

SCALES = 4000
"""Record length in length scales: the statistical error of the variance is then about 2 %."""
MAX_LAG = 5000
"""Samples (100 length scales) beyond which the correlations are negligible (e^-100)."""
Z = 4.0
"""Allowed deviation in standard errors (the records are seeded: the check is deterministic)."""


@pytest.fixture(scope="module")
def record():
    turb = Turbulence.preset("moderate")
    return turb, turb.record(SCALES * turb.length_u, streams(7, 1)[0].turbulence)


def _rho(turb: Turbulence, which: str, lags: np.ndarray) -> np.ndarray:
    if which == "u":
        return turb.correlation_u(lags) / turb.sigma_u ** 2
    return turb.correlation_v(lags) / turb.sigma_v ** 2


def _bartlett_se(rho_of, k: int, n: int) -> float:
    """Standard error of a sample autocorrelation at lag k of n samples (Bartlett's formula, known zero
    mean), from the true correlation ``rho_of(m)`` at integer lags."""
    m = np.arange(-MAX_LAG, MAX_LAG + 1)
    return math.sqrt(np.sum(rho_of(m) ** 2 + rho_of(m + k) * rho_of(m - k)) / n)


@pytest.mark.parametrize("which", ["u", "v"])
def test_dryden_variance_matches_sigma_squared(record, which):
    turb, rec = record
    y = rec.longitudinal if which == "u" else rec.lateral
    sigma = turb.sigma_u if which == "u" else turb.sigma_v
    se = sigma ** 2 * _bartlett_se(lambda m: _rho(turb, which, m * rec.spacing), 0, y.size)
    assert abs(np.mean(y ** 2) - sigma ** 2) <= Z * se
    assert se / sigma ** 2 < 0.05  # (the check means something)


@pytest.mark.parametrize("which", ["u", "v"])
def test_dryden_autocorrelation_matches_the_closed_form_in_time(record, which):
    """Met at airspeed V, the gust's autocorrelation is the spatial one at ξ = V τ (Taylor):
    exp(-Vτ/L_u) longitudinally, (1 - Vτ/(2 L_v)) exp(-Vτ/L_v) laterally."""
    turb, rec = record
    speed = 12.0
    t = np.arange(0.0, SCALES * turb.length_u / speed, rec.spacing / speed)
    u, v = rec.at(speed * t)
    y = u if which == "u" else v
    sigma = turb.sigma_u if which == "u" else turb.sigma_v
    length = turb.length_u if which == "u" else turb.length_v
    for k in (5, 25, 50, 100, 150):
        tau = k * (t[1] - t[0])
        sample = np.mean(y[:-k] * y[k:]) / sigma ** 2
        exact = math.exp(-speed * tau / length) * (1.0 if which == "u" else 1.0 - speed * tau / (2.0 * length))
        assert exact == pytest.approx(float(_rho(turb, which, speed * tau)), abs=1e-12)
        se = _bartlett_se(lambda m: _rho(turb, which, m * rec.spacing), k, y.size)
        assert abs(sample - exact) <= Z * se, (k, sample, exact, se)


def test_the_lateral_correlation_crosses_zero_at_two_length_scales(record):
    turb, _ = record
    assert turb.correlation_v(2.0 * turb.length_v) == pytest.approx(0.0, abs=1e-15)
    assert turb.correlation_v(3.0 * turb.length_v) < 0.0 < turb.correlation_u(3.0 * turb.length_u)


def test_presets_are_the_mil_f_8785c_low_altitude_intensities():
    h_ft = PRESET_ALTITUDE / FOOT
    a = 0.177 + 0.000823 * h_ft
    for name, w20_kt in (("light", 15.0), ("moderate", 30.0), ("severe", 45.0)):
        turb = Turbulence.preset(name)
        assert turb.sigma_u == turb.sigma_v == pytest.approx(0.1 * w20_kt * KNOT / a ** 0.4, rel=1e-12)
        assert turb.length_u == turb.length_v == pytest.approx(h_ft / a ** 1.2 * FOOT, rel=1e-12)
    assert Turbulence.preset("light").sigma_u == pytest.approx(1.2296, abs=1e-4)
    assert Turbulence.preset("moderate").length_u == pytest.approx(202.29, abs=1e-2)
    # at 1000 ft the model meets the medium/high-altitude one: sigma_u = sigma_w, L_u = 1000 ft
    top = Turbulence.preset("light", altitude=1000.0 * FOOT)
    assert top.sigma_u == pytest.approx(0.1 * 15.0 * KNOT, rel=1e-3)
    assert top.length_u == pytest.approx(1000.0 * FOOT, rel=2e-3)


def test_same_seed_same_record_and_independent_uav_streams():
    turb = Turbulence.preset("light")
    a = turb.record(500 * turb.length_u, streams(3, 2)[0].turbulence)
    again = turb.record(500 * turb.length_u, streams(3, 2)[0].turbulence)
    other = turb.record(500 * turb.length_u, streams(3, 2)[1].turbulence)
    np.testing.assert_array_equal(a.longitudinal, again.longitudinal)
    np.testing.assert_array_equal(a.lateral, again.lateral)
    assert not np.array_equal(a.longitudinal, turb.record(500 * turb.length_u, streams(4, 2)[0].turbulence).longitudinal)
    # independent: the cross-correlation at zero lag is within its statistical error of 0
    se = turb.sigma_u ** 2 * _bartlett_se(lambda m: _rho(turb, "u", m * a.spacing), 0, a.longitudinal.size) / math.sqrt(2)
    assert abs(np.mean(a.longitudinal * other.longitudinal)) <= Z * se
    # and a UAV's turbulence and noise streams differ
    s = streams(3, 1)[0]
    assert s.turbulence.standard_normal() != s.noise.standard_normal()


def test_wind_blows_from_its_direction():
    north = Wind(5.0, 0.0)  # from the north: towards the south
    assert (north.east, north.north) == pytest.approx((0.0, -5.0), abs=1e-12)
    east = Wind(4.0, 90.0)  # from the east: towards the west
    assert (east.east, east.north) == pytest.approx((-4.0, 0.0), abs=1e-12)
    assert Wind(3.0, 225.0).east == pytest.approx(3.0 / math.sqrt(2.0))  # from the south-west: to the north-east
    assert Wind(1.0, -90.0).from_deg == 270.0 and Wind(1.0, 720.0).from_deg == 0.0


def test_gnss_noise_statistics_and_zero_sigma():
    rng = streams(0, 1)[0].noise
    err = GnssNoise(2.0, 0.5).errors(40000, rng)
    for values, sigma in ((err.x, 2.0), (err.y, 2.0), (err.vx, 0.5), (err.vy, 0.5)):
        assert abs(np.std(values) - sigma) <= Z * sigma / math.sqrt(2 * values.size)
    assert abs(np.corrcoef(err.x[:-1], err.x[1:])[0, 1]) <= Z / math.sqrt(values.size)  # white
    zero = GnssNoise(0.0, 0.0).errors(10, streams(0, 1)[0].noise)
    assert not np.any(zero.x) and not np.any(zero.vy)


@pytest.mark.parametrize("make, error, match", [
    (lambda: Wind(-1.0, 0.0), InvalidInputError, r"Wind.speed must be >= 0, got -1.0"),
    (lambda: Wind(float("nan"), 0.0), InvalidInputError, r"Wind.speed must be finite, got nan"),
    (lambda: Wind(5.0, float("inf")), InvalidInputError, r"Wind.from_deg must be finite, got inf"),
    (lambda: Wind("5", 0.0), InvalidTypeError, r"Wind.speed must be a real number, got '5'"),
    (lambda: Turbulence(-1.0, 1.0, 100.0, 100.0), InvalidInputError, r"Turbulence.sigma_u must be >= 0, got -1.0"),
    (lambda: Turbulence(1.0, 1.0, 100.0, 0.0), InvalidInputError, r"Turbulence.length_v must be > 0, got 0.0"),
    (lambda: Turbulence.preset("gusty"), InvalidInputError, r"preset name must be one of .*got 'gusty'"),
    (lambda: Turbulence.preset(3), InvalidTypeError, r"preset name must be a str, got 3"),
    (lambda: Turbulence.preset("light", altitude=500.0), InvalidInputError, r"altitude must be within .*got 500.0"),
    (lambda: GnssNoise(-0.1, 0.0), InvalidInputError, r"GnssNoise.position_sigma must be >= 0, got -0.1"),
    (lambda: GnssNoise(1.0, float("nan")), InvalidInputError, r"GnssNoise.velocity_sigma must be finite, got nan"),
    (lambda: GnssNoise(1.0, 0.1, rate_hz=0.0), InvalidInputError, r"GnssNoise.rate_hz must be > 0, got 0.0"),
    (lambda: seed_value(-1), InvalidInputError, r"seed must be >= 0, got -1"),
    (lambda: seed_value(1.5), InvalidTypeError, r"seed must be an int, got 1.5"),
    (lambda: Turbulence.preset("light").record(100.0, 7), InvalidTypeError, r"rng must be a numpy.random.Generator"),
])
def test_bad_input_names_field_and_value(make, error, match):
    with pytest.raises(error, match=match):
        make()
