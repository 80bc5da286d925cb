import numpy as np
import pytest

from benchmarks.baselines import (
    bm3d_otsu_track,
    estimate_noise_sigma,
    nlm_otsu_curve,
    nlm_otsu_track,
)
from horizon.errors import SeedError


def test_nlm_otsu_track_clean_blob(moving_blob):
    st, true = moving_blob
    tr = nlm_otsu_track(st, true[0])
    assert tr.shape == true.shape
    assert np.max(np.hypot(*(tr - true).T)) < 0.5


def test_nlm_otsu_track_noisy_blob(moving_blob):
    st, true = moving_blob
    rng = np.random.default_rng(1)
    tr = nlm_otsu_track(st + 0.1 * rng.standard_normal(st.shape), true[0])
    assert np.max(np.hypot(*(tr - true).T)) < 1.0


def test_nlm_otsu_track_empty_frame_and_distractor(moving_blob):
    st, true = moving_blob
    st = st.copy()
    st[5] = 0.0  # nothing there
    st[7, 2:6, 2:6] = 1.0  # far distractor: the nearest component must win
    tr = nlm_otsu_track(st, true[0])
    assert np.isnan(tr[5]).all()
    ok = np.arange(len(tr)) != 5
    assert np.max(np.hypot(*(tr[ok] - true[ok]).T)) < 0.5


def test_noise_sigma_estimate():
    rng = np.random.default_rng(0)
    f = 0.2 * rng.standard_normal((128, 128))
    assert estimate_noise_sigma(f) == pytest.approx(0.2, rel=0.1)


@pytest.mark.parametrize("axis", [0, 1])
def test_nlm_otsu_curve_line(bright_line, axis):
    img, true = bright_line
    if axis == 0:
        curve = nlm_otsu_curve(img.T, (50, true[50]), axis=0)
    else:
        curve = nlm_otsu_curve(img, (true[50], 50), axis=1)
    assert curve.shape == true.shape
    assert not np.isnan(curve).any()
    assert np.max(np.abs(curve - true)) < 0.5


def test_validation(moving_blob):
    st, _true = moving_blob
    with pytest.raises(SeedError):
        nlm_otsu_track(st, (100, 100))


def test_bm3d_missing_message(moving_blob, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "bm3d", None)  # simulate absence
    with pytest.raises(ImportError, match="bm3d"):
        bm3d_otsu_track(*moving_blob[:1], (10.0, 10.0))
