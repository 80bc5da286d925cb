"""The horizons of a joint step as one stack (:func:`horizon.multi_joint.joint_step`):
their arrays (:class:`Horizons`), their reference waveforms computed when a re-pick
first needs them (:class:`_LazyRefs`), and which points are trusted (:func:`_trusted`).

Apart because every stage of the joint step (the patch offsets, the vote, the pair
re-picks, the protection) shares these: the stages import from here, never from each
other or from :mod:`horizon.multi_joint`, which drives them.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from ._names import FLAG_DISAGREE, FLAG_SUSPECT
from .result import Surface


class _LazyRefs:
    """Each horizon's reference waveform (:func:`horizon._repick.reference_wavelet` of
    its trusted points as traced), computed the first time a re-pick needs it: where
    nothing is re-picked (a clean stack) none is."""

    def __init__(self, vol, Z, use, half_windows):
        self._args = (vol, Z, use, half_windows)
        self._cache: dict[int, Any] = {}

    def __len__(self) -> int:
        return len(self._args[3])

    def __getitem__(self, k: int):
        if k not in self._cache:
            from ._repick import reference_wavelet

            vol, Z, use, hw = self._args
            # a mean waveform: 1000 evenly spread trusted points are as good as all
            self._cache[k] = reference_wavelet(vol, Z[k], use[k], hw[k], max_points=1000)
        return self._cache[k]


def _trusted(s: Surface, c_min: float) -> np.ndarray:
    return (np.isfinite(s.sample_index) & (s.confidence >= c_min)
            & ((s.flags & (FLAG_DISAGREE | FLAG_SUSPECT)) == 0))


class Horizons(NamedTuple):
    """The horizons of the joint step: the volume and the horizons' arrays.

    ``Z``, ``C`` and ``F`` are edited in place by the stages of the joint step.

    Attributes
    ----------
    vol : ndarray of shape (n_il, n_xl, n_samples)
    Z : ndarray of float, shape (n_h, n_il, n_xl)
        Positions (samples), NaN where untraced; top horizon first.
    C : ndarray of float, shape (n_h, n_il, n_xl)
        Confidences (0..1).
    F : ndarray of uint16, shape (n_h, n_il, n_xl)
        Flags (:mod:`horizon._names`).
    periods : list of float
        Each horizon's dominant period (samples).
    refs : sequence
        Each horizon's reference waveform (or None), e.g. :class:`_LazyRefs`.
    """

    vol: np.ndarray
    Z: np.ndarray
    C: np.ndarray
    F: np.ndarray
    periods: list
    refs: Any
