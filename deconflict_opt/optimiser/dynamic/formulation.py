"""The dynamic manoeuvre as a nonlinear program, built once per structure (see :mod:`.dynamics`).

Decision variables, per UAV that manoeuvres: course change ``θ`` and turn onset ``t_k`` (if it may
turn), evasion speed ``V_e`` and braking onset ``t_b`` (if it may change speed), exit time ``X``.
The braking mode and the turn direction are part of the structure and the bounds: they are enumerated.

Separation ``D >= d`` holds **in continuous time** over the whole horizon, split into four phases:

1. *Entry window* ``[0, T1]``, ``T1`` the end of the last entry transient (settled turns included):
   ``N + 1`` equally spaced samples ``t_k`` (spacing ``h``) with the proven dip bound below.
2. *Evasion legs* from ``T1``: every UAV flies straight; the pair's relative velocity stays outside the
   collision cone taken at the relative position at ``T1`` (exact for the straight lines, as in the
   instantaneous model; the evasion legs are held clear on their whole length).
3. *Exit window* ``[X_lo, T2]`` from the first exit to the end of the last exit transient: samples as in 1.
   Every exit comes after every entry transient (``X_i >= T1``).
4. *Final legs* from ``T2``: programme courses and speeds, the collision cone at ``T2``.

**Dip bound.** Let ``f(t) = |r(t)|²`` with ``|ṙ| <= V̄`` and ``|r̈| <= Ā`` on a sample interval of
length ``h``. Then ``f'' = 2(|ṙ|² + r·r̈) <= 2(V̄² + R Ā)`` with ``R`` the largest ``|r|`` on the
interval, ``R <= |r(t_k)| + 1.5 V̄ h`` for either end ``t_k``; and a function with ``f'' <= F`` lies above
its chord minus ``F h²/8``. Hence if every sample satisfies

    f(t_k) >= d² + (V̄² + (|r(t_k)| + 1.5 V̄ h) Ā) h² / 4,

then ``|r(t)| >= d`` for all t in the window. ``V̄`` is the sum of the two UAVs' largest speeds and
``Ā`` the sum of their largest accelerations (turn ``V ω`` plus braking or the acceleration limit),
both from the vehicle parameters (:func:`motion_bounds`). The bound is conservative where a pair is
close *during* a transient (the usual case has the transients far from the closest approach).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import casadi as ca
import numpy as np

from ..closest_search import newton_search
from ...dynamics import Motion, MotionKind, SpeedLaw
from ..formulation import Buffered, CompiledNLP, SeparationRows, compiled

UAV_PARAMETERS = ("x0", "y0", "k0", "v0", "omega", "tau", "kdrag", "v_p", "accel", "sigma",
                  "wk", "wv", "wt", "vbar", "abar")
ROW_PARAMETERS = ("d", "zx", "zy", "side_e", "side_f")
WINDOW_VARIABLES = ((-1, "t1"), (-1, "x_lo"), (-1, "t2"))
"""The windows' ends, decision variables too: any ``T1 >= every entry end``, ``T1 <= X_lo <= every exit``
and ``T2 >= every exit end`` make the four phases cover the horizon, and the constraints stay smooth
(a min or max over the UAVs would not be)."""
WINDOW_NUDGE = 1e-8
"""Weight of the windows' scaled lengths in what the solvers minimise (they are flat directions)."""
SAMPLES = 12
"""Sample intervals per transient window."""
PHASES = ("entry", "exit")
"""The transient windows, each with its closest-approach search (:attr:`DynamicNLP.searches`)."""


@dataclass(frozen=True)
class DynamicStructure(SeparationRows):
    """What the compiled NLP depends on: each UAV's motion kind (None: it flies its programme),
    the number of keep-out zones and of sample intervals per window, and whether the entry window is
    sampled (else the entry transients must end by a time ``T_cap`` before which no pair can close to
    ``d``: ``T_cap = min (D(0) - d) / V̄`` over the rows, a parameter)."""

    kinds: tuple[MotionKind | None, ...]
    zones: int = 0
    samples: int = SAMPLES
    entry_samples: bool = True

    @property
    def n(self) -> int:
        return len(self.kinds)

    @cached_property
    def variables(self) -> tuple[tuple[int, str], ...]:
        """(UAV, name) of each decision variable, in order."""
        out = []
        for i, kind in enumerate(self.kinds):
            if kind is None:
                continue
            if kind.turns:
                out += [(i, "theta"), (i, "t_turn")]
            if kind.speed_law is not SpeedLaw.HOLD:
                out += [(i, "v_e"), (i, "t_brake")]
            out.append((i, "t_exit"))
        return tuple(out) + WINDOW_VARIABLES

    @property
    def n_vars(self) -> int:
        return len(self.variables)

    @property
    def moving(self) -> tuple[int, ...]:
        return tuple(i for i, k in enumerate(self.kinds) if k is not None)

    @cached_property
    def exits(self) -> list[int]:
        """Positions of the exit times among the decision variables."""
        return [k for k, (_, name) in enumerate(self.variables) if name == "t_exit"]


