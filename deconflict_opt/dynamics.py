"""The motion a UAV flies for its manoeuvre commands: closed-form course and speed, integrated position.

This is the optimiser's model of the *dynamic* manoeuvre (any vehicle that is not ``Vehicle.ideal()``);
the instantaneous model is its limit. Per UAV (programme position ``p0``, course ``K0``, speed ``V0``;
vehicle turn-rate limit ``ω``, turn lag ``τ``, braking law, acceleration limit ``a``):

**Turn.** From the turn onset ``t_k`` the turn-rate command is ``σω`` (``σ`` the sign of the course
change ``θ``) for ``c = |θ|/ω`` seconds; the actual turn rate follows it through the first-order lag
``τ`` (the paper's constant angular velocity at a given rudder angle, reached aperiodically). The course is

    K(t) = K0 + σω [R(t - t_k) - R(t - t_k - c)],   R(u) = u⁺ + τ expm1(-u⁺/τ)   (u⁺ = max(u, 0)),

which rises monotonically to ``K0 + θ`` without overshoot; ``R(u) = u⁺`` without lag.

**Speed.** From the braking onset ``t_b`` the speed follows the braking law down to the evasion speed
``V_e`` — active (drag plus reverse thrust, ``m V' = -μ (V² + v_p²)``) or passive (``m V' = -μ V²``),
docs/design.md (braking laws, eq. (54)-(59)) — or, for a vehicle without a braking model, falls at ``a``; a speed increase
rises at ``a``.

**Exit section.** At the exit time ``X`` the reverse turn command (``-σω`` for ``c`` s) brings the course
back to ``K0`` and the speed returns to ``V0`` at the acceleration limit ``a``. After the exit transient
the UAV flies its programme course at programme speed, on a track parallel to its programme track:

    p(t) = p0 + e n + V0 u (t - Δ),   u = (sin K0, cos K0),   n = (cos K0, -sin K0),

with ``e`` the cross-track offset (m, positive to the right) and ``Δ`` the **time loss** (s): the UAV is
where its programme would have put it Δ seconds earlier.

**Settling.** A lagged turn settles exponentially; after ``SETTLE_LAGS`` lags the course error is below
``e^-20 ωτ`` (about 1e-9 rad), and the motion is taken as straight from then on (the quadrature below
is accurate to that order anyway).

**Position.** ``p(t) = p0 + ∫ v``: the integrand is smooth between *kinks* (command switches, the end of a
speed transient, and the breakpoints ``τ × TAIL_BREAKS`` after each switch that resolve the exponential
tail), so ``∫`` is a Gauss-Legendre rule of ``GAUSS_POINTS`` points between consecutive kinks, with the
kinks sorted by a compare-exchange network (they depend on the decision variables). On a kink-free
interval the rule is accurate to ~1e-8 of the interval's contribution.

All expressions are CasADi SX, built once per structure; see :mod:`.optimiser.formulation`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import StrEnum

import casadi as ca
import numpy as np

SETTLE_LAGS = 20.0
"""Lags after a turn command ends until its course is taken as settled."""
TAIL_BREAKS = (1.0, 3.0, 8.0, SETTLE_LAGS)
"""Kinks, in lags after each turn-command switch, that split the exponential tail for the quadrature."""
GAUSS_POINTS = 6
"""Gauss-Legendre points per kink-free interval."""
PASSIVE_FLOOR = 0.1
"""Passive braking only approaches 0 asymptotically: its evasion speed is at least this × V0."""

_XI, _WEIGHTS = np.polynomial.legendre.leggauss(GAUSS_POINTS)


class SpeedLaw(StrEnum):
    """How a UAV's speed reaches its evasion speed ``V_e``."""

    HOLD = "hold"
    """Unchanged: ``V_e = V0``."""
    ACTIVE = "active"
    """Braking by drag and reverse thrust (:func:`.braking.active`)."""
    PASSIVE = "passive"
    """Braking by drag alone (:func:`.braking.passive`); ``V_e`` at least :data:`PASSIVE_FLOOR` × V0."""
    RAMP_DOWN = "ramp_down"
    """Slowing at the acceleration limit (a vehicle without a braking model)."""
    RAMP_UP = "ramp_up"
    """Speeding up at the acceleration limit."""

    @property
    def brakes(self) -> bool:
        """One of the two braking laws."""
        return self in (SpeedLaw.ACTIVE, SpeedLaw.PASSIVE)

    @property
    def braking(self) -> str:
        """The law as :attr:`.Manoeuvre.braking` reports it."""
        return {SpeedLaw.HOLD: "none", SpeedLaw.RAMP_DOWN: "decel", SpeedLaw.RAMP_UP: "accel"}.get(self, self.value)


