"""Borrowed array views for the march's inner calls: no reference counting.

numba counts references to every array it passes to a compiled call or reads out of a
struct, with an atomic add on the array's memory record at each end. The march passes
its ~14 work arrays into the objective at every evaluation (tens per segment), and the
atomics took about 60 % of the march's time (``perf`` on one-seed surfaces: samples in
``NRT_incref`` / ``NRT_decref``, called from ``_curve_eval``, ``optimize_curve``,
``scan_slope`` and ``march_curve``). A *borrowed* view (:func:`borrow`) is the same
array (data pointer, shape, strides) without a memory record: numba's reference
counting skips it (a null test), and nothing else changes, so every number the march
computes stays bit for bit the same.

The owner must outlive the view: borrow only arrays that a caller keeps referenced for
as long as the view is used (arguments of the function, or locals kept alive to the
end with :func:`keep_alive`), and never return or store a view beyond that.
"""

from __future__ import annotations

import numba
from numba.core import types
from numba.extending import intrinsic

try:  # numba's array-struct helpers (0.59 .. 0.68 at least)
    from numba.np.arrayobj import make_array, populate_array
except ImportError:  # pragma: no cover - another numba: the plain arrays (slower, the same)
    make_array = populate_array = None


def _borrow(typingctx, arr):
    """``arr`` itself as a view without a memory record (see the module docstring)."""
    if not isinstance(arr, types.Array):
        return None

    def codegen(context, builder, sig, args):
        src = make_array(arr)(context, builder, value=args[0])
        dst = make_array(arr)(context, builder)
        populate_array(dst, data=src.data, shape=src.shape, strides=src.strides,
                       itemsize=src.itemsize, meminfo=None)
        return dst._getvalue()

    return arr(arr), codegen


def _keep_alive(typingctx, obj):
    """A use of ``obj`` that emits no code: numba keeps a variable (and the arrays it
    owns) alive up to its last use, so a :func:`borrow`'s owner is kept to this point."""

    def codegen(context, builder, sig, args):
        return context.get_dummy_value()

    return types.none(obj), codegen


if numba.config.DISABLE_JIT:  # plain Python (tests/test_kernels_nojit.py): nothing to skip
    def borrow(arr):
        """``arr`` itself."""
        return arr

    def keep_alive(obj):
        """Nothing: Python keeps ``obj`` alive."""
elif populate_array is None:
    @numba.njit(inline="always")
    def borrow(arr):
        """``arr`` itself (reference counted as usual)."""
        return arr

    @numba.njit(inline="always")
    def keep_alive(obj):
        """Nothing."""
else:
    borrow = intrinsic(_borrow)
    keep_alive = intrinsic(_keep_alive)
