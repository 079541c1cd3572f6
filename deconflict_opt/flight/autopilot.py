"""Flight-control loops that fly the optimiser's manoeuvres: python-control nonlinear I/O systems.

Per UAV, with named signals (all SI, angles in radians):

- **heading plant** (``rate_cmd``, ``speed`` → ``course``, ``turn_rate``): the inner turn-rate loop is the
  vehicle's first-order lag ``turn_lag`` after a saturation at ``±max_turn_rate`` — the optimiser's own
  turn model. A vehicle that turns by banking (``Autopilot.max_bank_deg``) lags in bank instead: the bank
  command ``atan(r_c V / g)`` is limited to the bank limit, and ``K̇ = g tan φ / V``.
- **speed plant** (``thrust_cmd`` → ``speed``, ``thrust``): ``m V̇ = T - μ V|V|`` — the braking laws' drag —
  with the thrust lagging its command by ``thrust_lag`` after a saturation at
  ``[-μ v_p², max_thrust]`` (full reverse thrust *is* the active braking law, zero thrust the passive one).
- **kinematics** (``course``, ``speed`` → ``x``, ``y``).
- **heading autopilot** ``r_c = r_ff + k_K wrap(K_ref + δ(e_n) - K)``, ``δ`` the cross-track guidance's
  course offset, ``-(k_n / k_K) e_n`` for small errors and bounded by ``INTERCEPT_DEG`` for large ones
  (a vector field for a straight track, :func:`intercept`), and **speed autopilot**
  ``T_c = T_ff + m (k_V (V_ref - V) - k_s e_s)``, ``e_n`` and ``e_s`` the cross- and along-track position
  errors (outputs ``cross_err``, ``along_err``; from ``x``, ``y`` and the references): two degrees of freedom — the planned turn-rate command
  and the thrust that makes the plant follow the planned speed (``T_ff = m V̇_ref + μ V_ref²``) are the
  feedforward, the feedback acts only on the deviation from the planned motion (course, speed, and the
  cross- and along-track position errors).

**Design** (:func:`design`). Each channel's error dynamics, linearised (python-control ``linearize``) about
straight flight at speed ``V``, is a chain of three real poles (position integrator, plant, actuator lag)
whose sum the controller cannot move (it feeds back no derivative of the actuator state). With all
closed-loop poles real (damping ≥ 1) the slowest one is then fastest when all three coincide at a third of
that sum; the design places a double pole at ``p = f · sum / 3`` and the third at ``sum - 2p`` (``f = 1``:
the triple pole), by matching the characteristic polynomial of the linear model. The factor ``f`` is the
largest on a grid for which the *nonlinear* step response to a track offset of ``Autopilot.design_step``
— with every saturation — overshoots by at most :data:`OVERSHOOT_TOL` percent, at the slowest and the
fastest design speed. The gains are scheduled on the reference speed (a table over the speed range).
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, replace
from functools import lru_cache

import numpy as np

from .. import _checks
from ..errors import InvalidInputError, InvalidTypeError
from ..units import G0
from ..vehicle import Vehicle

OVERSHOOT_TOL = 0.01
"""Percent: a step response counts as without overshoot below this (the integration's tolerance is
~1e-6 percent; saturation transients that matter are far above)."""
DESIGN_SPEEDS = 5
"""Speeds in the gain table over the vehicle's speed range."""
FACTORS = (1.0, 0.9, 0.8, 0.7, 0.6, 0.5, 0.4, 0.3, 0.2)
"""Pole-speed factors tried, fastest first."""
LOW_SPEED_FRACTION = 0.2
"""The gain schedule's lowest speed, as a fraction of max_speed: below it a course change moves the UAV
sideways too slowly for cross-track feedback to mean anything (a hovering multirotor)."""
DESIGN_RTOL, DESIGN_ATOL = 1e-7, 1e-6
"""Integration tolerances of the design's step responses (positions to ~1e-5 m: far below OVERSHOOT_TOL)."""
STEP_TIME_CONSTANTS = 15.0
"""Length of a design step response, in slowest closed-loop time constants."""

INTERCEPT_DEG = 60.0
"""The largest angle (degrees) between the commanded course and the reference course that the cross-track
guidance asks for (:func:`intercept`): a far-off UAV flies toward its track at this angle."""

