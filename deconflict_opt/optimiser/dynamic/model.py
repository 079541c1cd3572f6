"""One encounter in the dynamic NLP's terms: motion kinds, parameters, bounds and starts.

The optimiser's enumeration (:mod:`..search`) is shared with the instantaneous model: a start is an
instantaneous motion (a course change and a speed per UAV, from the analytic method), which fixes the
discrete choices here — each pair's passing side, each UAV's turn direction and course window, its
speed law (braking mode) — and seeds the continuous variables (onsets at 0, the exit after the evasion
legs' closest approaches). A start's θ = 0 chooses the right turn; the restarts of the best answer try
every UAV that barely turns the other way too (:meth:`DynamicModel.other_ways`).
"""

from __future__ import annotations

import copy
import itertools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from .. import closest_search
from .formulation import UAV_PARAMETERS, DynamicStructure, dip_margin, dynamic_nlp_for
from ...dynamics import PASSIVE_FLOOR, SETTLE_LAGS, MotionKind, SpeedLaw, law_names, transient_duration
from ...errors import InvalidInputError
from ..choices import Side, TurnDirection
from ..formulation import SolverStart, SolveSetup, objective_scale, warm_choice
from ...options import Weights

FEAS_TOL = 1e-9
"""Largest accepted constraint value (constraints are dimensionless: units of d² or relative speed)."""
SPEED_TOL = 1e-9
"""Relative speed change below which a start keeps the programme speed (:attr:`.SpeedLaw.HOLD`)."""
ENTRY_CAP_SHARE = 0.8
"""The entry window is left unsampled when a start's entry transients take at most this share of the
time before which no pair can close to d (their bound in the NLP is that whole time)."""
EXIT_MOVES = (("earlier", 0.8), ("earlier", 0.9), ("earlier", 0.95), ("later", 1.05), ("first", 0.95), ("closer", 0.5))
"""How :meth:`DynamicModel.restarts` moves an answer's exits (:meth:`DynamicModel.moved_exits`)."""
LAW_START_STEP = 0.02
"""A UAV that held its speed starts a braking law this share below it (from the programme speed
itself, where the law's transient has no length, IPOPT stayed there: seed 0's fixed wing)."""
BARELY_TURNS = 1e-3
"""Course change (rad) below which a UAV of an answer is tried turning the other way too
(:meth:`DynamicModel.other_ways`) ..."""
OTHER_WAY_ONSETS = (0.0, 0.5)
"""... with its turn onset moved these shares of the way to the first exit."""


def _row_total(values, a: int, b: int) -> float:
    """A per-UAV bound summed over a row's UAVs (a zone, b < 0, does not move)."""
    return values[a] + (values[b] if b >= 0 else 0.0)


def _lowest_minima(values, count: int = 2):
    """Where the ``count`` lowest local minima of each row's sampled functions are: ``values`` is
    (row, window, sample), a window's ends count as minima, and the mask is of that shape."""
    local = np.ones(values.shape, dtype=bool)
    local[..., 1:] &= values[..., 1:] <= values[..., :-1]
    local[..., :-1] &= values[..., :-1] <= values[..., 1:]
    flat = np.where(local, values, np.inf).reshape(len(values), -1)
    rows, lowest = np.arange(len(flat))[:, None], np.argsort(flat, axis=1, kind="stable")[:, :count]
    mask = np.zeros(flat.shape, dtype=bool)
    mask[rows, lowest] = np.isfinite(flat[rows, lowest])
    return mask.reshape(values.shape)


@dataclass(frozen=True)
class Approaches:
    """Closest approaches of the separation rows (pairs, then keep-out zones), in row order (or
    row × sample: a window's samples)."""

    distance: np.ndarray
    """Least distance (m)."""
    time: np.ndarray
    """When it is reached (s)."""


@dataclass(frozen=True)
class PlannedMotion:
    """A solution of one discrete choice's NLP, read by :meth:`DynamicModel.motion`: every UAV's commands
    (arrays over the UAVs, in the encounter's order; a UAV without the variable holds its programme) and
    what the NLP's report says of them."""

    theta: np.ndarray
    """Course change (rad)."""
    v_e: np.ndarray
    """Evasion speed (m/s)."""
    t_turn: np.ndarray
    """Turn onset (s)."""
    t_brake: np.ndarray
    """Onset of the speed change (s)."""
    t_exit: np.ndarray
    """Start of the exit section (s; ``inf`` for a UAV that does not manoeuvre)."""
    time_loss: np.ndarray
    """Time lost along the programme track (s)."""
    offset: np.ndarray
    """Lateral offset from the programme track after the exit (m)."""
    laws: tuple[SpeedLaw, ...]
    """Speed law of every UAV."""
    closest: Approaches
    """Each row's closest approach: the report's candidates, refined by :meth:`DynamicModel.closest`."""
    samples: Approaches = field(repr=False)
    """Each row's distances at the window samples, (row, sample)."""
    anchors: np.ndarray = field(repr=False)
    """The straight legs' anchors that the closest-approach searches start from."""
    x: np.ndarray = field(repr=False)
    """The solver's variables (scaled) it was read from."""


