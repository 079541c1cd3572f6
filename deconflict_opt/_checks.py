"""Validation of inputs: every failure names the field and the value."""

from __future__ import annotations

import math
from numbers import Real

import numpy as np

from .errors import InvalidInputError, InvalidTypeError


def real(field: str, value: object) -> float:
    """Return ``value`` as a finite float or raise naming ``field``."""
    if type(value) is float:  # (the usual case, without the abstract-class check)
        x = value
    elif isinstance(value, bool) or not isinstance(value, Real):
        raise InvalidTypeError(f"{field} must be a real number, got {value!r} ({type(value).__name__})")
    else:
        x = float(value)
    if not math.isfinite(x):
        raise InvalidInputError(f"{field} must be finite, got {value!r}")
    return x


def non_negative(field: str, value: object) -> float:
    x = real(field, value)
    if x < 0.0:
        raise InvalidInputError(f"{field} must be >= 0, got {value!r}")
    return x


def positive(field: str, value: object) -> float:
    x = real(field, value)
    if x <= 0.0:
        raise InvalidInputError(f"{field} must be > 0, got {value!r}")
    return x


def positive_or_inf(field: str, value: object) -> float:
    """A positive limit where ``inf`` means 'unlimited' (an ideal vehicle)."""
    if isinstance(value, Real) and not isinstance(value, bool) and float(value) == math.inf:
        return math.inf
    return positive(field, value)


def boolean(field: str, value: object) -> bool:
    """A bool (numpy's bool too); integers and strings are refused."""
    if not isinstance(value, (bool, np.bool_)):
        raise InvalidTypeError(f"{field} must be a bool, got {value!r}")
    return bool(value)


def text(field: str, value: object) -> str:
    if not isinstance(value, str) or not value:
        raise InvalidTypeError(f"{field} must be a non-empty string, got {value!r}")
    return value
