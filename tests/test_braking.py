"""Tests of deconflict_opt.braking against independent references.

The references are a fine numerical integration of the braking ODEs (duration
measured by an event, not by the closed form), quadrature of ``dt = dV / |dV/dt|``,
and the Taylor series of the motion at the onset.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from deconflict_opt import braking
from deconflict_opt.braking import BrakingMode, BrakingProfile
from deconflict_opt.errors import InvalidInputError, InvalidTypeError
from deconflict_opt.vehicle import Braking

# ------------------------------------------------------------------ tolerances

ODE_RTOL = 1e-13
"""Integrator tolerance: ~450 ulps, just above the 100 ulps below which scipy refuses."""
ODE_ATOL = 1e-20
"""Near-pure relative control; non-zero only so the zero initial position has a scale."""
ODE_REL = 1e-11
"""Closed form vs integration: the agreement measured is <= 1e-13; 100x room for the
integrator's global error growth and event location, still far below any formula slip."""
QUAD_EPSREL = 1e-13
"""Accuracy requested from scipy.integrate.quad (it delivers ~1e-15 on these smooth integrands)."""
QUAD_REL = 1e-12
"""Closed form vs quadrature: 10x the accuracy requested from quad."""
ROUND_REL = 1e-13
"""Two stable floating-point evaluations of one quantity (position just before the end vs
the distance formula, the law vs its Taylor series): measured <= 7e-16, ~500 ulps allowed."""


# ------------------------------------------------------------------ cases

# (id, mode, v0, v_target, mass, mu, v_p)
CASES = [
    ("paper-active-11-4", "active", 11.0, 4.0, 25.0, 0.1, 5.0),
    ("paper-active-8-0", "active", 8.0, 0.0, 25.0, 0.1, 5.0),
    ("paper-active-9.5-6", "active", 9.5, 6.0, 25.0, 0.1, 5.0),
    ("paper-passive-11-4", "passive", 11.0, 4.0, 25.0, 0.1, None),
    ("paper-passive-8-5", "passive", 8.0, 5.0, 25.0, 0.1, None),
    ("multirotor-active-15-0", "active", 15.0, 0.0, 2.5, 0.02, 20.0),
    ("multirotor-active-15-7.5", "active", 15.0, 7.5, 2.5, 0.02, 20.0),
    ("multirotor-passive-15-7.5", "passive", 15.0, 7.5, 2.5, 0.02, None),
    ("multirotor-passive-15-1", "passive", 15.0, 1.0, 2.5, 0.02, None),
    # extremes: weak reverse thrust (atan(v0/v_p) near pi/2), very strong reverse
    # thrust (tiny angles), a passive speed ratio of 3000
    ("heavy-weak-thrust-active-60-0", "active", 60.0, 0.0, 1000.0, 1e-3, 0.5),
    ("light-strong-thrust-active-0.5-0.1", "active", 0.5, 0.1, 0.05, 2.0, 100.0),
    ("passive-ratio-3000", "passive", 30.0, 0.01, 5.0, 0.05, None),
]
ACTIVE_CASES = [c for c in CASES if c[1] == "active"]


def _params(cases):
    return pytest.mark.parametrize("case", [pytest.param(c[1:], id=c[0]) for c in cases])


def make(mode, v0, v_target, mass, mu, v_p) -> BrakingProfile:
    return braking.active(v0, v_target, mass, mu, v_p) if mode == "active" else braking.passive(v0, v_target, mass, mu)


def acceleration(p: BrakingProfile, v):
    """dV/dt of the ODE (docs/design.md, braking laws)."""
    thrust = p.v_p ** 2 if p.mode is BrakingMode.ACTIVE else 0.0
    return -p.mu / p.mass * (v * v + thrust)


