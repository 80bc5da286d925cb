"""The feature width at the seed: candidates from the ridge response over scale, chosen
by how the learnt band holds along the feature (model.band_consistency,
feature._choose_width)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from horizon import trace_curve
from horizon.freecurve import feature, measure_feature, model
from horizon.freecurve.model import (
    band_consistency,
    model_features,
    model_membership,
    window_membership,
)


def _band(width, h=200, w=200, end=None):
    """A membership image: 1 inside a vertical band of ``width`` px centred on column
    100 (rows < ``end`` only, when given), 0 elsewhere."""
    cc = np.arange(w)[None, :].repeat(h, 0)
    p = (np.abs(cc - 100.0) <= width / 2.0).astype(float)
    if end is not None:
        p[end:] = 0.0
    return p


def test_band_consistency_holds_on_a_clean_band_of_the_right_width():
    p = _band(20)
    c = band_consistency(p, 100.0, 100.0, (1.0, 0.0), 20.0)
    assert c.share == pytest.approx(1.0)
    assert c.contrast == pytest.approx(1.0)
    assert c.stations >= 17  # every ~6.7 px out to 60 px each way
    assert len(c.widths) == c.stations  # the band's run at every station
    np.testing.assert_allclose(c.widths, 21.0, atol=1.01)  # 21 pixels >= 0.5
    # a 6 px candidate's stations see no run near their centre of its width: none
    # fits, but the runs they see are still reported where they centre near the track
    assert all(w > 12 for w in band_consistency(p, 100.0, 100.0, (1.0, 0.0), 6.0).widths)
    # a candidate 3x too narrow or too wide does not hold anywhere
    assert band_consistency(p, 100.0, 100.0, (1.0, 0.0), 6.0).share == 0.0
    assert band_consistency(p, 100.0, 100.0, (1.0, 0.0), 60.0).share == 0.0


def test_band_consistency_counts_where_the_band_ends_and_follows_a_slant():
    # the band widens 2.5x 20 px below the seed: the stations there fail
    p = np.maximum(_band(16), _band(40))
    p[:120] = _band(16)[:120]
    c = band_consistency(p, 100.0, 100.0, (1.0, 0.0), 16.0)
    assert 0.45 < c.share < 0.75
    # the band ends there instead: not judged (hidden, or its end) ...
    assert band_consistency(_band(16, end=120), 100.0, 100.0, (1.0, 0.0), 16.0).share == 1.0
    # ... but at most half the stations are dropped so: a 40 px stub holds on 7 of 19
    stub = _band(16, end=120)
    stub[:80] = 0.0
    c = band_consistency(stub, 100.0, 100.0, (1.0, 0.0), 16.0)
    assert c.share == pytest.approx(7 / (0.5 * c.stations), abs=0.06)
    # a band slanted 20 degrees off the seed's direction is followed (centre updates)
    rr, cc = np.indices((200, 200), dtype=float)
    t = np.deg2rad(20.0)
    d = np.abs((cc - 100.0) * np.cos(t) - (rr - 100.0) * np.sin(t))
    c2 = band_consistency((d <= 8.0).astype(float), 100.0, 100.0, (1.0, 0.0), 16.0)
    assert c2.share > 0.9
    # one side unbounded (an edge, not a band): no station holds
    assert band_consistency((cc >= 92).astype(float), 100.0, 100.0, (1.0, 0.0),
                            16.0).share == 0.0


def _highway(width=36.0, h=240, w=240, seed=0, crown=False):
    """An RGB road ``width`` px wide on textured grass, running down the rows at column
    120, with a bright double centre line (paint much brighter than the road's contrast
    to the grass) and dashed lane lines; ``crown``: a tree crown covering most of the
    road's width 40 px below the seed."""
    rng = np.random.default_rng(seed)
    rr, cc = np.indices((h, w), dtype=float)
    grass = np.array([0.25, 0.42, 0.18])
    img = grass[:, None, None] * (1 + 0.25 * gaussian_filter(rng.standard_normal((h, w)), 2.0)
                                  * 3)[None]
    v = cc - 120.0
    road = np.abs(v) <= width / 2
    img[:, road] = np.array([0.42, 0.42, 0.44])[:, None]
    centre = (np.abs(np.abs(v) - 1.2) <= 0.6)
    img[:, centre] = 0.95
    lanes = (np.abs(np.abs(v) - width / 4) <= 0.6) & ((rr % 24) < 10)
    img[:, lanes] = 0.9
    if crown:
        m = np.hypot(rr - 160.0, cc - 126.0) < 0.45 * width
        img[:, m] = np.array([0.10, 0.22, 0.08])[:, None] * (
            1 + 0.3 * gaussian_filter(rng.standard_normal((h, w)), 1.0))[m][None]
    img = img + 0.02 * rng.standard_normal(img.shape)
    return np.clip(img, 0, 1)