@dataclass(frozen=True)
class DynamicReport:
    """What the NLP's report says of a point (:meth:`DynamicNLP.report_at`): arrays over the UAVs that
    manoeuvre (``structure.moving``) or over the rows, as the report function's outputs of the same names."""

    time_loss: np.ndarray
    """Time lost along the programme track (s), per moving UAV."""
    offset: np.ndarray
    """Cross-track offset after the exit (m), per moving UAV."""
    entry_end: np.ndarray
    """End of each moving UAV's entry transients (s)."""
    exit_end: np.ndarray
    """End of each moving UAV's exit transients (s)."""
    evasion_start: np.ndarray
    """Virtual start (x, y at t = 0) of each moving UAV's straight evasion leg, stacked."""
    evasion_velocity: np.ndarray
    """Velocity (east, north) of each moving UAV's evasion leg, stacked."""
    closest_distance: np.ndarray
    """Per row, the least distance among the candidates (window samples, the straight legs' closest points)."""
    closest_time: np.ndarray
    """When."""
    sample_distance: np.ndarray
    """Distances at the window samples, (row, sample)."""
    sample_time: np.ndarray
    """Their times."""
    anchors: np.ndarray
    """The straight legs' anchors the closest-approach searches start from."""
    g: np.ndarray
    """The constraints."""


