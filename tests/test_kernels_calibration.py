"""The surface features' median kernel against a plain-NumPy median (and scipy's)."""

import numpy as np
import pytest
from scipy.ndimage import median_filter

from horizon import calibration as CAL
from horizon._kernels_calibration import median_nearest


def median_nearest_ref(x, si, sj):
    """Median over the si x sj box, edges replicated: NumPy only."""
    p = np.pad(x, ((si // 2, si // 2), (sj // 2, sj // 2)), mode="edge")
    win = np.lib.stride_tricks.sliding_window_view(p, (si, sj))
    return np.median(win.reshape(x.shape + (si * sj,)), axis=-1)


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (3, 2), (9, 13), (40, 31)])
@pytest.mark.parametrize("size", [(5, 5), (5, 1), (1, 5), (3, 3), (1, 1)])
def test_median_nearest_matches_numpy_and_scipy(shape, size):
    rng = np.random.default_rng(sum(shape) + 7 * size[0] + size[1])
    # ties (rounded values) and repeated edges exercise the ordering
    x = np.round(rng.normal(0.0, 3.0, shape), 1)
    out = np.empty(shape)
    median_nearest(x, size[0], size[1], out)
    np.testing.assert_array_equal(out, median_nearest_ref(x, *size))
    np.testing.assert_array_equal(out, median_filter(x, size=size, mode="nearest"))


def test_surface_median_helper_is_scipy_bit_for_bit():
    rng = np.random.default_rng(3)
    z = np.cumsum(rng.normal(0.0, 0.7, (30, 45)), axis=1) + 50.0
    np.testing.assert_array_equal(CAL._median(z, (5, 5)),
                                  median_filter(z, size=5, mode="nearest"))
    g = np.diff(z, axis=0)
    np.testing.assert_array_equal(CAL._median(g, (5, 1)),
                                  median_filter(g, size=(5, 1), mode="nearest"))
    assert CAL._median(np.empty((0, 4)), (5, 5)).shape == (0, 4)


def test_take_rows_is_boolean_take():
    rng = np.random.default_rng(8)
    from horizon._kernels_calibration import take_rows

    for n in (0, 1, 17):
        x = rng.normal(size=(n, 5))
        m = rng.uniform(size=n) > 0.4
        out = np.full((int(m.sum()), 5), np.nan)
        assert take_rows(x, m, out) == m.sum()
        np.testing.assert_array_equal(out, x[m])


def test_probability_and_stack_equal_the_numpy_spelling():
    # probability() gathers each side's rows with the kernel: the values of x[sel]
    rng = np.random.default_rng(9)
    F = 4
    model = {"split": 1, "models": [
        {"mean": rng.normal(size=F), "scale": rng.uniform(0.5, 2, F),
         "weights": rng.normal(size=F), "bias": 0.3} for _ in range(2)]}
    x = rng.normal(size=(6, 7, F))
    x[..., 1] = rng.uniform(size=(6, 7)) > 0.5
    want = np.empty((6, 7))
    for k, m in enumerate(model["models"]):
        sel = (x[..., 1] > 0.5) == bool(k)
        want[sel] = CAL._logistic(x[sel], m)
    np.testing.assert_array_equal(CAL.probability(x, model), want)
    np.testing.assert_array_equal(CAL.probability(x[0], model), want[0])
    for parts in ([rng.normal(size=(3, 4)), np.ones((3, 4), np.float32),
                   np.zeros((3, 4), bool)],  # float64 2-D: the kernel
                  [rng.normal(size=(5, 2)).astype(np.float32)] * 3,  # NumPy
                  [rng.normal(size=7), rng.normal(size=7)]):  # 1-D: NumPy
        got = CAL._stack_last(parts)
        np.testing.assert_array_equal(got, np.stack(parts, axis=-1))
        assert got.dtype == np.stack(parts, axis=-1).dtype
    # non-contiguous inputs: the kernel reads values, not memory
    a = rng.normal(size=(6, 8))
    parts = [a[::2], a[1::2].T.copy().T, np.full((3, 8), 2.5)]
    np.testing.assert_array_equal(CAL._stack_last(parts), np.stack(parts, axis=-1))
