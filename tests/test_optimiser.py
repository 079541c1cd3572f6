"""The optimiser against the analytic method (the instantaneous limit), and its contract."""

import dataclasses
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from deconflict_opt import (UAV, CourseSector, Encounter, KeepOutZone, InvalidInputError, InvalidTypeError, Limits, Pair,
                            SolverOptions, Status, Vehicle, Weights, load_encounter, solve)
from deconflict_opt.analytic import nearest_safe_course_speed, nearest_safe_courses, nearest_safe_speeds
from deconflict_opt.angles import wrap_pm180_deg
from deconflict_opt.units import KNOT, NMI
from independent import random_pairs
from validation import circle

warnings.filterwarnings("ignore", module="qpsolvers")

COURSE_TOL_DEG = 0.01    # issue 3: the NLP reproduces the analytic nearest point to 0.01°
SPEED_RTOL = 1e-4        # ... and to 1e-4 relative in speed
COST_RTOL = 1e-6         # IPOPT against SQP, and against the analytic cost
TIE_RTOL = 1e-4          # two passing sides this close in cost: the point may be either
IDEAL = Vehicle.ideal()
PAIRS = random_pairs(31, 200)
EXAMPLES_DIR = Path(__file__).resolve().parents[1] / "examples"


def _encounter(pair, turn=(True, True), speed=(True, True)):
    enc = Encounter.from_pair(pair, IDEAL)
    return dataclasses.replace(enc, uavs=tuple(dataclasses.replace(u, can_turn=t, can_change_speed=s)
                                               for u, t, s in zip(enc.uavs, turn, speed)))


def _tie(f, pair, **kw):
    costs = sorted(f(pair, side=s, **kw).cost for s in (1, 2))
    return costs[1] - costs[0] <= TIE_RTOL * costs[1]


@pytest.mark.parametrize("method", ["ipopt", "sqp", "sqpmethod"])
def test_courses_equal_the_analytic_nearest_point(method):
    for pair in PAIRS:
        ref = nearest_safe_courses(pair)
        r = solve(_encounter(pair, speed=(False, False)), method=method, weights=Weights(course=1.0, speed=0.0))
        assert r.status is Status.OPTIMAL, (pair, r.reason, r.alternatives)
        assert r.objective == pytest.approx(math.radians(ref.cost) ** 2, rel=COST_RTOL, abs=1e-14), pair
        if not _tie(nearest_safe_courses, pair):
            for m, k in zip(r.manoeuvres, (ref.course1_deg, ref.course2_deg)):
                assert abs(wrap_pm180_deg(m.course_deg - k)) <= COURSE_TOL_DEG, (pair, r.manoeuvres, ref)
        assert r.verify().ok, r.verify().violations


def test_speeds_equal_the_analytic_nearest_point():
    for pair in PAIRS:
        ref = nearest_safe_speeds(pair)
        r = solve(_encounter(pair, turn=(False, False)), weights=Weights(course=0.0, speed=1.0, speed_scale=1.0))
        if ref.status is not Status.OPTIMAL:
            assert r.status is not Status.OPTIMAL or r.verify().ok
            continue
        assert r.status is Status.OPTIMAL, (pair, r.reason)
        assert r.objective == pytest.approx(ref.cost ** 2, rel=COST_RTOL, abs=1e-14), pair
        if not _tie(nearest_safe_speeds, pair):
            for m, v in zip(r.manoeuvres, (ref.speed1, ref.speed2)):
                assert m.speed == pytest.approx(v, rel=SPEED_RTOL, abs=1e-9), (pair, r.manoeuvres, ref)
        assert r.verify().ok


