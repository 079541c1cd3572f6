"""What bounds a solve besides its own search: a time limit, a request to stop, and its progress.

A solve's search asks its :class:`Budget` before each NLP solve whether it may go on, and tells it
after each one what it has so far. When the budget ends the search (the time limit passed, or
``should_stop`` said so: the CLI's Ctrl-C), the solve returns the best answer found so far with the
status that says why it was cut short (:attr:`.Status.TIME_LIMIT`, :attr:`.Status.INTERRUPTED`). An
NLP solve already running is finished first: the limit is checked between solves.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from . import _checks
from .errors import InvalidTypeError
from .status import Status


@dataclass(frozen=True)
class Progress:
    """A solve's search so far, as its ``progress`` callback is told after each NLP solve.

    Attributes
    ----------
    solves : int
        NLP solves done (each discrete choice and start tried).
    best_objective : float or None
        The cheapest checked answer so far (None: none yet).
    elapsed : float
        Seconds since the solve began.
    last : str
        The label of the last solve (what was tried).
    """

    solves: int
    best_objective: float | None
    elapsed: float
    last: str


class Budget:
    """The bounds of one solve (see the module's docstring).

    Parameters
    ----------
    time_limit : float, optional
        Seconds after which no further NLP solve starts (None: no limit).
    should_stop : callable, optional
        ``() -> bool``, asked before each NLP solve; True ends the search as interrupted.
    progress : callable, optional
        ``(Progress) -> None``, told after each NLP solve.
    """

    def __init__(self, time_limit: float | None = None, should_stop: Callable[[], bool] | None = None,
                 progress: Callable[[Progress], None] | None = None) -> None:
        for name, value in (("should_stop", should_stop), ("progress", progress)):
            if value is not None and not callable(value):
                raise InvalidTypeError(f"{name} must be callable, got {_checks.shown(value)}")
        limit = math.inf if time_limit is None else _checks.positive_or_inf("time_limit", time_limit)
        self.time_limit, self.should_stop, self.progress = limit, should_stop, progress
        self.start = time.perf_counter()
        self.stopped: Status | None = None
        """Why the search was cut short (None: it was not)."""

    def exhausted(self) -> bool:
        """Whether the search must stop now (and, the first time, why: :attr:`stopped`)."""
        if self.stopped is None:
            if self.should_stop is not None and self.should_stop():
                self.stopped = Status.INTERRUPTED
            elif time.perf_counter() - self.start >= self.time_limit:
                self.stopped = Status.TIME_LIMIT
        return self.stopped is not None

    def report(self, solves: int, best_objective: float | None, last: str) -> None:
        """Tell the progress callback (if any) where the search is."""
        if self.progress is not None:
            self.progress(Progress(solves, best_objective, time.perf_counter() - self.start, last))

    def reason(self, solves: int) -> str:
        """Why the search was cut short, in words (for the Resolution's reason)."""
        why = (f"the time limit of {self.time_limit:g} s" if self.stopped is Status.TIME_LIMIT
               else "a request to stop")
        return (f"cut short by {why} after {solves} NLP solves "
                f"({time.perf_counter() - self.start:.3g} s): the best answer found so far, not proven the cheapest")
