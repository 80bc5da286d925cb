"""Bricks of a volume read lazily, in its own dtype, for the surface tracer.

A surface traces whole sections: the ribs of one order are crosslines (``axis=0``,
``data[:, l, :]``), of the other inlines (``axis=1``, ``data[l, :, :]``). A *brick* is a
band of consecutive sections of one kind: ``data[:, b0:b1]`` or ``data[b0:b1]``, cut at
fixed multiples of a brick length chosen so that one brick holds about
:data:`BRICK_BYTES`. :class:`LazyVolume` reads bricks on demand from a lazily indexed
or dask-backed :class:`xarray.DataArray` (a SEG-Y from :func:`horizon.io.open_segy`, a
Zarr / MDIO store), keeps the last few in a small LRU and reads the next brick in a
background thread while the current one is traced, so the memory a surface needs is a
few bricks, not the volume.

:class:`BrickLoader` turns a raw brick into what the batch kernel reads: the data in the
kernel's dtype (float32 or float64, as the in-memory path) and, where the volume has
NaN or a per-sample mask, the per-sample validity of that brick (uint8); with
``prefilter`` the scaled, B-spline prefiltered float64 brick. Everything a brick needs
is computed per trace, so a brick gives the same numbers as the same region of the
whole volume would (the tests check the lazy and in-memory surfaces are equal).

A loader pickles (the DataArray pickles as its file path or its dask graph), so the
same object reads tiles on Dask workers (:mod:`horizon.tiles`).
"""

from __future__ import annotations

import sys
import threading
import weakref
from collections import OrderedDict
from collections.abc import Iterator
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["BRICK_BYTES", "BrickLoader", "LazyVolume", "is_lazy"]

#: Target size of one brick of raw data (bytes): a few of them are in memory at a time.
BRICK_BYTES = 32 * 2**20

_NO_VALID = np.zeros((0, 0, 0), np.uint8)


def is_lazy(da) -> bool:
    """True when a DataArray's values are not in memory (lazily indexed or dask)."""
    var = getattr(da, "variable", None)
    if var is None:
        return False
    if getattr(da, "chunks", None) is not None:
        return True
    in_mem = getattr(var, "_in_memory", None)
    return in_mem is False


def _on_dask_worker() -> bool:
    if "distributed" not in sys.modules:
        return False
    try:
        from distributed import get_worker

        get_worker()
    except (ImportError, ValueError):
        return False
    return True


def _chunk_lengths(da) -> tuple[int, int] | None:
    chunks = getattr(da, "chunks", None)
    if chunks is not None and len(chunks) == 3:
        return int(chunks[0][0]), int(chunks[1][0])
    enc = getattr(da, "encoding", {}) or {}
    c = enc.get("chunks") or enc.get("preferred_chunks")
    if isinstance(c, dict):
        c = [c.get(str(d)) for d in da.dims]
    if c is not None and len(c) == 3 and all(isinstance(v, (int, np.integer)) and v > 0
                                             for v in c[:2]):
        return int(c[0]), int(c[1])
    return None


def _store_array(da):
    """The backend array (decoding included) under a dask-backed DataArray that is
    exactly one variable of a store as xarray opened it (``open_zarr``, ``open_dataset``
    with chunks: a graph of the original array and its chunk getter, nothing else), or
    None."""
    if getattr(da, "chunks", None) is None:
        return None  # not dask-backed (and ``da.data`` would load a lazy array whole)
    dsk = getattr(da.data, "dask", None)
    layers = getattr(dsk, "layers", None)
    if not layers or len(layers) != 2:
        return None
    orig = [k for k in layers if str(k).startswith("original-")]
    if len(orig) != 1:
        return None
    values = list(dict(layers[orig[0]]).values())
    if len(values) != 1:
        return None
    a = values[0]
    if tuple(getattr(a, "shape", ())) != tuple(da.shape) or \
            np.dtype(getattr(a, "dtype", None) or "V1") != da.dtype:
        return None
    return a


