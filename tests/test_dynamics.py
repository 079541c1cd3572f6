"""The dynamic model: planned motion against the independent flight simulation, the dip bound, solve()."""

from __future__ import annotations

import dataclasses
import math
import zlib
from pathlib import Path

import casadi as ca
import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

import deconflict_opt as dc
from deconflict_opt.cli import EXAMPLES
from deconflict_opt.optimiser.dynamic.formulation import dip_margin
from deconflict_opt.optimiser.dynamic.model import BARELY_TURNS, OTHER_WAY_ONSETS
from deconflict_opt.dynamics import Motion, MotionKind, SpeedLaw
from deconflict_opt.errors import InvalidInputError
from deconflict_opt.resolution import Manoeuvre
from deconflict_opt.simulation import fly

pytestmark = pytest.mark.slow  # (its solves take minutes: make test-fast leaves it out)
NAMES = ("x0", "y0", "k0", "v0", "omega", "tau", "kdrag", "v_p", "accel", "sigma")
LAW_LABEL = {"hold": "none", "active": "active", "passive": "passive", "ramp_down": "decel", "ramp_up": "accel"}


def _planned(kind, values, commands):
    """Compiled (entry position, exit position, course, speed) of a Motion at time t."""
    p = ca.SX.sym("p", len(NAMES))
    x = ca.SX.sym("x", 5)
    t = ca.SX.sym("t")
    m = Motion(kind, {n: p[i] for i, n in enumerate(NAMES)}, x[0], x[1], x[2], x[3], x[4])
    f = ca.Function("m", [x, p, t], [m.entry_position(t), m.exit_position(t), m.course(t), m.speed(t), m.entry_end])
    return lambda time: [np.array(v).ravel() for v in f(commands, [values[n] for n in NAMES], time)]


CASES = [(model, law) for model in ("paper", "multirotor", "fixed_wing") for law in SpeedLaw]


@pytest.mark.parametrize("model,law", CASES)
def test_planned_motion_equals_the_flight_simulation(model, law):
    """Closed-form courses and speeds plus quadrature against an adaptive ODE integration."""
    rng = np.random.default_rng(zlib.crc32(f"{model}/{law}".encode()))
    v = dc.Vehicle.load(model)
    v0 = 0.5 * (max(v.min_speed, 1.0) + v.max_speed)
    omega = math.radians(v.max_turn_rate_deg_s)
    for _ in range(3):
        theta = rng.uniform(-1.2, 1.2)
        if law in ("active", "passive", "ramp_down"):
            v_e = rng.uniform(max(v.min_speed, 0.3 * v0), 0.95 * v0)
        elif law == "ramp_up":
            v_e = rng.uniform(1.02 * v0, v.max_speed)
        else:
            v_e = v0
        t_turn, t_brake = rng.uniform(0.0, 5.0, 2)
        kind = MotionKind(True, v.turn_lag > 0.0, law)
        values = dict(x0=rng.uniform(-100, 100), y0=rng.uniform(-100, 100), k0=rng.uniform(0, 2 * math.pi), v0=v0,
                      omega=omega, tau=v.turn_lag, kdrag=v.braking.mu / v.braking.mass, v_p=v.braking.v_p,
                      accel=v.max_accel, sigma=math.copysign(1.0, theta))
        plan = _planned(kind, values, [theta, t_turn, v_e, t_brake, 0.0])
        entry_end = float(plan(0.0)[4][0])
        t_exit = entry_end + rng.uniform(1.0, 30.0)
        plan = _planned(kind, values, [theta, t_turn, v_e, t_brake, t_exit])
        uav = dc.UAV("A", values["x0"], values["y0"], math.degrees(values["k0"]), v0, v)
        flight = fly(uav, Manoeuvre("A", 0.0, v_e, t_turn, t_brake, LAW_LABEL[law], t_exit, math.degrees(theta)))
        scale = v0 * (t_exit + 60.0)
        for t in np.linspace(0.0, t_exit + 3 * (abs(theta) / omega + 20 * v.turn_lag) + 10.0, 40):
            entry, exit_, course, speed, _ = plan(t)
            position = entry if t <= t_exit else exit_
            state = flight.state(t)[:, 0]
            assert np.hypot(*(position - state[:2])) <= 1e-8 * scale + 1e-6, (t, position, state)
            assert abs(math.remainder(course[0] - state[2], 2 * math.pi)) <= 1e-6
            assert abs(speed[0] - state[4]) <= 1e-7 * v0


