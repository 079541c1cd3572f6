"""One encounter in the NLP's terms: parameters, bounds, course windows, passing sides, separation checks."""

from __future__ import annotations

import math

import numpy as np

from ..analytic.cone import SAME_MOTION_TOL, CollisionCone, same_motion
from ..analytic.cpa import below_separation, closest_approach_arrays, pairwise_closest_approach
from ..angles import FULL_CIRCLE, arcs_complement, arcs_intersection, wrap_pm180_deg
from ..encounter import Encounter
from ..errors import InvalidInputError
from ..options import Limits, Weights
from .choices import Side
from .dynamic.model import needs_dynamics
from .formulation import Parameters, Structure

RELATIVE_SPEED_FLOOR = 0.01
"""m/s: relative speed changes are taken relative to at least this (a hovering UAV has no scale)."""
STOP_TOL = SAME_MOTION_TOL
"""Speeds within this (relative) of a bound sit on it; course changes (rad) within it are zero."""


class Problem:
    """One encounter in the NLP's terms: parameters, bounds and per-pair cones."""

    def __init__(self, encounter: Encounter, weights: Weights, limits: Limits) -> None:
        self.encounter = encounter
        uavs = encounter.uavs
        self.names = [u.name for u in uavs]
        unknown = sorted(set(weights.responsibility) - set(self.names))
        if unknown:
            raise InvalidInputError(f"Weights.responsibility: no UAV named {unknown}")
        self.zones = encounter.zones
        self.structure = Structure(tuple(u.can_turn for u in uavs), tuple(u.can_change_speed for u in uavs),
                                   len(self.zones))
        self.course0 = np.radians([u.course_deg for u in uavs])
        self.speed0 = np.array([u.speed for u in uavs])
        r = np.array([weights.responsibility.get(n, 1.0) for n in self.names])
        scale = (np.full(len(uavs), weights.speed_scale) if weights.speed_scale
                 else np.maximum(self.speed0, RELATIVE_SPEED_FLOOR))
        self.course_weight = weights.course / r
        self.speed_weight = weights.speed / (r * scale ** 2)
        lo = np.array([max(u.vehicle.min_speed, limits.min_speed_factor * u.speed) for u in uavs])
        hi = np.array([min(u.vehicle.max_speed, limits.max_speed_factor * u.speed) for u in uavs])
        self.speed_bounds = tuple(zip(lo.tolist(), hi.tolist()))
        self.limits = limits
        # one relative-form Pair per constraint row: UAV pairs, then (UAV, zone) with the zone motionless
        self.row_zones = [None] * len(self.structure.pairs) + [z for z in self.zones for _ in uavs]
        """The keep-out zone of each constraint row (None for a pair of UAVs)."""
        self.pair_objects = [encounter.pair(a, b) for a, b in self.structure.pairs]
        self.pair_objects += [encounter.zone_pair(i, z) for z in self.zones for i in range(len(uavs))]
        self.row_names = [f"{self.names[a]}-{self.names[b]}" for a, b in self.structure.pairs]
        self.row_names += [f"{self.names[i]}-zone {z.name}" for z in self.zones for i in range(len(uavs))]
        self.cones = [None if p.separation_lost else CollisionCone.of(p) for p in self.pair_objects]
        self.speed_lo, self.speed_hi = lo, hi
        self.windows = [self._course_windows(i) if u.can_turn else [] for i, u in enumerate(uavs)]
        self.dynamic = needs_dynamics(encounter)
        # the weights' size, proportional to them, scales an NLP whose start costs nothing (time: dynamic only)
        used = (weights.course, weights.speed) + ((weights.time,) if self.dynamic else ())
        self.objective_unit = max(used) / float(r.min())

    def _course_windows(self, i: int) -> list[tuple[float, float]]:
        """Intervals of course change (rad) allowed to UAV i: within ±max change, outside hazard sectors.

        Worked out relative to the programme course, so the only cut of the θ line is the reverse
        course (θ = ±180°), where θ's own range ends anyway.
        """
        k0 = math.degrees(self.course0[i])
        span = self.limits.max_course_change_deg
        forbidden = [(lo - k0, hi - k0 + (360.0 if hi - lo >= 360.0 else 0.0))
                     for lo, hi in self.encounter.forbidden_courses(i)]
        if span >= 180.0 and not forbidden:
            return [(-math.pi, math.pi)]  # (what the arcs below give for the whole circle)
        reach = FULL_CIRCLE if span >= 180.0 else ((-span, span),)
        windows = []
        for lo, hi in arcs_intersection(reach, arcs_complement(forbidden)):
            if (lo, hi) == FULL_CIRCLE[0]:
                return [(-math.pi, math.pi)]
            start = float(wrap_pm180_deg(lo))
            end = start + (hi - lo) % 360.0
            pieces = [(start, end)] if end <= 180.0 else [(start, 180.0), (-180.0, end - 360.0)]
            windows += [(math.radians(a), math.radians(b)) for a, b in pieces if b > a]
        return windows

    def bounds_for(self, theta) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
        """Bounds of the decision vector with each turning UAV in the allowed window nearest ``theta``.

        The allowed courses are a union of windows (hazard sectors cut them): which window is a
        discrete choice, taken from the start like the passing sides.
        """
        lo, hi, chosen = [], [], []
        for i in range(len(self.windows)):
            if self.structure.turn[i]:
                a, b, j = self.window(i, theta[i])
                lo.append(a)
                hi.append(b)
                chosen.append(j)
        speed = list(self.structure.speed)
        return (np.concatenate([lo, self.speed_lo[speed]]), np.concatenate([hi, self.speed_hi[speed]]),
                tuple(chosen))

    def window(self, i: int, theta: float) -> tuple[float, float, int]:
        """UAV i's allowed course-change interval nearest ``theta`` (rad), and its index."""
        gaps = [0.0 if a <= theta <= b else min(abs(theta - a), abs(theta - b)) for a, b in self.windows[i]]
        j = gaps.index(min(gaps))  # (the first of the nearest, as argmin)
        return (*self.windows[i][j], j)

    def parameters(self, sides, objective_scale: float = 1.0) -> np.ndarray:
        gamma = np.array([c.gamma(s) for c, s in zip(self.cones, sides)])
        sign = np.array([Side(s).sign for s in sides])
        return Parameters(self.course0, self.speed0, self.course_weight, self.speed_weight, gamma, sign,
                          objective_scale).vector()

    def sides_at(self, theta, speed) -> tuple[Side, ...]:
        """Passing side of every pair at a motion: the cone boundary it is beyond (or nearest to)."""
        k = self.course0 + theta
        sides = []
        for (a, b), cone in zip(self.structure.rows, self.cones):
            kb, vb = (k[b], speed[b]) if b >= 0 else (0.0, 0.0)
            m1, m2 = (cone.margin(s, k[a], speed[a], kb, vb) for s in (1, 2))
            sides.append(Side.FIRST if m1 <= m2 else Side.SECOND)
        return tuple(sides)

    def snapped(self, theta, speed):
        """Courses (rad) and speeds with near-identical motions made identical, and limits exact.

        A speed within rounding of its bound is put on it and a course change within rounding of
        zero is zero. A pair whose optimum is zero relative velocity (equal speeds, courses matched) is safe only
        exactly there; an ulp apart, its relative course is anything. Copying one UAV's motion to
        the other restores the exact point the solver converged to.
        """
        theta = np.where(np.abs(theta) <= STOP_TOL, 0.0, theta)  # "no turn" exactly
        v = np.array(speed, dtype=float)
        for bound in (self.speed_lo, self.speed_hi):  # a stop (V = 0) must be exact for the CPA check
            v = np.where(np.abs(v - bound) <= STOP_TOL * np.maximum(1.0, bound), bound, v)
        k = self.course0 + theta
        for a, b in self.structure.pairs:
            if same_motion(k[a], v[a], k[b], v[b]):
                k[b], v[b] = k[a], v[a]
        return k, v

    def worst_pair(self) -> int:
        """Index (in the structure's pair order) of the pair with the smallest closest approach now."""
        d, _ = self.separations(self.course0, self.speed0)
        return int(np.argmin([d[a, b] for a, b in self.structure.pairs]))

    def separated(self, k, speed) -> bool:
        """Every pair keeps d_min and every UAV its distance from every zone, at courses ``k`` (rad) and
        speeds, by the closest-approach formula."""
        ratios = self.clearance_ratios(k, speed)
        return not below_separation(ratios, 1.0).any()

    def clearance_ratios(self, k, speed) -> np.ndarray:
        """Closest approach of every constraint row over its required distance (d_min or zone radius)."""
        d, _ = self.separations(k, speed)
        ratios = [d[a, b] / self.encounter.d_min for a, b in self.structure.pairs]
        if self.zones:
            zd, _ = self.zone_clearances(k, speed)
            ratios += [zd[i, j] / z.radius for j, z in enumerate(self.zones) for i in range(len(self.names))]
        return np.array(ratios)

    def zone_clearances(self, k, speed):
        """Closest approach of each UAV (rows) to each zone centre (columns), and when."""
        x = np.array([u.x for u in self.encounter.uavs])[:, None]
        y = np.array([u.y for u in self.encounter.uavs])[:, None]
        cx = np.array([z.x for z in self.zones])[None, :]
        cy = np.array([z.y for z in self.zones])[None, :]
        vx, vy = (speed * np.sin(k))[:, None], (speed * np.cos(k))[:, None]
        return closest_approach_arrays(cx - x, cy - y, -vx, -vy)  # broadcast to (UAV, zone)

    def separations(self, k, speed) -> np.ndarray:
        """Closest approach of every pair at courses ``k`` (rad) and speeds (the CPA formula, not the cones)."""
        x = np.array([u.x for u in self.encounter.uavs])
        y = np.array([u.y for u in self.encounter.uavs])
        d, t = pairwise_closest_approach(x, y, speed * np.sin(k), speed * np.cos(k))
        return d, t