class DynamicNLP(CompiledNLP):
    """Objective (course, speed and time-loss terms), ordering, sampled and cone separation constraints."""

    def __init__(self, structure: DynamicStructure) -> None:
        self.structure = s = structure
        n, rows = s.n, s.rows
        x = ca.SX.sym("x", s.n_vars)
        p = ca.SX.sym("p", len(UAV_PARAMETERS) * n + len(ROW_PARAMETERS) * len(rows) + s.n_vars + 2)
        par = [{name: p[j * n + i] for j, name in enumerate(UAV_PARAMETERS)} for i in range(n)]
        base = len(UAV_PARAMETERS) * n
        row_par = [{name: p[base + j * len(rows) + q] for j, name in enumerate(ROW_PARAMETERS)}
                   for q in range(len(rows))]
        # the solver's variables are scaled (courses in rad, speeds and times over their scales: p[-2-n_vars:-2])
        scale = p[p.numel() - 2 - s.n_vars:p.numel() - 2]
        var = {key: x[k] * scale[k] for k, key in enumerate(s.variables)}
        motions = [self._motion(kind, par[i], var, i) for i, kind in enumerate(s.kinds)]
        moving = [motions[i] for i in s.moving]
        t1, x_lo, t2 = (var[key] for key in WINDOW_VARIABLES)
        f = 0.0
        for i in s.moving:
            m, q = motions[i], par[i]
            f += q["wk"] * m.theta ** 2 + q["wv"] * (m.v_e - q["v0"]) ** 2 + q["wt"] * m.time_loss() ** 2
        order = [m.entry_end - t1 for m in moving] + [x_lo - m.t_exit for m in moving]
        order += [m.exit_end - t2 for m in moving] + [t1 - x_lo] + ([] if s.entry_samples else [t1 - p[-2]])
        sep = []
        closest = [[(ca.norm_2(self._legs(motions, par, row_par[q], a, b, 0.0, None)[0]), 0.0)]
                   for q, (a, b) in enumerate(rows)]  # the plan's closest approach per row: candidates
        sampled = [[] for _ in rows]  # ... and the window samples alone
        # a window's ends are on straight lines (before, between and after the transients)
        lines = {"entry": (None, "entry"), "exit": ("entry", "exit")}
        for window, phase in (((0.0, t1), "entry"), ((x_lo, t2), "exit")):
            lo, hi = window
            h = (hi - lo) / s.samples
            for k in range(s.samples + 1 if phase == "exit" or s.entry_samples else 0):
                t = lo + h * k
                ends = k in (0, s.samples)
                at = None if ends else [self._at(motions[i], par[i], phase, t) for i in range(n)]
                for q, (a, b) in enumerate(rows):
                    if ends:
                        r = self._legs(motions, par, row_par[q], a, b, t, lines[phase][k > 0])[0]
                    else:
                        r = (at[b] if b >= 0 else ca.vertcat(row_par[q]["zx"], row_par[q]["zy"])) - at[a]
                    sep.append(self._sampled(r, par, row_par[q], a, b, h))
                    closest[q].append((ca.norm_2(r), t))
                    sampled[q].append(closest[q][-1])
            start, end = (t1, x_lo) if phase == "entry" else (t2, None)
            for q, (a, b) in enumerate(rows):
                r, w = self._legs(motions, par, row_par[q], a, b, start, phase)
                sep.append(self._cone(r, w, row_par[q], par, a, b, phase))
                tau = ca.fmax(ca.dot(r, w) / (ca.dot(w, w) + 1e-300), 0.0)
                tau = ca.fmin(tau, end - start) if end is not None else tau
                closest[q].append((ca.norm_2(r - w * tau), start + tau))
        g = ca.vertcat(*order, *sep)
        report = [ca.vertcat(*[m.time_loss() for m in moving]), ca.vertcat(*[m.offset() for m in moving]),
                  ca.vertcat(*[m.entry_end for m in moving]), ca.vertcat(*[m.exit_end for m in moving]),
                  ca.vertcat(*[m.evasion_start for m in moving]),
                  ca.vertcat(*[m.vel_e for m in moving])]
        nearest = [_nearest(c) for c in closest]
        report += [ca.vertcat(*[d for d, _ in nearest]), ca.vertcat(*[t for _, t in nearest]),
                   ca.horzcat(*[ca.vertcat(*[d for d, _ in c]) for c in sampled]).T,
                   ca.horzcat(*[ca.vertcat(*[t for _, t in c]) for c in sampled]).T]
        anchors = [_anchor_vector(motions[i], phase) for i in range(n) for phase in ("entry", "exit")]
        report.append(ca.vertcat(*anchors))
        centres = [ca.vertcat(row["zx"], row["zy"]) for row in row_par]
        searches = {f"search_{phase}": self._search(motions, par, phase, x, p, [a.numel() for a in anchors], rows,
                                                    centres).function for phase in PHASES}
        # windows no longer than needed: a nudge of 1e-8 (the solvers see f ~ 1) on their scaled lengths
        self._compile(x, p, f, p[-1], g, self.regularisation(x), **searches,
                      report=ca.Function("report", [x, p], report + [g], ["x", "p"],
                                         ["time_loss", "offset", "entry_end", "exit_end", "evasion_start",
                                          "evasion_velocity", "closest_distance", "closest_time",
                                          "sample_distance", "sample_time", "anchors", "g"]))

    def _adopt(self, functions: dict[str, ca.Function]) -> None:
        super()._adopt(functions)
        self.report = Buffered(functions["report"])
        self.searches = {phase: Buffered(functions[f"search_{phase}"]) for phase in PHASES}

    def report_at(self, x, p) -> DynamicReport:
        """The report of the point ``x`` (scaled) at parameters ``p``."""
        return DynamicReport(**self.report.named(x, p))

    def regularisation(self, x):
        """The windows' nudge (their scaled lengths; numbers or CasADi)."""
        return WINDOW_NUDGE * (x[-3] + x[-1] - x[-2])

    @staticmethod
    def _motion(kind, par, var, i):
        if kind is None:
            return None
        return Motion(kind, par, var.get((i, "theta"), 0.0), var.get((i, "t_turn"), 0.0),
                      var.get((i, "v_e"), par["v0"]), var.get((i, "t_brake"), 0.0), var[(i, "t_exit")])

    @staticmethod
    def _search(motions, par, phase, x, p, sizes, rows, centres):
        """The closest-approach search of a phase's window (:mod:`.closest_search`), ``(x, p, anchors,
        *state) -> state``, on every UAV's planned motion from the anchors (the kinks and the
        positions there, as the report gives them): one kink-free rule per time and UAV. The entry
        motion holds until the exit window, the exit motion from the entry window's end."""
        flat, t = ca.SX.sym("anchors", sum(sizes)), ca.SX.sym("t")
        starts = np.cumsum([0] + sizes)
        states = []
        for i, motion in enumerate(motions):
            if motion is None:
                pos, vel = _programme(par[i], t)
            else:
                own = flat[starts[2 * i + (phase == "exit")]:starts[2 * i + 1 + (phase == "exit")]]
                k = own.numel() // 3
                pos = motion.position(t, phase, own[:k], ca.horzcat(own[k:2 * k], own[2 * k:]).T)
                vel = motion.velocity(t, phase)
            states.append(ca.Function(f"state_{i}", [x, p, flat, t], [pos, vel, ca.jacobian(vel, t)]))
        return newton_search(f"closest_{phase}", [x, p, flat], lambda i, at: states[i](x, p, flat, at), rows, centres)

    @staticmethod
    def _at(motion, par, phase, t):
        """Position of a UAV at time t of a window (the programme line for a UAV that holds)."""
        if motion is None:
            return _programme(par, t)[0]
        return motion.position(t, phase)

    @staticmethod
    def _sampled(r, par, row, a, b, h):
        """Sampled separation (relative position r) with the dip bound (module docstring), in units of d²."""
        f = ca.dot(r, r)
        d2 = row["d"] ** 2
        return (d2 + dip_margin(f, _row_sum(par, a, b, "vbar"), _row_sum(par, a, b, "abar"), h) - f) / d2

    @staticmethod
    def _legs(motions, par, row, a, b, t, phase):
        """Relative position ``p_b - p_a`` at time t and relative velocity ``v_a - v_b`` of the straight
        legs after a phase's transients ("entry": evasion legs, "exit": final legs, None: programme)."""
        def line(i):
            m = motions[i]
            if m is None or phase is None:
                return _programme(par[i], t)
            start, v = (m.evasion_start, m.vel_e) if phase == "entry" else (m.final_start, m.vel0)
            return start + v * t, v

        pa, va = line(a)
        pb, vb = line(b) if b >= 0 else (ca.vertcat(row["zx"], row["zy"]), ca.SX.zeros(2))
        return pb - pa, va - vb

    @staticmethod
    def _cone(r, w, row, par, a, b, phase):
        """Collision-cone margin of straight legs on the row's side (<= 0 is clear), over their speed scale."""
        d = row["d"]
        side = row["side_e"] if phase == "entry" else row["side_f"]
        f = ca.dot(r, r)
        root = ca.sqrt(ca.fmax(f - d * d, 1e-9 * d * d))  # clamped off 0: no infinite slope
        margin = side * (w[0] * (r[1] * root + side * r[0] * d) - w[1] * (r[0] * root - side * r[1] * d))
        return margin / (f * _row_sum(par, a, b, "vbar"))

    def pack(self, uav: dict[str, np.ndarray], rows: dict[str, np.ndarray], scale: np.ndarray, entry_cap: float,
             objective_scale: float) -> np.ndarray:
        """Parameter vector from per-UAV arrays (:data:`UAV_PARAMETERS`), per-row arrays, the scales of
        the decision variables (physical = scaled × scale), ``T_cap`` and the objective's scale."""
        return np.concatenate([np.concatenate([np.asarray(uav[k], dtype=float) for k in UAV_PARAMETERS]),
                               np.concatenate([np.asarray(rows[k], dtype=float) for k in ROW_PARAMETERS]),
                               np.asarray(scale, dtype=float), [entry_cap, objective_scale]])