REFERENCES = ("x_ref", "y_ref", "course_ref", "rate_ff", "speed_ref", "thrust_ff")
"""Inputs of :func:`uav_system`: the planned motion and its feedforward commands."""
OUTPUTS = ("x", "y", "course", "turn_rate", "speed", "thrust", "along_err", "cross_err")
"""Outputs of :func:`uav_system`."""


def _ct():
    import control

    return control


def _autopiloted(vehicle: Vehicle) -> Vehicle:
    if not isinstance(vehicle, Vehicle):
        raise InvalidTypeError(f"vehicle must be a Vehicle, got {vehicle!r}")
    if vehicle.autopilot is None:
        raise InvalidInputError(f"vehicle {vehicle.name!r} has no [autopilot] parameters: cannot be flown in "
                                f"closed loop")
    return vehicle


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


# ------------------------------------------------------------------- plants


def heading_plant(vehicle: Vehicle):
    """Turn dynamics: ``rate_cmd``, ``speed`` → ``course``, ``turn_rate`` (states ``course`` and
    ``turn_rate``, or ``bank`` for a vehicle that turns by banking)."""
    v = _autopiloted(vehicle)
    tau, omega = v.turn_lag, math.radians(v.max_turn_rate_deg_s)
    bank = v.autopilot.max_bank_deg
    if bank is None:
        def update(t, x, u, params):
            return [x[1], (min(max(u[0], -omega), omega) - x[1]) / tau]

        def output(t, x, u, params):
            return [x[0], x[1]]

        states = ("course", "turn_rate")
    else:
        phi_max = math.radians(bank)

        def update(t, x, u, params):
            speed = max(u[1], 1e-3)
            phi_c = math.atan(min(max(u[0], -omega), omega) * speed / G0)
            return [G0 * math.tan(x[1]) / speed, (min(max(phi_c, -phi_max), phi_max) - x[1]) / tau]

        def output(t, x, u, params):
            return [x[0], G0 * math.tan(x[1]) / max(u[1], 1e-3)]

        states = ("course", "bank")
    return _ct().nlsys(update, output, inputs=["rate_cmd", "speed"], states=list(states),
                       outputs=["course", "turn_rate"], name="heading_plant")


def speed_plant(vehicle: Vehicle):
    """Speed dynamics on the braking laws' plant: ``thrust_cmd`` → ``speed``, ``thrust``."""
    v = _autopiloted(vehicle)
    b, ap = v.braking, v.autopilot
    lo, hi = -b.mu * b.v_p ** 2, ap.max_thrust

    def update(t, x, u, params):
        speed, thrust = x
        return [(thrust - b.mu * speed * abs(speed)) / b.mass, (min(max(u[0], lo), hi) - thrust) / ap.thrust_lag]

    return _ct().nlsys(update, lambda t, x, u, params: [x[0], x[1]], inputs=["thrust_cmd"],
                       states=["speed", "thrust"], outputs=["speed", "thrust"], name="speed_plant")


def kinematics():
    """Position: ``course``, ``speed`` → ``x`` (east), ``y`` (north)."""
    def update(t, x, u, params):
        return [u[1] * math.sin(u[0]), u[1] * math.cos(u[0])]

    return _ct().nlsys(update, lambda t, x, u, params: [x[0], x[1]], inputs=["course", "speed"],
                       states=["x", "y"], outputs=["x", "y"], name="kinematics")


def track_errors(x: float, y: float, x_ref: float, y_ref: float, course_ref: float) -> tuple[float, float]:
    """Position error along (ahead positive) and across (right positive) the reference course."""
    dx, dy = x - x_ref, y - y_ref
    s, c = math.sin(course_ref), math.cos(course_ref)
    return dx * s + dy * c, dx * c - dy * s


# ------------------------------------------------------------- controllers


@dataclass(frozen=True)
class StepInfo:
    """``control.step_info`` of a nonlinear step response (times in s, overshoot in percent)."""

    rise_time: float
    settling_time: float
    overshoot: float
    undershoot: float

    @classmethod
    def of(cls, y: np.ndarray, t: np.ndarray, final: float) -> StepInfo:
        info = _ct().step_info(y, t, yfinal=final)
        return cls(info["RiseTime"], info["SettlingTime"], info["Overshoot"], info["Undershoot"])


