"""Closest point of approach on straight lines, and the situational-disturbance matrix.

With ``r = p2 - p1`` and ``u = v2 - v1``: ``t_cpa = max(0, -r·u / |u|²)`` and
``D_min = |r + u t_cpa|``. Zero relative velocity (UAVs in trail at the same
velocity) is guarded explicitly: the distance then stays ``|r|`` for ever.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from ..encounter import Encounter, Pair
from ..errors import InvalidInputError

CHUNK = 8192
"""Pairs per block in the array kernels: keeps the temporaries in cache (about 3x faster)."""
SEPARATION_RTOL = 1e-9
"""A pair whose closest approach is within this relative error below ``d_min`` counts as separated:
nearest safe manoeuvres lie exactly on ``D_min = d_min``, and rounding must not flag them."""


def below_separation(distance, d_min):
    """``D_min < d_min`` beyond rounding (the library's one test of a situational disturbance)."""
    return np.asarray(distance) < np.asarray(d_min) * (1.0 - SEPARATION_RTOL)


@dataclass(frozen=True)
class ClosestApproach:
    """Closest approach of a pair on its current straight lines.

    Attributes
    ----------
    distance : float
        ``D_min`` in m.
    time : float
        ``t_cpa`` in s from now (0 when the UAVs are not approaching).
    approaching : bool
        Whether the distance is decreasing now.
    """

    distance: float
    time: float
    approaching: bool


def _cpa_block(rx, ry, ux, uy, out_d, out_t) -> None:
    """One cache-sized block, in place. Zero relative velocity is guarded exactly: where
    ``|u|² = 0`` the division is skipped and ``-r·u = 0`` stands as ``t_cpa``."""
    t = ux * ux
    t += uy * uy
    ru = rx * ux
    ru += ry * uy
    np.negative(ru, out=ru)
    np.divide(ru, t, out=ru, where=t > 0.0)
    np.maximum(ru, 0.0, out=t)
    dx = ux * t
    dx += rx
    dy = uy * t
    dy += ry
    dx *= dx
    dy *= dy
    dx += dy
    np.sqrt(dx, out=out_d)
    out_t[...] = t


def closest_approach_arrays(rx: ArrayLike, ry: ArrayLike, ux: ArrayLike, uy: ArrayLike):
    """Vectorised closest approach for many pairs given in Cartesian form.

    Parameters
    ----------
    rx, ry : array_like
        Position of the second UAV relative to the first, m.
    ux, uy : array_like
        Velocity of the second relative to the first, m/s.

    Returns
    -------
    distance, time : ndarray
        ``D_min`` (m) and ``t_cpa`` (s), broadcast shape of the inputs.
    """
    arrays = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (rx, ry, ux, uy)))
    shape = arrays[0].shape
    flat = [np.ascontiguousarray(a).reshape(-1) for a in arrays]
    n = flat[0].size
    distance, time = np.empty(n), np.empty(n)
    for s in range(0, n, CHUNK):
        e = min(n, s + CHUNK)
        _cpa_block(*(a[s:e] for a in flat), distance[s:e], time[s:e])
    return distance.reshape(shape), time.reshape(shape)


def relative_states(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2):
    """``(rx, ry, ux, uy)`` of pairs given in the paper's relative form (arrays broadcast)."""
    a, k1, k2 = (np.radians(np.asarray(x, dtype=float)) for x in (bearing_deg, course1_deg, course2_deg))
    d, v1, v2 = (np.asarray(x, dtype=float) for x in (distance, speed1, speed2))
    return (d * np.sin(a), d * np.cos(a),
            v2 * np.sin(k2) - v1 * np.sin(k1), v2 * np.cos(k2) - v1 * np.cos(k1))


def closest_approach(pair: Pair) -> ClosestApproach:
    """Closest approach of a pair flying straight on.

    Examples
    --------
    The paper's Figure 7 situation (α = 90°, D = 3 mi, 15 and 20 kn on 45° and 315°):

    >>> from deconflict_opt import Pair, NMI, KNOT
    >>> cpa = closest_approach(Pair(90, 3 * NMI, 45, 15 * KNOT, 315, 20 * KNOT, NMI))
    >>> round(cpa.distance / NMI, 3)
    0.424
    """
    rx, ry, ux, uy = pair.relative_state()
    d, t = closest_approach_arrays(rx, ry, ux, uy)
    return ClosestApproach(float(d), float(t), bool(rx * ux + ry * uy < 0.0))


def closest_approach_many(bearing_deg, distance, course1_deg, speed1, course2_deg, speed2):
    """Closest approach of many pairs in relative form; returns ``(distance, time)`` arrays."""
    return closest_approach_arrays(*relative_states(bearing_deg, distance, course1_deg, speed1,
                                                    course2_deg, speed2))