def test_turn_is_aperiodic_and_rate_limited():
    v = dc.Vehicle.load("paper")
    omega, theta = math.radians(v.max_turn_rate_deg_s), math.radians(30.0)
    plan = _planned(MotionKind(True, True, "hold"), dict(x0=0.0, y0=0.0, k0=0.0, v0=10.0, omega=omega,
                    tau=v.turn_lag, kdrag=1.0, v_p=1.0, accel=1.0, sigma=1.0), [theta, 0.0, 10.0, 0.0, 1e6])
    t = np.linspace(0.0, 120.0, 2001)
    course = np.array([plan(s)[2][0] for s in t])
    assert np.all(np.diff(course) >= -1e-15)          # monotone: no overshoot
    assert course.max() <= theta + 1e-12
    assert course[-1] == pytest.approx(theta, abs=1e-9)
    assert np.max(np.diff(course) / np.diff(t)) <= omega * (1 + 1e-9)


def test_dip_bound_holds_between_samples():
    """Random smooth relative motions: if every sample clears d² by the dip margin, the continuous
    distance never drops below d (the lemma of the dynamic formulation)."""
    rng = np.random.default_rng(7)
    worst = math.inf
    for _ in range(400):
        k = rng.integers(1, 4)
        amp, freq, phase = rng.uniform(1, 50, k), rng.uniform(0.01, 0.5, k), rng.uniform(0, 2 * np.pi, (k, 2))
        r0, w = rng.uniform(-300, 300, 2), rng.uniform(-20, 20, 2)
        vbar = np.hypot(*w) + np.sum(amp * freq) * math.sqrt(2)
        abar = np.sum(amp * freq ** 2) * math.sqrt(2)
        span, n = rng.uniform(5, 120), int(rng.integers(4, 16))

        def r(t, amp=amp, freq=freq, phase=phase, r0=r0, w=w):
            t = np.asarray(t)[..., None]
            wave = np.stack([np.sum(amp * np.sin(freq * t + phase[:, 0]), -1), np.sum(amp * np.cos(freq * t + phase[:, 1]), -1)], -1)
            return r0 + w * t + wave

        nodes = np.linspace(0.0, span, n + 1)
        f = np.sum(r(nodes) ** 2, -1)
        h = span / n
        clear = f - dip_margin(f, vbar, abar, h)
        if clear.min() <= 0:
            continue
        d = math.sqrt(clear.min())  # the largest d the samples certify
        dense = np.sqrt(np.sum(r(np.linspace(0.0, span, 20001)) ** 2, -1)).min()
        assert dense >= d * (1 - 1e-12)
        worst = min(worst, dense / d)
    assert worst < 1.5  # the test did exercise tight cases


@pytest.fixture(scope="module")
def fig7():
    return dc.Encounter.from_pair(EXAMPLES["fig7"][1], dc.Vehicle.load("paper"))


@pytest.fixture(scope="module")
def fig7_solved(fig7):
    return {m: dc.solve(fig7, method=m) for m in ("ipopt", "sqp")}


def test_dynamic_fig7_is_optimal_verified_and_agrees(fig7, fig7_solved):
    ideal = dc.solve(dc.Encounter.from_pair(EXAMPLES["fig7"][1], dc.Vehicle.ideal()))
    for res in fig7_solved.values():
        assert res.status is dc.Status.OPTIMAL and res.dynamic
        check = res.verify()
        assert check.ok, check.violations
        assert check.min_separation >= fig7.d_min * (1 - 1e-6)
        assert res.objective >= ideal.objective
        for m in res.manoeuvres:
            assert math.isfinite(m.return_time) and m.return_time > 0
            assert res.time_loss[m.uav] > 0
    a, b = (fig7_solved[m].objective for m in ("ipopt", "sqp"))
    assert abs(a - b) <= 1e-6 * a


def test_dynamic_trajectory_turns_back_to_the_programme(fig7, fig7_solved):
    res = fig7_solved["ipopt"]
    tr = res.trajectory([0.0, res.horizon + 100.0])
    for i, u in enumerate(fig7.uavs):
        assert tr.course_deg[i, 0] == pytest.approx(u.course_deg % 360)
        assert math.remainder(tr.course_deg[i, 1] - u.course_deg, 360) == pytest.approx(0.0, abs=1e-6)
        assert tr.speed[i, 1] == pytest.approx(u.speed, rel=1e-9)