@dataclass(frozen=True)
class ChannelDesign:
    """One channel's design: gain table over speed, chosen pole factor, and its check.

    Attributes
    ----------
    name : str
        "heading" or "speed".
    speeds : tuple of float
        Speeds (m/s) of the gain table.
    gains : tuple of (float, float)
        Per speed, ``(k_K, k_n)`` (1/s, 1/(m s)) for the heading channel, ``(k_V, k_s)`` (1/s, 1/s²)
        for the speed channel.
    factor : float
        ``f``: the double pole at ``f`` times a third of the open-loop pole sum.
    poles : tuple of tuple of float
        Per speed, the closed-loop poles of the linearised channel (1/s, all real).
    damping : float
        Smallest damping ratio of those poles (≥ 1: aperiodic).
    steps : tuple of (float, StepInfo)
        The nonlinear step responses the factor was checked on, by speed.
    """

    name: str
    speeds: tuple[float, ...]
    gains: tuple[tuple[float, float], ...]
    factor: float
    poles: tuple[tuple[float, ...], ...]
    damping: float
    steps: tuple[tuple[float, StepInfo], ...]

    def gains_at(self, speed: float) -> tuple[float, float]:
        """Gains at a speed (linear in the table, held beyond its ends); plain floats: it runs in every
        evaluation of the closed loop."""
        v = self.speeds
        if speed <= v[0]:
            return self.gains[0]
        if speed >= v[-1]:
            return self.gains[-1]
        i = bisect.bisect_right(v, speed)
        w = (speed - v[i - 1]) / (v[i] - v[i - 1])
        (a0, b0), (a1, b1) = self.gains[i - 1], self.gains[i]
        return a0 + w * (a1 - a0), b0 + w * (b1 - b0)


@dataclass(frozen=True)
class Design:
    """The autopilot of one vehicle: both channels' designs."""

    vehicle: Vehicle
    heading: ChannelDesign
    speed: ChannelDesign


_POSITION = ["x", "y", "x_ref", "y_ref", "course_ref"]


def intercept(cross: float, gain: float) -> float:
    """The guidance's course offset (rad) from the reference course for a cross-track error ``cross`` (m,
    right of the track positive): ``-gain·cross`` for small errors (the linear design's ``k_n / k_K``),
    bounded by :data:`INTERCEPT_DEG` for large ones — a vector field for a straight track
    (``-χ∞ (2/π) atan(gain·cross / (χ∞ 2/π))``), so that a UAV of any offset flies toward its track at
    most that steeply and captures it instead of turning in circles."""
    bound = math.radians(INTERCEPT_DEG) * 2.0 / math.pi
    return -bound * math.atan(gain * cross / bound)


def heading_autopilot(design: Design):
    """``x``, ``y``, ``x_ref``, ``y_ref``, ``course_ref``, ``rate_ff``, ``speed_ref``, ``course`` →
    ``rate_cmd``, ``cross_err``."""
    ch = design.heading

    def output(t, x, u, params):
        cross = track_errors(*u[:5])[1]
        k_course, k_cross = ch.gains_at(u[6])
        return [u[5] + k_course * _wrap(u[4] + intercept(cross, k_cross / k_course) - u[7]), cross]

    return _ct().nlsys(None, output, inputs=_POSITION + ["rate_ff", "speed_ref", "course"],
                       outputs=["rate_cmd", "cross_err"], name="heading_autopilot")


def speed_autopilot(design: Design):
    """``x``, ``y``, ``x_ref``, ``y_ref``, ``course_ref``, ``speed_ref``, ``thrust_ff``, ``speed`` →
    ``thrust_cmd``, ``along_err``."""
    ch, mass = design.speed, design.vehicle.braking.mass

    def output(t, x, u, params):
        along = track_errors(*u[:5])[0]
        k_speed, k_along = ch.gains_at(u[5])
        return [u[6] + mass * (k_speed * (u[5] - u[7]) - k_along * along), along]

    return _ct().nlsys(None, output, inputs=_POSITION + ["speed_ref", "thrust_ff", "speed"],
                       outputs=["thrust_cmd", "along_err"], name="speed_autopilot")


