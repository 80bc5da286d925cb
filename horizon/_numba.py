"""The one place that sets numba options for every kernel of horizon.

``cache=True`` so a new process loads compiled kernels from disk instead of compiling;
fastmath without the no-NaN / no-Inf flags, because seismic and raster data have gaps and
the kernels test for them, and without ``reassoc``, so sums keep their order and results
do not depend on how a compilation vectorised them (measured: no slower without it).

Compile time (a cold cache): no kernel is called as a first-class function, so none
gets the C-callable wrapper (``no_cfunc_wrapper``); kernels called only by other
kernels (:data:`jit_internal`: ``_curve_eval``, ``optimize_curve``) get no Python
wrapper either. Each kernel compiles for
one signature: the Python side fixes dtypes and layouts, and the kernels pass no
literal constants where a variable of the same type would do (``benchmarks/
compile_profile.py`` lists what compiles).
"""

from __future__ import annotations

import numba

FASTMATH = {"nsz", "arcp", "contract", "afn"}
_OPTS = {"cache": True, "fastmath": FASTMATH, "nogil": True, "no_cfunc_wrapper": True}

#: Decorator for serial kernels.
jit = numba.njit(**_OPTS)

#: Decorator for kernels called only from other kernels (never from Python): no Python
#: wrapper is lowered and compiled for them.
jit_internal = numba.njit(**_OPTS, no_cpython_wrapper=True)

#: Decorator for small helpers inlined into kernels.
jit_inline = numba.njit(**_OPTS, inline="always")


def jit_parallel(func):
    """Decorator for kernels with a ``numba.prange`` outer loop."""
    return numba.njit(**_OPTS, parallel=True)(func)