def integrate(p: BrakingProfile):
    """Integrate (V, s) until V reaches v_target; the horizon is an a-priori bound, not p.duration."""
    k = p.mu / p.mass
    bounds = [(p.v0 - p.v_target) / (k * p.v_target ** 2)] if p.v_target > 0 else []
    if p.mode is BrakingMode.ACTIVE:
        bounds.append((p.v0 - p.v_target) / (k * p.v_p ** 2))  # |dV/dt| >= k v_p^2
    horizon = 1.01 * min(bounds)

    def reached(t, y):
        return y[0] - p.v_target

    reached.terminal, reached.direction = True, -1
    sol = solve_ivp(lambda t, y: [acceleration(p, y[0]), y[0]], (0.0, horizon), [p.v0, 0.0],
                    method="DOP853", rtol=ODE_RTOL, atol=ODE_ATOL, events=reached, dense_output=True)
    assert sol.status == 1 and len(sol.t_events[0]) == 1, "the target speed was never reached"
    return sol, sol.t_events[0][0], sol.y_events[0][0][1]


# ------------------------------------------------------------------ against references


@_params(CASES)
def test_matches_ode_integration(case):
    p = make(*case)
    sol, t_event, s_event = integrate(p)
    assert p.duration == pytest.approx(t_event, rel=ODE_REL, abs=0)
    assert p.distance == pytest.approx(s_event, rel=ODE_REL, abs=0)
    # interior points only: at the very end of a brake to zero the speed is 0 and has no relative error
    t = p.duration * np.array([0.0, 1e-3, 0.05, 0.25, 0.5, 0.75, 0.95])
    v_ode, s_ode = sol.sol(t)
    np.testing.assert_allclose(p.speed(t), v_ode, rtol=ODE_REL, atol=0)
    np.testing.assert_allclose(p.position(t), s_ode, rtol=ODE_REL, atol=0)


NEAR_EQUAL = [
    ("active-near-equal", "active", 10.0, 10.0 * (1 - 1e-9), 25.0, 0.1, 5.0),
    ("passive-near-equal", "passive", 10.0, 10.0 * (1 - 1e-9), 25.0, 0.1, None),
    ("active-slight", "active", 15.0, 14.999, 2.5, 0.02, 20.0),
]


@_params(CASES + NEAR_EQUAL)
def test_duration_and_distance_match_quadrature(case):
    """tau = int dV / |dV/dt| and S = int V dV / |dV/dt| over [v_target, v0]; also for
    targets within 1e-9 of v0, where the textbook atan/log differences cancel."""
    p = make(*case)
    opts = dict(epsabs=0.0, epsrel=QUAD_EPSREL, limit=200)
    tau, _ = quad(lambda v: -1.0 / acceleration(p, v), p.v_target, p.v0, **opts)
    dist, _ = quad(lambda v: -v / acceleration(p, v), p.v_target, p.v0, **opts)
    assert p.duration == pytest.approx(tau, rel=QUAD_REL, abs=0)
    assert p.distance == pytest.approx(dist, rel=QUAD_REL, abs=0)


@_params(CASES)
def test_position_at_small_t_matches_taylor_series(case):
    """s(t) = sum V^(n)(0) t^(n+1)/(n+1)!. Times are fractions of 1/(k (v0 + v_p)), below
    the series' radius of convergence in both laws, so four terms are exact to rounding."""
    p = make(*case)
    k, v0, v_p = p.mu / p.mass, p.v0, p.v_p or 0.0
    v1 = acceleration(p, v0)
    v2 = -2 * k * v0 * v1
    v3 = -2 * k * (v1 * v1 + v0 * v2)
    paper_errors = []
    for fraction in 10.0 ** -np.arange(4, 13):
        t = fraction / (k * (v0 + v_p))
        assert t < p.duration
        series = v0 * t + v1 * t ** 2 / 2 + v2 * t ** 3 / 6 + v3 * t ** 4 / 24
        assert p.position(t) == pytest.approx(series, rel=ROUND_REL, abs=0)
        if p.mode is BrakingMode.ACTIVE:
            theta0 = math.atan(v0 / v_p)
            paper = math.log(math.cos(theta0 - k * v_p * t) / math.cos(theta0)) / k
            paper_errors.append(abs(paper / series - 1))
    if paper_errors:  # the paper's form loses its digits here: this test would catch a return to it
        assert max(paper_errors) > ROUND_REL


# ------------------------------------------------------------------ shape of the profile