def test_speed_only_manoeuvre_enumerates_braking_modes():
    pair = EXAMPLES["fig8"][1]
    base = dc.Encounter.from_pair(pair, dc.Vehicle.load("paper"))
    enc = dc.Encounter(tuple(dc.UAV(u.name, u.x, u.y, u.course_deg, u.speed, u.vehicle, can_turn=False)
                             for u in base.uavs), base.d_min)
    res = dc.solve(enc)
    assert res.status is dc.Status.OPTIMAL
    assert any(m.braking in ("active", "passive") for m in res.manoeuvres)
    assert any(a.label.startswith("braking") for a in res.alternatives)
    assert res.verify().ok
    # every combination lists its speed laws, typed; the answer's is the cheapest optimal one's
    assert all(len(a.speed_laws) == 2 and all(isinstance(law, dc.SpeedLaw) for law in a.speed_laws)
               for a in res.alternatives)
    best = min((a for a in res.alternatives if a.status is dc.Status.OPTIMAL), key=lambda a: a.objective)
    assert best.objective == res.objective
    held = [abs(m.speed - u.speed) <= 1e-9 * u.speed for m, u in zip(res.manoeuvres, enc.uavs)]
    assert [m.braking for m in res.manoeuvres] == ["none" if h else LAW_LABEL[law]
                                                    for h, law in zip(held, best.speed_laws)]
    assert {dc.SpeedLaw.ACTIVE, dc.SpeedLaw.PASSIVE} <= {law for a in res.alternatives for law in a.speed_laws}


def test_mixing_ideal_and_real_vehicles_is_refused(fig7):
    a, b = fig7.uavs
    enc = dc.Encounter((a, dc.UAV(b.name, b.x, b.y, b.course_deg, b.speed, dc.Vehicle.ideal())), fig7.d_min)
    with pytest.raises(InvalidInputError, match="ideal"):
        dc.solve(enc)


def test_non_cooperative_uav_flies_its_programme(fig7):
    a, b = fig7.uavs
    enc = dc.Encounter((a, dc.UAV(b.name, b.x, b.y, b.course_deg, b.speed, b.vehicle, can_turn=False,
                                  can_change_speed=False)), fig7.d_min)
    res = dc.solve(enc)
    assert res.status is dc.Status.OPTIMAL
    assert res.manoeuvre(b.name).course_change_deg == 0.0 and res.manoeuvre(b.name).speed == b.speed
    assert res.verify().ok


_states = st.tuples(st.floats(-300, 300), st.floats(-300, 300), st.floats(0, 360), st.floats(0, 15),
                    st.booleans(), st.booleans())
_MULTIROTOR = dc.Vehicle.load("multirotor")


@given(st.lists(_states, min_size=2, max_size=3), st.sampled_from(["ipopt", "sqp"]))
@example([(0, 0, 0, 10, True, True), (0, 200, 180, 10, True, True)], "ipopt")       # head-on
@example([(0, 0, 90, 10, True, True), (0, 10, 90, 10, True, True)], "ipopt")        # parallel, too close
@example([(0, 0, 90, 10, True, True), (-100, 30, 90, 10, True, True)], "sqp")       # zero relative speed
@example([(0, 0, 90, 0, True, True), (100, 0, 270, 8, False, True)], "ipopt")       # hovering, speed only
@example([(0, 0, 0, 0, False, True), (0, -21, 0, 1, False, False)], "ipopt")       # hovering, may only brake
@example([(0, 0, 0, 5e-324, False, True), (0, -22, 0, 1, True, False)], "ipopt")   # all but hovering, overtaken
@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_dynamic_encounters_never_raise_and_optimal_verifies(states, method):
    uavs = tuple(dc.UAV(f"U{i}", x, y, k, v, _MULTIROTOR, t, s) for i, (x, y, k, v, t, s) in enumerate(states))
    res = dc.solve(dc.Encounter(uavs, d_min=20.0), method=method)
    assert isinstance(res.status, dc.Status) and math.isfinite(res.objective)
    if res.status is dc.Status.OPTIMAL:
        check = res.verify()
        assert check.ok, check.violations


def _nudged(enc, metres, seed=0):
    """The encounter one sensor update later: every UAV's position moved by a few metres."""
    rng = np.random.default_rng(seed)
    return dc.Encounter(tuple(dc.UAV(u.name, u.x + rng.normal(0, metres), u.y + rng.normal(0, metres), u.course_deg,
                                     u.speed, u.vehicle) for u in enc.uavs), enc.d_min)


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
def test_replanning_keeps_the_choice_and_matches_the_full_enumeration(fig7, fig7_solved, method):
    first = fig7_solved[method]
    same = dc.solve(fig7, method=method, warm_start=first, keep_choice=True)
    assert same.stats.starts == 1 and same.alternatives[0].label == "previous choice"
    assert same.objective == pytest.approx(first.objective, rel=1e-9)
    assert same.stats.iterations < first.stats.iterations / 10
    moved = _nudged(fig7, 0.01 * fig7.d_min)
    replanned = dc.solve(moved, method=method, warm_start=first, keep_choice=True)
    full = dc.solve(moved, method=method)
    assert replanned.status is dc.Status.OPTIMAL and replanned.stats.starts == 1
    assert replanned.alternatives[0].sides == first.alternatives[[a.objective for a in first.alternatives]
                                                                  .index(first.objective)].sides
    assert replanned.objective == pytest.approx(full.objective, rel=1e-6)
    check = replanned.verify()
    assert check.ok and check.min_separation >= fig7.d_min * (1 - 1e-6)


