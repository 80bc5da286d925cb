"""Exceptions and warnings raised by horizon.

One root, :class:`HorizonError`; every subclass also inherits the builtin a caller
would expect (``ValueError`` for bad arguments, ``OSError`` for bad files), so code
written against the builtins keeps working.
"""

from __future__ import annotations

__all__ = [
    "DataError",
    "HorizonError",
    "HorizonIOError",
    "HorizonWarning",
    "ParameterError",
    "SeedError",
]


class HorizonError(Exception):
    """Base class of every error raised by horizon."""


class HorizonIOError(HorizonError, OSError):
    """A file is missing, unreadable, corrupt, truncated or cannot be written."""


class ParameterError(HorizonError, ValueError):
    """A tracing parameter is out of its allowed range or of the wrong type."""


class SeedError(HorizonError, ValueError):
    """A seed point is outside the data, on invalid data, or badly specified."""


class DataError(HorizonError, ValueError):
    """Input data has the wrong shape, type or content (e.g. all NaN, constant)."""


class HorizonWarning(UserWarning):
    """Something suspicious that does not stop the work (e.g. Ω = 0 has no gradient)."""