@dataclass(frozen=True)
class ChoiceStart:
    """A start of one discrete choice: course changes (their signs and sizes choose each turning UAV's
    course window and direction), speeds, each row's passing side and each UAV's speed law."""

    label: str
    theta: np.ndarray
    speed: np.ndarray
    sides: tuple[Side, ...]
    laws: tuple[SpeedLaw, ...]
    values: dict | None = None
    """The start of the solver's variables, physical, by (UAV, name) (the windows' by (-1, name)): an
    answer's, with this θ and speed; a variable of the choice's NLP not among them starts as the guess."""



def needs_dynamics(encounter) -> bool:
    """Whether the encounter needs the dynamic model; refuses a mix of ideal and real manoeuvring vehicles."""
    movers = [u for u in encounter.uavs if u.can_turn or u.can_change_speed]
    real = [u.name for u in movers if not u.vehicle.is_ideal]
    if real and len(real) < len(movers):
        ideal = [u.name for u in movers if u.vehicle.is_ideal]
        raise InvalidInputError(f"UAVs {ideal} have ideal vehicles and {real} real ones: the dynamic model needs "
                                "finite dynamics for every UAV that may manoeuvre (or all ideal)")
    for u in movers if real else []:
        v = u.vehicle
        if u.can_turn and not math.isfinite(v.max_turn_rate_deg_s):
            raise InvalidInputError(f"UAV {u.name!r}: vehicle {v.name!r} has max_turn_rate_deg_s = inf; the dynamic "
                                    "model needs a finite turn rate for a UAV that may turn")
        if u.can_change_speed and not math.isfinite(v.max_accel):
            raise InvalidInputError(f"UAV {u.name!r}: vehicle {v.name!r} has max_accel = inf; the dynamic model "
                                    "needs a finite acceleration limit for a UAV that may change speed")
    return bool(real)