def test_replanning_from_another_structure_runs_the_full_enumeration(fig7, fig7_solved):
    a, b = fig7.uavs
    frozen = dc.Encounter((a, dc.UAV(b.name, b.x, b.y, b.course_deg, b.speed, b.vehicle, can_turn=False)), fig7.d_min)
    res = dc.solve(frozen, warm_start=fig7_solved["ipopt"], keep_choice=True)
    assert res.status is dc.Status.OPTIMAL and res.stats.starts > 1
    assert res.objective == pytest.approx(dc.solve(frozen).objective, rel=1e-9)


def test_replanning_needs_a_resolution(fig7):
    with pytest.raises(InvalidInputError, match="keep_choice"):
        dc.solve(fig7, warm_start={"UAV1": (50.0, 7.7)}, keep_choice=True)


@pytest.mark.parametrize("case", [5, 11, "three_uav"])
def test_planned_separation_of_every_pair_is_the_flown_one(case):
    """Binding or not, each pair's planned closest approach (distance and time) is the ODE flight's
    (in the three-UAV example UAV1 and UAV3 dip twice, the first time between samples)."""
    from pathlib import Path

    from validation.dynamic import encounter

    examples = Path(__file__).resolve().parents[1] / "examples"
    enc = dc.load_encounter(examples / "three_uav.toml") if case == "three_uav" else encounter(case)
    res = dc.solve(enc)
    assert res.status is dc.Status.OPTIMAL
    flown = res.verify().separations
    assert len(flown) == len(res.separations) == 3
    for plan, fly_ in zip(res.separations, flown):
        assert (plan.first, plan.second) == (fly_.first, fly_.second)
        assert plan.distance == pytest.approx(fly_.distance, rel=1e-6)
        assert plan.time == pytest.approx(fly_.time, abs=1e-3 * plan.time)


def _circling_search():
    """The compiled closest-approach search on two UAVs (one circling, one straight) and a zone centre,
    and the distance of a row at a time, from the same closed forms in numpy."""
    from deconflict_opt.optimiser import closest_search

    radius, rate = 1000.0, 0.02

    def motion(i, t, lib):
        if i == 0:
            c, s = lib.cos(rate * t), lib.sin(rate * t)
            return ((radius * c, radius * s), (-radius * rate * s, radius * rate * c),
                    (-radius * rate ** 2 * c, -radius * rate ** 2 * s))
        return (-1500.0 + 30.0 * t, 200.0 + 0.0 * t), (30.0 + 0.0 * t, 0.0 * t), (0.0 * t, 0.0 * t)

    centre = (300.0, 900.0)
    search = closest_search.newton_search("test", [], lambda i, t: [ca.vertcat(*v) for v in motion(i, t, ca)],
                                          [(0, 1), (1, -1)], [None, ca.vertcat(*centre)])

    def distance(t, row):
        a, b = row
        other = motion(b, t, np)[0] if b >= 0 else centre
        return float(math.hypot(*np.subtract(other, motion(a, t, np)[0])))

    return search, distance


@pytest.mark.parametrize("row, span", [((0, 1), (20.0, 80.0, 30.0, 20.0)), ((0, 1), (0.0, 40.0, 5.0, 20.0)),
                                       ((1, -1), (0.0, 120.0, 100.0, 60.0))])
def test_closest_approach_search_finds_the_brute_force_minimum(row, span):
    """The Newton search of the planned closest approach against a dense grid refined by a bounded
    scalar minimiser, on a circling and a straight UAV (and a UAV passing a zone)."""
    from scipy.optimize import minimize_scalar

    from deconflict_opt.optimiser import closest_search

    search, distance = _circling_search()
    lo, hi = span[0], span[1]
    grid = np.linspace(lo, hi, 20001)
    values = [distance(t, row) for t in grid]
    k = int(np.argmin(values))
    fine = minimize_scalar(lambda t: distance(t, row), bounds=(grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]),
                           method="bounded", options={"xatol": 1e-10})
    if values[k] < fine.fun:  # a minimum at an end of the span, which the bounded search only nears
        fine.fun, fine.x = values[k], grid[k]
    q = 0 if row == (0, 1) else 1
    [(found, d, t)] = closest_search.run(search, [], [(q, *span)], 2)
    ends = [(distance(end, row), end) for end in (lo, hi)]  # the caller's candidates (samples)
    d, t = min([(d, t)] + ends)
    assert found == q
    assert d == pytest.approx(fine.fun, rel=1e-10)
    assert t == pytest.approx(fine.x, abs=1e-3)


