"""The discrete choices the search enumerates: a passing side per constraint row, a turn direction per
UAV that may turn, a speed law per UAV that may change speed (:class:`~deconflict_opt.dynamics.SpeedLaw`,
which the motion model defines)."""

from __future__ import annotations

from enum import IntEnum

from ..dynamics import SpeedLaw

__all__ = ["Side", "SpeedLaw", "TurnDirection"]


class Side(IntEnum):
    """The side of a pair's (or a UAV and zone's) collision cone its relative motion passes on: the
    cone's boundaries as the analytic method numbers them (``side=1`` or ``2`` of :mod:`..analytic`)."""

    FIRST = 1
    SECOND = 2

    @property
    def other(self) -> Side:
        return Side.SECOND if self is Side.FIRST else Side.FIRST

    @property
    def sign(self) -> float:
        """+1 for the first side, -1 for the second: the sign the NLPs' cone constraints take."""
        return 1.0 if self is Side.FIRST else -1.0

    def __repr__(self) -> str:  # (a tuple of sides reads (1, 2) in labels and reports, as the analytic method's)
        return str(self.value)


class TurnDirection(IntEnum):
    """Which way a UAV turns: the sign of its course change (clockwise, to the right, is positive)."""

    LEFT = -1
    RIGHT = 1

    @classmethod
    def of(cls, theta: float) -> TurnDirection:
        """The direction of a course change (rad): left below 0, right from 0 (a start at no turn is
        right; -1e-300, "left, barely", picks left)."""
        return cls.LEFT if theta < 0.0 else cls.RIGHT

    @property
    def label(self) -> str:
        return self.name.lower()