class DynamicModel:
    """Builds the dynamic NLP's data for a start, and reads its answers."""

    def __init__(self, problem, weights: Weights) -> None:
        self.problem = problem
        self.build_time = 0.0
        enc = problem.encounter
        uavs = enc.uavs
        self.n = len(uavs)
        time_weight = weights.time / np.array([weights.responsibility.get(u.name, 1.0) for u in uavs])
        fastest = np.maximum(problem.speed0, problem.speed_hi)
        self.uav = {name: np.zeros(self.n) for name in UAV_PARAMETERS}
        for i, u in enumerate(uavs):
            v = u.vehicle
            turns, changes = u.can_turn, u.can_change_speed
            omega = math.radians(v.max_turn_rate_deg_s) if turns else 1.0
            vbar = fastest[i] if changes else u.speed
            brake = v.braking
            decel = 0.0
            if changes:
                decel = v.max_accel
                if brake is not None:
                    decel = max(decel, brake.mu * (u.speed ** 2 + brake.v_p ** 2) / brake.mass)
            values = dict(x0=u.x, y0=u.y, k0=problem.course0[i], v0=u.speed, omega=omega, tau=v.turn_lag,
                          kdrag=brake.mu / brake.mass if brake else 1.0, v_p=brake.v_p if brake else 1.0,
                          accel=v.max_accel if changes else 1.0, sigma=1.0, wk=problem.course_weight[i],
                          wv=problem.speed_weight[i], wt=time_weight[i], vbar=vbar,
                          abar=(vbar * omega if turns else 0.0) + decel)
            for name, value in values.items():
                self.uav[name][i] = value
        rows = problem.structure.rows
        zone = problem.row_zones
        rows_d = np.array([z.radius if z else enc.d_min for z in zone])
        self.row_vbar, self.row_abar = (np.array([_row_total(self.uav[key], a, b) for a, b in rows])
                                        for key in ("vbar", "abar"))
        self.distance = np.array([pair.distance for pair in problem.pair_objects])
        self.closing = np.maximum(self.row_vbar, 1e-12)
        self.entry_cap = float(np.min((self.distance - rows_d) / self.closing))
        self.time_scale = float(np.max(self.distance / self.closing))  # time to close the largest gap
        self.rows = dict(d=rows_d,
                         zx=np.array([z.x if z else 0.0 for z in zone]), zy=np.array([z.y if z else 0.0 for z in zone]),
                         side_e=np.ones(len(rows)), side_f=np.ones(len(rows)))

    def with_distances(self, share: float) -> DynamicModel:
        """This model with every required distance (pairs' and zones') ``share`` times its own: the
        recovery's model, when no manoeuvre keeps the full distances."""
        out = copy.copy(self)
        d = self.rows["d"] * share
        out.rows = dict(self.rows, d=d)
        out.entry_cap = float(np.min((self.distance - d) / self.closing))
        return out

    def law(self, i: int, speed: float) -> SpeedLaw:
        """Speed law of UAV i for a start speed: braking (active when it can) down, the limit up."""
        u = self.problem.encounter.uavs[i]
        if not u.can_change_speed or (u.can_turn and abs(speed - u.speed) <= SPEED_TOL * max(1.0, u.speed)):
            return SpeedLaw.HOLD  # (a UAV that may only change speed keeps that freedom: it may brake)
        if speed > u.speed * (1.0 + SPEED_TOL):
            return SpeedLaw.RAMP_UP
        return SpeedLaw.ACTIVE if u.vehicle.braking is not None else SpeedLaw.RAMP_DOWN

    def speed_laws(self, i: int) -> tuple[SpeedLaw, ...]:
        """Every speed law UAV i may use. Holding only when it has no other: the evasion speed of each
        other law may equal the programme speed, where its motion is the held one, so holding is a
        special case of each (and its optimum never below theirs)."""
        u, problem = self.problem.encounter.uavs[i], self.problem
        if not u.can_change_speed:
            return (SpeedLaw.HOLD,)
        v0, lo, hi = problem.speed0[i], problem.speed_lo[i], problem.speed_hi[i]
        braking = (SpeedLaw.ACTIVE, SpeedLaw.PASSIVE) if u.vehicle.braking is not None else (SpeedLaw.RAMP_DOWN,)
        laws = (braking if lo < v0 else ()) + ((SpeedLaw.RAMP_UP,) if hi > v0 else ())
        return laws or (SpeedLaw.HOLD,)

    def course_intervals(self, i: int) -> tuple[tuple[float, float], ...]:
        """UAV i's course-change intervals (rad), one per discrete choice of course window and turn
        direction: each allowed window split at θ = 0 (on both sides of a window that holds it)."""
        if not self.problem.structure.turn[i]:
            return ()
        out = []
        for lo, hi in self.problem.windows[i]:
            out += [(lo, min(hi, 0.0))] if lo < 0.0 else []
            out += [(max(lo, 0.0), hi)] if hi >= 0.0 else []
        return tuple(out)

    def neighbours(self, setup: SolveSetup, motion: PlannedMotion, sides: tuple[Side, ...]) -> list[ChoiceStart]:
        """Starts of the discrete choices one change away from an answer's (its ``setup``, ``motion``
        and passing ``sides``): another speed law of one UAV, another course interval (direction or
        window) of one UAV (with the answer's sides, and with the sides its start is beyond), the other
        side of one row; each from the answer's motion made to fit, and
        from the answer's solution (exits and windows too) where the choice has the same variables."""
        theta, speed, laws = motion.theta, motion.v_e, tuple(setup.laws)
        names = self.problem.names
        out = []

        def start(label, theta, speed, sides, new):
            return ChoiceStart(label, theta, speed, sides, new, self.named(setup, motion.x, theta, speed))

        for i in range(self.n):
            for law in self.speed_laws(i):
                if law != laws[i]:
                    new = laws[:i] + (law,) + laws[i + 1:]
                    out.append(start(f"{names[i]} speed law {law.value}", theta, self.fitted_speed(i, law, speed), sides, new))
            here = self.interval_of(i, theta[i])
            for interval in self.course_intervals(i):
                if interval != here:
                    for label, value in self.interval_starts(interval, theta[i]):
                        changed = theta.copy()
                        changed[i] = value
                        out.append(start(f"{names[i]} course {label}", changed, speed, sides, laws))
                        beyond = self.problem.sides_at(changed, speed)  # (turning the other way passes others
                        if beyond != sides:                               # on their other side)
                            out.append(start(f"{names[i]} course {label}, sides {beyond}", changed, speed, beyond, laws))
        for q in range(len(sides)):
            flipped = sides[:q] + (Side(sides[q]).other,) + sides[q + 1:]
            out.append(start(f"{self.problem.row_names[q]} side {flipped[q]}", theta, speed, flipped, laws))
        return out

    def named(self, setup: SolveSetup, x, theta, speed) -> dict:
        """A solution ``x`` of ``setup`` by (UAV, name), physical, with the course changes and evasion
        speeds of every UAV set to ``theta`` and ``speed``."""
        out = {var: float(v * s) for var, v, s in zip(setup.nlp.structure.variables, x, setup.scale)}
        out.update({(i, "theta"): float(theta[i]) for i in range(self.n)})
        out.update({(i, "v_e"): float(speed[i]) for i in range(self.n)})
        return out

    def every_choice(self, motion: PlannedMotion) -> list[ChoiceStart]:
        """A start of every combination of passing sides, course intervals and speed laws, from an answer's
        ``motion`` made to fit each (:meth:`neighbours`' moves, all at once)."""
        theta, speed = motion.theta, motion.v_e
        per_uav_theta = [[theta[i]] if not self.course_intervals(i) else
                         [self.interval_starts(c, theta[i])[0][1] for c in self.course_intervals(i)]
                         for i in range(self.n)]
        per_uav_law = [self.speed_laws(i) for i in range(self.n)]
        rows = len(self.problem.structure.rows)
        out = []
        for thetas in itertools.product(*per_uav_theta):
            for laws in itertools.product(*per_uav_law):
                v = speed.copy()
                for i, law in enumerate(laws):
                    v = self.fitted_speed(i, law, v)
                for sides in itertools.product(Side, repeat=rows):
                    out.append(ChoiceStart(f"every choice: sides {sides}, laws {law_names(laws)}", np.array(thetas), v,
                                           sides, laws))
        return out

    def choice_count(self) -> int:
        """How many combinations :meth:`every_choice` gives: 2 sides per row × the course intervals of each
        UAV that may turn × the speed laws of each UAV (counted without building them)."""
        count = 2 ** len(self.problem.structure.rows)
        for i in range(self.n):
            count *= max(1, len(self.course_intervals(i))) * len(self.speed_laws(i))
        return count

    def random_start(self, start: ChoiceStart, rng: np.random.Generator, max_turn: float) -> ChoiceStart:
        """Another start of ``start``'s discrete choice: each turning UAV's course change uniform in its
        course interval's part within ``max_turn`` (rad) of no turn (its nearest point when none is), each
        UAV that may change speed at a speed uniform in its range, moved into its law's."""
        theta, speed, problem = start.theta.copy(), start.speed.copy(), self.problem
        for i in range(self.n):
            interval = self.interval_of(i, theta[i])
            if interval is not None:
                lo, hi = max(interval[0], -max_turn), min(interval[1], max_turn)
                theta[i] = rng.uniform(lo, hi) if lo < hi else theta[i]
            if problem.structure.speed[i]:
                speed[i] = rng.uniform(problem.speed_lo[i], max(problem.speed_hi[i], problem.speed0[i]))
                speed = self.fitted_speed(i, start.laws[i], speed)
        return ChoiceStart(start.label, theta, speed, start.sides, start.laws)

    def interval_of(self, i: int, theta: float) -> tuple[float, float] | None:
        """The course interval (:meth:`course_intervals`) a start's θ chooses (None for a UAV that holds)."""
        if not self.problem.structure.turn[i]:
            return None
        lo, hi, _ = self.problem.window(i, theta)
        return (max(lo, 0.0), hi) if theta >= 0.0 else (lo, min(hi, 0.0))

    @staticmethod
    def interval_starts(interval: tuple[float, float], theta: float) -> list[tuple[str, float]]:
        """``(label, θ)`` starts in a course interval for a UAV now at ``θ``: the interval's point nearest
        no turn (-1e-300 for "left, barely": its sign picks the direction) and the mirrored turn when it
        falls inside and differs."""
        lo, hi = interval
        left = hi <= 0.0 and lo < 0.0
        nearest = (hi if hi < 0.0 else -1e-300) if left else lo
        direction = (TurnDirection.LEFT if left else TurnDirection.RIGHT).label
        out = [(f"{direction} from {math.degrees(nearest):.3g}°", nearest)]
        mirrored = -theta
        if lo <= mirrored <= hi and abs(mirrored - nearest) > BARELY_TURNS:
            out.append((f"{direction}, mirrored {math.degrees(mirrored):.3g}°", mirrored))
        return out

    def fitted_speed(self, i: int, law: SpeedLaw, speed) -> np.ndarray:
        """``speed`` with UAV i's evasion speed moved into the range of a speed law (the bounds of
        :meth:`setup` clip it too; here the law itself is told apart: the held speed is on every range)."""
        v0 = self.problem.speed0[i]
        out = np.array(speed, dtype=float)
        if law is SpeedLaw.RAMP_UP:
            out[i] = max(out[i], v0)
        elif law is SpeedLaw.PASSIVE:
            out[i] = min(max(out[i], PASSIVE_FLOOR * v0), v0)
        elif law is not SpeedLaw.HOLD:
            out[i] = min(out[i], v0)
        if law not in (SpeedLaw.HOLD, SpeedLaw.RAMP_UP) and out[i] >= v0:  # (a braking law at V_e = V0 is flat in V_e)
            out[i] = max(PASSIVE_FLOOR, 1.0 - LAW_START_STEP) * v0
        return out

    def kinds(self, laws) -> tuple:
        """Each UAV's motion kind for its speed law (None for a UAV that holds its programme)."""
        kinds = (MotionKind(u.can_turn, u.vehicle.turn_lag > 0.0, law) for u, law in zip(self.problem.encounter.uavs, laws))
        return tuple(k if k.manoeuvres else None for k in kinds)

    def setup(self, theta, speed, sides, laws=None, exit_lag: float = 1.0, previous: SolverStart | None = None
              ) -> SolveSetup:
        """NLP, start, parameters and bounds for a start motion, its passing sides and speed laws.

        The solver sees scaled variables (physical / scale): times over the programme's time scale,
        speeds over each UAV's largest speed, course changes in radians. ``previous`` (a Resolution's
        warm data) of the same structure gives the start, the final legs' sides and the objective scale.
        """
        problem = self.problem
        laws = tuple(self.law(i, s) for i, s in enumerate(speed)) if laws is None else \
            tuple(SpeedLaw(law) for law in laws)
        structure = DynamicStructure(self.kinds(laws), len(problem.zones),
                                     entry_samples=bool(self._entry_duration(theta, speed, laws) > ENTRY_CAP_SHARE * self.entry_cap))
        t = time.perf_counter()
        nlp, built = dynamic_nlp_for(structure)
        self.build_time += time.perf_counter() - t if built else 0.0
        sigma = np.array([float(TurnDirection.of(t)) for t in theta])
        uav = dict(self.uav, sigma=sigma)
        bounds = np.array([self._bounds(i, name, theta, speed, sigma, laws) for i, name in structure.variables])
        # (a hovering UAV that may only brake has V̄ = 0: its speed, fixed at 0, is scaled by 1 m/s)
        scale = np.array([1.0 if name == "theta" else (self.uav["vbar"][i] or 1.0) if name == "v_e"
                          else self.time_scale for i, name in structure.variables])
        lbx, ubx = bounds[:, 0] / scale, bounds[:, 1] / scale
        x0 = np.clip(bounds[:, 2] / scale, lbx, ubx)
        windows = tuple(tuple(b[:2]) for b, (_, name) in zip(bounds, structure.variables) if name == "theta")
        rows = dict(self.rows, side_e=np.array([Side(s).sign for s in sides]))

        def pack(rows, objective_scale=1.0):
            return nlp.pack(uav, rows, scale, self.entry_cap, objective_scale)

        choice = warm_choice(previous, structure)
        if choice is not None:  # the previous solution, its final legs' sides and objective scale
            rows["side_f"] = np.array(choice[2])
            return SolveSetup(nlp, np.clip(previous.x, lbx, ubx), pack(rows, previous.p[-1]), lbx, ubx,
                              (structure, windows, tuple(rows["side_f"]), exit_lag), laws, scale)
        if previous is not None and previous.values is not None:  # another choice's solution, by name
            named = previous.values
            x0 = np.clip(np.array([named.get(v, b[2]) for v, b in zip(structure.variables, bounds)]) / scale, lbx, ubx)
        else:
            x0 = self._exit_guess(nlp, structure, x0, pack(rows), exit_lag)
        finals = []
        for side in (1.0, -1.0):  # the final legs' side: the one with the smaller margin at the start
            g = np.array(nlp.constraints(x0, pack(dict(rows, side_f=np.full(len(rows["d"]), side))))).ravel()
            finals.append(g[-len(rows["d"]):])
        rows["side_f"] = np.where(finals[0] <= finals[1], 1.0, -1.0)
        f0 = float(nlp.objective(x0, pack(rows)))
        return SolveSetup(nlp, x0, pack(rows, objective_scale(f0, problem.objective_unit)), lbx, ubx,
                          (structure, windows, tuple(rows["side_f"]), exit_lag), laws, scale)

    def _entry_duration(self, theta, speed, laws) -> float:
        """Length of the entry transients of a start with both onsets at 0."""
        u = self.uav
        longest = 0.0
        for i, law in enumerate(laws):
            turn = abs(theta[i]) / u["omega"][i] + SETTLE_LAGS * u["tau"][i] if self.problem.structure.turn[i] else 0.0
            with np.errstate(all="ignore"):  # (passive braking near a standstill: 0/0 or x/0)
                brake = float(transient_duration(law, u["v0"][i], speed[i], u["kdrag"][i], u["v_p"][i],
                                                 u["accel"][i]))
            if math.isnan(brake):
                brake = 0.0 if speed[i] >= u["v0"][i] else math.inf  # drag never brings it to a stop
            longest = max(longest, turn, brake)
        return longest

    def _bounds(self, i, name, theta, speed, sigma, laws):
        problem = self.problem
        if name == "theta":
            lo, hi, _ = problem.window(i, theta[i])
            return (max(lo, 0.0), hi, theta[i]) if sigma[i] > 0 else (lo, min(hi, 0.0), theta[i])
        if name == "v_e":
            v0, lo, hi = problem.speed0[i], problem.speed_lo[i], problem.speed_hi[i]
            if laws[i] is SpeedLaw.RAMP_UP:
                return v0, hi, speed[i]
            floor = PASSIVE_FLOOR * v0 if laws[i] is SpeedLaw.PASSIVE else 0.0
            return max(lo, floor), min(hi, v0), speed[i]
        return 0.0, math.inf, 0.0  # onsets, exits and windows (the last two placed by _exit_guess)

    def _exit_guess(self, nlp, structure, x0, p, lag: float):
        """Exits after every entry transient and after the evasion legs' closest approaches, plus
        ``lag`` times the entry's length (about the exit's); the windows just cover the transients."""
        exits = structure.exits
        x = x0.copy()
        x[exits] = 0.0
        report = nlp.report_at(x, p)
        t1 = float(np.max(report.entry_end))
        later = t1
        enc = self.problem.encounter
        pos = np.array([[u.x, u.y] for u in enc.uavs])
        vel = np.array([[u.speed * math.sin(k), u.speed * math.cos(k)] for u, k in zip(enc.uavs, self.problem.course0)])
        starts = report.evasion_start.reshape(-1, 2)
        vels = report.evasion_velocity.reshape(-1, 2)
        for j, i in enumerate(structure.moving):
            pos[i], vel[i] = starts[j], vels[j]
        for a, b in structure.pairs:
            r, w = pos[b] - pos[a], vel[b] - vel[a]
            ww = float(w @ w)
            if ww > 0.0:
                later = max(later, -float(r @ w) / ww)
        x[exits] = (later + lag * t1) / self.time_scale
        t2 = float(np.max(nlp.report_at(x, p).exit_end))
        x[-3:] = np.array([t1, later + lag * t1, t2]) / self.time_scale
        return x

    def tight_windows(self, setup: SolveSetup, x):
        """``x`` with the windows just covering its transients (T1 the last entry end, X_lo the first exit,
        T2 the last exit end), or None when they do already."""
        out = self._tight(setup, x)
        return None if np.allclose(out[-3:], x[-3:], rtol=1e-9, atol=1e-12) else out

    def restarts(self, setup: SolveSetup, motion: PlannedMotion) -> list:
        """Labelled starts ``(label, x, theta)`` near an answer (its ``motion``), each in another basin:
        ``x`` the solver's start (None when it would not differ from the answer's), ``theta`` the course
        changes that choose the course windows (None: the answer's). An exit can settle where the exit
        window's samples bind it, and the window's length, which every exit sets, sets every pair's dip
        bound; the entry window's end decides where the evasion legs' cone takes over from its samples.
        From such a start the solvers often reach a cheaper optimum that no guess led to: with the exits
        moved (:data:`EXIT_MOVES`), with the entry window longer, and with a UAV that barely turns
        turning the other way (:meth:`other_ways`)."""
        x = motion.x
        out = [(f"exits {toward} × {factor:g}", self.moved_exits(setup, x, toward, factor), None)
               for toward, factor in EXIT_MOVES]
        out.append(("entry window longer", self.longer_entry_window(setup, x), None))
        return out + self.other_ways(setup, motion)

    def other_ways(self, setup: SolveSetup, motion: PlannedMotion) -> list:
        """``(label, x, theta)`` of each UAV that turns by less than :data:`BARELY_TURNS` where its course
        window holds both directions: turning the other way, a choice of another NLP (its window's other
        side; θ = 0 is on both, and a start's θ = 0 chose the right), from θ = 0 with its turn onset as it
        was and moved toward the first exit (:data:`OTHER_WAY_ONSETS`). An answer's UAV at θ ≈ 0 is often
        held at its window's bound: turning it the other way made 32 of the dynamic campaign's 500 3-UAV
        encounters 7e-5 to 22 % cheaper. At θ = 0 the onset moves nothing but the entry window's end, so
        that a solve from an onset at 0 can stay at θ = 0 where a later turn pays (seed 201: a turn by
        0.008° at 45 s)."""
        x, theta = motion.x, motion.theta
        out = []
        for k, (i, name) in enumerate(setup.nlp.structure.variables):
            if name != "t_turn" or abs(theta[i]) >= BARELY_TURNS:
                continue
            lo, hi, _ = self.problem.window(i, theta[i])
            if not lo < 0.0 < hi:
                continue
            other = theta.copy()
            other[i] = -1e-300 if theta[i] >= 0.0 else 0.0  # the sign picks the window (DynamicModel.setup)
            for share in OTHER_WAY_ONSETS:
                start = x.copy()
                start[k - 1] = 0.0  # (the course change precedes its onset among the variables)
                start[k] = x[k] + share * (x[-2] - x[k])
                later = f", onset {share:g} of the way to the first exit" if share else ""
                out.append((f"{self.problem.names[i]} turns the other way{later}", self._tight(setup, start), other))
        return out

    def moved_exits(self, setup: SolveSetup, x, toward: str, factor: float):
        """``x`` with exits moved, the windows then just covering the transients (None when none moves):
        each exit's time after the entry window's end scaled by ``factor`` (``toward="earlier"`` or ``"later"``), only
        the first exit's (``"first"``), or each one's time after the first exit (``"closer"``)."""
        exits = np.asarray(setup.nlp.structure.exits)
        anchor = float(np.min(x[exits])) if toward == "closer" else x[-3]
        moved = exits[np.argmin(x[exits])][None] if toward == "first" else exits
        out = x.copy()
        out[moved] = anchor + factor * (x[moved] - anchor)
        return None if np.allclose(out[exits], x[exits], rtol=1e-9, atol=1e-12) else self._tight(setup, out)

    def longer_entry_window(self, setup: SolveSetup, x):
        """``x`` with the entry window's end halfway to the latest it may be: the first exit, or ``T_cap``
        when the window is not sampled. The evasion legs are held clear by their cone from that end on
        (and before it by the window's samples or ``T_cap``): where it lies decides which binds."""
        latest = x[-2] if setup.nlp.structure.entry_samples else min(x[-2], self.entry_cap / self.time_scale)
        if latest <= x[-3]:
            return None
        out = x.copy()
        out[-3] = 0.5 * (x[-3] + latest)
        return out

    def _tight(self, setup: SolveSetup, x):
        structure = setup.nlp.structure
        report = setup.nlp.report_at(x, setup.p)
        out = x.copy()
        out[-3:] = np.array([float(np.max(report.entry_end)) / self.time_scale, float(np.min(x[structure.exits])),
                             float(np.max(report.exit_end)) / self.time_scale])
        return out

    def motion(self, setup: SolveSetup, x) -> tuple[bool, PlannedMotion]:
        """Whether every constraint holds at x (re-evaluated here: the solver's word is not the
        evidence), and the per-UAV commands of x with its report."""
        problem, structure = self.problem, setup.nlp.structure
        commands = {name: np.zeros(self.n) for name in ("theta", "t_turn", "t_brake")}
        commands["v_e"] = problem.speed0.copy()
        commands["t_exit"] = np.full(self.n, math.inf)
        for k, (i, name) in enumerate(structure.variables):
            if i >= 0:
                commands[name][i] = x[k] * setup.scale[k]
        report = setup.nlp.report_at(x, setup.p)
        moving = list(structure.moving)
        time_loss, offset = np.zeros(self.n), np.zeros(self.n)
        time_loss[moving], offset[moving] = report.time_loss.ravel(), report.offset.ravel()
        motion = PlannedMotion(**commands, time_loss=time_loss, offset=offset, laws=setup.laws, x=x,
                               closest=Approaches(report.closest_distance.ravel(), report.closest_time.ravel()),
                               samples=Approaches(np.atleast_2d(report.sample_distance),
                                                  np.atleast_2d(report.sample_time)),
                               anchors=report.anchors.ravel())
        g = report.g.ravel()
        return bool(np.all(np.isfinite(g))) and float(np.max(g, initial=-1.0)) <= FEAS_TOL, motion

    def closest(self, setup: SolveSetup, motion: PlannedMotion) -> Approaches:
        """Each row's closest approach in the plan: the report's candidates (the window samples and the
        straight legs' exact closest points), and a safeguarded Newton search for the time the distance
        is least from each of the row's two lowest local minima among its window samples, within one
        sample step and the window (a pair that is not binding may pass closest between samples, where
        the samples alone were up to 3e-4 of d_min too far; a pair may dip twice, as when one UAV turns
        back), and from the latest command switch of its UAVs inside the window (:meth:`_switches`). A
        search whose samples, less the dip bound, stay above the report's best is skipped: it cannot be
        lower. All searches of a window run in one compiled function (:mod:`.closest_search`)."""
        nlp, x = setup.nlp, motion.x
        structure = nlp.structure
        distance, when = motion.closest.distance.copy(), motion.closest.time.copy()
        count = structure.samples + 1
        windows = ("entry", "exit") if structure.entry_samples else ("exit",)
        shape = (len(structure.rows), len(windows), count)
        sample_d, sample_t = motion.samples.distance.reshape(shape), motion.samples.time.reshape(shape)
        steps = (sample_t[..., -1] - sample_t[..., 0]) / structure.samples
        minima = _lowest_minima(sample_d)
        searches = {phase: [] for phase in windows}

        def search(q, w, k, start=None):
            """A search from ``start`` (default: sample k's parabola vertex) within a sample step, near
            sample k, unless the dip lemma (which bounds how far below its samples the distance can
            fall) says nothing there is lower."""
            d_w, t_w, step = sample_d[q, w], sample_t[q, w], steps[q, w]
            f = d_w[max(k - 1, 0):k + 2] ** 2
            if start is None:
                start = _vertex(t_w[k], f, step) if 0 < k < count - 1 else t_w[k]
            if step > 0.0 and f.min() - dip_margin(f.max(), self.row_vbar[q], self.row_abar[q], step) \
                    < distance[q] ** 2:
                searches[windows[w]].append((q, max(start - step, t_w[0]), min(start + step, t_w[-1]), start, step))

        for q, w, k in zip(*np.nonzero(minima)):
            search(q, w, k)
        for (q, w), switch in self._switches(structure, windows, motion, sample_t):
            search(q, w, int(np.argmin(np.abs(sample_t[q, w] - switch))), switch)
        for phase, spans in searches.items():
            found = closest_search.run(nlp.searches[phase], [x, setup.p, motion.anchors], spans, len(structure.rows))
            for q, d, t in found:
                if d < distance[q]:
                    distance[q], when[q] = d, t
        return Approaches(distance, when)

    @staticmethod
    def _switches(structure, windows, motion, sample_t):
        """((row, window), time) of the latest command switch of each row's UAVs strictly inside each
        window, if any (one per row and window: with the two minima, the search's slots). A switch (a
        UAV turning back, say) can make a dip that its window's samples straddle unseen."""
        names = {"entry": ("t_turn", "t_brake"), "exit": ("t_exit",)}
        out = []
        for q, row in enumerate(structure.rows):
            for w, phase in enumerate(windows):
                lo, hi = sample_t[q, w, 0], sample_t[q, w, -1]
                inside = [getattr(motion, name)[i] for i in row if i >= 0 for name in names[phase]
                          if lo < getattr(motion, name)[i] < hi]
                out += [((q, w), max(inside))] if inside else []
        return out


def _vertex(t, f, step: float) -> float:
    """The least point of the parabola through three samples ``f`` (the middle one, at ``t``, the
    lowest) ``step`` apart: where a search starts. |r|² is a parabola in t where the pair flies
    straight, so that the first evaluation there usually ends the search."""
    curvature = f[0] - 2.0 * f[1] + f[2]
    return t + 0.5 * step * (f[0] - f[2]) / curvature if curvature > 0.0 else t