@pytest.mark.parametrize("seed", [0, 1])
def test_a_seed_on_a_wide_roads_centre_line_picks_the_roads_width(seed, monkeypatch):
    img = _highway(seed=seed)
    f = measure_feature(img, (120.0, 120.0), channel="auto")
    assert f.model is not None
    assert 36.0 / 1.4 < f.width < 36.0 * 1.4
    assert len(f.width_trials) >= 2
    cands = f.to_dict()["width_candidates"]  # reported in the result's info["scale"]
    assert max(c["width_px"] for c in cands) == pytest.approx(f.width)
    # the first guess alone (the seed colour's band) is the paint line
    monkeypatch.setattr(feature, "WIDTH_SEARCH", False)
    narrow = measure_feature(img, (120.0, 120.0), channel="auto")
    assert narrow.width < 10.0


def test_a_seed_on_a_plain_road_keeps_its_width():
    # no marks: the first guess is the road and holds; no wider candidate replaces it
    rng = np.random.default_rng(3)
    _rr, cc = np.indices((220, 220), dtype=float)
    img = np.array([0.25, 0.42, 0.18])[:, None, None] * (
        1 + 0.5 * gaussian_filter(rng.standard_normal((220, 220)), 2.0))[None]
    road = np.abs(cc - 110.0) <= 9.0
    img[:, road] = np.array([0.42, 0.42, 0.44])[:, None]
    img = np.clip(img + 0.02 * rng.standard_normal(img.shape), 0, 1)
    f = measure_feature(img, (110.0, 110.0), channel="auto")
    assert 18.0 / 1.3 < f.width < 18.0 * 1.3


@pytest.mark.parametrize("seed", [0, 1])
def test_a_seed_before_a_tree_crown_on_a_wide_road_picks_the_roads_width(seed, monkeypatch):
    # the crown hides the road (and its centre line) 14-46 px below the seed: those
    # stations are not judged, so the road's band still holds along the rest
    img = _highway(crown=True, seed=seed)
    f = measure_feature(img, (130.0, 120.0), channel="auto")
    assert 36.0 / 1.4 < f.width < 36.0 * 1.4
    # judged there, the road's band holds on too few stations to replace the first guess
    monkeypatch.setattr(model, "CONSIST_HIDDEN", -1.0)
    assert measure_feature(img, (130.0, 120.0), channel="auto").width < 10.0


def _shadowed_road(seed, width=16.0, h=240, w=240, factor=0.45, angle=0.3):
    """An RGB road on textured grass with two building shadows across it (70 and 22 px
    long, the bands scaled by ``factor``); returns the image and the distance (px) to
    the centreline."""
    rng = np.random.default_rng(seed)
    rr, cc = np.indices((h, w), dtype=float)
    d = np.abs(-(rr - h / 2) * np.sin(angle) + (cc - w / 2) * np.cos(angle))
    u = (rr - h / 2) * np.cos(angle) + (cc - w / 2) * np.sin(angle)
    img = np.array([0.25, 0.42, 0.18])[:, None, None] * (
        1 + 0.6 * gaussian_filter(rng.standard_normal((h, w)), 2.0))[None]
    img[:, d <= width / 2] = np.array([0.45, 0.45, 0.47])[:, None]
    img = img + 0.02 * rng.standard_normal(img.shape)
    for u0, length in ((55, 70), (-50, 22)):
        img[:, np.abs(u - u0) < length / 2] *= factor
    return np.clip(img, 0, 1), d


