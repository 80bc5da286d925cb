"""SEG-Y post-stack volumes and lines as lazy :class:`xarray.DataArray` objects.

The reader needs no SEG-Y library. It parses the 3600-byte file header itself (byte
order from the rev-2 byte-order word or the sample format code, samples per trace,
extended textual headers, additional trace headers), checks the layout against the
file size, then reads the few trace-header words it needs (inline, crossline, CDP X/Y,
coordinate scalar; offsets and CDP numbers only when the geometry asks for them) in one
chunked pass through an :class:`numpy.memmap` whose structured dtype holds only those
words. It builds the regular grid and a ``(iline, xline) -> trace index`` map from the
header values, and returns a DataArray whose data is a lazy :class:`SegyBackendArray`:
selecting one inline reads only that inline's traces (``pread``, one read per run of
consecutive traces), converted by vectorised NumPy (IBM float included). Missing traces
(irregular surveys) read as NaN. Nothing stays open or mapped between reads, so the
array pickles as its path and layout and its resident memory is what it returns.

Names follow segysak: dims ``iline``, ``xline`` (``cdp`` for 2-D lines) and ``twt``
(ms) or ``depth`` (m or ft); coords ``cdp_x`` and ``cdp_y``; variable ``data``.

The package's modules follow the read: :mod:`~horizon.io.segy.layout` (the file
header), :mod:`~horizon.io.segy.headers` (the trace-header pass),
:mod:`~horizon.io.segy.geometry` (line bytes, grid, trace map),
:mod:`~horizon.io.segy.samples` (decoding), :mod:`~horizon.io.segy.backend` (the lazy
array) and :mod:`~horizon.io.segy.reader` (:func:`open_segy`, :func:`describe_segy`).
"""
from __future__ import annotations

from .backend import SegyBackendArray
from .headers import scan_headers
from .layout import SegyLayout, read_layout
from .reader import describe_segy, open_segy
from .samples import ibm_to_float32

__all__ = ["SegyBackendArray", "SegyLayout", "describe_segy", "ibm_to_float32", "open_segy",
           "read_layout", "scan_headers"]
