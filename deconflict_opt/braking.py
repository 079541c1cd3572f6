"""Braking laws: speed and distance during a deceleration (docs/design.md, braking laws; the paper's eq. 54-59).

The drag is quadratic, ``mu * V**2``; active braking adds reverse thrust
``mu * v_p**2``. With ``k = mu / mass``:

- active: ``dV/dt = -k (V**2 + v_p**2)``, so
  ``V(t) = v_p tan(atan(V0/v_p) - k v_p t)``;
- passive: ``dV/dt = -k V**2``, so ``V(t) = V0 / (1 + k V0 t)``; it never
  reaches zero speed.

A :class:`BrakingProfile` is the whole motion along the track: flight at ``v0``
before the onset (``t <= 0``), the transient, then flight at ``v_target`` after
``duration``. Speed is continuous and position continuously differentiable.

The closed forms are rewritten so that no step cancels: differences of
``atan`` and ``log`` become one ``atan`` / ``log1p`` of the difference, and the
active position ``(1/k) ln(cos(θ0 - φ) / cos θ0)``, ``φ = k v_p t``, becomes
``(1/k) log1p(sin φ (V0/v_p - tan(φ/2)))``, accurate to rounding for small
``t`` where the paper's form loses every digit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from numpy.typing import ArrayLike

from . import _checks
from .errors import InvalidInputError, InvalidTypeError
from .vehicle import Braking

__all__ = ["BrakingMode", "BrakingProfile", "active", "passive", "profile"]


class BrakingMode(str, Enum):
    """How a UAV brakes."""

    ACTIVE = "active"
    """Drag plus reverse thrust: reaches any speed, zero included, in finite time."""
    PASSIVE = "passive"
    """Drag only: approaches zero speed but never reaches it."""


@dataclass(frozen=True)
class BrakingProfile:
    """Speed and distance along the track of a UAV braking from ``v0`` to ``v_target``.

    Times are in s from the braking onset, speeds in m/s, distances in m.
    Prefer the constructors :func:`active`, :func:`passive` and :func:`profile`.

    Attributes
    ----------
    mode : BrakingMode
        Active (reverse thrust) or passive (drag only) braking; the strings
        ``"active"`` / ``"passive"`` are accepted and converted.
    v0 : float
        Speed at the onset, >= 0.
    v_target : float
        Speed at the end of the transient, ``0 <= v_target <= v0``; > 0 when passive
        unless equal to ``v0``.
    mass : float
        Vehicle mass in kg, > 0.
    mu : float
        Quadratic drag coefficient in kg/m, > 0.
    v_p : float or None
        Reverse-thrust parameter in m/s, > 0, for active braking; ``None`` for passive.

    Raises
    ------
    InvalidInputError
        A value outside its domain (naming the field and the value).
    InvalidTypeError
        A value of the wrong type.
    """

    mode: BrakingMode
    v0: float
    v_target: float
    mass: float
    mu: float
    v_p: float | None

    def __post_init__(self) -> None:
        mode = _mode(self.mode)
        v0 = _checks.non_negative("v0", self.v0)
        v_target = _checks.non_negative("v_target", self.v_target)
        mass = _checks.positive("mass", self.mass)
        mu = _checks.positive("mu", self.mu)
        if mode is BrakingMode.ACTIVE:
            v_p = _checks.positive("v_p", self.v_p)
        elif self.v_p is not None:
            raise InvalidInputError(f"v_p must be None for passive braking, got {self.v_p!r}")
        else:
            v_p = None
        if v_target > v0:
            raise InvalidInputError(
                f"v_target ({v_target!r}) is above v0 ({v0!r}): braking cannot increase speed")
        if mode is BrakingMode.PASSIVE and v_target == 0.0 and v0 > 0.0:
            raise InvalidInputError(
                f"v_target must be > 0 for passive braking (drag alone never stops the UAV: "
                f"infinite time), got {self.v_target!r}")
        for name, value in (("mode", mode), ("v0", v0), ("v_target", v_target),
                            ("mass", mass), ("mu", mu), ("v_p", v_p)):
            object.__setattr__(self, name, value)

    @property
    def duration(self) -> float:
        """Length in s of the transient, from ``v0`` down to ``v_target``."""
        if self.v_target == self.v0:
            return 0.0
        k, v0, vy = self.mu / self.mass, self.v0, self.v_target
        if self.mode is BrakingMode.PASSIVE:
            return (v0 - vy) / (k * v0 * vy)  # (1/k)(1/vy - 1/v0)
        a = self.v_p
        return math.atan((v0 - vy) * a / (a * a + v0 * vy)) / (k * a)  # atan(v0/a) - atan(vy/a)

    @property
    def distance(self) -> float:
        """Distance in m travelled during the transient."""
        if self.v_target == self.v0:
            return 0.0
        k, v0, vy = self.mu / self.mass, self.v0, self.v_target
        if self.mode is BrakingMode.PASSIVE:
            return math.log1p((v0 - vy) / vy) / k  # (1/k) ln(v0/vy)
        a = self.v_p
        return math.log1p((v0 - vy) * (v0 + vy) / (vy * vy + a * a)) / (2.0 * k)

    def speed(self, t: ArrayLike) -> float | np.ndarray:
        """Speed in m/s at time ``t`` (s from the onset; scalar in, float out; array in, array out)."""
        t_arr = _times(t)
        tau = self.duration
        v = np.where(t_arr >= tau, self.v_target, self._transient(np.clip(t_arr, 0.0, tau))[0])
        return _scalar_or_array(v, t)

    def position(self, t: ArrayLike) -> float | np.ndarray:
        """Distance in m along the track from the onset point at time ``t`` (negative before it)."""
        t_arr = _times(t)
        tau = self.duration
        s = np.where(t_arr >= tau, self.distance, self._transient(np.clip(t_arr, 0.0, tau))[1])
        s = s + self.v0 * np.minimum(t_arr, 0.0) + self.v_target * np.maximum(t_arr - tau, 0.0)
        return _scalar_or_array(s, t)

    def _transient(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Speed and position by the braking law for ``0 <= t <= duration``."""
        k, v0 = self.mu / self.mass, self.v0
        if self.mode is BrakingMode.PASSIVE:
            x = k * v0 * t
            return v0 / (1.0 + x), np.log1p(x) / k
        r, phi = v0 / self.v_p, k * self.v_p * t  # phi <= atan(r) < pi/2 on the transient
        tan_phi = np.tan(phi)
        speed = self.v_p * (r - tan_phi) / (1.0 + r * tan_phi)  # v_p tan(atan r - phi)
        return speed, np.log1p(np.sin(phi) * (r - np.tan(0.5 * phi))) / k


