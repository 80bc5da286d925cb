import numpy as np
import pytest

from benchmarks.baselines import snake_curve, snake_to_curve, snake_track
from benchmarks.baselines.snake import _kass_matrix
from horizon.errors import DataError, SeedError


def test_snake_curve_follows_line(bright_line):
    img, true = bright_line
    w = img.shape[1]
    sn = snake_curve(img, (true[0], 0), (true[-1], w - 1), max_iter=1500)
    assert sn.shape == (w, 2)
    np.testing.assert_allclose(sn[0], (true[0], 0))
    np.testing.assert_allclose(sn[-1], (true[-1], w - 1))
    curve = snake_to_curve(sn, 1, w)
    assert not np.isnan(curve).any()
    assert np.max(np.abs(curve - true)) < 2.5
    # and it actually moved toward the line from the straight initialisation
    straight = np.linspace(true[0], true[-1], w)
    assert np.mean(np.abs(curve - true)) < 0.5 * np.mean(np.abs(straight - true))


def test_snake_track_follows_blob(moving_blob):
    st, true = moving_blob
    tr = snake_track(st, true[0], true[-1])
    assert tr.shape == true.shape
    np.testing.assert_allclose(tr[[0, -1]], true[[0, -1]])
    assert np.max(np.hypot(*(tr - true).T)) < 2.0


def test_kass_matrix_is_energy_hessian():
    rng = np.random.default_rng(0)
    p = rng.standard_normal(9)
    a = _kass_matrix(9, 0.1, 1.0)
    e = 0.1 * np.sum(np.diff(p) ** 2) + 1.0 * np.sum(np.diff(p, 2) ** 2)
    assert p @ a @ p == pytest.approx(e)


def test_snake_to_curve_and_validation():
    sn = np.array([[1.0, 0.0], [3.0, 2.0], [2.0, 4.0]])
    np.testing.assert_allclose(snake_to_curve(sn, 1, 6), [1, 2, 3, 2.5, 2, np.nan])
    with pytest.raises(SeedError):
        snake_curve(np.zeros((10, 10)), (0, 0), (20, 5))
    with pytest.raises(DataError):
        snake_track(np.zeros((2, 5, 5)), (0, 0), (1, 1))