def _answer_setup(enc):
    """The model, the NLP setup and the solution ``x`` of an encounter's IPOPT answer."""
    from deconflict_opt.optimiser.dynamic.model import DynamicModel
    from deconflict_opt.optimiser.problem import Problem
    from deconflict_opt.optimiser.starts import guess_start

    res = dc.solve(enc)
    weights = dc.Weights()
    problem = Problem(enc, weights, dc.Limits())
    start = guess_start(problem, res)
    model, warm = DynamicModel(problem, weights), res.warm
    return model, model.setup(start.theta, start.speed, warm.sides, warm.laws, warm.exit_lag, warm), warm.x


def test_restarts_move_the_exits_and_windows_as_documented():
    """Each restart of an answer (3 paper UAVs): the exits moved by the stated factor toward the entry
    window's end or the first exit, the windows then covering the transients; the entry window's end
    halfway to the latest it may be; none that would not move."""
    from validation.dynamic import encounter

    model, setup, x = _answer_setup(encounter(209))
    exits = setup.nlp.structure.exits
    e, t1 = x[exits], x[-3]
    _, motion = model.motion(setup, x)
    assert np.all(np.abs(motion.theta) >= BARELY_TURNS)  # (no UAV to turn the other way)
    starts = {label: start for label, start, theta in model.restarts(setup, motion)}
    expected = {f"exits {toward} × {f:g}": t1 + f * (e - t1)
                for toward, f in (("earlier", 0.8), ("earlier", 0.9), ("earlier", 0.95), ("later", 1.05))}
    expected["exits closer × 0.5"] = e.min() + 0.5 * (e - e.min())
    first = e.copy()
    first[np.argmin(e)] = t1 + 0.95 * (e.min() - t1)
    expected["exits first × 0.95"] = first
    assert set(starts) == set(expected) | {"entry window longer"}
    for label, moved in expected.items():
        start = starts[label]
        np.testing.assert_allclose(start[exits], moved, rtol=1e-12, err_msg=label)
        report = setup.nlp.report_at(start, setup.p)
        assert start[-2] == pytest.approx(moved.min(), rel=1e-12)  # X_lo: the first exit
        assert start[-1] * model.time_scale == pytest.approx(float(np.max(report.exit_end)), rel=1e-12)
    longer = starts["entry window longer"]
    latest = x[-2] if setup.nlp.structure.entry_samples else min(x[-2], model.entry_cap / model.time_scale)
    assert longer[-3] == pytest.approx(0.5 * (t1 + latest), rel=1e-12)
    np.testing.assert_array_equal(longer[:-3], x[:-3])
    assert model.moved_exits(setup, x, "earlier", 1.0) is None


