"""The one place that sets numba options for every kernel of horizon.

``cache=True`` so a new process loads compiled kernels from disk instead of compiling;
fastmath without the no-NaN / no-Inf flags, because seismic and raster data have gaps and
the kernels test for them, and without ``reassoc``, so sums keep their order and results
do not depend on how a compilation vectorised them (measured: no slower without it).
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}

#: Decorator for serial kernels.
jit = numba.njit(cache=True, fastmath=FASTMATH, nogil=True)

#: Decorator for small helpers inlined into kernels.
jit_inline = numba.njit(cache=True, fastmath=FASTMATH, nogil=True, inline="always")


def jit_parallel(func):
    """Decorator for kernels with a ``numba.prange`` outer loop."""
    return numba.njit(cache=True, fastmath=FASTMATH, nogil=True, parallel=True)(func)
