"""The paper's numeric examples and its errata, checked.

``python -m validation.paper`` prints a table: each numeric example of the paper
(Figures 3-10 and their text) with the paper's value and ours, then each erratum
(docs/design.md, "Errata of the source paper") demonstrated: the printed form against the corrected one against
an independent reference (brute force over a grid, the closest-approach formula,
or numerical integration of the braking ODE). Every row carries a pass/fail check;
the test suite requires all of them to pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import minimize_scalar

from deconflict_opt import KNOT, NMI, Pair, Status, Vehicle, braking
from deconflict_opt.analytic import (closest_approach, course_area_boundary, dangerous_courses,
                                     nearest_safe_course_speed, nearest_safe_courses, nearest_safe_speeds,
                                     speed_area)
from deconflict_opt.analytic.cpa import closest_approach_many


@dataclass(frozen=True)
class Row:
    """One line of the validation table."""

    item: str
    paper: str
    computed: str
    note: str
    ok: bool


def _mi(metres: float) -> str:
    return f"{metres / NMI:.3f} mi"


def _d_min(pair: Pair, **motion) -> float:
    return closest_approach(pair.with_motion(**motion)).distance


FIG3 = Pair(75, 3 * NMI, 0, 15 * KNOT, 0, 20 * KNOT, NMI)     # only the area is drawn: courses unused
FIG7 = Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI)
FIG8 = Pair(45, 3 * NMI, 90, 18 * KNOT, 180, 21 * KNOT, NMI)
FIG9 = Pair(45, 3 * NMI, 90, 17 * KNOT, 180, 22 * KNOT, NMI)  # Fig. 8's geometry with Fig. 9's speeds


def _grid_danger(pair: Pair, step: float = 0.5):
    """Brute force: dangerous share of the (K1, K2) torus from the closest-approach formula alone."""
    k = np.arange(0.0, 360.0, step)
    k1, k2 = np.meshgrid(k, k, indexing="ij")
    d, _ = closest_approach_many(pair.bearing_deg, pair.distance, k1, pair.speed1, k2, pair.speed2)
    return k1, k2, d < pair.d_min


def _area_rows(label: str, pair: Pair) -> list[Row]:
    k1, k2, brute = _grid_danger(pair)
    ours = dangerous_courses(pair, k1, k2)
    boundary = course_area_boundary(pair)
    worst = max(abs(_d_min(pair, course1_deg=x, course2_deg=y) - pair.d_min) / pair.d_min
                for c in boundary for x, y in zip(c.x[::40], c.y[::40]))
    agree = float(np.mean(ours == brute))
    return [Row(f"{label}: area S_D (V1={pair.speed1 / KNOT:.0f}, V2={pair.speed2 / KNOT:.0f} kn)",
                "figure", f"{100 * np.mean(ours):.2f}% of courses dangerous; grid agreement {100 * agree:.3f}%",
                f"boundary |D_min - d_d|/d_d <= {worst:.1e}", agree > 0.995 and worst < 1e-9)]


def _figure5_straight() -> Row:
    pair = FIG3.with_motion(speed2=15 * KNOT)
    residual = 0.0
    for c in course_area_boundary(pair):
        x, y = np.unwrap(np.radians(c.x)), np.unwrap(np.radians(c.y))
        residual = max(residual, float(np.max(np.abs(np.polyval(np.polyfit(x, y, 1), x) - y))))
    return Row("Fig. 5: V1 = V2 boundaries", "straight lines", f"max deviation from a line {residual:.1e} rad",
               "", residual < 1e-9)


def _figure7_rows() -> list[Row]:
    d0 = _d_min(FIG7)
    paper_point = _d_min(FIG7, course1_deg=63, course2_deg=323)
    paper_cost = math.hypot(63 - 45, 323 - 315)
    r = nearest_safe_courses(FIG7)
    return [
        Row("Fig. 7: D_min at K1 = 45°, K2 = 315°", "0.42 mi", _mi(d0), "", round(d0 / NMI, 2) == 0.42),
        Row("Fig. 7: D_min at the paper's evasion 63°/323°", "1.01 mi", _mi(paper_point),
            "safe, as the paper says", paper_point >= NMI),
        Row("Fig. 7: nearest safe courses", "63°, 323° (ΔK 18°, 8°)",
            f"{r.course1_deg:.2f}°, {r.course2_deg:.2f}° (D_min {_mi(r.d_cpa)})",
            f"erratum: distance {r.cost:.2f}° < paper's {paper_cost:.2f}°",
            r.status is Status.OPTIMAL and r.cost < paper_cost and abs(r.d_cpa / NMI - 1) < 1e-9),
    ]


def _figure8_rows() -> list[Row]:
    d0 = _d_min(FIG8)
    area = speed_area(FIG8)
    return [
        Row("Fig. 8: D_min at V1 = 18, V2 = 21 kn", "0.23 mi", _mi(d0), "", round(d0 / NMI, 2) == 0.23),
        Row("Fig. 8: lines V1 = k V2, condition (18)", "area exists",
            f"k* = {area.k_upper:.4f}, k_* = {area.k_lower:.4f}", "0 < k_* < k* < inf holds" if area.bounded
            else area.reason, area.bounded),
    ]


def _braked_d_min(pair: Pair, vehicle: Vehicle, speed1: float, speed2: float, mode: str) -> float:
    """Closest approach with both UAVs braking from t = 0 (exact laws, fine time search)."""
    prof = [braking.profile(v0, v, vehicle.braking, mode) for v0, v in ((pair.speed1, speed1), (pair.speed2, speed2))]
    e = [np.array([math.sin(math.radians(k)), math.cos(math.radians(k))]) for k in (pair.course1_deg, pair.course2_deg)]
    r0 = pair.distance * np.array([math.sin(math.radians(pair.bearing_deg)), math.cos(math.radians(pair.bearing_deg))])

    def dist(t):
        return np.linalg.norm(r0[:, None] + np.outer(e[1], prof[1].position(t)) - np.outer(e[0], prof[0].position(t)),
                              axis=0)

    horizon = 4.0 * pair.distance / max(1e-9, abs(speed1 - speed2) + 1e-3 * (speed1 + speed2))
    t = np.linspace(0.0, horizon, 200001)
    i = int(np.argmin(dist(t)))
    lo, hi = t[max(0, i - 1)], t[min(len(t) - 1, i + 1)]
    best = minimize_scalar(lambda s: float(dist(np.array([s]))[0]), bounds=(lo, hi), method="bounded",
                           options={"xatol": 1e-10})
    return float(min(best.fun, dist(t[[i]])[0]))


def _figure9_rows() -> list[Row]:
    vehicle = Vehicle.load("paper")
    d0 = _d_min(FIG9)
    s1, s2 = 14.5 * KNOT, 6.5 * KNOT
    instant = _d_min(FIG9, speed1=s1, speed2=s2)
    braked = _braked_d_min(FIG9, vehicle, s1, s2, "active")
    r = nearest_safe_speeds(FIG9)
    return [
        Row("Fig. 9: V1 = 17, V2 = 22 kn", "dangerous", _mi(d0), "", d0 < NMI),
        Row("Fig. 9: evasion 14.5/6.5 kn, active braking", "0.99 mi",
            f"{_mi(braked)} (instantaneous {_mi(instant)})",
            "'paper' vehicle model; the paper's vehicle data are not given", 0.9 * NMI < braked < instant),
        Row("Fig. 9: nearest safe speeds (instantaneous)", "14.5, 6.5 kn (chosen by hand)",
            f"{r.speed1 / KNOT:.2f}, {r.speed2 / KNOT:.2f} kn", f"ΔV {r.cost / KNOT:.2f} kn < "
            f"{math.hypot(17 - 14.5, 22 - 6.5):.2f} kn", r.status is Status.OPTIMAL and
            r.cost < math.hypot(17 - 14.5, 22 - 6.5) * KNOT and abs(r.d_cpa / NMI - 1) < 1e-9),
    ]


def _figure10_row() -> Row:
    pair = FIG7.with_motion(speed1=20 * KNOT, speed2=15 * KNOT)  # V1 > V2n as in Fig. 10
    r = nearest_safe_course_speed(pair, speed_per_degree=0.1 * KNOT)
    return Row("Fig. 10: nearest (K1, V2) in Ω_KV, V1 > V2n", "figure",
               f"K1 {r.course1_deg:.2f}°, V2 {r.speed2 / KNOT:.2f} kn (D_min {_mi(r.d_cpa)})",
               "metric 0.1 kn per degree", r.status is Status.OPTIMAL and abs(r.d_cpa / NMI - 1) < 1e-9)


def _speed_manoeuvre_rows() -> list[Row]:
    counter = nearest_safe_speeds(Pair(0, 3 * NMI, 0, 15 * KNOT, 180, 20 * KNOT, NMI))
    trail = nearest_safe_speeds(Pair(0, 3 * NMI, 0, 20 * KNOT, 0, 15 * KNOT, NMI))
    return [
        Row("Text: speed manoeuvre on counter-courses", "impossible", counter.status.value, counter.reason,
            counter.status is Status.NO_MANOEUVRE),
        Row("Text: speed manoeuvre on parallel courses", "impossible",
            f"{trail.status.value}: V1 {trail.speed1 / KNOT:.1f} kn = V2", "nuance: the follower can match "
            "speed; the relative course can only flip, and matching stops the closing", trail.status is
            Status.OPTIMAL and abs(trail.speed1 - trail.speed2) < 1e-9),
    ]


# ------------------------------------------------------------------ errata


def _erratum_eq6() -> Row:
    """(6) prints sin K_ij where sin γ_ij belongs; with it the inequality no longer describes safety."""
    pair = FIG7
    k1, k2, brute = _grid_danger(pair, 1.0)
    a, b = np.radians(k1), np.radians(k2)
    rho = pair.speed2 / pair.speed1
    beta = math.asin(pair.d_min / pair.distance)
    safe = {}
    for label, sin_g in (("corrected", lambda g: math.sin(g)), ("printed", None)):
        sides = []
        for sign, g in ((1.0, math.radians(pair.bearing_deg) - beta), (-1.0, math.radians(pair.bearing_deg) + beta)):
            lhs = np.sin(a) * math.cos(g) - np.cos(a) * (np.sin(a) if sin_g is None else sin_g(g))
            rhs = rho * (np.sin(b) * math.cos(g) - np.cos(b) * math.sin(g))
            sides.append(sign * (lhs - rhs) <= 0.0)
        safe[label] = sides[0] | sides[1]
    agree = {k: float(np.mean(v == ~brute)) for k, v in safe.items()}
    return Row("Erratum eq. (6): sin K_ij -> sin γ_ij", "printed", f"agreement with brute force: corrected "
               f"{100 * agree['corrected']:.2f}%, printed {100 * agree['printed']:.2f}%", "grid 1°, Fig. 7 speeds",
               agree["corrected"] > 0.99 and agree["printed"] < 0.95)


def _erratum_eq31() -> Row:
    pair = FIG7
    alpha, beta = math.radians(pair.bearing_deg), math.asin(pair.d_min / pair.distance)
    g1, g2 = alpha - beta, alpha + beta
    k2 = math.radians(pair.course2_deg)
    k1 = math.radians(60.0)
    printed = pair.speed1 * math.sin(k1 - g1) / math.sin(k2 - g2)
    same = pair.speed1 * math.sin(k1 - g1) / math.sin(k2 - g1)
    dp, dc = (_d_min(pair, course1_deg=60.0, speed2=abs(v)) for v in (printed, same))
    return Row("Erratum eq. (31)/(32): one γ in V2", "γ^(1) over γ^(2)",
               f"D_min at K1 = 60°: corrected {_mi(dc)}, printed {_mi(dp)}", "corrected lies on D_min = d_d",
               abs(dc / NMI - 1) < 1e-9 and abs(dp / NMI - 1) > 1e-3)


def _erratum_eq43() -> Row:
    pair = FIG7.with_motion(speed1=20 * KNOT, speed2=15 * KNOT)
    alpha, beta = math.radians(pair.bearing_deg), math.asin(pair.d_min / pair.distance)
    g1 = alpha - beta
    k2 = math.radians(pair.course2_deg)
    x = pair.speed2 / pair.speed1 * math.sin(k2 - g1)
    k_arcsin, k_arccos = (math.degrees(g1 + f(x)) for f in (math.asin, math.acos))
    v_at = lambda k: pair.speed1 * math.sin(math.radians(k) - g1) / math.sin(k2 - g1)  # noqa: E731
    return Row("Erratum eq. (43): arccos -> arcsin", "arccos",
               f"V2 on the boundary at K1max: arcsin {v_at(k_arcsin) / KNOT:.3f} kn, arccos "
               f"{v_at(k_arccos) / KNOT:.3f} kn", f"must equal V2n = {pair.speed2 / KNOT:.1f} kn; "
               f"(45)/(46) duplicated: (46) defines K1max^(1,2) = {k_arcsin % 360:.2f}° (eq. 49/50)",
               abs(v_at(k_arcsin) - pair.speed2) < 1e-9 and abs(v_at(k_arccos) - pair.speed2) > 0.01)


def _ode_time(v0: float, vy: float, m: float, mu: float, vp: float) -> float:
    ev = lambda t, v: v[0] - vy  # noqa: E731
    ev.terminal = True
    sol = solve_ivp(lambda t, v: [-mu * (v[0] ** 2 + vp ** 2) / m], (0, 1e6), [v0], events=ev, rtol=1e-12,
                    atol=1e-14, method="DOP853")
    return float(sol.t_events[0][0])


def _erratum_eq54() -> Row:
    b = Vehicle.load("paper").braking
    v0, vy = 22 * KNOT, 6.5 * KNOT
    printed = b.mass / (b.mu * b.v_p) * (math.atan(v0 / b.v_p) - vy / b.v_p)
    corrected = braking.active(v0, vy, b.mass, b.mu, b.v_p).duration
    ode = _ode_time(v0, vy, b.mass, b.mu, b.v_p)
    return Row("Erratum eq. (54): atan(V_y/V_p)", f"τ_a = {printed:.3f} s", f"corrected {corrected:.6f} s, ODE "
               f"{ode:.6f} s", "22 -> 6.5 kn, 'paper' vehicle", abs(corrected - ode) < 1e-6 * ode
               and abs(printed - ode) > 0.01 * ode)


def _erratum_eq57() -> Row:
    b = Vehicle.load("paper").braking
    v0, vy = 22 * KNOT, 6.5 * KNOT
    prof = braking.passive(v0, vy, b.mass, b.mu)
    sol = solve_ivp(lambda t, v: [-b.mu * v[0] ** 2 / b.mass, v[0]], (0, prof.duration), [v0, 0.0], rtol=1e-12,
                    atol=1e-12, method="DOP853", dense_output=True)
    t = prof.duration / 2
    eq59 = b.mass / (2 * b.mu) * math.log(v0 ** 2 / vy ** 2)
    return Row("Erratum eq. (57)/(58) duplicated", "τ_p twice, no V_p(t)",
               f"V_p(t) = V0/(1 + μV0t/m): {prof.speed(t):.9f} vs ODE {sol.sol(t)[0]:.9f} m/s; S_p (59) "
               f"{eq59:.3f} m vs ODE {sol.y[1, -1]:.3f} m", "(59) is right",
               abs(prof.speed(t) - sol.sol(t)[0]) < 1e-8 and abs(eq59 - sol.y[1, -1]) < 1e-6 * eq59)


def _erratum_eq62() -> Row:
    pair = FIG7.with_motion(speed1=15 * KNOT, speed2=20 * KNOT)
    alpha, beta = math.radians(pair.bearing_deg), math.asin(pair.d_min / pair.distance)
    g2 = alpha + beta
    printed = pair.speed1 / math.sin(math.radians(pair.course2_deg) - g2)
    return Row("Erratum eq. (62): |sin|", f"V2m = {printed / KNOT:.2f} kn", f"with |sin|: {abs(printed) / KNOT:.2f} kn",
               "a speed cannot be negative", printed < 0 < abs(printed))


def _erratum_branches() -> Row:
    share = {}
    for label, pair in (("ρ<1", FIG7.with_motion(speed1=20 * KNOT, speed2=15 * KNOT)), ("ρ>1", FIG7)):
        alpha, beta = math.radians(pair.bearing_deg), math.asin(pair.d_min / pair.distance)
        g = alpha - beta
        rho = pair.speed2 / pair.speed1
        k2 = np.radians(np.arange(0.0, 360.0, 0.1))
        x = rho * np.sin(k2 - g)
        ok = np.abs(x) <= 1
        k1 = g + np.arcsin(x[ok])  # the paper's "approaching" branch, eq. (12)
        approach = pair.speed1 * np.cos(k1 - g) - pair.speed2 * np.cos(k2[ok] - g) > 0
        share[label] = 100 * float(np.mean(~approach))
    return Row("Erratum text after eq. (11): branch (12) approaches", "always",
               f"eq. (12) points receding: ρ<1 {share['ρ<1']:.1f}%, ρ>1 {share['ρ>1']:.1f}%",
               "select by the approach condition", share["ρ<1"] == 0.0 and share["ρ>1"] > 0.0)


def rows() -> list[Row]:
    """Every row of the table (computed afresh)."""
    return [
        *_area_rows("Fig. 3", FIG3), _figure5_straight(),
        *_area_rows("Fig. 6", FIG3.with_motion(speed1=20 * KNOT, speed2=15 * KNOT)),
        *_figure7_rows(), *_figure8_rows(), *_figure9_rows(), _figure10_row(), *_speed_manoeuvre_rows(),
        _erratum_eq6(), _erratum_eq31(), _erratum_eq43(), _erratum_eq54(), _erratum_eq57(), _erratum_eq62(),
        _erratum_branches(),
    ]


def format_table(table: list[Row]) -> str:
    """Plain-text table, one row per check."""
    head = ("item", "paper", "computed", "note", "check")
    cells = [head] + [(r.item, r.paper, r.computed, r.note, "ok" if r.ok else "FAIL") for r in table]
    width = [max(len(c[i]) for c in cells) for i in range(4)]
    lines = [" | ".join(c[i].ljust(width[i]) for i in range(4)) + " | " + c[4] for c in cells]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)


def main() -> int:
    table = rows()
    print(format_table(table))
    failed = sum(not r.ok for r in table)
    print(f"\n{len(table) - failed} passed, {failed} failed")
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main())