def _programme(par, t):
    """Position at time t and velocity of a UAV flying its programme."""
    v = par["v0"] * ca.vertcat(ca.sin(par["k0"]), ca.cos(par["k0"]))
    return ca.vertcat(par["x0"], par["y0"]) + v * t, v


def _anchor_vector(motion, phase):
    """A phase's kinks, then the x and then the y of the positions there (empty for the programme)."""
    if motion is None:
        return ca.SX(0, 1)
    at = motion.anchors(phase)
    return ca.vertcat(*motion.kinks(phase), *[a[0] for a in at], *[a[1] for a in at])


def _row_sum(par, a, b, key):
    """A bound of a row's relative motion: the sum over its UAVs (a zone, b < 0, does not move)."""
    return par[a][key] + (par[b][key] if b >= 0 else 0.0)


def _nearest(candidates):
    """The smallest (distance, time) of a list of candidates."""
    best_d, best_t = candidates[0]
    for d, t in candidates[1:]:
        better = d < best_d
        best_d, best_t = ca.if_else(better, d, best_d), ca.if_else(better, t, best_t)
    return best_d, best_t


def dip_margin(f, vbar, abar, h):
    """What a sample's ``f = |r|²`` must exceed ``d²`` by (module docstring); numbers or CasADi."""
    return (vbar ** 2 + ((f + 1e-12) ** 0.5 + 1.5 * vbar * h) * abar) * h ** 2 / 4.0


def dynamic_nlp_for(structure: DynamicStructure) -> tuple[DynamicNLP, bool]:
    """The compiled dynamic NLP of a structure (see :func:`..formulation.compiled`)."""
    return compiled(structure, DynamicNLP)
