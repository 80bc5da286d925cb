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


@pytest.mark.parametrize("shape", [(16, 16), (1, 7), (7, 1), (5, 6, 4), (23,)])
@pytest.mark.parametrize("size", [1, 2, 5])
def test_box_min_is_scipys_minimum_filter(shape, size):
    a = np.random.default_rng(sum(shape) + size).standard_normal(shape)
    assert np.array_equal(F.box_min(a, size),
                          ndimage.minimum_filter(a, size=size, mode="nearest"))


@pytest.mark.parametrize("shape", [(20, 32, 32), (9, 1, 14), (40, 37), (1,), (3, 4, 5)])
@pytest.mark.parametrize("sigma", [(0.0, 1.5, 1.5), 0.7, (2.5, 0.0, 3.0)])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_gaussian_is_scipys_gaussian_filter(shape, sigma, dtype):
    if np.ndim(sigma) and len(sigma) != len(shape):
        sigma = sigma[:len(shape)] + (1.0,) * (len(shape) - len(sigma))
    a = np.random.default_rng(len(shape)).standard_normal(shape).astype(dtype)
    ref = ndimage.gaussian_filter(a, sigma, mode="nearest")
    out = F.gaussian(a, sigma)
    assert out.dtype == ref.dtype
    # scipy's weights and its symmetric-kernel order of operations: bit for bit
    assert np.array_equal(out, ref)


def test_gaussian_against_brute_force_and_of_a_large_array():
    rng = np.random.default_rng(3)
    a = rng.standard_normal(30)
    x = np.arange(-4, 5)
    w = np.exp(-0.5 * x ** 2)
    w /= w.sum()
    pad = np.pad(a, 4, mode="edge")
    brute = np.array([pad[i:i + 9] @ w for i in range(30)])
    np.testing.assert_allclose(F.gaussian(a, 1.0), brute, atol=1e-13)
    big = rng.standard_normal((4, 100, 100))
    assert big.size >= F.LARGE
    assert np.array_equal(F.gaussian(big, (0.0, 2.0, 2.0)),
                          ndimage.gaussian_filter(big, (0.0, 2.0, 2.0), mode="nearest"))


@pytest.mark.parametrize("order", [1, 2, 3])
def test_spline_at_is_scipys_map_coordinates(order):
    rng = np.random.default_rng(order)
    for ny, nx in ((32, 32), (1, 9), (7, 1), (5, 13)):
        frame = rng.standard_normal((ny, nx))
        y = rng.uniform(-6.0, ny + 6.0, 200)
        x = rng.uniform(-6.0, nx + 6.0, 200)
        y[:40] = np.round(y[:40])  # on a knot, and half way between knots
        x[20:60] = np.round(x[20:60]) + 0.5
        ref = ndimage.map_coordinates(frame, np.stack([y, x]), order=order,
                                      prefilter=False, mode="nearest")
        assert np.array_equal(F.spline_at(frame, y, x, order), ref)


def test_spline_at_against_the_basis():
    # degree 1 inside the frame: bilinear interpolation
    frame = np.arange(20.0).reshape(4, 5) ** 2
    y, x = np.array([1.25, 2.5]), np.array([0.5, 3.75])
    bil = [(1 - fy) * ((1 - fx) * frame[iy, ix] + fx * frame[iy, ix + 1])
           + fy * ((1 - fx) * frame[iy + 1, ix] + fx * frame[iy + 1, ix + 1])
           for iy, ix, fy, fx in zip(np.floor(y).astype(int), np.floor(x).astype(int),
                                     y % 1, x % 1)]
    np.testing.assert_allclose(F.spline_at(frame, y, x, 1), bil, atol=1e-12)
    # every degree reproduces a constant, and weights sum to one
    for order in (1, 2, 3):
        np.testing.assert_allclose(F.spline_at(np.full((6, 6), 2.5), y, x, order), 2.5)
    with pytest.raises(ValueError):
        F.spline_at(frame, y, x, 4)