@_params(CASES)
def test_ends_are_exact_and_continuous(case):
    p = make(*case)
    tau = p.duration
    assert p.speed(0.0) == p.v0 and p.position(0.0) == 0.0
    assert p.speed(tau) == p.v_target and p.position(tau) == p.distance
    just_before_end = np.nextafter(tau, 0.0)
    scale = max(p.v0, p.v_p or 0.0)  # speeds near 0 are judged against the profile's speed scale
    assert abs(p.speed(just_before_end) - p.v_target) <= ROUND_REL * scale
    assert p.position(just_before_end) == pytest.approx(p.distance, rel=ROUND_REL, abs=0)
    assert p.speed(np.nextafter(0.0, 1.0)) == pytest.approx(p.v0, rel=ROUND_REL, abs=0)


@_params(CASES)
def test_before_onset_and_after_end_fly_straight(case):
    p = make(*case)
    tau = p.duration
    for dt in (1e-9, 0.5, 3.0, 1e3):
        assert p.speed(-dt) == p.v0
        assert p.position(-dt) == -p.v0 * dt
        assert p.speed(tau + dt) == p.v_target
        assert p.position(tau + dt) == pytest.approx(p.distance + p.v_target * dt, rel=ROUND_REL, abs=0)


@_params(CASES)
def test_speed_decreases_and_position_increases(case):
    p = make(*case)
    t = np.linspace(0.0, p.duration, 2001)
    v, s = p.speed(t), p.position(t)
    assert np.all(np.diff(v) < 0)
    assert np.all(np.diff(s) > 0)
    assert v[0] == p.v0 and v[-1] == p.v_target


@_params(CASES[:1] + CASES[3:4])
def test_vectorised(case):
    p = make(*case)
    t = np.array([[-1.0, 0.0, 0.3 * p.duration], [0.9 * p.duration, p.duration, p.duration + 2.0]])
    for method in (p.speed, p.position):
        out = method(t)
        assert isinstance(out, np.ndarray) and out.shape == t.shape
        np.testing.assert_array_equal(out, [[method(float(x)) for x in row] for row in t])
        assert type(method(1.0)) is float and type(method(np.float64(1.0))) is float
        assert isinstance(method([0.0, 1.0]), np.ndarray)


@pytest.mark.parametrize("make_profile", [
    lambda: braking.active(9.0, 9.0, 25.0, 0.1, 5.0),
    lambda: braking.passive(9.0, 9.0, 25.0, 0.1),
    lambda: braking.passive(0.0, 0.0, 25.0, 0.1),  # already stopped: nothing to brake
    lambda: braking.active(0.0, 0.0, 25.0, 0.1, 5.0),
], ids=["active", "passive", "passive-at-rest", "active-at-rest"])
def test_target_equal_to_v0_is_a_zero_duration_profile(make_profile):
    p = make_profile()
    assert p.duration == 0.0 and p.distance == 0.0
    t = np.array([-2.0, 0.0, 1.5, 40.0])
    np.testing.assert_array_equal(p.speed(t), np.full(4, p.v0))
    np.testing.assert_array_equal(p.position(t), p.v0 * t)


def test_profile_from_vehicle_braking():
    b = Braking(mass=25.0, mu=0.1, v_p=5.0)
    assert braking.profile(11.0, 4.0, b, "active") == braking.active(11.0, 4.0, 25.0, 0.1, 5.0)
    assert braking.profile(11.0, 4.0, b, BrakingMode.PASSIVE) == braking.passive(11.0, 4.0, 25.0, 0.1)
    p = braking.profile(11.0, 4.0, b, "passive")
    assert p.mode is BrakingMode.PASSIVE and p.v_p is None
    assert BrakingProfile("active", 11, 4, 25, 0.1, 5).mode is BrakingMode.ACTIVE


# ------------------------------------------------------------------ bad input

GOOD = dict(v0=10.0, v_target=4.0, mass=25.0, mu=0.1, v_p=5.0)


def _bad_values(mode):
    for field in GOOD if mode == "active" else set(GOOD) - {"v_p"}:
        for value in (math.nan, math.inf, -math.inf, -1.0):
            yield mode, field, value
        if field in ("mass", "mu", "v_p"):
            yield mode, field, 0.0


