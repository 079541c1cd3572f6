"""One vocabulary of outcomes for every method, analytic or numerical."""

from __future__ import annotations

from enum import Enum


class Status(str, Enum):
    """Outcome of an analysis or a resolution.

    The string values are stable and are what the CLI and JSON output print.
    """

    OPTIMAL = "optimal"
    """A manoeuvre was found and it is the global optimum of its kind."""
    NO_CONFLICT = "no_conflict"
    """The closest approach already respects the permitted distance: nothing to do."""
    LOSS_OF_SEPARATION = "loss_of_separation"
    """The UAVs are already closer than the permitted distance at t = 0."""
    NO_MANOEUVRE = "no_manoeuvre"
    """No manoeuvre of the requested kind can restore the separation (the reason says why)."""
    INFEASIBLE = "infeasible"
    """Limits or hazards leave no separation-keeping manoeuvre."""
    ITERATION_LIMIT = "iteration_limit"
    NUMERICAL_ERROR = "numerical_error"
    TIME_LIMIT = "time_limit"
    """The solve's time limit cut the search short: the manoeuvre is the best found so far, checked but not
    proven the cheapest (none when no answer was found yet)."""
    INTERRUPTED = "interrupted"
    """A request to stop (Ctrl-C in the CLI) cut the search short: as :attr:`TIME_LIMIT`."""

    @property
    def solved(self) -> bool:
        """True when the result carries a usable manoeuvre (or none is needed)."""
        return self in (Status.OPTIMAL, Status.NO_CONFLICT)
