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
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np

from .. import _checks
from ..angles import wrap_pi
from ..braking import BrakingProfile
from ..encounter import Encounter
from ..errors import InvalidInputError, InvalidTypeError
from ..resolution import PairSeparation, Resolution, Trajectory
from ..vehicle import Vehicle
from . import disturbed
from .disturbances import GnssNoise, Streams, Turbulence, Wind, seed_value, streams

AUTHORITY = 0.8
"""The share of each vehicle's turn rate, acceleration and reverse thrust that :func:`plan` lets the
optimiser use; the rest is the autopilot's to correct with."""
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
STEPS_PER_LAG = 20
"""RK4 steps per smallest lag of the plan's and the true vehicle's in a disturbed flight (:mod:`.disturbed`):
positions to about 1e-4 m of the adaptive integration of the still-air flight."""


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
class FlightConditions:
    """What a flight was flown in: the checked arguments of :func:`simulate`.

    Attributes
    ----------
    plant : tuple of Vehicle
        Per UAV (in the encounter's order) the true vehicle integrated.
    wind : Wind or None
    turbulence : Turbulence or None
    noise : GnssNoise or None
    rate_hz : float or None
        The autopilot's sample rate (zero-order hold); None: continuous.
    delay : float
        Seconds from the autopilot's output to the actuators.
    seed : int
        Of every random process (:func:`.disturbances.streams`).
    """

    plant: tuple[Vehicle, ...]
    wind: Wind | None = None
    turbulence: Turbulence | None = None
    noise: GnssNoise | None = None
    rate_hz: float | None = None
    delay: float = 0.0
    seed: int = 0

    def is_nominal(self, encounter: Encounter) -> bool:
        """True for the plan's own vehicles in still air with perfect sensors and a continuous autopilot
        without delay: the flight of today's closed loop (``control.input_output_response``)."""
        return (self.plant == tuple(u.vehicle for u in encounter.uavs) and self.wind is None
                and self.turbulence is None and self.noise is None and self.rate_hz is None and self.delay == 0.0)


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
    conditions : FlightConditions or None
        The true vehicles, disturbances and autopilot timing flown.
    cannot_hold : tuple of str
        UAVs that cannot hold their planned track, with the reason (e.g. a wind faster than their top
        airspeed); the flight is still integrated and its numbers are what that UAV would do.
    """

    encounter: Encounter
    resolution: Resolution
    flown: Trajectory
    planned: Trajectory
    separations: tuple[PairSeparation, ...]
    drift: tuple[Drift, ...]
    violations: tuple[str, ...]
    zone_clearances: tuple[PairSeparation, ...] = ()
    conditions: FlightConditions | None = None
    cannot_hold: tuple[str, ...] = ()

    @property
    def holds_track(self) -> bool:
        """False when some UAV cannot hold its planned track (:attr:`cannot_hold` says why)."""
        return not self.cannot_hold

    @property
    def min_separation(self) -> float:
        """Smallest flown distance (m) of any pair."""
        return min(s.distance for s in self.separations)

    @property
    def ratio(self) -> float:
        """Smallest flown distance over ``d_min``."""
        return self.min_separation / self.encounter.d_min


def plan(encounter: Encounter, margin: float | None = None, authority: float = AUTHORITY,
         **solve_kwargs) -> Resolution:
    """:func:`~deconflict_opt.solve` with room for the closed loop's drift and authority left to its feedback.

    Parameters
    ----------
    encounter : Encounter
    margin : float, optional
        Metres added to ``d_min``; default: the sum of the two largest ``Autopilot.planning_margin`` of
        the encounter's vehicles (each UAV of a pair may drift by its own margin).
    authority : float
        The share (0 < authority <= 1) of each vehicle's turn rate, acceleration and reverse thrust the plan
        may use (:meth:`.Vehicle.with_authority`): a plan at the limits leaves the autopilot nothing to
        correct with in the direction it needs, so the flown turn overshoots and the braking undershoots.
    **solve_kwargs
        Passed to ``solve`` (method, weights, limits, ...).

    Returns
    -------
    Resolution
        Of the encounter with the enlarged ``d_min`` and the derated vehicles; fly it with
        ``simulate(encounter, resolution)``, on the encounter's own vehicles.
    """
    from ..optimiser import solve

    if not isinstance(encounter, Encounter):
        raise InvalidTypeError(f"encounter must be an Encounter, got {encounter!r}")
    if margin is None:
        margins = sorted((_autopilot(u).planning_margin for u in encounter.uavs), reverse=True)
        margin = margins[0] + margins[1]
    margin = _checks.non_negative("margin", margin)
    derated = tuple(replace(u, vehicle=u.vehicle.with_authority(authority)) for u in encounter.uavs)
    return solve(replace(encounter, uavs=derated, d_min=encounter.d_min + margin), **solve_kwargs)


def simulate(encounter: Encounter, resolution: Resolution, *, plant: Mapping[str, Vehicle] | None = None,
             wind: Wind | None = None, turbulence: Turbulence | str | None = None, noise: GnssNoise | None = None,
             rate_hz: float | None = None, delay: float = 0.0, seed: int = 0) -> ClosedLoopFlight:
    """Fly every UAV's manoeuvre through its autopilot and measure the realised separations.

    The autopilot is designed on the encounter's vehicle, with its full limits (it does not know the
    truth), and follows the plan, which may have been made with less of them (:func:`plan`); what it
    flies may differ from both (docs/flight.md). With every option at its default the flight is the
    encounter's vehicle in still air, integrated adaptively by ``control.input_output_response``; otherwise
    by the fixed-step integrator of :mod:`.disturbed` (``wind=Wind(0, 0)`` flies the same still air
    through it).

    Parameters
    ----------
    encounter : Encounter
        The UAVs (with vehicles that have ``[autopilot]`` parameters) and the ``d_min`` to judge by.
    resolution : Resolution
        A dynamic resolution of the same UAVs (e.g. from :func:`plan`).
    plant : mapping of str to Vehicle, optional
        By UAV name, the true vehicle (with ``[autopilot]`` parameters: its actuators); UAVs not named
        fly the plan's vehicle.
    wind : Wind, optional
        Constant wind (speed, direction it blows from).
    turbulence : Turbulence or str, optional
        Dryden turbulence, or the name of a preset: "light", "moderate", "severe".
    noise : GnssNoise, optional
        Errors of the GNSS position and velocity the autopilot measures.
    rate_hz : float, optional
        A sampled autopilot at this rate with zero-order hold; default continuous.
    delay : float
        Seconds (>= 0) between the autopilot's output and the actuators.
    seed : int
        One seed (>= 0) for every random process; each UAV has its own streams.

    Returns
    -------
    ClosedLoopFlight
        ``flown`` holds the ground track (ground course and speed); ``cannot_hold`` names the UAVs that
        cannot hold their planned track and why.

    Raises
    ------
    InvalidTypeError, InvalidInputError
        Wrong types or values (naming the argument and the value); an instantaneous resolution or one of
        other UAVs; a vehicle without autopilot; an evasion speed the vehicle cannot hold.
    """
    from ..simulation import fly
    from .autopilot import design

    _check(encounter, resolution)
    conditions = _conditions(encounter, plant, wind, turbulence, noise, rate_hz, delay, seed)
    designs = [design(u.vehicle) for u in encounter.uavs]
    flights = [fly(u, m) for u, m in zip(resolution.encounter.uavs, resolution.manoeuvres)]  # (the plan's vehicles)
    slowest = min(-max(p) for d in designs for p in d.heading.poles + d.speed.poles)
    t_end = max(f.horizon for f in flights) + SETTLE_TIME_CONSTANTS / slowest
    switches = [_switches(f, t_end) for f in flights]
    t = _grid(encounter, flights, t_end, switches)
    nominal = conditions.is_nominal(encounter)
    rand = streams(conditions.seed, len(encounter.uavs))
    flown, planned = [], []
    for i, (uav, d, flight, cuts) in enumerate(zip(encounter.uavs, designs, flights, switches)):
        ref = _references(flight, t)
        if nominal:
            rows = _fly(d, uav, flight, t, ref, cuts)
            flown.append(np.vstack([rows, rows[3]]))  # still air: the airspeed is the ground speed
        else:
            flown.append(_fly_disturbed(d, uav, conditions.plant[i], flight, t, cuts, conditions, rand[i]))
        planned.append(ref)
    flown_tr = _trajectory(t, [f[:4] for f in flown])
    planned_tr = _trajectory(t, [(r[0], r[1], r[2], r[4]) for r in planned])
    names = [u.name for u in encounter.uavs]
    seps = tuple(_pair(names, flown_tr, a, b) for a in range(len(names)) for b in range(a + 1, len(names)))
    zones = tuple(_zone(name, flown_tr, i, z) for z in encounter.zones for i, name in enumerate(names))
    drift = tuple(_drift(name, flown_tr, planned_tr, i) for i, name in enumerate(names))
    violations = _speed_violations(names, conditions.plant, [f[4] for f in flown])
    return ClosedLoopFlight(encounter, resolution, flown_tr, planned_tr, seps, drift, violations, zones,
                            conditions, _cannot_hold(names, conditions, planned_tr))


def _conditions(encounter, plant, wind, turbulence, noise, rate_hz, delay, seed) -> FlightConditions:
    """The arguments of :func:`simulate`, checked (each error names the argument and the value)."""
    names = [u.name for u in encounter.uavs]
    true = {u.name: u.vehicle for u in encounter.uavs}
    if plant is not None:
        if not isinstance(plant, Mapping):
            raise InvalidTypeError(f"plant must be a mapping of UAV name to Vehicle, got {plant!r}")
        for name, vehicle in plant.items():
            if name not in true:
                raise InvalidInputError(f"plant: no UAV named {name!r}; have {names}")
            if not isinstance(vehicle, Vehicle):
                raise InvalidTypeError(f"plant[{name!r}] must be a Vehicle, got {vehicle!r}")
            if vehicle.autopilot is None:
                raise InvalidInputError(f"plant[{name!r}]: vehicle {vehicle.name!r} has no [autopilot] parameters "
                                        f"(its actuators)")
            true[name] = vehicle
    for field, value, kind in (("wind", wind, Wind), ("noise", noise, GnssNoise)):
        if value is not None and not isinstance(value, kind):
            raise InvalidTypeError(f"{field} must be a {kind.__name__} or None, got {value!r}")
    if isinstance(turbulence, str):
        turbulence = Turbulence.preset(turbulence)
    elif turbulence is not None and not isinstance(turbulence, Turbulence):
        raise InvalidTypeError(f"turbulence must be a Turbulence, a preset name or None, got {turbulence!r}")
    rate = None if rate_hz is None else _checks.positive("rate_hz", rate_hz)
    return FlightConditions(tuple(true[n] for n in names), wind, turbulence, noise, rate,
                            _checks.non_negative("delay", delay), seed_value(seed))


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
        return [(u.name, u.x, u.y, u.course_deg, u.speed) for u in enc.uavs]

    if motion(encounter) != motion(resolution.encounter) or not all(
            u.vehicle.can_fly_plans_of(p.vehicle) for u, p in zip(encounter.uavs, resolution.encounter.uavs)):
        raise InvalidInputError("resolution is of other UAVs than the encounter (names or states differ, or a "
                                "vehicle cannot fly what the plan's was given)")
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


def _feedforward(cmd, t_mid: float, v):
    """Turn-rate command (rad/s) and thrust (N, at the planned speeds v) of the segment containing t_mid:
    the thrust that makes the plan's vehicle follow the planned speed, ``m dV/dt + mu V|V|``."""
    rate, law = _phase(cmd, t_mid)
    if law == "active":
        return rate, np.full_like(v, -cmd.mu * cmd.v_p ** 2)  # the plan's full reverse thrust
    if law == "passive":
        return rate, np.zeros_like(v)  # idle
    accel = 0.0
    if law == "ramp":
        target = cmd.speed if t_mid < cmd.exit_time else cmd.speed0
        accel = math.copysign(cmd.max_accel, target - (cmd.speed0 if t_mid < cmd.exit_time else cmd.speed))
    return rate, cmd.mass * accel + cmd.mu * v * np.abs(v)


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
        u[3], u[5] = _feedforward(flight.cmd, 0.5 * (lo + hi), u[4])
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


