"""horizon.multi_vote's bounded isochron carry (VOTE_FILL_REACH) and horizon.multi_plain's
stacked event snap of plain sets."""

import numpy as np
import pytest

import horizon
import horizon.multi_plain as MP
import horizon.multi_vote as MV
from horizon.multi_vote import _fill_nearest


def test_fill_within_unbounded_is_fill_nearest_and_bound_leaves_far_nan():
    rng = np.random.default_rng(0)
    a = np.full((30, 40), np.nan)
    a[3:6, 4:7] = rng.normal(80, 3, (3, 3))
    a[20, 30] = 91.0
    np.testing.assert_array_equal(MV.fill_within(a, None), _fill_nearest(a))
    b = MV.fill_within(a, 4.0)
    from scipy.ndimage import distance_transform_edt

    dist = distance_transform_edt(np.isnan(a))
    near = dist <= 4.0
    np.testing.assert_array_equal(b[near], _fill_nearest(a)[near])
    assert np.isnan(b[~near]).all() and (~near).any()


def _event_volume(shift_patch=0.0, noise=0.3, seed=1):
    """A Ricker trough (period 4 samples) on a gently dipping surface, sigma ``noise``
    of its peak, and the surface ``shift_patch`` samples off over one patch."""
    rng = np.random.default_rng(seed)
    ni, nx, ns = 24, 26, 80
    ii, jj = np.indices((ni, nx))
    z = 40.0 + 0.08 * ii + 0.05 * jj
    t = np.arange(ns)[None, None, :] - z[..., None]
    f = 1.0 / 4.0
    ricker = (1 - 2 * (np.pi * f * t) ** 2) * np.exp(-(np.pi * f * t) ** 2)
    vol = -ricker + noise * rng.normal(size=ricker.shape)
    off = z.copy()
    off[5:15, 6:18] += shift_patch
    return vol, z, off


def test_stacked_snap_returns_an_offset_patch_to_its_event():
    vol, z, off = _event_volume(shift_patch=1.5)
    out = MP.stacked_snap(vol, off, -1, 4.0, reach=0.5, radius=2)
    patch = np.zeros(z.shape, bool)
    patch[5:15, 6:18] = True
    inner = patch.copy()
    inner[:7] = inner[13:] = False  # away from the patch's border (mixed boxes)
    inner[:, :8] = inner[:, 16:] = False
    assert np.abs(off - z)[inner].min() > 1.0
    assert np.abs(out - z)[inner].max() < 0.5
    # the right points stay right (moves under EVENT_SNAP_MIN_MOVE are not made)
    far = ~patch
    assert np.mean(np.abs(out - z)[far] <= 1.0) == 1.0
    # a point with no event of that sign within the reach does not move
    same = MP.stacked_snap(vol, z + 2.0, -1, 4.0, reach=0.2, radius=2)
    assert np.mean(same == z + 2.0) > 0.95


def test_stacked_snap_keeps_nan_and_the_other_polarity_goes_the_other_way():
    vol, z, _ = _event_volume(noise=0.0)
    zz = z.copy()
    zz[0, 0] = np.nan
    out = MP.stacked_snap(vol, zz, -1, 4.0, reach=0.5, radius=1)
    assert np.isnan(out[0, 0])
    # a peak sought from the trough: the side lobes are 1.5-2.5 samples away, beyond
    # a reach of 0.3 period (1.2 samples): nothing moves
    same = MP.stacked_snap(vol, z, 1, 4.0, reach=0.3, radius=1)
    np.testing.assert_array_equal(same, z)


@pytest.mark.parametrize("snap", [None, 0.5])
def test_trace_surfaces_with_event_snap(monkeypatch, snap):
    monkeypatch.setattr(MP, "EVENT_SNAP", snap)
    v = horizon.synthetic.seismic_volume(20, 20, 120, n_reflectors=2, seed=0)
    seeds = [(10, 10, float(v.horizons[r, 10, 10])) for r in range(2)]
    res = horizon.trace_surfaces(v.data, seeds)
    z = res.sample_index
    with np.errstate(invalid="ignore"):
        assert np.all(~(np.diff(z, axis=0) < 1.0))
        p1 = [np.nanmean(np.abs(z[r] - v.horizons[r]) <= 1) for r in range(2)]
    assert min(p1) > 0.95
