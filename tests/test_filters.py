"""The NumPy filters of the curve path against the scipy.ndimage filters they replace
there (and a brute-force box mean)."""

import numpy as np
import pytest
from scipy import ndimage

from horizon import _filters as F


@pytest.mark.parametrize("shape", [(17, 40), (3, 5), (120, 301), (1, 9), (9, 1)])
@pytest.mark.parametrize("size", [(9, 13), (3, 3), (1, 5), (4, 6)])
def test_box_mean_is_scipys_uniform_filter(shape, size):
    a = np.random.default_rng(sum(shape) + sum(size)).standard_normal(shape)
    ref = ndimage.uniform_filter(a, size, mode="nearest")
    out = F.box_mean(a, size)
    np.testing.assert_allclose(out, ref, rtol=0, atol=1e-13)
    # the same order of operations as scipy's (1.17): equal bit for bit there
    assert np.array_equal(out, ref)


def test_box_mean_of_a_large_array_is_scipys_too():
    a = np.random.default_rng(2).standard_normal((2, 200, 180))
    assert a.size >= F.LARGE
    out = F.box_mean(a, (9, 13), axes=(1, 2))
    assert np.array_equal(out[1], ndimage.uniform_filter(a[1], (9, 13), mode="nearest"))
    assert np.array_equal(out, np.stack([F._box_mean1d(F._box_mean1d(x, 9, 0), 13, 1)
                                         for x in a]))


def test_box_mean_against_brute_force():
    rng = np.random.default_rng(1)
    a = rng.standard_normal((11, 14))
    size = (5, 7)
    pad = np.pad(a, ((2, 2), (3, 3)), mode="edge")
    brute = np.array([[pad[i:i + 5, j:j + 7].mean() for j in range(14)] for i in range(11)])
    np.testing.assert_allclose(F.box_mean(a, size), brute, atol=1e-12)


@pytest.mark.parametrize("size", [1, 3, 9, 11, 25])
def test_running_max_min_median_are_scipys(size):
    rng = np.random.default_rng(size)
    for n in (1, 5, 40, 300):
        a = rng.standard_normal(n)
        assert np.array_equal(F.running_max(a, size),
                              ndimage.maximum_filter1d(a, size, mode="nearest"))
        assert np.array_equal(F.running_min(a, size),
                              ndimage.minimum_filter1d(a, size, mode="nearest"))
        assert np.array_equal(F.running_median(a, size),
                              ndimage.median_filter(a, size=size, mode="nearest"))


def test_running_median_refuses_an_even_size():
    with pytest.raises(ValueError):
        F.running_median(np.arange(5.0), 4)


def test_distance_to_true_is_scipys_edt():
    rng = np.random.default_rng(3)
    for n, p in ((1, 1.0), (30, 0.1), (200, 0.02), (50, 0.5)):
        m = rng.random(n) < p
        m[rng.integers(n)] = True
        assert np.array_equal(F.distance_to_true(m), ndimage.distance_transform_edt(~m))
    with pytest.raises(ValueError):
        F.distance_to_true(np.zeros(4, bool))