def _speed_violations(names, plants, airspeeds) -> tuple[str, ...]:
    """Flown airspeeds outside the true vehicle's range (in still air the airspeed is the ground speed)."""
    out = []
    for name, vehicle, v in zip(names, plants, airspeeds):
        lo, hi = vehicle.min_speed, vehicle.max_speed
        if v.min() < lo - 1e-6 * hi or v.max() > hi * (1 + 1e-6):
            out.append(f"{name}: flown airspeed between {v.min():.6g} and {v.max():.6g} m/s, outside the vehicle's "
                       f"[{lo:.6g}, {hi:.6g}]")
    return tuple(out)


def _air_needed(conditions: FlightConditions, planned: Trajectory, i: int) -> tuple[np.ndarray, np.ndarray]:
    """East and north air velocity (m/s) that makes UAV i's planned ground velocity in the mean wind."""
    k = np.radians(planned.course_deg[i])
    w = conditions.wind
    east, north = (w.east, w.north) if w is not None else (0.0, 0.0)
    return planned.speed[i] * np.sin(k) - east, planned.speed[i] * np.cos(k) - north


def _cannot_hold(names, conditions: FlightConditions, planned: Trajectory) -> tuple[str, ...]:
    """UAVs whose planned ground track needs an airspeed outside their true speed range in the wind."""
    out = []
    for i, (name, vehicle) in enumerate(zip(names, conditions.plant)):
        speed = np.hypot(*_air_needed(conditions, planned, i))
        lo, hi = vehicle.min_speed, vehicle.max_speed
        if speed.max() > hi * (1 + 1e-9) or speed.min() < lo - 1e-9 * hi:
            w = conditions.wind
            air = "still air" if w is None else f"the wind ({w.speed:.6g} m/s from {w.from_deg:.6g} deg)"
            out.append(f"{name}: its planned track in {air} needs airspeeds {speed.min():.6g} to {speed.max():.6g} "
                       f"m/s, outside vehicle {vehicle.name!r}'s [{lo:.6g}, {hi:.6g}] m/s")
    return tuple(out)


