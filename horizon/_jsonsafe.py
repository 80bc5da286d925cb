"""One conversion of nested results (dicts, sequences, NumPy values, paths) to what
:func:`json.dumps` accepts; used for the ``info`` and provenance attributes that
results and stores write."""

from __future__ import annotations

import os
from typing import Any

import numpy as np


def json_safe(value: Any) -> Any:
    """``value`` with dicts (string keys), lists/tuples (as lists), arrays (as nested
    lists), NumPy scalars (as Python scalars) and paths (as strings) converted, at any
    depth; anything else unchanged."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, os.PathLike):
        return os.fspath(value)
    return value