def test_course_and_speed_equal_the_analytic_nearest_point():
    spd = 0.02  # m/s of speed worth one degree
    weights = Weights(course=1.0, speed=1.0, speed_scale=spd * 180.0 / math.pi)
    for pair in PAIRS:
        ref = nearest_safe_course_speed(pair, spd)
        r = solve(_encounter(pair, turn=(True, False), speed=(False, True)), weights=weights)
        assert r.status is Status.OPTIMAL, (pair, r.reason)
        assert r.objective == pytest.approx(math.radians(ref.cost) ** 2, rel=COST_RTOL, abs=1e-14), pair
        if not _tie(nearest_safe_course_speed, pair, speed_per_degree=spd):
            assert abs(wrap_pm180_deg(r.manoeuvres[0].course_deg - ref.course1_deg)) <= COURSE_TOL_DEG
            assert r.manoeuvres[1].speed == pytest.approx(ref.speed2, rel=SPEED_RTOL, abs=1e-9)


def test_ipopt_and_sqp_agree_on_three_uavs():
    rng = np.random.default_rng(4)
    checked = 0
    while checked < 30:
        uavs = tuple(UAV(f"U{i}", *rng.uniform(-3000, 3000, 2), rng.uniform(0, 360), rng.uniform(10, 30), IDEAL)
                     for i in range(3))
        try:
            enc = Encounter(uavs, d_min=500.0)
            a = solve(enc, method="ipopt")
        except InvalidInputError:
            continue
        if a.status is not Status.OPTIMAL:
            continue
        for other in ("sqp", "sqpmethod"):
            b = solve(enc, method=other)
            assert b.status is Status.OPTIMAL, (other, b.reason, b.alternatives)
            assert b.objective == pytest.approx(a.objective, rel=COST_RTOL, abs=1e-12), other
            assert b.verify().ok
        assert a.verify().ok
        checked += 1


@pytest.mark.parametrize("n", [3, 5, 8])
def test_circle_problem_beats_or_equals_the_roundabout(n):
    row = circle.run(n, "ipopt")
    assert row.ok, row
    assert row.min_separation_nm >= 5.0 * (1 - 1e-9)


def test_hazard_sectors_equal_the_analytic_nearest_point():
    rng = np.random.default_rng(8)
    for pair in PAIRS[:60]:
        free = nearest_safe_courses(pair)
        sectors = []
        for k, uav in ((free.course1_deg, "UAV1"), (free.course2_deg, "UAV2")):  # cover the free optimum
            lo = k - rng.uniform(0.5, 20)
            sectors.append(CourseSector(uav, lo, k + rng.uniform(0.5, 20)))
        enc = dataclasses.replace(_encounter(pair, speed=(False, False)), hazards=tuple(sectors))
        ref = nearest_safe_courses(pair, enc.forbidden_courses("UAV1"), enc.forbidden_courses("UAV2"))
        r = solve(enc, weights=Weights(course=1.0, speed=0.0))
        if ref.status is not Status.OPTIMAL:
            assert r.status is not Status.OPTIMAL
            continue
        assert r.status is Status.OPTIMAL, (pair, r.reason)
        assert r.objective == pytest.approx(math.radians(ref.cost) ** 2, rel=1e-6), (pair, sectors, r.alternatives)
        assert r.verify().ok, r.verify().violations


def test_statuses_and_reasons():
    lost = Encounter((UAV("A", 0, 0, 0, 10, IDEAL), UAV("B", 0, 50, 180, 10, IDEAL)), d_min=100.0)
    assert solve(lost).status is Status.LOSS_OF_SEPARATION and "A-B" in solve(lost).reason
    calm = Encounter((UAV("A", 0, 0, 180, 10, IDEAL), UAV("B", 0, 5000, 0, 10, IDEAL)), d_min=100.0)
    assert solve(calm).status is Status.NO_CONFLICT
    frozen = Encounter((UAV("A", 0, 0, 0, 10, IDEAL, False, False), UAV("B", 0, 5000, 180, 10, IDEAL, False, False)),
                       d_min=100.0)
    r = solve(frozen)
    assert r.status is Status.INFEASIBLE and "no UAV may" in r.reason