# ------------------------------------------------------------ the disturbed flight


def _fly_disturbed(design, uav, vehicle: Vehicle, flight, t: np.ndarray, cuts: np.ndarray,
                   conditions: FlightConditions, rand: Streams) -> np.ndarray:
    """Rows x, y, ground course (rad), ground speed, airspeed on the grid t: the true vehicle in the
    disturbed air, flown by the nominal vehicle's autopilot through :func:`.disturbed.fly`."""
    from .autopilot import heading_autopilot, speed_autopilot

    nominal = uav.vehicle
    h = min(nominal.turn_lag, nominal.autopilot.thrust_lag, vehicle.turn_lag,
            vehicle.autopilot.thrust_lag) / STEPS_PER_LAG
    times, samples = _boundaries(t, cuts, h, conditions)
    stage = np.stack([times[:-1], 0.5 * (times[:-1] + times[1:]), times[1:]], axis=1)
    ref = _StageReferences.of(flight, stage, cuts)
    air = _air(conditions, ref, stage, rand)
    laws = [(sys.outfcn, list(sys.input_labels)) for sys in (heading_autopilot(design), speed_autopilot(design))]
    rows = ref.rows()

    def law(n: int, j: int, x: float, y: float, course: float, speed: float) -> tuple[float, float]:
        values = {name: r[n, j] for name, r in rows.items()}
        values.update(x=x, y=y, course=course, speed=speed)
        rate, thrust = (f(0.0, None, [values[k] for k in labels], {})[0] for f, labels in laws)
        return rate, thrust

    out = disturbed.fly(vehicle, law, _start(design, uav, vehicle, air), times, air,
                        _sensor(conditions, times, rand), disturbed.Sampling(np.isin(times[:-1], samples),
                                                                             conditions.delay))
    idx = np.searchsorted(times, t)
    return np.vstack([out.x[idx], out.y[idx], out.course[idx], out.speed[idx], out.airspeed[idx]])


