"""Independent fine simulation of a commanded manoeuvre: the check of the optimiser's dynamic model.

It shares no code with :mod:`.dynamics` (closed-form courses and speeds plus quadrature): it integrates
the vehicle's differential equations with an adaptive Runge-Kutta method (DOP853, tight tolerances),
segment by segment between the command switches, with the end of a speed transient found as an event.

State ``(x, y, K, ω, V)``: ``ẋ = V sin K``, ``ẏ = V cos K``, ``K̇ = ω``, ``τ ω̇ = ω_c - ω`` (``ω = ω_c``
without lag), and ``V̇`` from the braking law (``m V̇ = -μ (V² + v_p²)`` active, ``-μ V²`` passive) or
``±a`` at the acceleration limit, until the target speed is reached.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

RTOL, ATOL = 1e-12, 1e-10


@dataclass(frozen=True)
class Command:
    """What one UAV is told (all times in s from t = 0; angles in radians).

    ``law`` is "none", "active", "passive", "decel" or "accel" (how the speed reaches ``speed``).
    """

    x0: float
    y0: float
    course0: float
    speed0: float
    course_change: float
    turn_onset: float
    speed: float
    brake_onset: float
    law: str
    exit_time: float
    max_turn_rate: float
    turn_lag: float
    mass: float
    mu: float
    v_p: float
    max_accel: float


class Flight:
    """The simulated motion of one UAV; ``state(t)`` for any ``t >= 0``."""

    def __init__(self, cmd: Command, horizon: float) -> None:
        from scipy.integrate import solve_ivp

        self.cmd, self.horizon = cmd, horizon
        duration = abs(cmd.course_change) / cmd.max_turn_rate if cmd.course_change else 0.0
        sign = math.copysign(1.0, cmd.course_change)
        self._turns = [(cmd.turn_onset, cmd.turn_onset + duration, sign * cmd.max_turn_rate),
                       (cmd.exit_time, cmd.exit_time + duration, -sign * cmd.max_turn_rate)]
        switches = sorted({0.0, horizon, *[t for seg in self._turns for t in seg[:2]], cmd.brake_onset,
                           cmd.exit_time} - {math.inf})
        switches = [t for t in switches if 0.0 <= t <= horizon]
        state = np.array([cmd.x0, cmd.y0, cmd.course0, 0.0, cmd.speed0])
        self._pieces = []
        for lo, hi in zip(switches[:-1], switches[1:]):
            if hi <= lo:
                continue
            target = self._speed_target(0.5 * (lo + hi))
            event = None
            if target is not None:
                def event(t, s, v=target):
                    return s[4] - v
                event.terminal = True
            t0 = lo
            while t0 < hi:
                sol = solve_ivp(self._rhs, (t0, hi), state, method="DOP853", rtol=RTOL, atol=ATOL,
                                dense_output=True, events=event)
                self._pieces.append((sol.t[0], sol.t[-1], sol.sol))
                state = sol.y[:, -1].copy()
                t0 = sol.t[-1]
                if sol.status == 1:  # the speed transient ended: hold the target exactly from here
                    state[4] = target
                    event = None

    def _speed_target(self, t: float):
        """Speed the transient running at t aims for, or None when the speed holds."""
        c = self.cmd
        if c.law == "none":
            return None
        return c.speed if c.brake_onset <= t < c.exit_time else (c.speed0 if t >= c.exit_time else None)

    def _rhs(self, t, s):
        c = self.cmd
        _, _, k, w, v = s
        command = sum(rate for lo, hi, rate in self._turns if lo <= t < hi)
        if c.turn_lag > 0.0:
            w_dot, k_dot = (command - w) / c.turn_lag, w
        else:
            w_dot, k_dot = 0.0, command
        target = self._speed_target(t)
        v_dot = 0.0
        if target is not None:
            # monotone towards the target and 0 once there (the event ends the transient exactly)
            start = c.speed0 if t < c.exit_time else c.speed
            if target < start and v > target:
                braking = c.law in ("active", "passive") and t < c.exit_time
                v_dot = -c.mu * (v * v + (c.v_p ** 2 if c.law == "active" else 0.0)) / c.mass if braking else -c.max_accel
            elif target > start and v < target:
                v_dot = c.max_accel
        return [v * math.sin(k), v * math.cos(k), k_dot, w_dot, v_dot]

    def state(self, t) -> np.ndarray:
        """``(x, y, K, ω, V)`` at times t (shape (5, len(t))); straight beyond the horizon."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.empty((5, t.size))
        for lo, hi, sol in self._pieces:
            inside = (t >= lo) & (t <= hi)
            if inside.any():
                out[:, inside] = sol(t[inside])
        beyond = t > self.horizon
        if beyond.any():  # the transients are over: the commanded final motion, exactly
            end = self._pieces[-1][2](self.horizon)
            c = self.cmd
            exited = c.exit_time <= self.horizon
            course = c.course0 if exited else c.course0 + c.course_change
            speed = c.speed0 if exited or c.law == "none" else c.speed
            dt = t[beyond] - self.horizon
            out[:, beyond] = np.array([end[0], end[1], course, 0.0, speed])[:, None]
            out[0, beyond] += speed * math.sin(course) * dt
            out[1, beyond] += speed * math.cos(course) * dt
        return out


def fly(uav, manoeuvre) -> Flight:
    """Simulate one UAV of an encounter flying its :class:`~deconflict_opt.resolution.Manoeuvre`.

    The simulation runs until every transient has died out (the exit's turn and speed change, plus 40
    turn lags) and extrapolates straight beyond.
    """
    v = uav.vehicle
    m = manoeuvre
    brake = v.braking
    exit_time = m.return_time
    rate = math.radians(v.max_turn_rate_deg_s)
    theta = math.radians(m.course_change_deg)
    end = 0.0
    if math.isfinite(exit_time):
        end = exit_time + abs(theta) / rate + abs(m.speed - uav.speed) / v.max_accel + 40.0 * v.turn_lag + 1.0
    cmd = Command(uav.x, uav.y, math.radians(uav.course_deg), uav.speed, theta, m.turn_onset, m.speed,
                  m.brake_onset, m.braking, exit_time, rate, v.turn_lag, brake.mass if brake else 1.0,
                  brake.mu if brake else 0.0, brake.v_p if brake else 0.0, v.max_accel)
    return Flight(cmd, max(end, 1.0))