def test_limits_can_make_it_infeasible():
    head_on = Encounter((UAV("A", 0, 0, 0, 10, IDEAL, True, False), UAV("B", 0, 5000, 180, 10, IDEAL, True, False)),
                        d_min=2000.0)
    r = solve(head_on, limits=Limits(max_course_change_deg=1.0))
    assert r.status is Status.INFEASIBLE and r.alternatives
    assert "best reaches" in r.reason and "A-B" not in r.reason and "course limit" in r.reason
    # the recovery manoeuvre: both turn the full degree, to opposite sides, maximising the miss distance
    changes = [m.course_change_deg for m in r.manoeuvres]
    assert changes[0] == pytest.approx(changes[1], abs=1e-6) and abs(changes[0]) == pytest.approx(1.0, abs=1e-6)
    miss = r.separations[0].distance
    assert 0.0 < miss < 2000.0
    assert miss == pytest.approx(r.verify().separations[0].distance, rel=1e-6)


def test_responsibility_shifts_the_manoeuvre():
    pair = Pair(90, 3000.0, 45, 8.0, 315, 10.0, 1000.0)
    enc = _encounter(pair, speed=(False, False))
    even = solve(enc, weights=Weights(speed=0.0))
    shifted = solve(enc, weights=Weights(speed=0.0, responsibility={"UAV1": 4.0}))
    assert abs(shifted.manoeuvre("UAV1").course_change_deg) > abs(even.manoeuvre("UAV1").course_change_deg)
    assert abs(shifted.manoeuvre("UAV2").course_change_deg) < abs(even.manoeuvre("UAV2").course_change_deg)


def test_warm_start_from_a_previous_resolution():
    enc = _encounter(PAIRS[0], speed=(False, False))
    first = solve(enc, weights=Weights(speed=0.0))
    again = solve(enc, weights=Weights(speed=0.0), warm_start=first)
    assert again.objective == pytest.approx(first.objective, rel=1e-9)
    assert any(a.label == "warm start" for a in again.alternatives) or again.stats.starts >= 1


def test_bad_arguments_are_refused():
    enc = _encounter(PAIRS[0])
    with pytest.raises(InvalidInputError, match="method"):
        solve(enc, method="simplex")
    with pytest.raises(InvalidTypeError, match="weights"):
        solve(enc, weights={"course": 1})
    with pytest.raises(InvalidInputError, match="responsibility"):
        solve(enc, weights=Weights(responsibility={"nobody": 2.0}))
    with pytest.raises(InvalidTypeError, match="encounter"):
        solve(PAIRS[0])
    with pytest.raises(InvalidInputError, match="max_course_change_deg"):
        Limits(max_course_change_deg=200)


@pytest.mark.parametrize("method", ["ipopt", "sqp", "sqpmethod"])
def test_solver_options_reach_every_method(method):
    enc = load_encounter(EXAMPLES_DIR / "fig7.toml")
    tight = solve(enc, method=method)
    loose = solve(enc, method=method, solver_options=SolverOptions(tol=1e-3))
    assert tight.status is loose.status is Status.OPTIMAL
    assert loose.stats.iterations < tight.stats.iterations
    assert loose.objective == pytest.approx(tight.objective, rel=1e-3) and loose.verify().ok
    cut = solve(enc, method=method, solver_options=SolverOptions(max_iter=1))
    assert cut.status is Status.ITERATION_LIMIT, cut.reason
    assert "iteration limit" in cut.reason and cut.verify().ok  # (the separated start it could not improve)
    with pytest.raises(InvalidTypeError, match="solver_options must be a SolverOptions"):
        solve(_no_conflict(), method=method, solver_options={"tol": 1e-3})


def _no_conflict():
    """Two UAVs flying apart: solve returns at its first check, unless it refuses an argument before."""
    return Encounter((UAV("A", 0, 0, 0, 10, IDEAL), UAV("B", 0, -5000, 180, 10, IDEAL)), 500.0)


def test_qp_solver_is_checked_before_the_conflict_check():
    import qpsolvers

    with pytest.raises(InvalidInputError, match="qp_solver 'nonsense'") as info:
        solve(_no_conflict(), method="sqp", qp_solver="nonsense")
    assert all(repr(name) in str(info.value) for name in qpsolvers.available_solvers), info.value
    for method in ("ipopt", "sqp", "sqpmethod"):
        with pytest.raises(InvalidTypeError, match="qp_solver must be a non-empty string, got 3"):
            solve(_no_conflict(), method=method, qp_solver=3)


