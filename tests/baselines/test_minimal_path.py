import numpy as np
import pytest

from benchmarks.baselines import (
    minimal_path,
    minimal_path_fmm,
    path_cost,
    path_to_curve,
    path_to_track,
)
from horizon.errors import DataError, SeedError


def _ends(true):
    return (round(true[0]), 0), (round(true[-1]), len(true) - 1)


@pytest.mark.parametrize("eps", [0.01, 1.0])
def test_mcp_follows_bright_line(bright_line, eps):
    img, true = bright_line
    s, e = _ends(true)
    path = minimal_path(img, s, e, eps=eps)
    assert path.ndim == 2 and path.shape[1] == 2 and path.dtype == np.int64
    assert tuple(path[0]) == s and tuple(path[-1]) == e
    curve = path_to_curve(path, 1, img.shape[1])
    assert not np.isnan(curve).any()
    assert np.max(np.abs(curve - true)) <= 1.0


def test_fmm_follows_bright_line(bright_line):
    img, true = bright_line
    s, e = _ends(true)
    path = minimal_path_fmm(img, s, e, eps=0.01)
    assert path.shape[1] == 2
    np.testing.assert_allclose(path[0], s)
    np.testing.assert_allclose(path[-1], e)
    curve = path_to_curve(path, 1, img.shape[1])
    assert np.isnan(curve).sum() == 0
    assert np.max(np.abs(curve - true)) <= 1.0


def test_path_in_stack(moving_blob):
    st, true = moving_blob
    n = st.shape[0]
    s = (0, *np.rint(true[0]).astype(int))
    e = (n - 1, *np.rint(true[-1]).astype(int))
    for fn in (minimal_path, minimal_path_fmm):
        track = path_to_track(fn(st, s, e), n)
        assert track.shape == (n, 2)
        assert not np.isnan(track).any()
        assert np.max(np.abs(track - true)) <= 1.0


def test_cost_is_inverse_speed(bright_line):
    img, _ = bright_line
    c = path_cost(img, (5, 5), eps=0.01)
    np.testing.assert_allclose(c, 0.01 + np.abs(img[5, 5] - img))


def test_nan_is_impassable(bright_line):
    img, true = bright_line
    img = img.copy()
    img[:, 50] = np.nan
    s, e = _ends(true)
    with pytest.raises(SeedError):
        minimal_path(img, s, e)
    img[round(true[50]), 50] = 1.0  # one gap open
    path = minimal_path(img, s, e)
    assert np.isfinite(img[tuple(path.T)]).all()


def test_converters_and_validation():
    p = np.array([[3, 0], [4, 0], [5, 1], [7, 3]])
    np.testing.assert_allclose(path_to_curve(p, 1, 5), [3.5, 5, np.nan, 7, np.nan])
    np.testing.assert_allclose(path_to_curve(p, 0, 8)[3:6], [0, 0, 1])
    tr = path_to_track(np.array([[0, 1, 2], [0, 3, 4], [2, 5, 6]]), 3)
    np.testing.assert_allclose(tr, [[2, 3], [np.nan, np.nan], [5, 6]])
    with pytest.raises(SeedError):
        minimal_path(np.zeros((5, 5)), (0, 0), (9, 9))
    with pytest.raises(DataError):
        minimal_path(np.zeros(5), (0,), (4,))
