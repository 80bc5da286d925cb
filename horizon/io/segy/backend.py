"""The lazy array of a SEG-Y volume: selecting one inline reads only its traces.
"""
from __future__ import annotations

import os

import numpy as np
from xarray.backends import BackendArray
from xarray.core import indexing

from horizon.errors import HorizonIOError

from .._util import display
from .layout import SegyLayout
from .samples import _decode, _read_traces

#: the most sample data read from the file in one gather (bytes of output)
MAX_BLOCK_BYTES = 32 * 2**20
# --------------------------------------------------------------------------------------
# lazy array
# --------------------------------------------------------------------------------------
class SegyBackendArray(BackendArray):
    """Lazy N-D view of a SEG-Y file's traces on a regular grid.

    Shape ``trace_map.shape + (n_samples,)``; grid cells with trace index -1 read as
    NaN. Supports basic indexing (ints and slices); xarray handles the rest. Each read
    takes the traces asked for with ``pread`` (one read per run of consecutive traces),
    in the file's sample format, and converts them: only those traces are read, and
    the resident memory is the output's.

    Parameters
    ----------
    layout : SegyLayout
        Where the traces are and how their samples are stored.
    trace_map : ndarray of int64, shape (n_iline, n_xline) or (n_cdp,)
        Trace index of each grid cell, -1 where the survey has no trace.
    dtype : numpy dtype of the output (float32 or float64).
    """

    def __init__(self, layout: SegyLayout, trace_map, dtype):
        self.layout = layout
        self.trace_map = trace_map
        self.shape = tuple(trace_map.shape) + (int(layout.ns),)
        self.dtype = np.dtype(dtype)
        self.path = display(layout.path)

    def close(self) -> None:
        """Nothing stays open between reads (kept for ``DataArray.close``)."""

    def _check_unchanged(self) -> None:
        """Refuse to read a file that changed size (a mapped read past its end crashes)."""
        lay = self.layout
        try:
            now = os.stat(lay.path).st_size
        except OSError as exc:
            why = exc.strerror or exc
            raise HorizonIOError(f"{self.path}: cannot be read any more ({why}) — it was "
                                 "moved or deleted since it was opened") from exc
        if now != lay.size:
            raise HorizonIOError(f"{self.path}: the file changed since it was opened ({now} "
                                 f"bytes, {lay.size} before) — open it again")

    def read_traces(self, idx, skey: slice = slice(None), *, out: np.ndarray | None = None,
                    rows: np.ndarray | None = None) -> np.ndarray:
        """Samples ``skey`` of traces ``idx`` (file order), shape (len(idx), n_sel).

        With ``out`` (and ``rows``, one row of ``out`` per trace; default 0..len-1) the
        samples are decoded batch by batch straight into ``out``: reading a whole volume
        then needs the volume plus one batch, not two volumes.
        """
        idx = np.asarray(idx, dtype=np.int64)
        order = (np.arange(idx.size) if idx.size < 2 or bool(np.all(idx[1:] >= idx[:-1]))
                 else np.argsort(idx, kind="stable"))
        nsel = len(range(*skey.indices(self.shape[-1])))
        if out is None:
            out = np.empty((idx.size, nsel), dtype=self.dtype)
            rows = None
        dest = np.arange(idx.size) if rows is None else np.asarray(rows, dtype=np.int64)
        if idx.size == 0 or nsel == 0:
            return out
        self._check_unchanged()
        lay = self.layout
        batch = max(1, MAX_BLOCK_BYTES // max(1, nsel * self.dtype.itemsize))
        try:
            for b0 in range(0, idx.size, batch):
                sel = order[b0 : b0 + batch]
                raw = _read_traces(lay, idx[sel], skey)
                out[dest[sel]] = _decode(raw, lay.fmt, lay.endian, self.dtype)
        except (OSError, ValueError, IndexError) as exc:
            raise HorizonIOError(
                f"{self.path}: reading traces failed ({type(exc).__name__}: {exc}) — the "
                "file may have been modified, truncated or moved since it was opened; open "
                "it again") from exc
        return out

    def __getitem__(self, key):
        return indexing.explicit_indexing_adapter(
            key, self.shape, indexing.IndexingSupport.BASIC, self._raw_indexing_method)

    def _raw_indexing_method(self, key: tuple) -> np.ndarray:
        lead, skey = key[:-1], key[-1]
        squeeze = isinstance(skey, (int, np.integer))
        if squeeze:
            k = int(skey) % self.shape[-1]
            skey = slice(k, k + 1)
        nsel = len(range(*skey.indices(self.shape[-1])))
        sub = np.asarray(self.trace_map[lead])
        flat = sub.ravel()
        out = np.full((flat.size, nsel), np.nan, dtype=self.dtype)
        pos = np.flatnonzero(flat >= 0)
        if pos.size and nsel:
            self.read_traces(flat[pos], skey, out=out, rows=pos)  # no second volume
        out = out.reshape(sub.shape + (nsel,))
        return out[..., 0] if squeeze else out