@pytest.mark.parametrize(("guess", "error", "pattern"), [
    ({"UAV1": ("west", 5.0)}, InvalidTypeError, r"warm_start\['UAV1'\]: course_deg .* 'west'"),
    ({"UAV1": (50.0, "fast")}, InvalidTypeError, r"warm_start\['UAV1'\]: speed .* 'fast'"),
    ({"UAV1": (math.nan, 5.0)}, InvalidInputError, r"warm_start\['UAV1'\]: course_deg must be finite, got nan"),
    ({"UAV2": (50.0, math.inf)}, InvalidInputError, r"warm_start\['UAV2'\]: speed must be finite, got inf"),
    ({"UAV2": (50.0, -1.0)}, InvalidInputError, r"warm_start\['UAV2'\]: speed must be >= 0, got -1.0"),
    ({"UAV1": (50.0,)}, InvalidTypeError, r"warm_start\['UAV1'\] must be a pair .* \(50.0,\)"),
    ({"UAV1": "ab"}, InvalidTypeError, r"warm_start\['UAV1'\] must be a pair .* 'ab'"),
    ({"UAV1": np.zeros((2, 2))}, InvalidTypeError, r"warm_start\['UAV1'\] must be a pair"),
    ({"nobody": (50.0, 5.0)}, InvalidInputError, r"warm_start: no UAV named 'nobody'"),
    ({0: (50.0, 5.0)}, InvalidInputError, r"warm_start: no UAV named 0"),
    ([("UAV1", (50.0, 5.0))], InvalidTypeError, r"warm_start must be a mapping"),
])
def test_warm_start_entries_are_checked(guess, error, pattern):
    with pytest.raises(error, match=pattern):
        solve(_encounter(PAIRS[0]), warm_start=guess)


def test_a_checked_warm_start_mapping_is_tried():
    first = solve(_encounter(PAIRS[0]))
    guess = {m.uav: (np.float64(m.course_deg), np.float32(m.speed)) for m in first.manoeuvres}
    again = solve(_encounter(PAIRS[0]), warm_start=guess)
    assert again.status is Status.OPTIMAL and any(a.label == "warm start" for a in again.alternatives)
    assert again.objective == pytest.approx(first.objective, rel=1e-9)


FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)
TINY = 1e-12  # a common weight factor far below the old fixed objective floor (1e-12 absolute)


def _scaled_objectives(enc, method, factor=TINY):
    """The optimum's objective with the default weights and with them all times ``factor``, the latter
    over ``factor``."""
    one, tiny = (solve(enc, method=method, weights=Weights(course=c, speed=c, time=c * Weights().time))
                 for c in (1.0, factor))
    assert one.status is Status.OPTIMAL and tiny.status is Status.OPTIMAL, (one.reason, tiny.reason)
    return one.objective, tiny.objective / factor


@pytest.mark.parametrize("method", ["ipopt", "sqp", "sqpmethod"])
def test_the_optimum_scales_with_a_common_weight_factor(method):
    # the objective is linear in a common factor of the weights: so is its minimum (IPOPT stopped at
    # once, 'optimal' and dozens of times too costly, when tiny weights left the NLP unscaled)
    one, tiny = _scaled_objectives(Encounter.from_pair(FIG7, IDEAL), method)
    assert tiny == pytest.approx(one, rel=1e-6)


@pytest.mark.slow
def test_the_dynamic_optimum_scales_with_a_common_weight_factor():
    # (at 1e-12 some of the dynamic starts still cost more than the old floor; at 1e-15 none: 3.3x too costly)
    one, tiny = _scaled_objectives(Encounter.from_pair(FIG7, Vehicle.load("paper")), "ipopt", factor=1e-15)
    assert tiny == pytest.approx(one, rel=1e-6)