def _boundaries(t: np.ndarray, cuts: np.ndarray, h: float, c: FlightConditions) -> tuple[np.ndarray, np.ndarray]:
    """Step boundaries: the output grid, the feedforward switches, steps of at most h, and (sampled
    autopilot) the samples and their delayed applications, (noise) the GNSS fixes; and the samples."""
    t_end = float(t[-1])
    parts = [t, cuts, np.linspace(0.0, t_end, int(math.ceil(t_end / h)) + 1)]
    samples = np.empty(0)
    if c.rate_hz is not None:
        samples = np.arange(int(math.floor(t_end * c.rate_hz)) + 1) / c.rate_hz
        parts += [samples, samples + c.delay]
    if c.noise is not None:
        parts.append(np.arange(int(math.floor(t_end * c.noise.rate_hz)) + 1) / c.noise.rate_hz)
    times = np.unique(np.concatenate(parts))
    return times[times <= t_end], samples


@dataclass(frozen=True)
class _StageReferences:
    """The planned motion and the feedforward at the stage times, arrays (steps, 3)."""

    x_ref: np.ndarray
    y_ref: np.ndarray
    course_ref: np.ndarray
    rate_ff: np.ndarray
    speed_ref: np.ndarray
    thrust_ff: np.ndarray

    @classmethod
    def of(cls, flight, stage: np.ndarray, cuts: np.ndarray) -> _StageReferences:
        x, y, k, _, v = (a.reshape(stage.shape) for a in flight.state(stage.ravel()))
        rate, thrust = np.zeros_like(v), np.zeros_like(v)
        segment = np.searchsorted(cuts, stage[:, 1]) - 1
        for i in np.unique(segment):  # the feedforward of the segment each step lies in
            at = segment == i
            rate[at], thrust[at] = _feedforward(flight.cmd, 0.5 * (cuts[i] + cuts[i + 1]), v[at])
        return cls(x, y, k, rate, v, thrust)

    def rows(self) -> dict[str, np.ndarray]:
        """By the autopilots' input names."""
        return {name: getattr(self, name) for name in ("x_ref", "y_ref", "course_ref", "rate_ff", "speed_ref",
                                                        "thrust_ff")}


