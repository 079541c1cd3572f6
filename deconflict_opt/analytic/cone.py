"""The collision cone: the one geometric fact the whole analytic method rests on.

A pair is dangerous when the relative velocity ``w = v1 - v2`` (the motion of
UAV 1 seen from UAV 2) points into the open cone of half-angle
``β = arcsin(d_min / D)`` around the bearing ``α`` from UAV 1 to UAV 2, i.e.
when the relative course ``K_ot`` lies strictly between the paper's boundary
directions ``γ^(1) = α - β`` and ``γ^(2) = α + β`` (eq. 21-23).

The cone is the intersection of two half-planes, so with the *margins*

    m_j = s_j [V1 sin(K1 - γ_j) - V2 sin(K2 - γ_j)],   s_1 = +1, s_2 = -1,

a situation is dangerous exactly when ``m_1 > 0`` and ``m_2 > 0``, and it is
safe "on side j" when ``m_j <= 0``. ``m_j = 0`` is the paper's boundary
equation (9)/(27) *with* the approach condition built in: no choice of arcsin
branch is needed (that choice is wrong in the paper for ``V2 > V1``), and zero
relative velocity (``m_1 = m_2 = 0``) is correctly safe. Each margin is linear
in each speed and a sinusoid in each course, which makes bands and the
speed manoeuvre exact in closed form.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..angles import wrap_pi
from ..encounter import Pair
from ..errors import InvalidInputError

SAME_MOTION_TOL = 1e-9
"""Courses (rad) and speeds (relative) this close are the same motion: see :func:`same_motion`."""
SIDES = (1, 2)
"""Boundary labels, as the paper's superscripts: side 1 is ``K_ot = α - β``, side 2 ``K_ot = α + β``."""
SIGN = {1: 1.0, 2: -1.0}


@dataclass(frozen=True)
class CollisionCone:
    """Cone of dangerous relative courses of a pair (angles in radians).

    Only defined while ``distance > d_min``; use :attr:`Pair.separation_lost` first.
    """

    alpha: float
    beta: float

    @classmethod
    def of(cls, pair: Pair) -> CollisionCone:
        if pair.separation_lost:
            raise InvalidInputError(f"collision cone undefined: distance {pair.distance!r} m <= d_min {pair.d_min!r} m (separation already lost)")
        return cls(np.radians(pair.bearing_deg), float(np.arcsin(pair.d_min / pair.distance)))

    def gamma(self, side: int) -> float:
        """Boundary relative course ``γ^(side)`` in radians."""
        return self.alpha - self.beta if side == 1 else self.alpha + self.beta

    def margin(self, side: int, k1, v1, k2, v2):
        """``m_side`` (m/s): positive on the dangerous side of that boundary (radians in, broadcasting)."""
        g = self.gamma(side)
        return SIGN[side] * (v1 * np.sin(np.subtract(k1, g)) - v2 * np.sin(np.subtract(k2, g)))

    def dangerous(self, k1, v1, k2, v2):
        """Strictly inside the cone: ``D_min < d_min`` while approaching."""
        return (self.margin(1, k1, v1, k2, v2) > 0.0) & (self.margin(2, k1, v1, k2, v2) > 0.0)


def same_motion(k1, v1, k2, v2):
    """Whether two motions (courses in rad, speeds) coincide to rounding.

    At zero relative velocity a pair is safe only *exactly*: an ulp apart its relative course is
    anything. Optima found there must be returned as exactly equal motions; this says when.
    """
    return (np.abs(wrap_pi(np.subtract(k1, k2))) <= SAME_MOTION_TOL) & (np.abs(np.subtract(v1, v2)) <= SAME_MOTION_TOL * np.add(v1, v2))