def law_names(laws) -> str:
    """Speed laws as a label reads them: ``('active', 'hold')``."""
    return str(tuple(SpeedLaw(law).value for law in laws))


@dataclass(frozen=True)
class MotionKind:
    """What the compiled expressions of one UAV depend on.

    Attributes
    ----------
    turns : bool
        The UAV may turn (its course change and turn onset are decision variables).
    lagged : bool
        Its turn rate has a first-order lag (``τ > 0``).
    speed_law : SpeedLaw
        Anything but :attr:`SpeedLaw.HOLD` makes the evasion speed and the braking onset decision
        variables (its value as a string is accepted and converted).
    """

    turns: bool
    lagged: bool
    speed_law: SpeedLaw

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed_law", SpeedLaw(self.speed_law))  # (one repr, one cache key)

    @property
    def manoeuvres(self) -> bool:
        return self.turns or self.speed_law is not SpeedLaw.HOLD


def speed_transient(law: SpeedLaw, v0, s, kdrag, v_p, accel):
    """Speed ``s`` seconds after the onset (``0 <= s <=`` :func:`transient_duration`)."""
    law = SpeedLaw(law)  # (a string is accepted)
    if law is SpeedLaw.ACTIVE:
        r, phi = v0 / v_p, kdrag * v_p * s
        tan_phi = ca.tan(phi)
        return v_p * (r - tan_phi) / (1.0 + r * tan_phi)  # v_p tan(atan(V0/v_p) - k v_p s)
    if law is SpeedLaw.PASSIVE:
        return v0 / (1.0 + kdrag * v0 * s)
    if law is SpeedLaw.RAMP_DOWN:
        return v0 - accel * s
    if law is SpeedLaw.RAMP_UP:
        return v0 + accel * s
    return v0


def transient_duration(law: SpeedLaw, v0, v_e, kdrag, v_p, accel):
    """Seconds from the onset until the speed reaches ``v_e`` (``kdrag = μ/m``)."""
    law = SpeedLaw(law)  # (a string is accepted)
    if law is SpeedLaw.ACTIVE:
        return ca.atan((v0 - v_e) * v_p / (v_p * v_p + v0 * v_e)) / (kdrag * v_p)
    if law is SpeedLaw.PASSIVE:
        return (v0 - v_e) / (kdrag * v0 * v_e)
    if law in (SpeedLaw.RAMP_DOWN, SpeedLaw.RAMP_UP):
        return ca.fabs(v0 - v_e) / accel
    return 0.0 * v0


def _insert(sorted_list: list, value) -> list:
    """Insert an expression into a list already sorted (min/max compare-exchange)."""
    out = list(sorted_list) + [value]
    for i in range(len(out) - 1, 0, -1):
        lo, hi = ca.fmin(out[i - 1], out[i]), ca.fmax(out[i - 1], out[i])
        out[i - 1], out[i] = lo, hi
    return out


