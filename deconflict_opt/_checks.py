"""Validation of inputs: every failure names the field and the value."""

from __future__ import annotations

import math
import os
import sys
import tempfile
from collections.abc import Mapping, Sequence
from numbers import Real
from pathlib import Path

import numpy as np

from .errors import InvalidInputError, InvalidTypeError


def shown(value: object) -> str:
    """``repr(value)``, except an integer too long to print usefully (or at all: Python refuses to turn
    one of over 4300 digits into text), which is shown by its order of magnitude."""
    if isinstance(value, int) and not isinstance(value, bool) and abs(value) >= 10 ** 30:
        exponent = math.log10(abs(value))  # (exact for any int: no float conversion)
        mantissa = 10.0 ** (exponent - math.floor(exponent))
        return f"{'-' if value < 0 else ''}{mantissa:.6g}e+{math.floor(exponent)} (an int)"
    return repr(value)


def real(field: str, value: object) -> float:
    """Return ``value`` as a finite float or raise naming ``field``."""
    if type(value) is float:  # (the usual case, without the abstract-class check)
        x = value
    elif isinstance(value, bool) or not isinstance(value, Real):
        raise InvalidTypeError(f"{field} must be a real number, got {value!r} ({type(value).__name__})")
    else:
        try:
            x = float(value)
        except OverflowError:  # an int (or Fraction) beyond the largest float
            raise InvalidInputError(f"{field} must be finite (within ±{sys.float_info.max:.6g}), "
                                    f"got {shown(value)}") from None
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
    # (compared, not converted: an int beyond the floats is refused by ``positive``, naming the field)
    if isinstance(value, Real) and not isinstance(value, bool) and value == math.inf:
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


def motions(field: str, value: object, names: Sequence[str]) -> dict[str, tuple[float, float]]:
    """A mapping of UAV name to ``(course_deg, speed)``, checked: known names, finite courses and
    speeds, speeds >= 0; returned with the numbers as floats."""
    if not isinstance(value, Mapping):
        raise InvalidTypeError(f"{field} must be a mapping of UAV name to (course_deg, speed), got {value!r}")
    checked = {}
    for name, motion in value.items():
        if not isinstance(name, str) or name not in names:
            raise InvalidInputError(f"{field}: no UAV named {name!r}; have {list(names)}")
        where = f"{field}[{name!r}]"
        if (isinstance(motion, (str, bytes)) or not isinstance(motion, (Sequence, np.ndarray))
                or getattr(motion, "ndim", 1) != 1 or len(motion) != 2):
            raise InvalidTypeError(f"{where} must be a pair (course_deg, speed), got {motion!r}")
        checked[name] = (real(f"{where}: course_deg", motion[0]), non_negative(f"{where}: speed", motion[1]))
    return checked


def writable_folder(field: str, folder: object) -> Path:
    """``folder`` as a :class:`~pathlib.Path` to a folder that exists (made now, with its parents) and takes
    a new file: proved by writing one, as permissions alone do not tell (``/proc`` refuses root too)."""
    if not isinstance(folder, (str, os.PathLike)):
        raise InvalidTypeError(f"{field} must be a str or path, got {folder!r}")
    path = Path(folder)
    if path.exists() and not path.is_dir():
        raise InvalidInputError(f"{field}: {str(path)!r} is a file, not a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=path, prefix=".write-test-"):
            pass
    except OSError as exc:
        raise InvalidInputError(f"{field}: cannot write in the folder {str(path)!r}: {exc.strerror or exc}") from None
    return path
