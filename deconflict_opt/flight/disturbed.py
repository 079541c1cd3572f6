"""One true UAV flown in disturbed air by a control law: the integrator behind the disturbed closed loop.

The plant is the true vehicle's heading and speed dynamics (:func:`.autopilot.heading_plant`,
:func:`.autopilot.speed_plant`: their own update functions, so that the physics is written once) in
the *air*: its course state is the heading ψ of the air velocity and its speed state the airspeed
``V_a``. Over the ground it moves at air velocity + wind + gust::

    ẋ = (V_a + u_g) sin ψ + v_g cos ψ + w_east,   ẏ = (V_a + u_g) cos ψ - v_g sin ψ + w_north

(the gust ``u_g`` along the air velocity, ``v_g`` across it to the right; a kinematic gust model: the
air velocity's dynamics do not feel the gust). The control law sees GNSS navigation: position and
ground velocity plus the current fix's errors, from which the ground course and ground speed.

Integration: the classical fixed-step Runge-Kutta method (RK4) over given step boundaries; every
discontinuity (command switches, control samples, delayed command applications, GNSS fixes) is a
boundary, so each step integrates a smooth right-hand side. A sampled law (``rate_hz``) is evaluated
at its sample times and its command held (zero-order hold) from the sample time plus ``delay``; a
continuous law is evaluated at every stage (with a delay: its output at the stage time minus the
delay, interpolated in its history at the boundaries).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ..vehicle import Vehicle
from .autopilot import heading_plant, speed_plant

STAGES = 3
"""Stage times per RK4 step: its start, its midpoint, its end."""

Law = Callable[[int, int, float, float, float, float], tuple[float, float]]
"""``law(step, stage, x, y, course, speed) -> (rate_cmd, thrust_cmd)``: the commands (rad/s, N) from
the measured position (m), ground course (rad) and ground speed (m/s) at stage ``stage`` (0, 1, 2:
start, midpoint, end) of step ``step``."""


@dataclass(frozen=True)
class State:
    """Plant state: heading (rad), turn rate (rad/s) or bank (rad), airspeed (m/s), thrust (N), x, y (m)."""

    heading: float
    turn: float
    airspeed: float
    thrust: float
    x: float
    y: float


@dataclass(frozen=True)
class Air:
    """The air's velocity over the ground: a constant wind (m/s, east and north) and gusts (m/s, along and
    across the air velocity) at every stage time, arrays of shape (steps, :data:`STAGES`)."""

    wind_east: float
    wind_north: float
    gust_along: np.ndarray
    gust_across: np.ndarray


@dataclass(frozen=True)
class Sensor:
    """Errors of the navigation the law sees, held over each step (arrays of shape (steps,)): position
    (m) and velocity (m/s), east and north."""

    x: np.ndarray
    y: np.ndarray
    vx: np.ndarray
    vy: np.ndarray


@dataclass(frozen=True)
class Sampling:
    """How the law runs: ``sampled[n]`` says whether it samples at the start of step n (all False:
    continuous); ``delay`` (s) before its output reaches the plant."""

    sampled: np.ndarray
    delay: float

    @property
    def continuous(self) -> bool:
        """True when the law is evaluated at every stage."""
        return not self.sampled.any()


@dataclass(frozen=True)
class Flown:
    """The integrated motion at the step boundaries: position (m), ground course (rad), ground speed,
    heading (rad) and airspeed (m/s)."""

    x: np.ndarray
    y: np.ndarray
    course: np.ndarray
    speed: np.ndarray
    heading: np.ndarray
    airspeed: np.ndarray


def fly(vehicle: Vehicle, law: Law, start: State, times: np.ndarray, air: Air, sensor: Sensor,
        sampling: Sampling) -> Flown:
    """Integrate the true ``vehicle`` under ``law`` over the step boundaries ``times`` (s)."""
    heading_rhs, speed_rhs = heading_plant(vehicle).updfcn, speed_plant(vehicle).updfcn
    gu, gv = air.gust_along, air.gust_across

    def ground(n: int, j: int, s: list) -> tuple[float, float]:
        sk, ck = math.sin(s[0]), math.cos(s[0])
        along = s[2] + gu[n, j]
        return (along * sk + gv[n, j] * ck + air.wind_east, along * ck - gv[n, j] * sk + air.wind_north)

    def measured(n: int, j: int, s: list) -> tuple[float, float, float, float]:
        vx, vy = ground(n, j, s)
        vx, vy = vx + sensor.vx[n], vy + sensor.vy[n]
        return s[4] + sensor.x[n], s[5] + sensor.y[n], math.atan2(vx, vy), math.hypot(vx, vy)

    def rhs(t: float, n: int, j: int, s: list, cmd: tuple[float, float]) -> list:
        d_heading = heading_rhs(t, s[0:2], [cmd[0], s[2]], {})
        d_speed = speed_rhs(t, s[2:4], [cmd[1]], {})
        return [*d_heading, *d_speed, *ground(n, j, s)]

    commands = _Commands(law, sampling, measured)
    steps = times.size - 1
    out = np.empty((6, times.size))
    s = [start.heading, start.turn, start.airspeed, start.thrust, start.x, start.y]
    for n in range(steps):
        t0, h = float(times[n]), float(times[n + 1] - times[n])
        out[:, n] = _outputs(s, ground(n, 0, s))
        commands.step(n, t0, s)
        k1 = rhs(t0, n, 0, s, commands.at(n, 0, t0, s))
        s2 = [a + 0.5 * h * b for a, b in zip(s, k1)]
        k2 = rhs(t0 + 0.5 * h, n, 1, s2, commands.at(n, 1, t0 + 0.5 * h, s2))
        s3 = [a + 0.5 * h * b for a, b in zip(s, k2)]
        k3 = rhs(t0 + 0.5 * h, n, 1, s3, commands.at(n, 1, t0 + 0.5 * h, s3))
        s4 = [a + h * b for a, b in zip(s, k3)]
        k4 = rhs(t0 + h, n, 2, s4, commands.at(n, 2, t0 + h, s4))
        s = [a + h / 6.0 * (b + 2.0 * c + 2.0 * d + e) for a, b, c, d, e in zip(s, k1, k2, k3, k4)]
    out[:, steps] = _outputs(s, ground(steps - 1, 2, s))
    return Flown(*out)


def _outputs(s: list, velocity: tuple[float, float]) -> list:
    vx, vy = velocity
    return [s[4], s[5], math.atan2(vx, vy), math.hypot(vx, vy), s[0], s[2]]


class _Commands:
    """What reaches the plant: the law's output, sampled and held or continuous, after the delay."""

    def __init__(self, law: Law, sampling: Sampling, measured) -> None:
        self.law, self.sampling, self.measured = law, sampling, measured
        self.times: list[float] = []  # the law's outputs so far (sampled: at the samples; else at boundaries)
        self.values: list[tuple[float, float]] = []

    def _evaluate(self, n: int, j: int, s: list) -> tuple[float, float]:
        return self.law(n, j, *self.measured(n, j, s))

    def step(self, n: int, t0: float, s: list) -> None:
        """At the start of step n: a sampled law samples; a delayed continuous one records its output."""
        sampled = self.sampling.sampled[n]
        if sampled or (self.sampling.continuous and self.sampling.delay > 0.0):
            self.times.append(t0)
            self.values.append(self._evaluate(n, 0, s))

    def at(self, n: int, j: int, t: float, s: list) -> tuple[float, float]:
        delay = self.sampling.delay
        if self.sampling.continuous and delay == 0.0:
            return self._evaluate(n, j, s)
        when = t - delay
        i = bisect.bisect_right(self.times, when + 1e-9) - 1
        if i < 0:  # before the first output arrives: the first one, as if flown before t = 0
            return self.values[0]
        if not self.sampling.continuous or i == len(self.times) - 1:
            return self.values[i]  # held
        w = (when - self.times[i]) / (self.times[i + 1] - self.times[i])
        (a0, b0), (a1, b1) = self.values[i], self.values[i + 1]
        return a0 + w * (a1 - a0), b0 + w * (b1 - b0)