def _air(c: FlightConditions, ref: _StageReferences, stage: np.ndarray, rand: Streams) -> disturbed.Air:
    """Wind, and the gusts met along the distance flown through the air (Taylor's frozen field: the
    planned motion's airspeed in the wind, integrated over the stage times)."""
    east, north = (c.wind.east, c.wind.north) if c.wind is not None else (0.0, 0.0)
    if c.turbulence is None:
        return disturbed.Air(east, north, np.zeros(stage.shape), np.zeros(stage.shape))
    air = np.hypot(ref.speed_ref * np.sin(ref.course_ref) - east, ref.speed_ref * np.cos(ref.course_ref) - north)
    times, speed = np.empty(2 * stage.shape[0] + 1), np.empty(2 * stage.shape[0] + 1)
    times[0:-1:2], times[1::2], times[-1] = stage[:, 0], stage[:, 1], stage[-1, 2]
    speed[0:-1:2], speed[1::2], speed[-1] = air[:, 0], air[:, 1], air[-1, 2]
    distance = np.concatenate([[0.0], np.cumsum(0.5 * (speed[1:] + speed[:-1]) * np.diff(times))])
    along, across = c.turbulence.record(float(distance[-1]), rand.turbulence).at(distance)
    idx = 2 * np.arange(stage.shape[0])[:, None] + np.arange(3)[None, :]
    return disturbed.Air(east, north, along[idx], across[idx])


def _sensor(c: FlightConditions, times: np.ndarray, rand: Streams) -> disturbed.Sensor:
    """The GNSS errors held over each step: those of the last fix at or before its start."""
    steps = times.size - 1
    if c.noise is None:
        zero = np.zeros(steps)
        return disturbed.Sensor(zero, zero, zero, zero)
    fixes = np.arange(int(math.floor(times[-1] * c.noise.rate_hz)) + 1) / c.noise.rate_hz
    err = c.noise.errors(fixes.size, rand.noise)
    fix = np.searchsorted(fixes, times[:-1], side="right") - 1
    return disturbed.Sensor(err.x[fix], err.y[fix], err.vx[fix], err.vy[fix])


def _start(design, uav, vehicle: Vehicle, air: disturbed.Air) -> disturbed.State:
    """The steady state the autopilot holds on the programme's straight track in the mean wind: the air
    velocity that gives the planned ground velocity (its speed within the vehicle's range), the true drag's thrust, and the along-track offset
    at which the speed law commands that thrust (no integral action: the offset is not zero when the
    true drag or the wind differ from the plan's still air)."""
    k0, v0 = math.radians(uav.course_deg), uav.speed
    ax, ay = v0 * math.sin(k0) - air.wind_east, v0 * math.cos(k0) - air.wind_north
    # (within what the vehicle can fly: a UAV that cannot hold its track starts at its speed limit)
    airspeed = min(max(math.hypot(ax, ay), vehicle.min_speed), vehicle.max_speed)
    b, ap = vehicle.braking, vehicle.autopilot
    thrust = min(max(b.mu * airspeed * airspeed, -b.mu * b.v_p ** 2), ap.max_thrust)
    plan_b = uav.vehicle.braking
    offset = (plan_b.mu * v0 * v0 - thrust) / (plan_b.mass * design.speed.gains_at(v0)[1])
    return disturbed.State(math.atan2(ax, ay), 0.0, airspeed, thrust, uav.x + offset * math.sin(k0),
                 uav.y + offset * math.cos(k0))