uav_states = st.tuples(st.floats(-5000, 5000), st.floats(-5000, 5000), st.floats(0, 360), st.floats(0, 30),
                       st.booleans(), st.booleans())


@given(st.lists(uav_states, min_size=2, max_size=4), st.sampled_from(["ipopt", "sqp", "sqpmethod"]))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_random_encounters_never_raise_and_optimal_verifies(states, method):
    uavs = tuple(UAV(f"U{i}", x, y, k, v, IDEAL, t, s) for i, (x, y, k, v, t, s) in enumerate(states))
    r = solve(Encounter(uavs, d_min=400.0), method=method)
    assert isinstance(r.status, Status)
    if r.status is Status.OPTIMAL:
        assert r.verify().ok, r.verify().violations


# ------------------------------------------------------------------ regressions found in review


def test_one_cooperative_uav_against_a_frozen_one_tries_both_sides():
    pair = Pair(159.38, 3196.2, 256.48, 22.59, 312.79, 36.38, 1000.0)
    r = solve(_encounter(pair, turn=(True, False), speed=(False, False)), weights=Weights(speed=0.0))
    assert r.status is Status.OPTIMAL and r.verify().ok
    assert r.manoeuvre("UAV1").course_change_deg == pytest.approx(51.13, abs=0.02)  # brute force: +51.14°


@pytest.mark.parametrize("n", [6, 8, 12])
def test_symmetric_circle_without_warm_start_finds_the_roundabout(n):
    uavs = tuple(UAV(f"A{i}", 5000 * math.sin(2 * math.pi * i / n), 5000 * math.cos(2 * math.pi * i / n),
                     math.degrees(2 * math.pi * i / n) + 180, 20.0, IDEAL, can_change_speed=False) for i in range(n))
    r = solve(Encounter(uavs, 500.0), weights=Weights(speed=0.0))
    theta = math.asin(500 / (2 * 5000 * math.sin(math.pi / n)))
    assert r.status is Status.OPTIMAL and r.verify().ok
    assert r.objective <= n * theta ** 2 * (1 + 1e-8)


def test_a_full_stop_is_kept_exactly():
    head_on = Encounter((UAV("A", 0, 0, 0, 20, IDEAL, can_turn=False), UAV("B", 0, 5000, 180, 20, IDEAL, can_turn=False)),
                        500.0)
    r = solve(head_on)
    assert r.status is Status.OPTIMAL and [m.speed for m in r.manoeuvres] == [0.0, 0.0]
    assert r.verify().ok and r.separations[0].distance == pytest.approx(5000.0)


def test_warm_start_from_another_structure_is_accepted():
    pair = PAIRS[0]
    first = solve(_encounter(pair))
    r = solve(_encounter(pair, speed=(False, False)), warm_start=first)
    assert r.status is Status.OPTIMAL and r.verify().ok


def test_verify_flags_a_uav_that_may_not_manoeuvre():
    r = solve(_encounter(PAIRS[1], speed=(False, False)), weights=Weights(speed=0.0))
    frozen = dataclasses.replace(r.encounter, uavs=tuple(dataclasses.replace(u, can_turn=False)
                                                          for u in r.encounter.uavs))
    assert not dataclasses.replace(r, encounter=frozen).verify().ok


def test_keep_out_zones_are_avoided_in_continuous_time():
    pair = Pair(90, 3000.0, 45, 8.0, 315, 10.0, 1000.0)
    free = solve(_encounter(pair, speed=(False, False)), weights=Weights(speed=0.0))
    m = free.manoeuvre("UAV1")
    k = math.radians(m.course_deg)
    zone = KeepOutZone("Z", 1500 * math.sin(k), 1500 * math.cos(k), 300.0)  # on UAV1's evasion path
    enc = dataclasses.replace(_encounter(pair, speed=(False, False)), hazards=(zone,))
    r = solve(enc, weights=Weights(speed=0.0))
    assert r.status is Status.OPTIMAL and r.verify().ok, r.verify().violations
    assert r.objective >= free.objective
    clear = {c.first: c.distance for c in r.zone_clearances}
    assert clear["UAV1"] >= 300.0 * (1 - 1e-9)
    # the fine simulation agrees with the reported clearances
    fine = {s.first: s.distance for s in r.verify().separations if s.second == "Z"}
    assert fine["UAV1"] == pytest.approx(clear["UAV1"], rel=1e-6)


