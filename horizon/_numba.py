"""The one place that sets numba options for every kernel of horizon.

``cache=True`` so a new process loads compiled kernels from disk instead of compiling;
fastmath without the no-NaN / no-Inf flags, because seismic and raster data have gaps and
the kernels test for them, and without ``reassoc``, so sums keep their order and results
do not depend on how a compilation vectorised them (measured: no slower without it).

Compile time (a cold cache): no kernel is called as a first-class function, so none
gets the C-callable wrapper (``no_cfunc_wrapper``); kernels called only by other
kernels (:func:`jit_internal`: ``_curve_eval``, ``optimize_curve``, ``_lag_ncc_work``
...) get no Python wrapper either. Each kernel compiles for one signature: the Python
side fixes dtypes and layouts, and a kernel called from another compiles for the
argument types, never for literal constants (:func:`_by_type`). Whole-volume
``prange`` passes whose outputs do not depend on the schedule compile their parallel
kernel only for large inputs (:func:`jit_parallel_sized`). ``benchmarks/
compile_profile.py`` lists what compiles, ``benchmarks/compile_passes.py`` where the
time goes.
"""

from __future__ import annotations

import functools
import types as pytypes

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


def jit_parallel_sized(min_size):
    """Decorator for a ``numba.prange`` kernel that pays only on large inputs: one body,
    two kernels, chosen per call by the size of the first argument (an array): serial
    below ``min_size`` elements, parallel from it. A small input (every first session,
    the tests, small volumes) compiles only the serial kernel, ~3x cheaper than the
    parallel one; results are the same (each prange iteration writes its own outputs).

    The serial kernel is compiled from a copy of the function under its own qualified
    name, so that the two have separate disk-cache entries (numba keys a cache entry by
    the function's name, signature and bytecode, not by ``parallel``).
    """
    def decorate(func):
        twin = pytypes.FunctionType(func.__code__, func.__globals__, func.__name__,
                                    func.__defaults__, func.__closure__)
        twin.__qualname__ = func.__qualname__ + "_serial"
        twin.__module__ = func.__module__
        twin.__doc__ = func.__doc__
        serial = jit(twin)
        parallel = jit_parallel(func)

        @functools.wraps(func)
        def kernel(*args):
            return (parallel if args[0].size >= min_size else serial)(*args)

        kernel.serial = serial
        kernel.parallel = parallel
        return kernel

    return decorate
