"""Solver back-ends of the optimiser: one module each, one result type and status vocabulary for all."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...status import Status


@dataclass(frozen=True)
class BackendResult:
    """What a back-end returns for one NLP solve.

    Attributes
    ----------
    x : ndarray
        Decision vector found.
    objective : float
    status : Status
        Translated from the back-end's own codes.
    reason : str
        The back-end's own words (its return status).
    iterations : int
    solve_time : float
        Seconds of this solve.
    lam_g, lam_x : ndarray
        Multipliers of the constraints and of the bounds (for warm starts).
    hessian : ndarray or None
        The SQP method's last Hessian of the Lagrangian (for its warm starts); None from the others.
    """

    x: np.ndarray
    objective: float
    status: Status
    reason: str
    iterations: int
    solve_time: float
    lam_g: np.ndarray
    lam_x: np.ndarray
    hessian: np.ndarray | None = None
