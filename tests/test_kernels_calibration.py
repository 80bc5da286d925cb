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
