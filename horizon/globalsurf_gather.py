"""Traces for the global step from a volume in memory, lazy or tiled (split from
:mod:`horizon.globalsurf`, which re-exports :class:`TraceGatherer`).
"""

from __future__ import annotations

import numpy as np

__all__ = ["TraceGatherer", "pair_ends"]


class TraceGatherer:
    """``gather(ii, jj) -> (traces, valid)`` and ``gather.rows(a, b)`` for
    :func:`global_step`.

    From the volume in memory (``arr``, with the per-sample ``valid`` or None), or, for a
    lazy or tiled volume (``arr`` None), from the brick ``loader``: the same values
    either way, so a tiled surface gets the same global step. Samples of traces that are
    not ``allowed`` are not valid. ``finite``: the caller knows every sample of ``arr`` is
    finite (the surface's statistics pass said so), so :meth:`rows` need not look.
    """

    def __init__(self, arr, valid, allowed, loader=None, finite: bool = False):
        self.arr, self.valid, self.allowed, self.loader = arr, valid, allowed, loader
        self.finite = bool(finite) and arr is not None

    def rows(self, a: int, b: int):
        """Inlines ``a:b``: (block (b - a, n_xl, n_samples), valid uint8 of that shape or
        of shape (0, 0, 0) when every sample may be used)."""
        if self.arr is not None:
            blk = self.arr[a:b]
            v = None if self.valid is None else self.valid[a:b]
        else:
            blk = self.loader.raw(slice(a, b), slice(None))
            v = self.loader.valid(slice(a, b), slice(None), blk)
        if v is None and not self.finite and not np.isfinite(blk).all():
            v = np.isfinite(blk)
        vb = (np.zeros((0, 0, 0), np.uint8) if v is None else
              np.ascontiguousarray(v & np.isfinite(blk)).view(np.uint8))
        return np.ascontiguousarray(blk), vb

    def __call__(self, ii, jj):
        ii = np.asarray(ii, np.int64)
        jj = np.asarray(jj, np.int64)
        if self.arr is not None:
            tr = np.asarray(self.arr[ii, jj], dtype=np.float64)
            ok = (np.ones(tr.shape, bool) if self.valid is None else
                  np.asarray(self.valid[ii, jj]).astype(bool))
        else:
            loader = self.loader
            ns = loader.shape[2]
            tr = np.empty((ii.size, ns))
            ok = np.ones((ii.size, ns), bool)
            for k, (i, j) in enumerate(zip(ii, jj)):
                sl = (slice(int(i), int(i) + 1), slice(int(j), int(j) + 1))
                raw = loader.raw(*sl)
                tr[k] = raw[0, 0]
                v = loader.valid(*sl, raw)
                if v is not None:
                    ok[k] = v[0, 0]
        ok &= np.isfinite(tr) & self.allowed[ii, jj][:, None]
        return np.where(ok, tr, 0.0), ok.astype(np.uint8)


def pair_ends(z: np.ndarray, pa: np.ndarray, pb: np.ndarray, gather):
    """Both ends of the trace pairs ``(pa[k], pb[k])``, each trace gathered once, as
    :func:`horizon._kernels_globalsurf.group_scores` takes them.

    Parameters
    ----------
    z : ndarray (n_il, n_xl)
        The surface (sample index) at every trace.
    pa, pb : ndarray of int (n_pairs, 2)
        (inline, crossline) indices of the pairs' two ends.
    gather : callable
        ``gather(ii, jj) -> (traces, valid)``, e.g. a :class:`TraceGatherer`.

    Returns
    -------
    traces : ndarray float64 (n_traces, n_samples), C-contiguous
    valid : ndarray (n_traces, n_samples) or as ``gather`` gives it, C-contiguous
    ia, ib : ndarray int64 (n_pairs,)
        Rows of ``traces`` of each pair's ends.
    za, zb : ndarray float64 (n_pairs,)
        The surface at each pair's ends (samples).
    """
    nx = z.shape[1]
    n = pa.shape[0]
    pts = np.concatenate([pa, pb])
    uniq, inv = np.unique(pts[:, 0] * nx + pts[:, 1], return_inverse=True)
    traces, valid = gather(uniq // nx, uniq % nx)
    return (np.ascontiguousarray(traces, np.float64), np.ascontiguousarray(valid),
            inv[:n].astype(np.int64), z[pa[:, 0], pa[:, 1]].astype(np.float64),
            inv[n:].astype(np.int64), z[pb[:, 0], pb[:, 1]].astype(np.float64))