def test_a_uav_that_barely_turns_is_tried_turning_the_other_way():
    """Campaign seed 201's IPOPT answer: U1 turns right by 0.008°, less than BARELY_TURNS, in a course
    window that holds both ways. Its other-way starts: U1's window the left one (the others' as they
    were), U1's course change 0, its onset as it was and moved the stated share of the way to the first
    exit, every other variable as it was but the windows, which cover the transients."""
    from validation.dynamic import encounter

    model, setup, x = _answer_setup(encounter(201))
    _, motion = model.motion(setup, x)
    theta = motion.theta
    assert np.nonzero(np.abs(theta) < BARELY_TURNS)[0].tolist() == [1] and theta[1] > 0.0
    turn = setup.nlp.structure.variables.index((1, "t_turn"))
    ways = model.other_ways(setup, motion)
    assert [label for label, _, _ in ways] == ["U1 turns the other way",
                                                "U1 turns the other way, onset 0.5 of the way to the first exit"]
    for (_, start, other), share in zip(ways, OTHER_WAY_ONSETS):
        assert other[1] < 0.0 and np.array_equal(other[[0, 2]], theta[[0, 2]])
        assert start[turn - 1] == 0.0 and start[turn] == pytest.approx(x[turn] + share * (x[-2] - x[turn]))
        kept = np.ones(x.size, dtype=bool)
        kept[[turn - 1, turn, -3, -2, -1]] = False
        np.testing.assert_array_equal(start[kept], x[kept])
        report = setup.nlp.report_at(start, setup.p)
        assert start[-3] * model.time_scale == pytest.approx(float(np.max(report.entry_end)), rel=1e-12)
        assert start[-2] == min(start[setup.nlp.structure.exits])
        other_setup = model.setup(other, motion.v_e, (1,) * len(setup.nlp.structure.rows), setup.laws)
        assert other_setup.lbx[turn - 1] < 0.0 == other_setup.ubx[turn - 1]


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
def test_turning_the_other_way_finds_the_cheaper_choice(method):
    """Campaign seed 745 (3 multirotors): every start left U2 at θ = 0, the bound of its right-turn
    window (0.0129274). Turned the other way it is 22 % cheaper (0.0101378, by -2.65°), for both
    methods, and flies clear. (With U0 and U2 braking too, 0.00931634, which the search finds without
    its budget of refinements: :data:`deconflict_opt.optimiser.search.MAX_REFINEMENTS`.)"""
    from validation.dynamic import encounter

    enc = encounter(745)
    res = dc.solve(enc, method=method)
    assert res.status is dc.Status.OPTIMAL
    assert res.objective <= 0.010137835153 * (1 + 1e-6)
    assert res.manoeuvres[2].course_change_deg < -1.0
    check = res.verify()
    assert check.ok and min(s.distance for s in check.separations) >= enc.d_min * (1 - 1e-4)


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
def test_an_encounter_solved_only_from_the_recovery_motion_is_optimal(method):
    """Closed-loop campaign seed 249 (3 fixed-wing UAVs, the first unable to turn): every analytic
    start's NLP is infeasible and only the recovery motion's is not; the dynamic NLP solved from it is
    optimal and flies clear (it was a numerical error, the recovery motion not re-solved)."""
    from validation.closed_loop import case_encounter

    enc = case_encounter(249)
    res = dc.solve(enc, method=method)
    assert res.status is dc.Status.OPTIMAL
    assert any(a.label == "recovery" and a.status is dc.Status.OPTIMAL for a in res.alternatives)
    check = res.verify()
    assert check.ok and min(s.distance for s in check.separations) >= enc.d_min * (1 - 1e-4)


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
def test_a_back_end_claiming_success_with_a_non_finite_answer_is_a_numerical_error(method, monkeypatch):
    """A back-end's "optimal" with a non-finite x (an exit time run off to infinity) is not read as a
    motion: every alternative is a numerical error, without a warning from arithmetic on inf - inf (the
    hypothesis test below met them)."""
    import warnings

    from deconflict_opt.optimiser.backends import ipopt, sqp
    from validation.dynamic import encounter

    module = ipopt if method == "ipopt" else sqp
    real = module.solve

    def infinite_answer(*args, **kwargs):
        res = real(*args, **kwargs)
        return dataclasses.replace(res, x=np.full_like(res.x, np.inf), status=dc.Status.OPTIMAL)

    monkeypatch.setattr(module, "solve", infinite_answer)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        res = dc.solve(encounter(2), method=method)
    assert res.status is not dc.Status.OPTIMAL
    assert res.alternatives and all(a.status is dc.Status.NUMERICAL_ERROR for a in res.alternatives)


@pytest.mark.parametrize("seed, agreed", [(201, 0.00628852747682), (209, 0.210984555283), (601, 0.00342226984279),
                                          (629, 0.475974655351), (873, 0.0271434326332)])
def test_both_methods_reach_where_they_had_settled_apart(seed, agreed):
    """Campaign encounters (3 UAVs) where the methods had settled 4e-6 to 5 % apart, until both reached
    ``agreed``: 209, IPOPT's restarts, cold, found its own optimum again; 601, the SQP crawled to its
    iteration limit on the cheapest sides; 629, IPOPT's first round of restarts found a cheaper optimum,
    but only a second round from it the SQP's; 873, only IPOPT's restart with the exits earlier × 0.8
    found the cheapest, the SQP's with × 0.9 does; 201, U1 barely turns, and only IPOPT followed the
    valley of its onset to a later turn the other way (the SQP stopped on its saddle points). The search
    over the discrete choices may find cheaper ones: each method's is at most ``agreed`` and flies clear."""
    from validation.dynamic import encounter

    enc = encounter(seed)
    for method in ("ipopt", "sqp"):
        res = dc.solve(enc, method=method, qp_solver="daqp")
        assert res.status is dc.Status.OPTIMAL, method
        assert res.objective <= agreed * (1 + 1e-6), method
        assert res.verify().ok, method


def _choice(model, start_theta, laws, sides):
    """A start's discrete choice: each UAV's course interval and speed law, each row's side."""
    return tuple(model.interval_of(i, t) for i, t in enumerate(start_theta)), tuple(laws), tuple(sides)