def test_a_lone_uav_heading_into_a_zone_turns_away():
    a = UAV("A", 0, 0, 0, 10, IDEAL, True, False)
    b = UAV("B", 50000, 0, 90, 10, IDEAL, True, False)   # far away, no conflict
    enc = Encounter((a, b), 500.0, hazards=(KeepOutZone("Z", 0, 3000, 400.0),))
    r = solve(enc, weights=Weights(speed=0.0))
    assert r.status is Status.OPTIMAL and r.verify().ok
    assert abs(r.manoeuvre("A").course_change_deg) == pytest.approx(math.degrees(math.asin(400 / 3000)), rel=1e-6)
    assert r.manoeuvre("B").course_change_deg == 0.0


def test_inside_a_zone_is_lost_separation():
    enc = Encounter((UAV("A", 0, 0, 0, 10, IDEAL), UAV("B", 9000, 0, 0, 10, IDEAL)), 500.0,
                    hazards=(KeepOutZone("Z", 0, 100, 400.0),))
    r = solve(enc)
    assert r.status is Status.LOSS_OF_SEPARATION and "zone Z" in r.reason


def test_an_optimum_next_to_a_speed_bound_is_not_lost_to_snapping():
    """Snapping a speed onto its bound moved this answer across the separation boundary by 1.3e-9 and
    the cheaper passing side was thrown away (found by the dynamic campaign, seed 251)."""
    from validation.dynamic import encounter, ideal

    r = solve(ideal(encounter(251)))
    assert r.status is Status.OPTIMAL and r.verify().ok
    assert r.objective == pytest.approx(0.048614090765, rel=1e-6)


def test_replanning_the_instantaneous_model_keeps_the_choice():
    enc = _encounter(PAIRS[0], speed=(False, False))
    first = solve(enc, weights=Weights(speed=0.0))
    again = solve(enc, weights=Weights(speed=0.0), warm_start=first, keep_choice=True)
    assert again.stats.starts == 1 and again.objective == pytest.approx(first.objective, rel=1e-9)
    moved = dataclasses.replace(enc, uavs=(dataclasses.replace(enc.uavs[0], x=enc.uavs[0].x + 5.0),) + enc.uavs[1:])
    replanned = solve(moved, weights=Weights(speed=0.0), warm_start=first, keep_choice=True)
    assert replanned.objective == pytest.approx(solve(moved, weights=Weights(speed=0.0)).objective, rel=1e-6)
    assert replanned.verify().ok


def test_sqp_penalty_comes_down_after_the_elastic_phase():
    """The SQP's l1 merit penalty: raised to an elastic step's slack price, brought back within
    [PENALTY_MARGIN, PENALTY_MARGIN × PENALTY_SPAN] × the largest multiplier by the next step that
    is not elastic (a penalty thousands of times too large made line searches crawl), never below."""
    from deconflict_opt.optimiser.backends import sqp

    run = object.__new__(sqp._Solve)  # (update_penalty needs only the penalty)
    run.penalty = 1.0
    margin, span = sqp.PENALTY_MARGIN, sqp.PENALTY_SPAN
    for lam, elastic, expected in ((1e4, True, margin * 1e4), (2.0, False, margin * span * 2.0),
                                   (100.0, False, margin * 100.0), (1.0, True, margin * 100.0),
                                   (1.0, False, margin * span * 1.0)):
        run.update_penalty(np.array([0.0, lam]), elastic)
        assert run.penalty == pytest.approx(expected)