def plant(vehicle: Vehicle):
    """The open-loop UAV: ``rate_cmd``, ``thrust_cmd`` → ``course``, ``turn_rate``, ``speed``, ``thrust``,
    ``x``, ``y`` (the system the design linearises)."""
    ct = _ct()
    return ct.interconnect([heading_plant(vehicle), speed_plant(vehicle), kinematics()],
                           inputs=["rate_cmd", "thrust_cmd"],
                           outputs=["course", "turn_rate", "speed", "thrust", "x", "y"], name="plant")


def uav_system(design: Design):
    """One UAV in closed loop: inputs :data:`REFERENCES`, outputs :data:`OUTPUTS`."""
    v = design.vehicle
    return _ct().interconnect(
        [heading_plant(v), speed_plant(v), kinematics(), heading_autopilot(design), speed_autopilot(design)],
        inputs=list(REFERENCES), outputs=list(OUTPUTS), name=f"uav_{v.name}")


# ------------------------------------------------------------------- design


def trim(vehicle: Vehicle, speed: float) -> tuple[np.ndarray, np.ndarray]:
    """Plant state and input of straight flight north at ``speed`` (states in :func:`plant`'s order)."""
    b = vehicle.braking
    thrust = b.mu * speed * speed
    return np.array([0.0, 0.0, speed, thrust, 0.0, 0.0]), np.array([0.0, thrust])


def linearise(vehicle: Vehicle, speed: float):
    """``control.StateSpace`` of :func:`plant` about straight flight north at ``speed``."""
    _autopiloted(vehicle)
    _checks.positive("speed", speed)
    x0, u0 = trim(vehicle, speed)
    return plant(vehicle).linearize(x0, u0)


def _channel_gains(lin, channel: str, factor: float, scale: float) -> tuple[tuple[float, float], np.ndarray]:
    """Gains of one channel by matching the characteristic polynomial of its linear error dynamics.

    The channel's states are (position, course or speed, actuator); feedback ``u = -scale (g1 x1 + g0 x0)``
    (x0 the position). The polynomial's coefficients are affine in the gains: solved from three
    evaluations."""
    if channel == "heading":  # cross-track = east at course 0; input rate_cmd
        idx, inp, pos, mid = [0, 1, 4], 0, 4, 0
    else:
        idx, inp, pos, mid = [2, 3, 5], 1, 5, 2
    a = np.asarray(lin.A)[np.ix_(idx, idx)]
    b = np.asarray(lin.B)[idx, inp]
    i_pos, i_mid = idx.index(pos), idx.index(mid)

    def closed(g_mid: float, g_pos: float) -> np.ndarray:
        k = np.zeros(3)
        k[i_mid], k[i_pos] = g_mid * scale, g_pos * scale
        return a - np.outer(b, k)

    total = float(np.trace(a))  # the pole sum the gains cannot move
    p = factor * total / 3.0
    q = total - 2.0 * p
    want = np.poly([p, p, q])  # monic, roots p, p, q (negative)
    base = np.poly(closed(0.0, 0.0))
    d_mid = np.poly(closed(1.0, 0.0)) - base
    d_pos = np.poly(closed(0.0, 1.0)) - base
    m = np.array([[d_mid[2], d_pos[2]], [d_mid[3], d_pos[3]]])
    g_mid, g_pos = np.linalg.solve(m, (want - base)[2:])
    return (float(g_mid), float(g_pos)), np.sort(np.linalg.eigvals(closed(g_mid, g_pos)).real)


def _damping(poles: np.ndarray) -> float:
    return float(min(-p.real / abs(p) for p in poles)) if len(poles) else math.inf


def _speeds(vehicle: Vehicle) -> np.ndarray:
    lo = max(vehicle.min_speed, LOW_SPEED_FRACTION * vehicle.max_speed)
    return np.linspace(lo, vehicle.max_speed, DESIGN_SPEEDS)


def _table(vehicle: Vehicle, channel: str, factor: float):
    gains, poles = [], []
    scale = 1.0 if channel == "heading" else vehicle.braking.mass
    for v in _speeds(vehicle):
        g, p = _channel_gains(linearise(vehicle, float(v)), channel, factor, scale)
        gains.append(g)
        poles.append(tuple(float(x) for x in p))
    return tuple(gains), tuple(poles)