def test_the_neighbours_of_an_answer_change_one_discrete_choice_each():
    """The neighbours of a 2-multirotor answer: each differs from it in exactly one of its UAVs' course
    interval or speed law or its pair's side, and together they hold every other value of each."""
    from validation.dynamic import encounter

    model, setup, x = _answer_setup(encounter(10))
    _, motion = model.motion(setup, x)
    sides = (1,)  # (the moves are relative to the answer's choice)
    here = _choice(model, motion.theta, setup.laws, sides)
    seen = set()
    for start in model.neighbours(setup, motion, sides):
        there = _choice(model, start.theta, start.laws, start.sides)
        changed = [(part, i) for part in range(3) for i in range(len(here[part])) if here[part][i] != there[part][i]]
        if start.sides != sides:  # (a course interval's start with the sides it is beyond, or a side flipped)
            changed = [(part, i) for part, i in changed if part != 2] or [(2, 0)]
        assert len(changed) == 1, start.label
        part, i = changed[0]
        seen.add((part, i, there[part][i]))
    every = {(0, i, c) for i in range(2) for c in model.course_intervals(i) if c != here[0][i]}
    every |= {(1, i, law) for i in range(2) for law in model.speed_laws(i) if law != here[1][i]}
    every |= {(2, 0, 3 - sides[0])}
    assert seen == every
    assert model.speed_laws(0) == ("active", "passive")  # (holding is the special case V_e = V0 of both)


def test_every_choice_is_the_product_of_the_discrete_choices():
    """Every combination of course intervals, speed laws and sides, each once."""
    from validation.dynamic import encounter

    model, setup, x = _answer_setup(encounter(10))
    _, motion = model.motion(setup, x)
    starts = model.every_choice(motion)
    choices = {_choice(model, s.theta, s.laws, s.sides) for s in starts}
    assert len(choices) == len(starts) == 2 * 2 * 2 * 2 * 2  # 2 intervals and 2 laws per UAV, 2 sides


def test_the_screen_solves_every_discrete_choice_and_lists_each():
    """Two multirotors that may turn and brake: 2 sides x (left, right)^2 x (active, passive)^2 = 32 choices,
    each screened from two starts and listed in the alternatives with what it gave."""
    import itertools

    m = dc.Vehicle.load("multirotor")
    enc = dc.Encounter((dc.UAV("U0", -603.203, -160.028, 74.7655, 10.7991, m),
                        dc.UAV("U1", -422.118, -370.606, 48.9311, 9.8233, m)), d_min=20.0)
    res = dc.solve(enc, method="sqp", qp_solver="daqp")
    screened = [a for a in res.alternatives if a.label.startswith("screen: ")]
    expected = {f"screen: sides ({side},), U0 {d0}, U1 {d1}, laws ('{l0}', '{l1}')"
                for side, d0, d1, l0, l1 in itertools.product((1, 2), ("left", "right"), ("left", "right"),
                                                              ("active", "passive"), ("active", "passive"))}
    assert {a.label.rsplit(", ", 1)[0] for a in screened} == expected
    assert len(screened) == 2 * len(expected)
    assert res.coverage == dc.resolution.ChoiceCoverage(len(expected), True)
    assert res.status is dc.Status.OPTIMAL and res.verify().ok
    cheapest = min(a.objective for a in screened if a.status is dc.Status.OPTIMAL)
    assert res.objective <= cheapest * (1 + 1e-6)  # (the answer is no dearer than any screened choice)


def test_a_search_without_the_screen_says_its_answer_is_not_proven_over_every_choice(monkeypatch):
    """Beyond MAX_SCREEN_CHOICES (three UAVs: 512) no screen runs, and the Resolution says so (as does a
    two-UAV search with the limit lowered, which counts its combinations alike); the instantaneous model
    has no coverage to report."""
    from deconflict_opt.optimiser import search
    from validation.dynamic import encounter

    monkeypatch.setattr(search, "MAX_SCREEN_CHOICES", 0)
    res = dc.solve(encounter(10), method="sqp", qp_solver="daqp")
    assert res.status is dc.Status.OPTIMAL and res.coverage == dc.resolution.ChoiceCoverage(32, False)
    assert not any(a.label.startswith("screen: ") for a in res.alternatives)
    ideal = dc.solve(dc.Encounter.from_pair(EXAMPLES["fig7"][1], dc.Vehicle.ideal()))
    assert ideal.coverage is None


def test_every_choice_screens_three_uavs_too_and_is_no_dearer():
    """Three multirotors, the last non-cooperative: 8 sides x 2 x 2 turn directions x 2 x 2 braking laws =
    128 combinations, beyond the default screen; with every_choice each is solved (two starts each), and
    the answer is verified and no dearer than the default search's."""
    from validation.dynamic_reference import case_encounter

    enc = case_encounter(43)
    default = dc.solve(enc, method="sqp", qp_solver="daqp")
    every = dc.solve(enc, method="sqp", qp_solver="daqp", every_choice=True)
    assert default.coverage == dc.resolution.ChoiceCoverage(128, False)
    assert every.coverage == dc.resolution.ChoiceCoverage(128, True)
    assert sum(a.label.startswith("screen: ") for a in every.alternatives) == 2 * 128
    assert every.status is dc.Status.OPTIMAL and every.verify().ok
    assert every.objective <= default.objective * (1 + 1e-9)
    with pytest.raises(dc.InvalidTypeError, match="every_choice must be a bool"):
        dc.solve(enc, every_choice="yes")