@dataclass(frozen=True)
class DisturbanceMatrix:
    """Pairwise situational disturbance of N UAVs (symmetric N×N arrays).

    Attributes
    ----------
    names : tuple of str
        Row/column labels.
    distance : ndarray
        ``D_min`` for each pair (diagonal: ``inf``).
    time : ndarray
        ``t_cpa`` for each pair (diagonal: 0).
    d_min : float
        The permitted distance used.

    ``dangerous`` and ``level`` are derived on first access (N² work each).
    """

    names: tuple[str, ...]
    distance: np.ndarray
    time: np.ndarray
    d_min: float

    @cached_property
    def dangerous(self) -> np.ndarray:
        """``D_min < d_min`` beyond rounding (:data:`SEPARATION_RTOL`): a situational disturbance."""
        return below_separation(self.distance, self.d_min)

    @cached_property
    def level(self) -> np.ndarray:
        """Disturbance level ``max(0, 1 - D_min / d_min)``: 0 without danger, 1 on a collision course."""
        level = np.divide(self.distance, -self.d_min)  # in place: N² temporaries cost as much as the kernel
        level += 1.0
        return np.maximum(level, 0.0, out=level)

    def conflicts(self) -> list[tuple[str, str, float, float]]:
        """Dangerous pairs ``(name_i, name_j, D_min, t_cpa)``, most dangerous first."""
        i, j = np.nonzero(np.triu(self.dangerous, 1))
        order = np.lexsort((self.time[i, j], self.distance[i, j]))
        return [(self.names[i[k]], self.names[j[k]], float(self.distance[i[k], j[k]]),
                 float(self.time[i[k], j[k]])) for k in order]


def pairwise_closest_approach(x: ArrayLike, y: ArrayLike, vx: ArrayLike, vy: ArrayLike,
                              out: tuple[np.ndarray, np.ndarray] | None = None):
    """All-pairs closest approach of N UAVs (state-based detection, vectorised by row blocks).

    Pass ``out=(distance, time)`` (two float N×N arrays) to reuse buffers when detection runs
    repeatedly: first touching fresh 2×N² memory costs a quarter of the time at N = 3000.

    Each unordered pair is computed once (row blocks of the upper triangle), then mirrored
    tile by tile (a whole-matrix transposed copy is cache-hostile and costs as much as the kernel).
    Returns ``(distance, time)`` as N×N arrays; the diagonal holds ``inf`` and 0.
    """
    x, y, vx, vy = (np.asarray(a, dtype=float).reshape(-1) for a in (x, y, vx, vy))
    n = x.size
    if out is None:
        distance, time = np.empty((n, n)), np.empty((n, n))
    else:
        distance, time = out
        for name, a in zip(("distance", "time"), out):
            if not (isinstance(a, np.ndarray) and a.shape == (n, n) and a.dtype == float):
                raise InvalidInputError(f"out {name} must be a float array of shape {(n, n)}, got {a!r:.60}")
    if n * n <= CHUNK:
        # a few UAVs: the whole square in one block, without the triangle's bookkeeping; the same
        # numbers, as the kernel's results are even in (r, u) exactly
        _cpa_block(x - x[:, None], y - y[:, None], vx - vx[:, None], vy - vy[:, None], distance, time)
    else:
        s = 0
        while s < n:
            e = min(n, s + max(1, CHUNK // max(1, n - s)))
            cols = slice(s, n)
            block = (x[cols] - x[s:e, None], y[cols] - y[s:e, None], vx[cols] - vx[s:e, None],
                     vy[cols] - vy[s:e, None])
            _cpa_block(*block, distance[s:e, cols], time[s:e, cols])
            s = e
        for a in (distance, time):
            _mirror_upper(a)
    np.fill_diagonal(distance, np.inf)
    np.fill_diagonal(time, 0.0)
    return distance, time


def _mirror_upper(a: np.ndarray, tile: int = 128) -> None:
    """Copy the upper triangle onto the lower one, in cache-sized tiles."""
    n = a.shape[0]
    for i in range(0, n, tile):
        diag = a[i:i + tile, i:i + tile]
        diag[...] = np.triu(diag) + np.triu(diag, 1).T
        for j in range(i + tile, n, tile):
            a[j:j + tile, i:i + tile] = a[i:i + tile, j:j + tile].T


def disturbance_matrix(encounter: Encounter) -> DisturbanceMatrix:
    """Situational-disturbance matrix of an encounter (who is dangerous to whom, how much, when)."""
    distance, time = pairwise_closest_approach(*encounter.states())
    return DisturbanceMatrix(tuple(u.name for u in encounter.uavs), distance, time, encounter.d_min)