def test_window_membership_sees_the_feature_in_shadow(monkeypatch):
    monkeypatch.setattr(model, "SHADOW_GAIN_MAX", 3.0)  # off by default
    img, d = _shadowed_road(0)
    z = (img - np.median(img, (1, 2), keepdims=True)) / img.std((1, 2), keepdims=True)
    f = measure_feature(img, (120.0, 120.0), channel="auto")
    centre, spread = f.centre, f.spread
    z = (img - centre[:, None, None]) / spread[:, None, None]
    rr, cc = np.indices(d.shape, dtype=float)
    u = (rr - 120) * np.cos(0.3) + (cc - 120) * np.sin(0.3)
    road_sun = (d < 4) & (np.abs(u) < 20)
    road_shade = (d < 4) & (np.abs(u - 55) < 25)
    grass_shade = (d > 20) & (np.abs(u - 55) < 25)
    p = window_membership(z, centre, spread, f.model)
    assert p[road_sun].mean() > 0.8
    assert p[road_shade].mean() > 0.7
    assert p[grass_shade].mean() < 0.3
    plain = model_membership(model_features(z), f.model)
    assert window_membership(z, centre, spread, f.model).shape == plain.shape
    assert plain[road_shade].mean() < 0.3  # unlit, the shadowed road is not the road
    np.testing.assert_allclose(p[road_sun], plain[road_sun], atol=0.05)
    monkeypatch.setattr(model, "SHADOW_GAIN_MAX", 1.0)
    np.testing.assert_array_equal(window_membership(z, centre, spread, f.model), plain)


def test_a_road_through_a_long_shadow_is_traced_on_its_centre(monkeypatch):
    img, d = _shadowed_road(1)

    def on_centre():
        c = trace_curve(img, (120.0, 120.0), mode="free")
        r = np.clip(np.round(c.row).astype(int), 0, 239)
        k = np.clip(np.round(c.col).astype(int), 0, 239)
        assert c.length > 200
        return np.mean(d[r, k] <= 3.0)

    plain = on_centre()  # the default: the shadow test off
    monkeypatch.setattr(model, "SHADOW_GAIN_MAX", 3.0)
    lit = on_centre()
    assert lit > 0.97 and lit > plain


def _worn_road(seed, width=36.0, inner=12.0, h=240, w=240):
    """An RGB road ``width`` px wide on textured grass down the rows at column 120, its
    central ``inner`` px darker (worn asphalt): a seed there sees the strip first."""
    rng = np.random.default_rng(seed)
    _rr, cc = np.indices((h, w), dtype=float)
    img = np.array([0.25, 0.42, 0.18])[:, None, None] * (
        1 + 0.5 * gaussian_filter(rng.standard_normal((h, w)), 2.0))[None]
    v = np.abs(cc - 120.0)
    img[:, v <= width / 2] = np.array([0.42, 0.42, 0.44])[:, None]
    img[:, v <= inner / 2] = np.array([0.30, 0.30, 0.33])[:, None]
    img = gaussian_filter(img, (0, 1.0, 1.0)) + 0.02 * rng.standard_normal(img.shape)
    return np.clip(img, 0, 1)


@pytest.mark.parametrize("seed", [0, 2])
def test_the_width_ladder_never_blocks_a_scale_peak(seed, monkeypatch):
    # the rungs (1.6 and 2.2 x the strip's 12 px) are tried after the peaks: tried
    # first, the 26 px rung learnt the strip again and the road's 31 px peak was then
    # skipped as "the same" (seed 2: 13 px)
    img = _worn_road(seed)
    monkeypatch.setattr(feature, "WIDTH_LADDER", (1.6, 2.2))
    f = measure_feature(img, (120.0, 120.0), channel="auto")
    assert f.width == pytest.approx(37.0, abs=2.0)
    monkeypatch.setattr(feature, "WIDTH_LADDER", ())
    assert measure_feature(img, (120.0, 120.0), channel="auto").width == pytest.approx(
        f.width)


def test_the_width_ladder_does_not_widen_a_plain_road(monkeypatch):
    monkeypatch.setattr(feature, "WIDTH_LADDER", (1.6, 2.2))
    test_a_seed_on_a_plain_road_keeps_its_width()