def test_sqp_elastic_subproblem_of_an_infeasible_linearisation_is_solved():
    """A real subproblem (3 paper UAVs, seed 407 of the dynamic campaign, the first iteration from the
    cheapest passing sides) whose linearised separation constraints are infeasible: its elastic QP, with
    a Hessian of eigenvalues 1e-4 to 92 against a slack price of 8.9e3, is solved by either back-end
    (with a slack curvature of 1e-9 both failed, and the SQP with them), and both give the same step."""
    from pathlib import Path

    import qpsolvers

    from deconflict_opt.optimiser.backends import sqp

    data = np.load(Path(__file__).parent / "data" / "infeasible_linearisation.npz")
    m = data["rhs"].size
    steps = {}
    for name in ("osqp", "daqp"):
        assert sqp._qp_once(qpsolvers, data["hessian"], data["grad"], data["jac"], data["rhs"], data["lo"],
                            data["hi"], name) is None  # the linearisation is infeasible: the elastic QP it is
        out = sqp._qp_step(qpsolvers, data["hessian"], data["grad"], -data["rhs"], data["jac"], np.zeros(m),
                           data["lo"], data["hi"], name)
        assert out is not None and out[2], name
        steps[name] = out[0]
        assert np.all(out[0] >= data["lo"] - 1e-9) and np.all(out[0] <= data["hi"] + 1e-9)
    np.testing.assert_allclose(steps["osqp"], steps["daqp"], atol=1e-6)


@pytest.mark.parametrize("escapes", [0, None])
def test_sqp_leaves_a_saddle_point_along_its_negative_curvature(escapes, monkeypatch):
    """``min x₁² - x₂²`` on the box [-1, 1]² from (0.5, 0): the gradient never has an x₂ part, and the
    floored Hessian stops the SQP at the saddle (0, 0), a KKT point. Its reduced Hessian's eigenvalue -2
    (x₂) sends it on to the minimum (0, ±1), f = -1; with no escape allowed it stays at the saddle
    (daqp: its steps are exact, where OSQP's rounding in x₂ grows along the negative curvature)."""
    import casadi as ca

    from deconflict_opt.optimiser.backends import NLPSolve, sqp
    from deconflict_opt.optimiser.formulation import CompiledNLP

    class Saddle(CompiledNLP):
        def __init__(self):
            x, p = ca.SX.sym("x", 2), ca.SX.sym("p", 1)
            self._compile(x, p, x[0] ** 2 - x[1] ** 2, p[0], ca.vertcat(x[0] + x[1] - 10.0))

    if escapes is not None:
        monkeypatch.setattr(sqp, "MAX_ESCAPES", escapes)
    res = sqp.solve(NLPSolve(Saddle(), np.array([0.5, 0.0]), np.array([1.0]), -np.ones(2), np.ones(2), np.zeros(1)),
                    sqp.SqpOptions("daqp"))
    assert res.status is Status.OPTIMAL
    if escapes == 0:
        assert res.objective == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(res.x, 0.0, atol=1e-9)
    else:
        assert res.objective == pytest.approx(-1.0, abs=1e-12)
        assert res.x[0] == pytest.approx(0.0, abs=1e-9) and abs(res.x[1]) == 1.0


@pytest.mark.parametrize("method,rel", [("ipopt", 1e-5), ("sqp", 1e-9)])
def test_a_tiny_course_weight_beside_a_unit_speed_weight_still_gives_the_course_optimum(method, rel):
    # courses 1e12 times cheaper than speeds: the optimum turns only (a speed change would save ~1e-24),
    # the analytic nearest courses' cost times the weight. At the start's objective scale the course
    # directions look flat to the solvers' stopping tests: the answer is solved again at its own scale
    ref = nearest_safe_courses(FIG7)
    r = solve(Encounter.from_pair(FIG7, IDEAL), method=method, weights=Weights(course=TINY, speed=1.0))
    assert r.status is Status.OPTIMAL, r.reason
    assert r.objective == pytest.approx(TINY * math.radians(ref.cost) ** 2, rel=rel)
    assert all(abs(m.speed - u.speed) <= 1e-6 * u.speed for m, u in zip(r.manoeuvres, r.encounter.uavs))
    assert r.verify().ok