def step_response(design: Design, channel: str, speed: float, step: float | None = None, duration=None):
    """Nonlinear closed-loop response to a track offset of ``step`` m (default ``design_step``): across
    the track ("heading") or along it ("speed"), from straight flight north at ``speed``.

    Returns ``(t, y)``: the position (m) moving from 0 to ``step``."""
    ct, v = _ct(), design.vehicle
    if channel not in ("heading", "speed"):
        raise InvalidInputError(f"channel must be 'heading' or 'speed', got {channel!r}")
    step = v.autopilot.design_step if step is None else _checks.real("step", step)
    sys = uav_system(design)
    slowest = min(-max(p) for p in design.heading.poles + design.speed.poles)
    t = np.linspace(0.0, duration or STEP_TIME_CONSTANTS / slowest, 1001)
    thrust = v.braking.mu * speed * speed
    u = np.zeros((len(REFERENCES), t.size))
    u[0] = step if channel == "heading" else 0.0
    u[1] = speed * t + (step if channel == "speed" else 0.0)
    u[4], u[5] = speed, thrust
    x0 = np.zeros(sys.nstates)
    names = list(sys.state_labels)
    x0[names.index("speed_plant_speed")], x0[names.index("speed_plant_thrust")] = speed, thrust
    resp = ct.input_output_response(sys, t, u, x0, solve_ivp_kwargs={"rtol": DESIGN_RTOL, "atol": DESIGN_ATOL})
    y = resp.outputs[OUTPUTS.index("x")] if channel == "heading" else resp.outputs[OUTPUTS.index("y")] - speed * t
    return t, y


@lru_cache(maxsize=16)
def design(vehicle: Vehicle) -> Design:
    """Gains for the fastest aperiodic response of both channels under the actuator limits.

    Parameters
    ----------
    vehicle : Vehicle
        With ``[autopilot]`` parameters.

    Returns
    -------
    Design
        Gain tables, closed-loop poles (all real), and the nonlinear step responses (``step_info``) at
        the slowest and fastest design speeds, each with overshoot below :data:`OVERSHOOT_TOL` percent.

    Raises
    ------
    InvalidInputError
        The vehicle has no autopilot parameters, or no factor of :data:`FACTORS` is aperiodic.
    """
    v = _autopiloted(vehicle)
    channels = {}
    for name in ("speed", "heading"):  # a track offset across couples into the speed channel, not back
        for factor in FACTORS:
            gains, poles = _table(v, name, factor)
            channels[name] = ChannelDesign(name, tuple(float(s) for s in _speeds(v)), gains, factor, poles,
                                           min(_damping(np.array(p)) for p in poles), ())
            trial = _trial(v, channels, name)
            steps = []
            for speed in channels[name].speeds[::DESIGN_SPEEDS - 1]:  # the slowest (most saturated) first
                t, y = step_response(trial, name, speed)
                steps.append((speed, StepInfo.of(y, t, v.autopilot.design_step)))
                if steps[-1][1].overshoot > OVERSHOOT_TOL:
                    break
            if len(steps) == 2 and all(s.overshoot <= OVERSHOOT_TOL for _, s in steps):
                channels[name] = replace(channels[name], steps=tuple(steps))
                break
        else:
            raise InvalidInputError(f"vehicle {v.name!r}: no aperiodic {name} design among factors {FACTORS}")
    return Design(v, channels["heading"], channels["speed"])


def _trial(vehicle: Vehicle, channels: dict, name: str) -> Design:
    """A design to test one channel with (the heading channel's test uses the speed design already made;
    the speed channel's test, straight flight, does not excite the heading channel)."""
    other = "speed" if name == "heading" else "heading"
    if other not in channels:
        gains, poles = _table(vehicle, other, 1.0)
        channels = {**channels, other: ChannelDesign(other, tuple(float(s) for s in _speeds(vehicle)), gains, 1.0,
                                                     poles, min(_damping(np.array(p)) for p in poles), ())}
    return Design(vehicle, channels["heading"], channels["speed"])