class _ChunkReader:
    """Blocks ``[il, xl, :]`` of a Zarr array on local disk, each chunk file read and
    decoded in this thread (numcodecs, into one reused buffer) and copied into the
    block, without zarr's async codec pipeline; :meth:`of` gives None for anything it
    does not know (sharding, filters, other stores, chunks across the last axis...):
    the caller reads through zarr then."""

    def __init__(self, root, keyfn, chunks, shape, dtype, codec, fill):
        self.root, self.keyfn, self.chunks, self.shape = root, keyfn, chunks, shape
        self.dtype, self.codec, self.fill = dtype, codec, fill

    @classmethod
    def of(cls, arr):
        from pathlib import Path

        import numcodecs

        try:
            md = arr.metadata
            root = getattr(arr.store, "root", None)
            if root is None or arr.ndim != 3:
                return None
            root = Path(root) / arr.path if arr.path else Path(root)
            chunks = tuple(int(c) for c in arr.chunks)
            if chunks[2] != arr.shape[2]:
                return None
            dtype = np.dtype(arr.dtype)
            if md.zarr_format == 3:
                from zarr.codecs import BloscCodec, BytesCodec, GzipCodec, ZstdCodec

                codecs = list(md.codecs)
                if not codecs or not isinstance(codecs[0], BytesCodec):
                    return None
                endian = getattr(codecs[0].endian, "value", codecs[0].endian)
                if dtype.itemsize > 1:
                    dtype = dtype.newbyteorder("<" if endian == "little" else ">")
                rest = codecs[1:]
                if len(rest) > 1:
                    return None
                codec = None
                if rest:
                    c = rest[0]
                    if isinstance(c, ZstdCodec):
                        codec = numcodecs.Zstd(level=c.level)
                    elif isinstance(c, BloscCodec):
                        codec = numcodecs.Blosc()
                    elif isinstance(c, GzipCodec):
                        codec = numcodecs.GZip(level=c.level)
                    else:
                        return None
                keyfn = md.encode_chunk_key
            elif md.zarr_format == 2:
                if md.filters or md.order != "C":
                    return None
                codec = md.compressor
                keyfn = md.encode_chunk_key
            else:
                return None
            fill = md.fill_value
        except (AttributeError, ImportError, TypeError, ValueError):  # not a plain store
            return None
        return cls(root, keyfn, chunks, tuple(arr.shape), dtype, codec, fill)

    def read(self, il: slice, xl: slice, out: np.ndarray | None = None) -> np.ndarray:
        """The block ``[il, xl, :]``, into ``out`` when it has the block's shape and
        dtype (a buffer used again: on this 2-core VM fresh memory costs 5-10 ms per MB
        to fault in, 3-5x decoding the chunks into it, measured)."""
        ni, nx, ns = self.shape
        a0, a1, _ = il.indices(ni)  # steps of 1 (the caller checks)
        b0, b1, _ = xl.indices(nx)
        ci, cj, _ = self.chunks
        shape = (max(a1 - a0, 0), max(b1 - b0, 0), ns)
        dt = self.dtype.newbyteorder("=")
        if out is None or out.shape != shape or out.dtype != dt or not out.flags.c_contiguous:
            out = np.empty(shape, dt)
        buf = np.empty(ci * cj * ns, self.dtype)
        for i in range(a0 // ci, -(-a1 // ci)):
            ra, rb = max(a0, i * ci), min(a1, (i + 1) * ci)
            for j in range(b0 // cj, -(-b1 // cj)):
                ca, cb = max(b0, j * cj), min(b1, (j + 1) * cj)
                dst = out[ra - a0: rb - a0, ca - b0: cb - b0]
                try:
                    raw = (self.root / self.keyfn((i, j, 0))).read_bytes()
                except FileNotFoundError:
                    dst[...] = self.fill
                    continue
                if self.codec is None:
                    chunk = np.frombuffer(raw, self.dtype)
                else:
                    self.codec.decode(raw, out=buf)
                    chunk = buf
                chunk = chunk.reshape(ci, cj, ns)
                dst[...] = chunk[ra - i * ci: rb - i * ci, ca - j * cj: cb - j * cj]
        return out


def _zarr_array(backend):
    """The ``zarr.Array`` under xarray's backend array when nothing but indexing wrappers
    (no CF decoding: no scale, offset or fill masking) stand between them, else None."""
    x = backend
    for _ in range(8):
        name = type(x).__name__
        if name == "Array" and type(x).__module__.startswith("zarr"):
            return x
        if name == "ZarrArrayWrapper":
            x = getattr(x, "_array", None)
            continue
        if name not in ("ImplicitToExplicitIndexingAdapter", "CopyOnWriteArray",
                        "MemoryCachedArray", "LazilyIndexedArray"):
            return None
        if name == "LazilyIndexedArray" and any(
                not (isinstance(k, slice) and k == slice(None))
                for k in getattr(getattr(x, "key", None), "tuple", (None,))):
            return None  # a view of part of the array
        x = getattr(x, "array", None)
    return None


def kernel_dtype(dtype) -> np.dtype:
    """float32 and float64 stay as they are (the kernel is compiled for both); anything
    else is read as float64, as the in-memory path does."""
    dt = np.dtype(dtype)
    return dt if dt in (np.float32, np.float64) else np.dtype(np.float64)


class LazyVolume:
    """A 3-D ``(iline, xline, sample)`` DataArray read in blocks, never as a whole.

    Parameters
    ----------
    da : xarray.DataArray
        Already in ``(iline, xline, vertical)`` order; lazily indexed or dask-backed.
    """

    def __init__(self, da) -> None:
        if da.dtype.kind not in "fiub":
            from .errors import DataError

            raise DataError(f"volume must be numeric; got dtype {da.dtype}")
        self.da = da
        self.shape = tuple(int(s) for s in da.shape)
        self.dtype = kernel_dtype(da.dtype)
        self.dims = tuple(str(d) for d in da.dims)
        self._direct = _store_array(da)
        #: the store's chunk files read in this thread (for Dask workers: one thread
        #: each, where zarr's own pool of decoding threads competes with the other
        #: workers for the cores)
        self._chunks = None
        if self._direct is not None:
            za = _zarr_array(self._direct)
            if za is not None and np.dtype(za.dtype) == da.dtype and \
                    tuple(za.shape) == self.shape:
                self._chunks = _ChunkReader.of(za)

    @property
    def ndim(self) -> int:
        return 3

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def chunk_lengths(self) -> tuple[int, int] | None:
        """The store's chunk lengths along iline and xline (dask chunks, else the
        Zarr / MDIO encoding), or None: bricks cut on chunk borders read each chunk once
        (a brick across a border decodes both chunks whole)."""
        return _chunk_lengths(self.da)

    def read(self, il=slice(None), xl=slice(None), out: np.ndarray | None = None
             ) -> np.ndarray:
        """The block ``[il, xl, :]`` (slices; steps allowed), C-contiguous, kernel dtype.

        ``out``: a buffer of the block's shape and dtype to decode into, when the store's
        chunks are read directly (in a Dask worker); else, or when it does not fit, a
        new array is returned."""
        if self._chunks is not None and il.step in (None, 1) and xl.step in (None, 1) \
                and _on_dask_worker():
            arr = self._chunks.read(il, xl, out)
            if arr.dtype == self.dtype:
                return arr  # the buffer itself (ascontiguousarray gives a view)
            return np.ascontiguousarray(arr, dtype=self.dtype)
        if self._direct is not None:
            # a store's variable as xarray opened it: read the block from the store
            # directly (a dask graph per block cost 25-45% more CPU, and 1.5-2x inside a
            # Dask worker task, measured per tile)
            arr = np.asarray(self._direct[il, xl, slice(None)])
            return np.ascontiguousarray(arr, dtype=self.dtype)
        sub = self.da.isel({self.dims[0]: il, self.dims[1]: xl})
        if sub.chunks is not None and _on_dask_worker():
            # inside a worker task dask's default scheduler for nested computes costs
            # 2-3x the CPU of reading the chunks in this thread (measured)
            sub = sub.compute(scheduler="synchronous")
        arr = np.asarray(sub.values)
        return np.ascontiguousarray(arr, dtype=self.dtype)

    def __getstate__(self):
        return {"da": self.da}

    def __setstate__(self, state):
        self.__init__(state["da"])


@dataclass
class BrickLoader:
    """What the kernel reads for a block of the volume (picklable).

    Attributes
    ----------
    volume : LazyVolume or ndarray (n_il, n_xl, n_samples)
    allowed : ndarray of bool (n_il, n_xl)
        Traces that may be used.
    all_finite : bool
        Every sample of the volume is finite (then no per-sample validity is needed
        unless ``mask`` is per sample).
    mask : ndarray of bool (n_il, n_xl, n_samples) or None
        Per-sample "do not use" mask.
    prefilter : tuple or None
        ``(scale, params)``: give the scaled, B-spline prefiltered float64 block (as
        the in-memory path does for ``prefilter=True``).
    """

    volume: Any
    allowed: np.ndarray
    all_finite: bool = True
    mask: np.ndarray | None = None
    prefilter: tuple | None = None
    _allowed_u8: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.allowed = np.ascontiguousarray(self.allowed, dtype=bool)
        self._allowed_u8 = self.allowed.view(np.uint8)

    @property
    def shape(self) -> tuple[int, int, int]:
        return tuple(self.volume.shape)

    @property
    def per_sample(self) -> bool:
        return (not self.all_finite) or self.mask is not None

    def raw(self, il: slice, xl: slice) -> np.ndarray:
        if isinstance(self.volume, np.ndarray):
            return np.ascontiguousarray(self.volume[il, xl])
        return self.volume.read(il, xl)

    def valid(self, il: slice, xl: slice, raw: np.ndarray) -> np.ndarray | None:
        """Per-sample validity of the block (bool), None when every sample of an
        allowed trace is valid."""
        if not self.per_sample:
            return None
        v = np.isfinite(raw)
        if self.mask is not None:
            v &= ~np.asarray(self.mask[il, xl], dtype=bool)
        v &= self.allowed[il, xl][:, :, None]
        return v

    def load(self, il: slice, xl: slice, raw: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """-> (data, valid_u8 or the empty "all valid" array, allowed_u8) of the block
        (``raw``: the block already read)."""
        from .kernels import surface as KS

        if raw is None:
            raw = self.raw(il, xl)
        valid = self.valid(il, xl, raw)
        valid_u8 = _NO_VALID if valid is None else np.ascontiguousarray(valid).view(np.uint8)
        allowed_u8 = np.ascontiguousarray(self._allowed_u8[il, xl])
        if self.prefilter is not None:
            from .tracing.conditioning import _prefilter

            scale, p = self.prefilter
            data = np.empty(raw.shape, np.float64)
            KS.scale_volume(raw, float(scale), allowed_u8, valid_u8, data)
            data = np.ascontiguousarray(_prefilter(data, p, (2,)), dtype=np.float64)
            return data, valid_u8, allowed_u8
        return raw, valid_u8, allowed_u8


def brick_length(shape, axis: int, itemsize: int, budget: int | None = None,
                 chunks: tuple[int, int] | None = None) -> int:
    """Sections per brick: about ``budget`` bytes of raw data (default
    :data:`BRICK_BYTES`), a whole number of the store's chunks (``chunks``: lengths
    along iline, xline) when the budget holds at least one."""
    budget = BRICK_BYTES if budget is None else budget
    ni, nx, ns = shape
    line = (ni if axis == 0 else nx) * ns * itemsize
    n = ni if axis == 1 else nx
    length = int(max(1, min(n, budget // max(line, 1))))
    return chunk_aligned(length, n, None if chunks is None else chunks[1 - axis])


def chunk_aligned(length: int, n: int, chunk: int | None) -> int:
    """``length`` rounded down to a multiple of ``chunk`` (when it holds one and the
    axis more than one chunk)."""
    if chunk is None or chunk <= 0 or n <= chunk or length < chunk or length >= n:
        return length
    return (length // chunk) * chunk


def brick_slices(shape, axis: int, k: int, length: int) -> tuple[slice, slice]:
    """The (il, xl) slices of brick ``k`` of sections of kind ``axis``."""
    n = shape[1] if axis == 0 else shape[0]
    b = slice(k * length, min((k + 1) * length, n))
    return (slice(None), b) if axis == 0 else (b, slice(None))


class BrickCache:
    """Bricks of sections read through a :class:`BrickLoader`, an LRU of ``keep`` of them,
    the next one read ahead in a background thread.

    Parameters
    ----------
    loader : BrickLoader
    budget : int
        Bytes of raw data per brick.
    keep : int
        Bricks kept after use (the hole-filling pass comes back to earlier lines).
    """

    def __init__(self, loader: BrickLoader, *, budget: int | None = None, keep: int = 2):
        self.loader = loader
        self.shape = loader.shape
        itemsize = np.dtype(getattr(loader.volume, "dtype", np.float64)).itemsize
        chunks = volume_chunks(loader.volume)
        self.length = {a: brick_length(self.shape, a, itemsize, budget, chunks)
                       for a in (0, 1)}
        self.keep = max(1, int(keep))
        self._lru: OrderedDict[tuple[int, int], tuple] = OrderedDict()
        self._pending: dict[tuple[int, int], Future] = {}
        self._lock = threading.Lock()
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="horizon-brick")
        weakref.finalize(self, self._pool.shutdown, wait=False)
        self.reads = 0
        #: factor the kernel applies to the data as it reads it
        self.scale = 1.0

    def close(self) -> None:
        self._pool.shutdown(wait=True)
        self._lru.clear()
        self._pending.clear()

    def _load(self, key):
        axis, k = key
        il, xl = brick_slices(self.shape, axis, k, self.length[axis])
        self.reads += 1
        return self.loader.load(il, xl)

    def prefetch(self, key) -> None:
        with self._lock:
            if key in self._lru or key in self._pending:
                return
            self._pending[key] = self._pool.submit(self._load, key)

    def get(self, key) -> tuple:
        with self._lock:
            if key in self._lru:
                self._lru.move_to_end(key)
                return self._lru[key]
            fut = self._pending.pop(key, None)
        value = fut.result() if fut is not None else self._load(key)
        with self._lock:
            self._lru[key] = value
            while len(self._lru) > self.keep:
                self._lru.popitem(last=False)
        return value

    def blocks(self, axis: int, lines: np.ndarray) -> Iterator[tuple]:
        """Group ``lines`` (section indices of kind ``axis``) by brick, in brick order.

        Yields ``(sel, local_lines, data, valid_u8, allowed_u8)``: ``sel`` indexes
        ``lines`` (and the output rows), ``local_lines`` are the sections' indices
        inside the brick.
        """
        lines = np.asarray(lines, dtype=np.int64)
        if lines.size == 0:
            return
        length = self.length[axis]
        kk = lines // length
        keys = np.unique(kk)
        for n, k in enumerate(keys):
            if n + 1 < keys.size:
                self.prefetch((axis, int(keys[n + 1])))
            data, valid_u8, allowed_u8 = self.get((axis, int(k)))
            sel = np.flatnonzero(kk == k)
            local = np.ascontiguousarray(lines[sel] - int(k) * length)
            yield sel, local, data, valid_u8, allowed_u8


def volume_chunks(volume) -> tuple[int, int] | None:
    """:meth:`LazyVolume.chunk_lengths` (None for an array in memory)."""
    fn = getattr(volume, "chunk_lengths", None)
    return fn() if fn is not None else None


def subsample_rows(b0: int, blk: np.ndarray, step: int) -> tuple[int, np.ndarray]:
    """The traces of inlines ``b0:b0 + len(blk)`` on the ``[::step, ::step]`` grid of
    the volume: ``(first row of that grid, rows)``, for a brick starting anywhere."""
    first = (-b0) % step
    return (b0 + first) // step, blk[first::step, ::step]


def stream_stats(volume: LazyVolume, step: int, budget: int | None = None):
    """One pass over ``volume`` in bricks of inlines.

    Returns
    -------
    tr_max, tr_min : ndarray (n_il, n_xl)
        As :func:`horizon.kernels.surface.trace_stats`.
    all_finite : bool
    sub : ndarray (ceil(n_il / step), ceil(n_xl / step), n_samples)
        ``volume[::step, ::step]`` (for the normalisation).
    """
    from .kernels import surface as KS

    ni, nx, ns = volume.shape
    length = brick_length(volume.shape, 1, volume.dtype.itemsize, budget,
                          volume_chunks(volume))
    tr_max = np.empty((ni, nx))
    tr_min = np.empty((ni, nx))
    sub = np.empty((len(range(0, ni, step)), len(range(0, nx, step)), ns), volume.dtype)
    all_finite = True
    with ThreadPoolExecutor(max_workers=1) as pool:
        fut = pool.submit(volume.read, slice(0, min(length, ni)))
        for b0 in range(0, ni, length):
            blk = fut.result()
            b1 = min(b0 + length, ni)
            if b1 < ni:
                fut = pool.submit(volume.read, slice(b1, min(b1 + length, ni)))
            hi, lo, fin = KS.trace_stats(blk)
            tr_max[b0:b1] = hi
            tr_min[b0:b1] = lo
            all_finite &= bool(fin)
            r0, rows = subsample_rows(b0, blk, step)
            sub[r0: r0 + rows.shape[0]] = rows
            del blk
    return tr_max, tr_min, all_finite, sub


def amplitude_at(loader: BrickLoader, z: np.ndarray, cubic, budget: int | None = None):
    """``cubic(block, z[block])`` over bricks of inlines (invalid samples NaN)."""
    ni, nx, _ns = loader.shape
    out = np.full((ni, nx), np.nan)
    itemsize = np.dtype(getattr(loader.volume, "dtype", np.float64)).itemsize
    length = brick_length(loader.shape, 1, itemsize, budget, volume_chunks(loader.volume))
    rows = np.flatnonzero(np.isfinite(z).any(axis=1))
    for b0 in range(0, ni, length):
        b1 = min(b0 + length, ni)
        if not ((rows >= b0) & (rows < b1)).any():
            continue
        il = slice(b0, b1)
        raw = loader.raw(il, slice(None))
        valid = loader.valid(il, slice(None), raw)
        out[b0:b1] = cubic(raw if valid is None else np.where(valid, raw, np.nan), z[b0:b1])
    return out
