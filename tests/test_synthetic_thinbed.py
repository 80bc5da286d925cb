"""Thin-bed packages of the layered generator (horizon.synthetic.thinbed): the truth is a
weak event between two strong ones that splits or pinches out laterally."""
from __future__ import annotations

import numpy as np
import pytest

from horizon.errors import ParameterError
from horizon.synthetic import seismic_section, seismic_volume
from horizon.synthetic import thinbed as TB
from horizon.synthetic.layered import _smooth_field


def _model(n=40, lateral=(30, 30), seed=0):
    rng = np.random.default_rng(seed)
    th = rng.uniform(2.0, 8.0, n)
    depth = np.broadcast_to(np.cumsum(th)[:, None, None], (n, *lateral)).copy()
    coef = np.broadcast_to(rng.normal(0, 0.02, n)[:, None, None], (n, *lateral)).copy()
    return depth, coef, rng


@pytest.mark.parametrize("seed", range(6))
def test_plant_keeps_the_column_in_order_and_builds_the_package(seed):
    depth, coef, rng = _model(seed=seed)
    P = 9.0
    d2, c2, weak, modes = TB.plant(depth, coef, P, 2, 200, 20, rng, _smooth_field)
    assert d2.shape == (depth.shape[0] + 8, 30, 30) and c2.shape == d2.shape
    assert (np.diff(d2, axis=0) >= -1e-9).all()  # still in order: _render needs it
    for w, mode in zip(weak, modes):
        a = w - (2 if mode == "split" else 1)  # the strong contrast above
        b = a + 3
        sa, sw, sb = np.sign(np.median(c2[a])), np.sign(np.median(c2[w])), \
            np.sign(np.median(c2[b]))
        assert sa == sw == sb  # one sign: a weak peak (trough) between two strong ones
        assert np.median(np.abs(c2[w])) < 0.7 * min(np.median(np.abs(c2[a])),
                                                    np.median(np.abs(c2[b])))
        gap_a = d2[w] - d2[a]
        assert 0.6 * P < gap_a.min() and gap_a.max() < 1.45 * P
        if mode == "split":
            climb = d2[w] - d2[w - 1]  # the branch that climbs from W to A
            assert climb.min() < 0.05 * P and climb.max() > 0.85 * gap_a.min()
        else:
            base = d2[w + 1] - d2[w]  # the base of the weak lens: 0 in the pinched band
            assert base.min() < 1e-9 and base.max() > 0.45 * P
            assert np.sign(np.median(c2[w + 1])) == -sw
    # the weak rows are ordered shallow to deep and the rest of the column is pushed down
    assert (np.diff(weak) > 0).all()
    assert d2[-1].min() > depth[-1].min()


def test_plant_refuses_packages_that_do_not_fit():
    depth, coef, rng = _model()
    with pytest.raises(ParameterError, match="thin-bed"):
        TB.plant(depth, coef, 15.0, 3, 200, 20, rng, _smooth_field)


def test_volume_truth_is_the_weak_event_between_two_strong_ones():
    v = seismic_volume(32, 32, 160, reflectivity="layered", n_reflectors=1, noise=0.0,
                       seed=4, thin_beds=True, shape="dipping")
    assert v.horizons.shape == (1, 32, 32)
    h, pol = v.horizons[0], int(v.polarity[0])
    ok = np.isfinite(h)
    assert ok.mean() > 0.3
    P = v.period_samples
    ii, jj = np.nonzero(ok)
    k = np.round(h[ok]).astype(int)
    tr = pol * v.data[ii, jj]  # clean (noise 0)
    at = tr[np.arange(k.size), k]
    # on an extremum of the stated polarity (within a sample of it)
    nb = np.maximum(tr[np.arange(k.size), k - 1], tr[np.arange(k.size), k + 1])
    assert np.mean(at >= nb - 0.05 * np.abs(at)) > 0.95 and (at > 0).mean() > 0.95
    # a stronger event of the same polarity within 1.3 periods above or below, on most
    # traces: the weak event between two strong ones
    r = int(np.ceil(1.3 * P))
    win = np.stack([tr[np.arange(k.size), np.clip(k + o, 0, v.data.shape[2] - 1)]
                    for o in range(-r, r + 1) if abs(o) >= 0.5 * P], axis=1)
    ratio = win.max(axis=1) / at
    assert np.mean(ratio > 1.0) > 0.85 and np.median(ratio) > 1.3


