"""The feature model learnt at the seed (horizon.freecurve.model) and the tracer's
model channel: membership, width from its profile, the look-ahead's profile test,
edges on the membership's contrast."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter

from horizon import trace_curve
from horizon.freecurve import measure_feature
from horizon.freecurve.model import (
    FeatureModel,
    band_run,
    fit_model,
    learn_model,
    model_features,
    model_membership,
)
from horizon.freecurve.ridge import band_scores, edge_contrast


def test_model_membership_matches_a_numpy_reference():
    rng = np.random.default_rng(0)
    nf = 4
    A = rng.standard_normal((nf, nf))
    B = rng.standard_normal((nf, nf))
    m = FeatureModel(rng.standard_normal(nf), A @ A.T + np.eye(nf), rng.standard_normal(nf),
                     B @ B.T + np.eye(nf), 0.3)
    feats = rng.standard_normal((nf, 5, 6))
    got = model_membership(feats, m)
    want = np.empty((5, 6))
    for i in range(5):
        for j in range(6):
            x = feats[:, i, j]
            df, db = x - m.mu_f, x - m.mu_b
            llr = 0.5 * (db @ m.icov_b @ db - df @ m.icov_f @ df) + m.bias
            want[i, j] = 1.0 / (1.0 + np.exp(-np.clip(llr, -30, 30)))
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-14)


def test_fit_model_separates_two_gaussian_classes():
    rng = np.random.default_rng(1)
    Xf = rng.normal(2.0, 0.3, (400, 3))
    Xb = rng.normal(0.0, 1.0, (400, 3))
    m = fit_model(Xf, Xb)
    pf = model_membership(rng.normal(2.0, 0.3, (3, 200)), m)
    pb = model_membership(rng.normal(0.0, 1.0, (3, 200)), m)
    assert pf.mean() > 0.9 and pb.mean() < 0.2


def test_band_run_finds_the_run_around_zero_with_subpixel_ends():
    v = np.arange(-10, 11, dtype=float)
    prof = np.clip(1.0 - np.abs(v - 1.0) / 5.0, 0, 1)  # 0.5 at v = -1.5 and 3.5
    left, right = band_run(prof, v)
    assert left == pytest.approx(-1.5) and right == pytest.approx(3.5)
    # a run that leaves the profile has no end there; nothing above: None
    assert band_run(np.where(v < 2, 1.0, 0.0), v)[0] is None
    assert band_run(np.zeros_like(v), v) is None


def test_band_scores_match_a_pointwise_reference():
    def sample(r, c):
        return np.exp(-0.5 * ((np.asarray(c) - 20.0) / 4.0) ** 2)  # a band along rows

    rows = np.array([[10.0, 12.0]])
    cols = np.array([[20.0, 23.0]])
    head = np.array([[0.0, 0.3]])
    got = band_scores(sample, rows, cols, head, 2.0, 9.0)
    edge = band_scores(sample, rows, cols, head, 2.0, 9.0, side=1.0)
    for k in range(2):
        r, c, a = rows[0, k], cols[0, k], head[0, k]
        nr, nc = -np.sin(a), np.cos(a)
        inner = np.mean([sample(r, c), sample(r + 2 * nr, c + 2 * nc),
                         sample(r - 2 * nr, c - 2 * nc)])
        outer = 0.5 * (sample(r + 9 * nr, c + 9 * nc) + sample(r - 9 * nr, c - 9 * nc))
        assert got[0, k] == pytest.approx(inner - outer)
        assert edge[0, k] == pytest.approx(sample(r - 2 * nr, c - 2 * nc) -
                                           sample(r + 2 * nr, c + 2 * nc))


def test_edge_contrast_matches_finite_differences():
    rng = np.random.default_rng(2)
    img = gaussian_filter(rng.standard_normal((60, 70)), 3.0)  # smooth: FD are exact
    sigma = 2.0
    sm = gaussian_filter(img, sigma, mode="nearest")
    gr, gc = np.gradient(sm)
    want = sigma * np.hypot(gr, gc)
    got = edge_contrast(img, sigma)
    inner = (slice(8, -8), slice(8, -8))
    assert np.median(np.abs(got - want)[inner]) < 0.05 * np.median(want[inner])
    # a unit step: 1 / sqrt(2 pi) on it at any scale
    step = np.zeros((40, 40))
    step[:, 20:] = 1.0
    assert edge_contrast(step, 3.0)[20, 19:21].mean() == pytest.approx(
        1 / np.sqrt(2 * np.pi), rel=0.05)


def _textured_road(width, h=220, w=220, angle=0.0, seed=0):
    """Three bands: a road of the land's mean brightness but another colour and a
    smoother texture, with white dashes, through two-colour textured land."""
    rng = np.random.default_rng(seed)
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    d = np.abs(-(rr - h / 2) * np.sin(angle) + (cc - w / 2) * np.cos(angle))
    u = (rr - h / 2) * np.cos(angle) + (cc - w / 2) * np.sin(angle)
    mix = (gaussian_filter(rng.standard_normal((h, w)), 6) > 0)[None]
    land = np.where(mix, np.array([0.3, 0.5, 0.2])[:, None, None],
                    np.array([0.5, 0.4, 0.3])[:, None, None])
    land = land + 0.08 * rng.standard_normal((3, h, w))
    road = np.array([0.4, 0.4, 0.45])[:, None, None] + 0.01 * rng.standard_normal((3, h, w))
    if width <= 0:
        return land, d
    on = (d <= width / 2)[None]
    img = np.where(on, road, land)
    dash = (d < 1.0) & (np.mod(u, 20) < 8)
    img[:, dash] = 0.9
    return img, d


@pytest.mark.parametrize("width", [10.0, 24.0, 40.0])
def test_width_is_measured_on_the_membership_profile(width):
    img, _ = _textured_road(width, angle=0.4)
    z = (img - img.mean((1, 2), keepdims=True)) / img.std((1, 2), keepdims=True)
    feats = model_features(z)
    m, w, T, off, p = learn_model(feats, 110.0, 110.0, (1.0, 0.0), 14.0)
    assert abs(off) < 2.0  # the seed is on the centreline
    assert m is not None and m.kind == "line"
    assert abs(w - width) < 0.15 * width + 1.0, (width, w)
    # the direction along the road (angle 0.4 rad from the row axis), either way round
    assert abs(abs(T[0] * np.cos(0.4) + T[1] * np.sin(0.4)) - 1.0) < 0.02
    assert p[110, 110] > 0.9 and p[110, 110 + int(width)] < 0.3


def test_default_traces_a_road_the_band_combination_cannot_see():
    img, d = _textured_road(16.0, angle=0.3)
    c = trace_curve(img, (110.0, 110.0), mode="free")
    assert c.info["scale"]["channel"] == "model"
    assert abs(c.feature.width - 16.0) < 4.0
    # the centreline: within 3 px of it, and from edge to edge (about 220 px)
    r = np.clip(np.round(c.row).astype(int), 0, 219)
    k = np.clip(np.round(c.col).astype(int), 0, 219)
    assert np.mean(d[r, k] <= 3.0) > 0.9
    assert c.length > 180
    assert set(c.stop_reason.values()) <= {"edge", "faded"}
    # the bands alone (the old default) do not hold the road
    b = trace_curve(img, (110.0, 110.0), mode="free", channel="bands")
    rb = np.clip(np.round(b.row).astype(int), 0, 219)
    kb = np.clip(np.round(b.col).astype(int), 0, 219)
    assert np.sum(d[rb, kb] <= 3.0) < np.sum(d[r, k] <= 3.0)


def test_user_scale_overrides_the_model_width():
    img, _ = _textured_road(16.0)
    f = measure_feature(img, (110.0, 110.0), channel="model", width=24.0)
    assert f.model is not None and f.width == pytest.approx(24.0)


def test_a_road_that_ends_stops_faded_where_it_ends():
    img, _d = _textured_road(14.0, angle=0.0)  # along the rows, at column 110
    land, _ = _textured_road(0.0, seed=7)
    img[:, 160:] = land[:, 160:]
    c = trace_curve(img, (60.0, 110.0), mode="free")
    assert "faded" in c.stop_reason.values()
    assert c.row.max() < 160 + 12
    assert c.row.min() < 10


def test_an_edge_between_two_learnt_regions_is_followed():
    rng = np.random.default_rng(3)
    h = w = 200
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    bound = 100 + 25 * np.sin(rr / 40.0)
    land = cc < bound
    img = np.where(land[None], np.array([0.3, 0.4, 0.2])[:, None, None],
                   np.array([0.1, 0.2, 0.4])[:, None, None])
    img = img + np.where(land[None], 0.06, 0.01) * rng.standard_normal((3, h, w))
    r0 = 100.0
    c0 = float(100 + 25 * np.sin(r0 / 40.0))
    c = trace_curve(img, (r0, c0), mode="free", feature="edge")
    assert c.feature.kind == "edge" and c.info["scale"]["channel"] == "model"
    err = np.abs(c.col - (100 + 25 * np.sin(c.row / 40.0)))
    assert np.median(err) < 1.5 and np.mean(err < 3) > 0.9
    assert c.row.max() - c.row.min() > 150