@pytest.mark.parametrize("seed, cheapest", [(35, 0.388081801)])
def test_every_choice_reaches_the_choice_the_default_search_misses(seed, cheapest):
    """Three 'paper' UAVs, the first speed-only (validation.dynamic_reference.case_encounter): 256
    combinations, beyond the default screen, whose search ended 0.145 % dearer (0.388644715); solving
    every combination reaches ``cheapest``, and it flies clear."""
    from validation.dynamic_reference import case_encounter

    every = dc.solve(case_encounter(seed), method="sqp", qp_solver="daqp", every_choice=True)
    assert every.coverage == dc.resolution.ChoiceCoverage(256, True)
    assert every.status is dc.Status.OPTIMAL and every.verify().ok
    assert every.objective <= cheapest * (1 + 1e-6)


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
def test_braking_is_tried_where_no_start_brakes(method):
    """validation.dynamic.encounter(10), rounded: every analytic start only turns (0.00389488); braking
    U0 actively is 4.9 times cheaper (0.000797179, found by a start from the instantaneous optimum), and
    the search now finds it from its own starts."""
    m = dc.Vehicle.load("multirotor")
    enc = dc.Encounter((dc.UAV("U0", -603.203, -160.028, 74.7655, 10.7991, m),
                        dc.UAV("U1", -422.118, -370.606, 48.9311, 9.8233, m)), d_min=20.0)
    res = dc.solve(enc, method=method, qp_solver="daqp")
    assert res.status is dc.Status.OPTIMAL
    assert res.objective <= 0.000797178737 * (1 + 1e-6)
    assert res.manoeuvres[0].braking == "active"
    check = res.verify()
    assert check.ok and check.min_separation >= enc.d_min * (1 - 1e-6)


def test_both_methods_reach_figure_9s_cheapest_braking():
    """Figure 9 (braking only): active braking of both UAVs holds the cheapest optimum, 2.88943, which IPOPT
    missed (2.89123, passive): that choice's first optimum, 2.89463, is 0.2 % dearer than the passive one's."""
    enc = dc.load_scenario(Path(__file__).parents[1] / "examples" / "fig9.toml").encounter
    for method in ("ipopt", "sqp"):
        res = dc.solve(enc, method=method, qp_solver="daqp")
        assert res.status is dc.Status.OPTIMAL
        assert res.objective == pytest.approx(2.8894292784, rel=1e-8), method
        assert [m.braking for m in res.manoeuvres] == ["active", "none"]  # (UAV2 ends at its programme speed)
        assert res.verify().ok


@pytest.mark.parametrize("method", ["ipopt", "sqp"])
@pytest.mark.parametrize("seed, reference", [(0, 0.00306623453), (11, 1.66880619)])
def test_the_search_reaches_the_reference_campaigns_cheaper_answers(seed, reference, method):
    """Reference campaign encounters where warm-started solves found cheaper verified answers than the
    search's own: seed 0 (2 fixed wings), where U0 brakes actively from its programme speed (IPOPT stayed
    at V_e = V0); seed 11 (3 'paper' UAVs, U0 speed-only), where U1 turns the other way (-27.7°, not
    +51.7°) and passes the others on their other sides (3.5 times cheaper)."""
    from validation.dynamic_reference import case_encounter

    enc = case_encounter(seed)
    res = dc.solve(enc, method=method, qp_solver="daqp")
    assert res.status is dc.Status.OPTIMAL
    assert res.objective <= reference * (1 + 1e-6)
    assert res.verify().ok


def test_late_detection_is_infeasible_with_the_continuations_manoeuvre_flown_by_the_vehicles():
    """Two paper vehicles head-on 2000 m apart for a d_min of 1852 m: no start's NLP converges. The status
    says infeasible, and the manoeuvre is the continuation's (the distances scaled down until one
    converges), flown by the vehicles' dynamics: verify() flies what the plan says, below d_min (it was
    a numerical error with the instantaneous model's motion, two 180° turns the vehicles cannot fly)."""
    paper = dc.Vehicle.load("paper")
    enc = dc.Encounter((dc.UAV("A", 0.0, 0.0, 0.0, 8.0, paper), dc.UAV("B", 0.0, 2000.0, 180.0, 8.0, paper)),
                       d_min=1852.0)
    res = dc.solve(enc)
    assert res.status is dc.Status.INFEASIBLE and res.dynamic and "keeps" in res.reason
    check = res.verify()
    assert not check.ok and check.min_separation == pytest.approx(res.separations[0].distance, rel=1e-6)
    assert 0.9 * enc.d_min < check.min_separation < enc.d_min