class Motion:
    """Symbolic motion of one UAV: courses, speeds and positions as expressions of its commands.

    Parameters
    ----------
    kind : MotionKind
    par : dict of SX
        ``x0, y0, k0, v0, omega, tau, kdrag, v_p, accel, sigma`` of the UAV (``k0`` and ``omega`` in
        radians, ``sigma`` the turn direction ±1).
    theta, t_turn, v_e, t_brake, t_exit : SX or float
        Course change, turn onset, evasion speed, braking onset and exit time (the fixed values when
        the UAV may not do that).
    """

    def __init__(self, kind: MotionKind, par: dict, theta, t_turn, v_e, t_brake, t_exit) -> None:
        self.kind, self.par = kind, par
        self.theta, self.v_e, self.t_exit = theta, v_e, t_exit
        k0, v0 = par["k0"], par["v0"]
        self.p0 = ca.vertcat(par["x0"], par["y0"])
        self.u0 = ca.vertcat(ca.sin(k0), ca.cos(k0))
        self.vel0 = v0 * self.u0
        self.vel_e = v_e * ca.vertcat(ca.sin(k0 + theta), ca.cos(k0 + theta))
        self.c = par["sigma"] * theta / par["omega"] if kind.turns else 0.0
        law = kind.speed_law
        self.t_b, self.t_k = t_brake, t_turn
        self.brake_time = transient_duration(law, v0, v_e, par["kdrag"], par["v_p"], par["accel"])
        self.return_time = ca.fabs(v0 - v_e) / par["accel"] if law is not SpeedLaw.HOLD else 0.0
        entry = self._course_kinks(t_turn) if kind.turns else []
        exit_ = self._course_kinks(t_exit) if kind.turns else [t_exit]
        if law is not SpeedLaw.HOLD:
            entry = _insert(_insert(entry, t_brake), t_brake + self.brake_time) if entry else \
                [t_brake, t_brake + self.brake_time]
            exit_ = _insert(exit_, t_exit + self.return_time)
        self.entry_kinks, self.exit_kinks = entry, exit_
        self.entry_end, self.exit_end = entry[-1], exit_[-1]
        # straight motion after each transient, as a virtual start at t = 0: p(t) = q + v t
        self._anchors = {}
        self.evasion_start = self.anchors("entry")[-1] - self.vel_e * self.entry_end
        self.final_start = self.anchors("exit")[-1] - self.vel0 * self.exit_end

    def _course_kinks(self, onset) -> list:
        """Switches of a turn command and the breakpoints resolving the lag's exponentials after
        each (those after the onset may fall before or after the command's end: sorted in)."""
        if not self.kind.lagged:
            return [onset, onset + self.c]
        tau = self.par["tau"]
        kinks = [onset, onset + self.c] + [onset + self.c + tau * b for b in TAIL_BREAKS]
        for b in TAIL_BREAKS[:-1]:
            kinks = _insert(kinks, onset + tau * b)
        return kinks

    def _ramp(self, u):
        up = ca.fmax(u, 0.0)
        if not self.kind.lagged:
            return up
        tau = self.par["tau"]
        return up + tau * ca.expm1(-up / tau)

    def course(self, t, phase: str | None = None):
        """Course (rad) at time t; ``phase`` "entry" (before the exit) or "exit" (after the entry has
        settled) drops the terms that are constant there."""
        k0 = self.par["k0"]
        if not self.kind.turns:
            return k0 + 0.0 * t
        r, c, rate = self._ramp, self.c, self.par["sigma"] * self.par["omega"]
        entry = rate * (r(t - self.t_k) - r(t - self.t_k - c)) if phase != "exit" else self.theta
        back = rate * (r(t - self.t_exit) - r(t - self.t_exit - c)) if phase != "entry" else 0.0
        return k0 + entry - back

    def speed(self, t, phase: str | None = None):
        """Speed (m/s) at time t (``phase`` as for :meth:`course`)."""
        p, law = self.par, self.kind.speed_law
        v0 = p["v0"]
        if law is SpeedLaw.HOLD:
            return v0 + 0.0 * t
        s = ca.fmin(ca.fmax(t - self.t_b, 0.0), self.brake_time)
        braking = speed_transient(law, v0, s, p["kdrag"], p["v_p"], p["accel"])
        back = self.v_e + ca.sign(v0 - self.v_e) * p["accel"] * ca.fmin(ca.fmax(t - self.t_exit, 0.0),
                                                                        self.return_time)
        if phase == "entry":
            return braking
        if phase == "exit":
            return back
        return ca.if_else(t < self.t_b + self.brake_time, braking, ca.if_else(t < self.t_exit, self.v_e, back))

    def velocity(self, t, phase: str | None = None):
        k = self.course(t, phase)
        return self.speed(t, phase) * ca.vertcat(ca.sin(k), ca.cos(k))

    def kinks(self, phase: str) -> list:
        """The kinks of a phase ("entry" or "exit"), sorted."""
        return self.entry_kinks if phase == "entry" else self.exit_kinks

    def _phase(self, phase: str):
        """A phase's kinks and the velocities before its first and after its last kink."""
        before, after = (self.vel0, self.vel_e) if phase == "entry" else (self.vel_e, self.vel0)
        return self.kinks(phase), before, after

    def anchors(self, phase: str) -> list:
        """Positions at a phase's kinks: from the straight motion before the first, then ∫ v over
        each kink-free interval (built once)."""
        if phase not in self._anchors:
            kinks, vel_before, _ = self._phase(phase)
            start = self.p0 if phase == "entry" else self.evasion_start
            out = [start + vel_before * kinks[0]]
            for lo, hi in zip(kinks[:-1], kinks[1:]):
                out.append(out[-1] + self._gauss(lo, hi, phase))
            self._anchors[phase] = out
        return self._anchors[phase]

    def _gauss(self, a, b, phase):
        half = 0.5 * (b - a)
        return sum((w * half) * self.velocity(a + half * (xi + 1.0), phase) for xi, w in zip(_XI, _WEIGHTS))

    def position(self, t, phase: str, kinks=None, anchors=None):
        """Position at ``t`` in a phase: the straight motion before its first kink, the anchor of the
        last kink below ``t`` plus one kink-free rule up to ``t``, the straight motion after its last
        kink. ``kinks`` and ``anchors`` (a 2 × K matrix) may be given as values already evaluated:
        then only that last rule is left to compute.

        ``if_else``, not fmin/fmax, throughout: each piece is kinked where t meets a kink and only
        their sum is smooth; CasADi's fmin/fmax split a tie's derivative half-half between their
        arguments, which breaks the sum's derivative when the optimum puts a sample time on a kink."""
        own, vel_before, vel_after = self._phase(phase)
        if kinks is None:
            kinks, anchors = own, self.anchors(phase)
        else:
            kinks, anchors = ca.vertsplit(kinks), ca.horzsplit(anchors)
        last, at = kinks[0], anchors[0]
        for kink, anchor in zip(kinks[1:], anchors[1:]):
            passed = kink <= t
            last, at = ca.if_else(passed, kink, last), ca.if_else(passed, anchor, at)
        pos = ca.if_else(t <= kinks[0], anchors[0] + vel_before * (t - kinks[0]), at + self._gauss(last, t, phase))
        return ca.if_else(t >= kinks[-1], anchors[-1] + vel_after * (t - kinks[-1]), pos)

    def entry_position(self, t):
        """Position at ``0 <= t`` during the entry transient (exact until the exit)."""
        return self.position(t, "entry")

    def exit_position(self, t):
        """Position at ``t`` at or after the end of the entry transient."""
        return self.position(t, "exit")

    def time_loss(self):
        """Δ (s): along-track delay of the final motion behind the programme (see the module docstring)."""
        return -ca.dot(self.final_start - self.p0, self.u0) / ca.fmax(self.par["v0"], 1e-2)

    def offset(self):
        """e (m): cross-track offset of the final motion, positive to the right of the programme track."""
        n = ca.vertcat(self.u0[1], -self.u0[0])
        return ca.dot(self.final_start - self.p0, n)
