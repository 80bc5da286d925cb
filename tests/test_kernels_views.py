"""Borrowed views (horizon.kernels.views): the same array, without reference counting."""

from __future__ import annotations

import numpy as np

from horizon._numba import jit
from horizon.kernels.views import borrow, keep_alive


@jit
def _through_view(a, b):
    """Write through borrowed views of ``a`` (2-D) and a fresh array; read them back."""
    own = np.zeros(b.shape[0])
    va = borrow(a)
    vo = borrow(own)
    for i in range(va.shape[0]):
        for j in range(va.shape[1]):
            va[i, j] += 1.0
    for i in range(vo.shape[0]):
        vo[i] = b[i] * 2.0
    s = 0.0
    for i in range(own.shape[0]):  # the owner sees what the view wrote
        s += own[i]
    keep_alive(own)
    return s, va.shape[0], va.shape[1], va.strides[0], va.strides[1]


def test_borrow_is_the_same_array():
    a = np.arange(12.0).reshape(3, 4)
    b = np.arange(5.0)
    s, n0, n1, s0, s1 = _through_view(a, b)
    np.testing.assert_array_equal(a, np.arange(12.0).reshape(3, 4) + 1.0)
    assert s == 2.0 * b.sum()
    assert (n0, n1, s0, s1) == (3, 4, a.strides[0], a.strides[1])
    # a strided view keeps its strides
    base = np.arange(24.0).reshape(4, 6)
    c = base[::2, 1::2]
    _, n0, n1, s0, s1 = _through_view(c, b)
    assert (n0, n1, s0, s1) == (2, 3, c.strides[0], c.strides[1])
    want = np.arange(24.0).reshape(4, 6)
    want[::2, 1::2] += 1.0  # only the view's elements moved
    np.testing.assert_array_equal(base, want)