@pytest.mark.parametrize("mode, field, value", [*_bad_values("active"), *_bad_values("passive")])
def test_invalid_numbers_name_the_field(mode, field, value):
    kwargs = {**GOOD, field: value}
    if mode == "passive":
        del kwargs["v_p"]
    with pytest.raises(InvalidInputError, match=re.escape(f"{field} must be")) as info:
        getattr(braking, mode)(**kwargs)
    assert repr(value) in str(info.value)
    assert isinstance(info.value, ValueError)


@pytest.mark.parametrize("field", list(GOOD))
def test_wrong_types_name_the_field(field):
    with pytest.raises(InvalidTypeError, match=re.escape(f"{field} must be a real number, got '3'")):
        braking.active(**{**GOOD, field: "3"})


def test_passive_braking_to_zero_is_rejected():
    with pytest.raises(InvalidInputError, match=r"v_target must be > 0 for passive braking.*infinite time.*0\.0"):
        braking.passive(10.0, 0.0, 25.0, 0.1)


@pytest.mark.parametrize("mode", ["active", "passive"])
def test_target_above_v0_is_rejected(mode):
    b = Braking(25.0, 0.1, 5.0)
    with pytest.raises(InvalidInputError, match=r"v_target \(10\.5\) is above v0 \(10\.0\): braking cannot increase speed"):
        braking.profile(10.0, 10.5, b, mode)


def test_bad_mode():
    b = Braking(25.0, 0.1, 5.0)
    with pytest.raises(InvalidInputError, match=r"mode must be one of \['active', 'passive'\], got 'reverse'"):
        braking.profile(10.0, 4.0, b, "reverse")
    with pytest.raises(InvalidInputError, match="mode"):
        braking.profile(10.0, 4.0, b, "ACTIVE")  # the values are lower case
    with pytest.raises(InvalidTypeError, match="mode must be a BrakingMode or a string, got 1"):
        braking.profile(10.0, 4.0, b, 1)


def test_bad_braking_and_v_p_for_passive():
    with pytest.raises(InvalidTypeError, match=r"braking must be a Braking, got \(25, 0\.1, 5\)"):
        braking.profile(10.0, 4.0, (25, 0.1, 5), "active")
    with pytest.raises(InvalidInputError, match="v_p must be None for passive braking, got 5.0"):
        BrakingProfile(BrakingMode.PASSIVE, 10.0, 4.0, 25.0, 0.1, 5.0)
    with pytest.raises(InvalidTypeError, match="v_p must be a real number, got None"):
        BrakingProfile(BrakingMode.ACTIVE, 10.0, 4.0, 25.0, 0.1, None)


def test_bad_times():
    p = braking.active(10.0, 4.0, 25.0, 0.1, 5.0)
    for t in (math.nan, [0.0, math.inf]):
        with pytest.raises(InvalidInputError, match="t must be finite"):
            p.speed(t)
        with pytest.raises(InvalidInputError, match="t must be finite"):
            p.position(t)
    with pytest.raises(InvalidTypeError, match="t must be real"):
        p.position("soon")


# ------------------------------------------------------------------ property


@st.composite
def profiles(draw):
    mode = draw(st.sampled_from(["active", "passive"]))
    v0 = draw(st.floats(0.1, 100.0))
    low = 0.0 if mode == "active" else 1e-3  # passive: speed ratio up to 1000
    v_target = v0 * draw(st.floats(low, 1.0))
    mass, mu = draw(st.floats(0.1, 1000.0)), draw(st.floats(1e-3, 10.0))
    v_p = draw(st.floats(0.1, 100.0)) if mode == "active" else None
    return make(mode, v0, v_target, mass, mu, v_p)


@settings(max_examples=300, deadline=None)
@given(profiles())
def test_distance_is_the_integral_of_speed(p):
    tau = p.duration
    assert p.position(tau) == p.distance
    # the transient law itself (the last instant before the end) agrees with the distance formula
    assert p.position(np.nextafter(tau, 0.0)) == pytest.approx(p.distance, rel=ROUND_REL, abs=0)
    integral, _ = quad(p.speed, 0.0, tau, epsabs=0.0, epsrel=QUAD_EPSREL, limit=200)
    assert integral == pytest.approx(p.distance, rel=QUAD_REL, abs=0)
