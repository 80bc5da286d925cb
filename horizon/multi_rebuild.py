"""A horizon of a set rebuilt on new positions (after the joint step, a reseed, a guide).

Its own module so that the set's stages (:mod:`horizon.multi_reseed`,
:mod:`horizon.guide`) and :mod:`horizon.multi` share it without importing each other.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .result import Surface


def set_arrays(arr: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The two views of a set's amplitudes ``arr`` (n_il, n_xl, n_samples) that its
    stages read: NaN-free for the scores (the joint step, the reseed's windows, the
    snap) and NaN where not finite for the rebuild's validity; ``arr`` itself for both
    when it is all finite. Computed once per call and handed to each stage.

    Parameters
    ----------
    arr : ndarray, shape (n_il, n_xl, n_samples)

    Returns
    -------
    (ndarray, ndarray)
        ``(vol, valid_arr)``.
    """
    if bool(np.isfinite(arr).all()):
        return arr, arr
    return np.nan_to_num(arr), np.where(np.isfinite(arr), arr, np.nan)


def rebuild(s: Surface, vol: np.ndarray, z: np.ndarray, c: np.ndarray, f: np.ndarray,
            valid_arr: np.ndarray) -> Surface:
    """A Surface with new positions; amplitude and dips recomputed, similarity kept
    where the point is unchanged (NaN where it was re-picked)."""
    import warnings

    from .surface import _index_to_coord

    changed = ~((z == s.sample_index) | (np.isnan(z) & np.isnan(s.sample_index)))
    sim = np.where(changed, np.nan, s.similarity)
    # the traced amplitudes where the point is unchanged; only re-picks are sampled
    amp = np.array(s.amplitude, dtype=float, copy=True)
    if changed.any():
        # the cubic at the changed points only (the same taps as the surface's
        # amplitude, horizon.kernels.surface.cubic_at), not a pass over the whole map
        from ._repick import _cubic_points

        ci, cj = np.nonzero(changed & np.isfinite(z))
        amp[changed] = np.nan
        amp[ci, cj] = _cubic_points(valid_arr, ci, cj, z[ci, cj])
    vert = _index_to_coord(s._geom.get("vcoord"), z)
    ni, nx = z.shape
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        dip_il = np.gradient(vert, axis=0) if ni > 1 else np.full_like(vert, np.nan)
        dip_xl = np.gradient(vert, axis=1) if nx > 1 else np.full_like(vert, np.nan)
    bb = None if s.backbone is None else (s.backbone & np.isfinite(z))
    info = dict(s.info)
    info["points"] = int(np.isfinite(z).sum())
    return replace(s, sample_index=z, similarity=sim, confidence=np.where(np.isfinite(z), c,
                                                                          0.0),
                   flags=f, amplitude=amp, dip_iline=dip_il, dip_xline=dip_xl, backbone=bb,
                   info=info)