def active(v0: float, v_target: float, mass: float, mu: float, v_p: float) -> BrakingProfile:
    """Active braking (drag plus reverse thrust ``mu * v_p**2``) from ``v0`` to ``v_target``.

    Parameters
    ----------
    v0, v_target : float
        Initial and final speed in m/s, ``0 <= v_target <= v0``.
    mass : float
        Mass in kg.
    mu : float
        Quadratic drag coefficient in kg/m.
    v_p : float
        Reverse-thrust parameter in m/s.

    Returns
    -------
    BrakingProfile
    """
    return BrakingProfile(BrakingMode.ACTIVE, v0, v_target, mass, mu, v_p)


def passive(v0: float, v_target: float, mass: float, mu: float) -> BrakingProfile:
    """Passive braking (drag only) from ``v0`` to ``v_target``.

    Parameters
    ----------
    v0, v_target : float
        Initial and final speed in m/s, ``0 < v_target <= v0`` (or both 0).
    mass : float
        Mass in kg.
    mu : float
        Quadratic drag coefficient in kg/m.

    Returns
    -------
    BrakingProfile
    """
    return BrakingProfile(BrakingMode.PASSIVE, v0, v_target, mass, mu, None)


def profile(v0: float, v_target: float, braking: Braking,
            mode: BrakingMode | str) -> BrakingProfile:
    """Braking of a vehicle with parameters ``braking`` from ``v0`` to ``v_target``.

    Parameters
    ----------
    v0, v_target : float
        Initial and final speed in m/s.
    braking : Braking
        The vehicle's braking parameters (mass, drag, reverse thrust).
    mode : BrakingMode or {"active", "passive"}
        Passive braking ignores ``braking.v_p``.

    Returns
    -------
    BrakingProfile
    """
    if not isinstance(braking, Braking):
        raise InvalidTypeError(f"braking must be a Braking, got {braking!r} ({type(braking).__name__})")
    mode = _mode(mode)
    v_p = braking.v_p if mode is BrakingMode.ACTIVE else None
    return BrakingProfile(mode, v0, v_target, braking.mass, braking.mu, v_p)


def _mode(value: object) -> BrakingMode:
    if isinstance(value, BrakingMode):
        return value
    if not isinstance(value, str):
        raise InvalidTypeError(f"mode must be a BrakingMode or a string, got {value!r} ({type(value).__name__})")
    try:
        return BrakingMode(value)
    except ValueError:
        raise InvalidInputError(
            f"mode must be one of {[m.value for m in BrakingMode]}, got {value!r}") from None


def _times(t: ArrayLike) -> np.ndarray:
    try:
        t_arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise InvalidTypeError(f"t must be real number(s), got {t!r}") from None
    if not np.all(np.isfinite(t_arr)):
        raise InvalidInputError(f"t must be finite, got {t!r}")
    return t_arr


def _scalar_or_array(x: np.ndarray, like: ArrayLike) -> float | np.ndarray:
    return float(x) if np.ndim(like) == 0 else x
