"""Input handling shared by the tracers: DataArray or array, the along axis, coordinates
and seeds in coordinates or indices, masks and sizes.

Moved out of :mod:`horizon.trace`, which re-imports every name (:mod:`horizon.track`,
:mod:`horizon.surface` and :mod:`horizon.multi` import them there).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .. import _names
from ..errors import DataError, ParameterError, SeedError

_VERTICAL = (_names.TWT, _names.DEPTH, _names.SAMPLES, "time", "z")



# ----------------------------------------------------------------------------------
# input handling
# ----------------------------------------------------------------------------------
def _is_dataarray(obj: Any) -> bool:
    return type(obj).__name__ == "DataArray" and hasattr(obj, "dims")


def _along_axis_of(da, axis) -> int:
    dims = list(da.dims)
    if axis is None:
        vertical = [d for d in dims if d in _VERTICAL]
        if len(vertical) == 1:
            return 1 - dims.index(vertical[0])
        return 1
    if isinstance(axis, str):
        if axis not in dims:
            raise ParameterError(f"axis={axis!r} is not a dimension of the data; dims are {dims}")
        return dims.index(axis)
    return _check_axis(axis, 2)


def _check_axis(axis: Any, ndim: int) -> int:
    if isinstance(axis, bool) or not isinstance(axis, (int, np.integer)):
        raise ParameterError(f"axis={axis!r} is invalid: expected 0 or 1 (or a dimension name)")
    ax = int(axis)
    if ax < 0:
        ax += ndim
    if ax not in (0, 1):
        raise ParameterError(f"axis={axis!r} is invalid: expected 0 or 1 for a 2-D array")
    return ax


def _check_coord(coord: np.ndarray, dim: str) -> None:
    """A numeric dimension coordinate must be finite and strictly monotonic: a twt
    axis built from a sample rate of 0, a negative or a NaN one is refused here."""
    c = np.asarray(coord)
    if c.size < 2 or not np.issubdtype(c.dtype, np.number):
        return
    c = c.astype(float)
    if not np.all(np.isfinite(c)):
        raise DataError(f"the {dim} coordinate has NaN or infinite values: the axis (e.g. "
                        "a twt built from a NaN sample rate) must be finite")
    d = np.diff(c)
    if not (np.all(d > 0) or np.all(d < 0)):
        raise DataError(f"the {dim} coordinate is not strictly increasing or decreasing "
                        f"(runs {c[0]:g}, {c[1]:g}, ... {c[-1]:g}): a sample rate of 0 or "
                        "repeated values; give a valid axis (sample interval > 0)")


_LINE_DIMS = ("iline", "xline", "cdp")  # trace numbers: a seed must name one exactly


def _coord_to_index(coord: np.ndarray, value: float, dim: str, integer: bool) -> float:
    c = np.asarray(coord, dtype=float)
    if c.size == 1:
        if not np.isclose(value, c[0]):
            raise SeedError(f"seed {dim}={value} is outside the data ({dim} is {c[0]} only)")
        return 0.0
    lo, hi = float(np.nanmin(c)), float(np.nanmax(c))
    step = abs(float(np.median(np.diff(c))))
    if not (lo - 0.5 * step <= value <= hi + 0.5 * step):
        raise SeedError(
            f"seed {dim}={value} is outside the data: {dim} runs from {lo:g} to {hi:g}"
        )
    if integer:
        idx = int(np.argmin(np.abs(c - value)))
        if abs(c[idx] - value) > 0.5 * step + 1e-9:
            raise SeedError(f"seed {dim}={value} falls between {dim} values of the data")
        if dim in _LINE_DIMS and not np.isclose(c[idx], value, rtol=0, atol=1e-6 * step):
            # a line number names one trace: 880.5 is not silently taken as 880 or 881
            near = sorted(c[np.argsort(np.abs(c - value))[:2]])
            raise SeedError(f"seed {dim}={value:g} is not a {dim} number of the data; the "
                            f"nearest are {' and '.join(f'{v:g}' for v in near)}")
        return float(idx)
    order = np.argsort(c)
    return float(np.interp(value, c[order], np.arange(c.size, dtype=float)[order]))


def _seed_from_mapping(seed: Mapping, dims: tuple[str, ...], coords: list[np.ndarray],
                       integer_dims: tuple[int, ...]) -> list[float]:
    unknown = set(seed) - set(dims)
    missing = [d for d in dims if d not in seed]
    if unknown or missing:
        raise SeedError(
            f"seed {dict(seed)} must give exactly the dimensions {list(dims)}"
            + (f"; unknown {sorted(unknown)}" if unknown else "")
            + (f"; missing {missing}" if missing else "")
        )
    out = []
    for i, d in enumerate(dims):
        try:
            v = float(seed[d])
        except (TypeError, ValueError):
            raise SeedError(f"seed {d}={seed[d]!r} is not a number") from None
        if not math.isfinite(v):
            raise SeedError(f"seed {d}={seed[d]!r} is not finite")
        out.append(_coord_to_index(coords[i], v, d, i in integer_dims))
    return out


def _seed_from_sequence(seed: Any, shape: tuple[int, ...], names: tuple[str, ...], *,
                        what: str = "data", hint: str = "") -> list[float]:
    """A seed given as index numbers, one per dimension, checked: finite and inside
    ``shape`` (the ``what`` of the messages); ``hint`` is appended to the message for a
    seed that is not a sequence of numbers."""
    try:
        vals = [float(v) for v in seed]
    except (TypeError, ValueError):
        raise SeedError(
            f"seed {seed!r} is invalid: expected {len(shape)} numbers ({', '.join(names)}) "
            f"in index units, or a mapping of dimension name to coordinate{hint}"
        ) from None
    if len(vals) != len(shape):
        raise SeedError(
            f"seed {seed!r} has {len(vals)} values; expected {len(shape)} ({', '.join(names)})"
        )
    for v, n, name in zip(vals, shape, names):
        if not math.isfinite(v):
            raise SeedError(f"seed {name}={v} is not finite")
        if not -0.5 <= v <= n - 0.5:
            raise SeedError(f"seed {name}={v:g} is outside the {what} (valid 0 to {n - 1})")
    return vals


def _check_size(shape: tuple[int, ...]) -> None:
    if 0 in shape or min(shape) < 2:
        raise DataError(f"image of shape {shape} is too small to trace (needs ≥ 2 × 2)")


def _valid_mask(arr: np.ndarray, mask: Any, what: str) -> np.ndarray:
    """Finite and unmasked samples (``mask`` True = excluded); at least one required."""
    valid = np.isfinite(arr)
    if mask is not None:
        m = np.asarray(mask)
        if m.shape != arr.shape:
            raise DataError(f"mask has shape {m.shape}; the {what} has shape {arr.shape}")
        valid &= ~m.astype(bool)
    if not valid.any():
        raise DataError(f"{what} has no valid (finite, unmasked) samples")
    return valid


def _as_float_array(values: Any, what: str) -> np.ndarray:
    arr = np.asarray(values)
    if arr.dtype.kind not in "fiub":
        raise DataError(f"{what} must be numeric; got dtype {arr.dtype}")
    return np.asarray(arr, dtype=np.float64)