def test_default_mode_unchanged_and_sparse_refused():
    kw = {"reflectivity": "layered", "n_reflectors": 2, "noise": 0.2, "seed": 3}
    a = seismic_volume(20, 20, 160, **kw)
    b = seismic_volume(20, 20, 160, thin_beds=False, **kw)
    np.testing.assert_array_equal(a.data, b.data)
    np.testing.assert_array_equal(a.horizons, b.horizons)
    c = seismic_volume(20, 20, 160, thin_beds=True, **{**kw, "n_reflectors": 1})
    assert not np.array_equal(a.data, c.data)
    with pytest.raises(ParameterError, match="layered"):
        seismic_volume(20, 20, 160, thin_beds=True)
    s = seismic_section(60, 160, reflectivity="layered", n_reflectors=1, seed=2,
                        thin_beds=True)
    assert s.horizons.shape == (1, 60)


def test_slow_kind_plants_only_slow_splits_whose_larger_share_climbs():
    depth, coef, rng = _model(seed=1)
    _d2, c2, weak, modes = TB.plant(depth, coef, 8.0, 2, 200, 20, rng, _smooth_field,
                                    kind="slow")
    assert modes == ("split", "split")
    for w in weak:
        climb, stay = np.median(np.abs(c2[w - 1])), np.median(np.abs(c2[w]))
        assert climb > stay  # the branch that climbs into the event above is the larger
    with pytest.raises(ParameterError, match="thin_beds"):
        seismic_volume(20, 20, 160, reflectivity="layered", n_reflectors=1,
                       thin_beds="fast")


@pytest.mark.parametrize("seed", range(3))
def test_cycle_kind_climbs_one_full_cycle_into_the_strong_event_above(seed):
    depth, coef, rng = _model(seed=seed)
    P = 8.0
    d2, c2, weak, modes = TB.plant(depth, coef, P, 2, 200, 20, rng, _smooth_field,
                                   kind="cycle")
    assert modes == ("cycle", "cycle")
    assert (np.diff(d2, axis=0) >= -1e-9).all()
    for w in weak:
        a, x, b = d2[w - 2], d2[w - 1], d2[w + 1]
        gap_a, gap_b = d2[w] - a, b - d2[w]
        # the strong events 0.9-1.1 periods from the weak one (+- a few % laterally)
        assert 0.8 * P < gap_a.min() and gap_a.max() < 1.2 * P
        assert 0.8 * P < gap_b.min() and gap_b.max() < 1.2 * P
        # the climbing branch starts on W and rides towards A (all the way where the
        # ramp ends inside the grid: one full cycle), on a long ramp
        climbed = (d2[w] - x) / gap_a
        assert climbed.min() < 1e-9 and 0.5 < climbed.max() <= 1 + 1e-9
        moving = (climbed > 1e-6) & (climbed < 1 - 1e-6)
        assert moving.mean() > 0.2
        # it carries the larger share; the lower branch stays (the truth)
        assert np.median(np.abs(c2[w - 1])) > np.median(np.abs(c2[w])) > 0


def test_cycle_kind_truth_is_kept_beyond_the_fork():
    kw = {"reflectivity": "layered", "n_reflectors": 1, "noise": 0.0, "seed": 5,
          "shape": "dipping"}
    v = seismic_volume(48, 48, 180, thin_beds="cycle", **kw)
    h = v.horizons[0]
    ok = np.isfinite(h)
    assert ok.mean() > 0.4
    # NaN only at the fork (where the two branches make one composite peak): the truth
    # has points on both sides of the NaN band, not only the piece around the seed
    from scipy.ndimage import label

    _lab, n = label(ok)
    assert n >= 2 or ok.mean() > 0.9
    old = seismic_volume(48, 48, 180, thin_beds=True, **kw)
    assert not np.array_equal(old.data, v.data)
