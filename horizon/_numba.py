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
from numba.core import types

FASTMATH = {"nsz", "arcp", "contract", "afn"}
_OPTS = {"cache": True, "fastmath": FASTMATH, "nogil": True, "no_cfunc_wrapper": True}


def _by_type(dispatcher):
    """``dispatcher``, compiled for the types of the arguments a kernel calls it with,
    never for their literal values: numba types a constant argument (``f(x, 0)``) as
    ``Literal[int](0)`` and compiles the callee once more for it (and for every other
    constant), next to the signature Python's calls compile. Calls from Python are
    typed by value already."""
    get_call_template = getattr(dispatcher, "get_call_template", None)
    if get_call_template is None:  # NUMBA_DISABLE_JIT: the plain function
        return dispatcher

    def by_type(args, kws):
        return get_call_template(tuple(types.unliteral(a) for a in args),
                                 {n: types.unliteral(a) for n, a in kws.items()})

    dispatcher.get_call_template = by_type
    return dispatcher


_jit = numba.njit(**_OPTS)
_jit_internal = numba.njit(**_OPTS, no_cpython_wrapper=True)


def jit(func):
    """Decorator for serial kernels."""
    return _by_type(_jit(func))


def jit_internal(func):
    """Decorator for kernels called only from other kernels (never from Python): no
    Python wrapper is lowered and compiled for them."""
    return _by_type(_jit_internal(func))


#: :data:`jit_internal` for a kernel whose literal arguments select code at compile
#: time (``_curve_eval``'s ``want_grad``: one specialisation with and one without the
#: gradient), so compiled once per literal value.
jit_internal_literal = _jit_internal

#: Decorator for small helpers inlined into kernels.
jit_inline = numba.njit(**_OPTS, inline="always")


def jit_parallel(func):
    """Decorator for kernels with a ``numba.prange`` outer loop."""
    return _by_type(numba.njit(**_OPTS, parallel=True)(func))

