"""The search for a planned pair's closest approach between window samples, compiled with the NLP.

Each constraint row (a pair of UAVs, or a UAV and a zone centre) has :data:`SLOTS` search slots:
its two lowest local minima among a window's samples, and a command switch of its UAVs inside the
window (see :meth:`.DynamicModel.closest`). A slot's search is a safeguarded Newton iteration on
``f = |r|²`` (``f' = 2 r·ṙ``, ``f'' = 2 (|ṙ|² + r·r̈)``) in its bracket ``[lo, hi]`` (one sample step
either side of the minimum): the bracket shrinks by the sign of ``f'`` and a Newton point outside it
(or a concave ``f``) gives way to bisection. A step below ``tol`` has converged, and the quadratic
model's minimum ``f - f'²/(2f'')`` there is a candidate (its error is of the third order in the step),
as is every point evaluated. A compiled evaluation takes :data:`SEARCH_STEPS` steps of every slot and
returns their state, so that the caller continues only while some search has not converged: usually
one CasADi call, where numpy took a call per step and thirty array operations.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from .formulation import Buffered

SLOTS = 3
"""Search slots per row."""
MAX_STEPS = 12
"""Largest number of steps of a search (quadratic convergence takes 1-4)."""
TIME_TOL = 1e-4
"""A search has converged when its Newton step falls below this share of a sample step."""
SEARCH_STEPS = 3
"""Newton steps per evaluation of the search (from the samples' parabola, 1 or 2 converge)."""
STATE = ("t", "lo", "hi", "tol", "best_f", "best_t", "done")
"""A slot's search state: the next point, the bracket, the convergence step, the best f and its time,
and whether it is over (a converged search stays where it converged: a step past a minimum at a kink
of ``f''`` would only bisect towards it again)."""


def newton_search(name: str, inputs: list, state, rows, centres) -> Buffered:
    """The compiled search, ``(*inputs, *STATE) -> STATE``, :data:`SLOTS` slots per row.

    Parameters
    ----------
    inputs : list of SX
        What the motion depends on (the NLP's x and p, the anchors).
    state : callable
        ``state(i, t) -> (position, velocity, acceleration)`` of UAV i at time t (SX).
    rows : sequence of (a, b)
        The constraint rows; ``b < 0`` is a zone with centre ``centres[row]`` (SX 2-vector).
    """
    slots = SLOTS * len(rows)
    start = {key: ca.SX.sym(key, slots) for key in STATE}
    out = {key: [] for key in STATE}
    for s in range(slots):
        a, b = rows[s // SLOTS]
        t, lo, hi, tol, best_f, best_t, done = (start[key][s] for key in STATE)
        for _ in range(SEARCH_STEPS):
            pa, va, aa = state(a, t)
            pb, vb, ab = state(b, t) if b >= 0 else (centres[s // SLOTS], ca.SX.zeros(2), ca.SX.zeros(2))
            r, w, acc = pb - pa, vb - va, ab - aa
            f, slope, curvature = ca.dot(r, r), ca.dot(r, w), ca.dot(w, w) + ca.dot(r, acc)  # f, f'/2, f''/2
            better = f < best_f
            new_f, new_t = ca.if_else(better, f, best_f), ca.if_else(better, t, best_t)
            falling = slope <= 0.0
            new_lo, new_hi = ca.if_else(falling, ca.fmax(lo, t), lo), ca.if_else(falling, hi, ca.fmin(hi, t))
            convex = curvature > 0.0
            divisor = ca.if_else(convex, curvature, 1.0)
            newton = t - slope / divisor
            inside = ca.logic_and(convex, ca.logic_and(newton > new_lo, newton < new_hi))
            converged = ca.logic_and(inside, ca.fabs(newton - t) <= tol)
            model = f - slope * slope / divisor
            lower = ca.logic_and(converged, model < new_f)
            new_f, new_t = ca.if_else(lower, model, new_f), ca.if_else(lower, newton, new_t)
            step = ca.if_else(inside, newton, 0.5 * (new_lo + new_hi))
            t, lo, hi, best_f, best_t = (ca.if_else(done, old, new) for old, new in
                                         ((t, step), (lo, new_lo), (hi, new_hi), (best_f, new_f), (best_t, new_t)))
            done = ca.logic_or(done, ca.logic_or(converged, new_hi - new_lo <= tol))
        for key, value in zip(STATE, (t, lo, hi, tol, best_f, best_t, done)):
            out[key].append(value)
    return Buffered(ca.Function(name, inputs + [start[key] for key in STATE],
                                [ca.vertcat(*out[key]) for key in STATE], {"cse": True}))


def run(search: Buffered, inputs: list, spans, rows: int) -> list[tuple[int, float, float]]:
    """The least distance of each span ``(row, lo, hi, start, sample step)`` (at most :data:`SLOTS` per row), and
    when: ``(row, distance, time)``. A span's ends are samples, which the caller has among its
    candidates: a minimum at an end is theirs."""
    state = {key: np.zeros(SLOTS * rows) for key in STATE}
    state["best_f"][:], state["done"][:] = np.inf, 1.0  # (an unused slot is over)
    used = []
    for row, lo, hi, start, step in spans:
        slot = SLOTS * row + sum(1 for s in used if s // SLOTS == row)
        for key, value in zip(STATE, (start, lo, hi, TIME_TOL * step, np.inf, start, 0.0)):
            state[key][slot] = value
        used.append(slot)
    for _ in range(math.ceil(MAX_STEPS / SEARCH_STEPS)):
        state = dict(zip(STATE, (v.ravel() for v in search(*inputs, *(state[key] for key in STATE)))))
        if state["done"].all():
            break
    return [(slot // SLOTS, math.sqrt(max(state["best_f"][slot], 0.0)), float(state["best_t"][slot])) for slot in used]
