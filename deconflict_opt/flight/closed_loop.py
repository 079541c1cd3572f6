"""Every UAV's manoeuvre flown in closed loop through its autopilot (:mod:`.autopilot`).

:func:`simulate` takes the commands of a dynamic :class:`~deconflict_opt.resolution.Resolution` — turn and
braking onsets, evasion course and speed, the exit back to the programme — and flies them: the planned
motion (the independent ODE flight of the open-loop commands, :mod:`.simulation`, which matches the
optimiser's model to ~1e-8) is the reference, the planned turn-rate command and the thrust that follows
the planned speed are the feedforward, and the autopilot's feedback corrects what the real plant does
differently (thrust lag, bank dynamics, saturations). ``control.input_output_response`` integrates each
UAV segment by segment between the command switches (the feedforward jumps there). The result holds the
flown and planned trajectories, the realised separation of every pair and the drift of each UAV from
its plan.

:func:`plan` is ``solve`` with ``d_min`` enlarged by the vehicles' ``planning_margin``: the drift measured by
``validation.closed_loop``, so that the *flown* separation holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .. import _checks
from ..angles import wrap_pi
from ..braking import BrakingProfile
from ..encounter import Encounter
from ..errors import InvalidInputError, InvalidTypeError
from ..resolution import PairSeparation, Resolution, Trajectory

SETTLE_TIME_CONSTANTS = 12.0
"""The flight runs this many slowest closed-loop time constants beyond the plan's last transient
(residual errors below ~1e-4 of their peak), then extrapolates straight."""
SAMPLES_PER_D_MIN = 20
"""Output samples while two UAVs close by d_min at their largest speeds (the minimum between samples
is then found by a local closest approach)."""
SAMPLES_PER_LAG = 4
"""Reference samples per smallest actuator time constant wherever the planned motion curves: during turn
commands and speed transients, and TAIL_LAGS lags after every switch (the references are interpolated
linearly; on the straight legs they are exactly linear)."""
TAIL_LAGS = 12.0
RTOL, ATOL = 1e-7, 1e-5


@dataclass(frozen=True)
class Drift:
    """How far one UAV's closed-loop flight departs from its plan (largest values over the flight).

    Attributes
    ----------
    uav : str
    position : float
        Largest distance (m) between flown and planned position.
    course_deg : float
        Largest course error (deg).
    speed : float
        Largest speed error (m/s).
    """

    uav: str
    position: float
    course_deg: float
    speed: float


@dataclass(frozen=True)
class ClosedLoopFlight:
    """Result of :func:`simulate`.

    Attributes
    ----------
    encounter : Encounter
        The encounter flown (its ``d_min`` is the one the separations are judged by).
    resolution : Resolution
    flown, planned : Trajectory
        Closed-loop and planned motion on the same time samples (s).
    separations : tuple of PairSeparation
        Per pair, the smallest flown distance and its time (straight flight beyond the last sample).
    drift : tuple of Drift
        Per UAV.
    violations : tuple of str
        Flown speeds outside the vehicle's range.
    zone_clearances : tuple of PairSeparation
        Per keep-out zone and UAV (``second`` is the zone's name), the smallest flown distance to its centre.
    """

    encounter: Encounter
    resolution: Resolution
    flown: Trajectory
    planned: Trajectory
    separations: tuple[PairSeparation, ...]
    drift: tuple[Drift, ...]
    violations: tuple[str, ...]
    zone_clearances: tuple[PairSeparation, ...] = ()

    @property
    def min_separation(self) -> float:
        """Smallest flown distance (m) of any pair."""
        return min(s.distance for s in self.separations)

    @property
    def ratio(self) -> float:
        """Smallest flown distance over ``d_min``."""
        return self.min_separation / self.encounter.d_min


def plan(encounter: Encounter, margin: float | None = None, **solve_kwargs) -> Resolution:
    """:func:`~deconflict_opt.solve` with room for the closed loop's drift.

    Parameters
    ----------
    encounter : Encounter
    margin : float, optional
        Metres added to ``d_min``; default: the sum of the two largest ``Autopilot.planning_margin`` of
        the encounter's vehicles (each UAV of a pair may drift by its own margin).
    **solve_kwargs
        Passed to ``solve`` (method, weights, limits, ...).

    Returns
    -------
    Resolution
        Of the encounter with the enlarged ``d_min``; fly it with ``simulate(encounter, resolution)``.
    """
    from ..optimiser import solve

    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    if margin is None:
        margins = sorted((_autopilot(u).planning_margin for u in encounter.uavs), reverse=True)
        margin = margins[0] + margins[1]
    margin = _checks.non_negative("margin", margin)
    return solve(replace(encounter, d_min=encounter.d_min + margin), **solve_kwargs)


def simulate(encounter: Encounter, resolution: Resolution) -> ClosedLoopFlight:
    """Fly every UAV's manoeuvre through its autopilot and measure the realised separations.

    Parameters
    ----------
    encounter : Encounter
        The UAVs (with vehicles that have ``[autopilot]`` parameters) and the ``d_min`` to judge by.
    resolution : Resolution
        A dynamic resolution of the same UAVs (e.g. from :func:`plan`).

    Returns
    -------
    ClosedLoopFlight

    Raises
    ------
    InvalidTypeError, InvalidInputError
        Wrong types; an instantaneous resolution or one of other UAVs; a vehicle without autopilot; an
        evasion speed the vehicle cannot hold.
    """
    from .autopilot import design
    from ..simulation import fly

    _check(encounter, resolution)
    designs = [design(u.vehicle) for u in encounter.uavs]
    flights = [fly(u, m) for u, m in zip(encounter.uavs, resolution.manoeuvres)]
    slowest = min(-max(p) for d in designs for p in d.heading.poles + d.speed.poles)
    t_end = max(f.horizon for f in flights) + SETTLE_TIME_CONSTANTS / slowest
    switches = [_switches(f, t_end) for f in flights]
    t = _grid(encounter, flights, t_end, switches)
    flown, planned = [], []
    for uav, d, flight, cuts in zip(encounter.uavs, designs, flights, switches):
        ref = _references(flight, t)
        flown.append(_fly(d, uav, flight, t, ref, cuts))
        planned.append(ref)
    flown_tr = _trajectory(t, [f[:4] for f in flown])
    planned_tr = _trajectory(t, [(r[0], r[1], r[2], r[4]) for r in planned])
    names = [u.name for u in encounter.uavs]
    seps = tuple(_pair(names, flown_tr, a, b) for a in range(len(names)) for b in range(a + 1, len(names)))
    zones = tuple(_zone(name, flown_tr, i, z) for z in encounter.zones for i, name in enumerate(names))
    drift = tuple(_drift(name, flown_tr, planned_tr, i) for i, name in enumerate(names))
    return ClosedLoopFlight(encounter, resolution, flown_tr, planned_tr, seps, drift,
                            _speed_violations(encounter, flown_tr), zones)


# ------------------------------------------------------------------ helpers


def _autopilot(uav):
    if uav.vehicle.autopilot is None:
        raise InvalidInputError(f"UAV {uav.name!r}: vehicle {uav.vehicle.name!r} has no [autopilot] parameters")
    return uav.vehicle.autopilot


def _check(encounter, resolution) -> None:
    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    if not isinstance(resolution, Resolution):
        raise InvalidTypeError(f"resolution must be a Resolution, got {resolution!r}")
    if not resolution.dynamic:
        raise InvalidInputError("resolution is instantaneous (ideal vehicles): there is nothing to fly in closed loop")

    def motion(enc):
        return [(u.name, u.x, u.y, u.course_deg, u.speed, u.vehicle) for u in enc.uavs]

    if motion(encounter) != motion(resolution.encounter):
        raise InvalidInputError("resolution is of other UAVs than the encounter (names, states or vehicles differ)")
    for u, m in zip(encounter.uavs, resolution.manoeuvres):
        _autopilot(u)
        v = u.vehicle
        if not v.min_speed <= m.speed <= v.max_speed:
            raise InvalidInputError(f"Manoeuvre({m.uav}).speed = {m.speed!r} m/s: vehicle {v.name!r} cannot hold it "
                                    f"(speed range [{v.min_speed:.6g}, {v.max_speed:.6g}] m/s)")


def _transient(cmd, v0: float, v1: float, law: str) -> float:
    """Seconds the planned speed takes from v0 to v1 by a law (the plan's, :mod:`.braking`)."""
    if v0 == v1:
        return 0.0
    if law in ("active", "passive") and v1 < v0:
        return BrakingProfile(law, v0, v1, cmd.mass, cmd.mu, cmd.v_p if law == "active" else None).duration
    return abs(v1 - v0) / cmd.max_accel


def _switches(flight, t_end: float) -> np.ndarray:
    """Times where a feedforward command jumps: turn-command switches, speed-transient ends."""
    c = flight.cmd
    turn = abs(c.course_change) / c.max_turn_rate if c.course_change else 0.0
    times = [0.0, t_end]
    if turn:
        times += [c.turn_onset, c.turn_onset + turn, c.exit_time, c.exit_time + turn]
    if c.law != "none" and c.speed != c.speed0:
        times += [c.brake_onset, c.brake_onset + _transient(c, c.speed0, c.speed, c.law), c.exit_time,
                  c.exit_time + _transient(c, c.speed, c.speed0, "ramp")]
    times = np.unique([x for x in times if math.isfinite(x) and 0.0 <= x <= t_end])
    return times


def _grid(encounter, flights, t_end: float, switches) -> np.ndarray:
    """Sample times: SAMPLES_PER_D_MIN, and SAMPLES_PER_LAG wherever the planned motion curves."""
    v_max = max(u.vehicle.max_speed for u in encounter.uavs)
    lag = min(min(u.vehicle.turn_lag, u.vehicle.autopilot.thrust_lag) for u in encounter.uavs)
    h, fine = encounter.d_min / (SAMPLES_PER_D_MIN * 2.0 * v_max), lag / SAMPLES_PER_LAG
    parts = [np.linspace(0.0, t_end, int(math.ceil(t_end / h)) + 1), *switches]
    for flight, cuts in zip(flights, switches):
        for lo, hi in zip(cuts[:-1], cuts[1:]):
            rate, law = _phase(flight.cmd, 0.5 * (lo + hi))
            end = hi if rate or law else min(hi, lo + TAIL_LAGS * lag)  # curved all along, or a lag's tail
            parts.append(np.arange(lo, end, fine))
    t = np.unique(np.concatenate(parts))
    return t[t <= t_end]


def _phase(cmd, t_mid: float) -> tuple[float, str | None]:
    """The plan's turn-rate command (rad/s) in the segment containing t_mid, and how its speed changes
    there: "active" / "passive" braking, "ramp" at the acceleration limit, or None (held)."""
    c = cmd
    turn = abs(c.course_change) / c.max_turn_rate if c.course_change else 0.0
    sign = math.copysign(c.max_turn_rate, c.course_change)
    rate = (sign if c.turn_onset <= t_mid < c.turn_onset + turn else 0.0) - \
        (sign if c.exit_time <= t_mid < c.exit_time + turn else 0.0)
    if c.law != "none" and c.speed != c.speed0:
        if c.brake_onset <= t_mid < min(c.exit_time, c.brake_onset + _transient(c, c.speed0, c.speed, c.law)):
            return rate, c.law if c.law in ("active", "passive") else "ramp"
        if c.exit_time <= t_mid < c.exit_time + _transient(c, c.speed, c.speed0, "ramp"):
            return rate, "ramp"
    return rate, None


def _feedforward(cmd, vehicle, t_mid: float, v):
    """Turn-rate command (rad/s) and thrust (N, at the planned speeds v) of the segment containing t_mid:
    the thrust that makes the plant follow the planned speed, ``m dV/dt + mu V|V|``."""
    rate, law = _phase(cmd, t_mid)
    b = vehicle.braking
    if law == "active":
        return rate, np.full_like(v, -b.mu * b.v_p ** 2)  # full reverse thrust
    if law == "passive":
        return rate, np.zeros_like(v)  # idle
    accel = 0.0
    if law == "ramp":
        target = cmd.speed if t_mid < cmd.exit_time else cmd.speed0
        accel = math.copysign(cmd.max_accel, target - (cmd.speed0 if t_mid < cmd.exit_time else cmd.speed))
    return rate, b.mass * accel + b.mu * v * np.abs(v)


def _references(flight, t: np.ndarray) -> np.ndarray:
    """Rows x_ref, y_ref, course_ref, rate_ff, speed_ref, thrust_ff on the grid: the planned motion (the
    feedforward rows are filled per segment by :func:`_fly`: a sample on a switch belongs to two)."""
    x, y, k, _, v = flight.state(t)
    return np.vstack([x, y, k, np.zeros_like(t), v, np.zeros_like(t)])


def _fly(design, uav, flight, t: np.ndarray, ref: np.ndarray, cuts: np.ndarray) -> np.ndarray:
    """Closed-loop outputs (rows x, y, course, speed) on the grid, one input_output_response per segment."""
    import control

    from .autopilot import OUTPUTS, uav_system

    sys = uav_system(design)
    b = uav.vehicle.braking
    k0, v0 = math.radians(uav.course_deg), uav.speed
    state = dict(heading_plant_course=k0, speed_plant_speed=v0, speed_plant_thrust=b.mu * v0 * v0,
                 kinematics_x=uav.x, kinematics_y=uav.y)
    x0 = np.array([state.get(name, 0.0) for name in sys.state_labels])
    out = np.empty((4, t.size))
    rows = [OUTPUTS.index(s) for s in ("x", "y", "course", "speed")]
    for lo, hi in zip(cuts[:-1], cuts[1:]):
        seg = slice(np.searchsorted(t, lo), np.searchsorted(t, hi) + 1)
        u = ref[:, seg].copy()
        u[3], u[5] = _feedforward(flight.cmd, uav.vehicle, 0.5 * (lo + hi), u[4])
        resp = control.input_output_response(sys, t[seg], u, x0, return_states=True,
                                             solve_ivp_kwargs={"rtol": RTOL, "atol": ATOL})
        out[:, seg] = resp.outputs[rows]
        x0 = resp.states[:, -1]
    return out


def _trajectory(t, rows) -> Trajectory:
    x, y, k, v = (np.array([r[n] for r in rows]) for n in range(4))
    return Trajectory(t, x, y, np.degrees(k) % 360.0, v)


def _velocity(tr: Trajectory, i: int) -> tuple[np.ndarray, np.ndarray]:
    k = np.radians(tr.course_deg[i])
    return tr.speed[i] * np.sin(k), tr.speed[i] * np.cos(k)


def _closest(t, rx, ry, ux, uy) -> tuple[float, float]:
    """Smallest |r| of a relative motion sampled at t (velocity u): the best sample, refined by the local
    closest approach of the motion at that sample, and the straight flight after the last sample."""
    d = np.hypot(rx, ry)
    i = int(np.argmin(d))
    best = [(float(d[i]), float(t[i]))]
    h = t[min(i + 1, t.size - 1)] - t[max(i - 1, 0)]
    for idx, lo, hi in ((i, -h, h), (t.size - 1, 0.0, math.inf)):
        uu = ux[idx] ** 2 + uy[idx] ** 2
        s = min(max(-(rx[idx] * ux[idx] + ry[idx] * uy[idx]) / uu, lo), hi) if uu > 0 else 0.0
        best.append((math.hypot(rx[idx] + ux[idx] * s, ry[idx] + uy[idx] * s), float(t[idx] + s)))
    return min(best)


def _pair(names, tr: Trajectory, a: int, b: int) -> PairSeparation:
    (uax, uay), (ubx, uby) = _velocity(tr, a), _velocity(tr, b)
    dist, when = _closest(tr.t, tr.x[b] - tr.x[a], tr.y[b] - tr.y[a], ubx - uax, uby - uay)
    return PairSeparation(names[a], names[b], dist, when)


def _zone(name, tr: Trajectory, i: int, zone) -> PairSeparation:
    dist, when = _closest(tr.t, tr.x[i] - zone.x, tr.y[i] - zone.y, *_velocity(tr, i))
    return PairSeparation(name, zone.name, dist, when)


def _drift(name, flown: Trajectory, planned: Trajectory, i: int) -> Drift:
    pos = np.hypot(flown.x[i] - planned.x[i], flown.y[i] - planned.y[i])
    course = np.abs(wrap_pi(np.radians(flown.course_deg[i] - planned.course_deg[i])))
    return Drift(name, float(pos.max()), float(np.degrees(course.max())),
                 float(np.abs(flown.speed[i] - planned.speed[i]).max()))


def _speed_violations(encounter, flown: Trajectory) -> tuple[str, ...]:
    out = []
    for u, v in zip(encounter.uavs, flown.speed):
        lo, hi = u.vehicle.min_speed, u.vehicle.max_speed
        if v.min() < lo - 1e-6 * hi or v.max() > hi * (1 + 1e-6):
            out.append(f"{u.name}: flown speed between {v.min():.6g} and {v.max():.6g} m/s, outside the vehicle's "
                       f"[{lo:.6g}, {hi:.6g}]")
    return tuple(out)
