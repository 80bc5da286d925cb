"""Drawing helpers of the recordings: colour maps, runs, polynomials."""
from __future__ import annotations

import logging
from typing import Any

import numpy as np

logger = logging.getLogger("horizon.log")
logger.addHandler(logging.NullHandler())

_VERTICAL = ("twt", "depth", "samples", "time", "z")

# viridis at 9 anchors (RGB 0-255), interpolated linearly
_VIRIDIS = np.array([
    [68, 1, 84], [71, 44, 122], [59, 81, 139], [44, 113, 142], [33, 144, 141],
    [39, 173, 129], [92, 200, 99], [170, 220, 50], [253, 231, 37]], dtype=float)
_FLAG_COLORS = {1: (230, 25, 75), 2: (255, 165, 0)}


def colormap(values, lo: float = 0.0, hi: float = 1.0) -> np.ndarray:
    """Viridis colours (uint8 RGB, shape (M, 3)) of ``values`` scaled from ``lo`` to ``hi``.

    NaN values are grey.
    """
    v = np.asarray(values, dtype=float).reshape(-1)
    span = hi - lo if hi > lo else 1.0
    u = np.clip((v - lo) / span, 0.0, 1.0)
    pos = np.nan_to_num(u, nan=0.0) * (len(_VIRIDIS) - 1)
    i0 = np.minimum(pos.astype(int), len(_VIRIDIS) - 2)
    f = (pos - i0)[:, None]
    rgb = _VIRIDIS[i0] * (1 - f) + _VIRIDIS[i0 + 1] * f
    rgb[~np.isfinite(v)] = 128.0
    return np.rint(rgb).astype(np.uint8)


def _seismic_rgb(img: np.ndarray) -> np.ndarray:
    """Blue-white-red RGB (uint8) of a 2-D amplitude image, symmetric about zero."""
    a = np.nan_to_num(np.asarray(img, dtype=float))
    s = float(np.percentile(np.abs(a), 99)) or 1.0
    u = np.clip(a / s, -1.0, 1.0)
    r = np.where(u < 0, 1.0 + u, 1.0)
    b = np.where(u > 0, 1.0 - u, 1.0)
    g = 1.0 - np.abs(u)
    return np.rint(np.stack([r, g, b], axis=-1) * 255).astype(np.uint8)


def _is_dataarray(obj: Any) -> bool:
    return type(obj).__name__ == "DataArray" and hasattr(obj, "dims")


def _integral(c: np.ndarray | None) -> bool:
    if c is None or c.size == 0 or c.dtype.kind not in "iuf":
        return False
    c = np.asarray(c, dtype=float)
    return bool(np.all(np.isfinite(c)) and np.all(c == np.round(c))
                and np.all(np.abs(c) < 2**62))


def _runs(ok: np.ndarray) -> list[slice]:
    """Slices of the contiguous True runs of ``ok``."""
    out, start = [], None
    for i, v in enumerate(ok):
        if v and start is None:
            start = i
        elif not v and start is not None:
            out.append(slice(start, i))
            start = None
    if start is not None:
        out.append(slice(start, len(ok)))
    return out


def _poly(coef: np.ndarray, x: np.ndarray) -> np.ndarray:
    out = np.zeros_like(x, dtype=float)
    for n in range(coef.shape[-1] - 1, -1, -1):
        out = out * x + coef[n]
    return out

