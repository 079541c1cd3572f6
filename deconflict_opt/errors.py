"""The library's exceptions.

Bad input raises :class:`InvalidInputError` (a :class:`ValueError`) or
:class:`InvalidTypeError` (a :class:`TypeError`), always naming the field and
the offending value. Situations without a solution are *not* exceptions: they
are reported through :class:`deconflict_opt.status.Status`.
"""

from __future__ import annotations


class DeconflictError(Exception):
    """Base class of every exception raised on purpose by deconflict_opt."""


class InvalidInputError(DeconflictError, ValueError):
    """A value is outside its domain (NaN, negative distance, unknown name, ...)."""


class InvalidTypeError(DeconflictError, TypeError):
    """A value has the wrong type."""


class ModelFileError(InvalidInputError):
    """A vehicle model file is missing, malformed or unphysical."""
