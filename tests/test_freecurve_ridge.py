"""The ridge guidance of the free tracer (horizon.freecurve.ridge) and free-curve
recordings: kernels against plain-NumPy references, junctions, the fade stop, --rrd."""

from __future__ import annotations

import math

import numpy as np
import pytest

from horizon.freecurve.ridge import (
    RidgeField,
    choose_heading,
    hessian_ridge,
    path_scores,
)


def _bar(n: int, width: float, angle_deg: float, centre=None) -> np.ndarray:
    """A bright bar of contrast 1 and the given width through the image centre at
    ``angle_deg`` (anti-aliased by 1 px)."""
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    c0 = (n - 1) / 2 if centre is None else centre
    a = math.radians(angle_deg)
    d = np.abs(-(rr - c0) * math.cos(a) + (cc - c0) * math.sin(a))
    return np.clip(width / 2 + 0.5 - d, 0.0, 1.0)


def _bar_ridge_reference(width: float, sigma: float) -> float:
    """sigma^2 |S''(0)| of a bar [-a, a] smoothed by a Gaussian: 2 (a/s) phi(a/s)."""
    x = (width / 2) / sigma
    return 2.0 * x * math.exp(-0.5 * x * x) / math.sqrt(2.0 * math.pi)


@pytest.mark.parametrize("angle", [0.0, 30.0, 90.0, 135.0])
@pytest.mark.parametrize("width,sigma", [(8.0, 4.0), (12.0, 3.0), (6.0, 5.0)])
def test_hessian_ridge_matches_the_analytic_bar(angle, width, sigma):
    img = _bar(129, width, angle)
    r = hessian_ridge(img, sigma)
    ref = _bar_ridge_reference(width, sigma)
    assert r[64, 64] == pytest.approx(ref, rel=0.04)
    assert np.all(r >= 0)


def test_hessian_ridge_eigenvalue_against_numpy():
    """The closed-form smaller eigenvalue equals numpy's eigvalsh of the Hessian."""
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(3)
    img = gaussian_filter(rng.standard_normal((40, 50)), 1.0)
    s = 2.0
    H = np.empty((40, 50, 2, 2))
    H[..., 0, 0] = gaussian_filter(img, s, order=(2, 0), mode="nearest")
    H[..., 1, 1] = gaussian_filter(img, s, order=(0, 2), mode="nearest")
    H[..., 0, 1] = H[..., 1, 0] = gaussian_filter(img, s, order=(1, 1), mode="nearest")
    lmin = np.linalg.eigvalsh(H)[..., 0]
    np.testing.assert_allclose(hessian_ridge(img, s), s * s * np.maximum(0.0, -lmin),
                               atol=1e-12)


def test_path_scores_against_loops():
    rng = np.random.default_rng(0)
    field = rng.random((60, 60))

    def sample(rows, cols):
        from scipy.ndimage import map_coordinates

        return map_coordinates(field, [np.ravel(rows), np.ravel(cols)], order=1,
                               mode="nearest").reshape(np.shape(rows))

    P = np.array([30.0, 30.0])
    T = np.array([0.6, 0.8])
    ang, sc = path_scores(sample, P, T, 20.0, 30.0, 10.0, 15.0)
    base = math.atan2(T[1], T[0])
    ref = []
    for a in np.deg2rad(np.arange(-30, 31, 10)):
        pts1 = [P + t * np.array([math.cos(base + a), math.sin(base + a)])
                for t in range(1, 11)]
        s1 = np.mean([sample(np.array([p[0]]), np.array([p[1]]))[0] for p in pts1])
        best2 = -np.inf
        for b in np.deg2rad([-15.0, 0.0, 15.0]):
            d2 = np.array([math.cos(base + a + b), math.sin(base + a + b)])
            s2 = np.mean([sample(np.array([(pts1[-1] + t * d2)[0]]),
                                 np.array([(pts1[-1] + t * d2)[1]]))[0]
                          for t in range(1, 11)])
            best2 = max(best2, s2)
        ref.append(0.5 * (s1 + best2))
    np.testing.assert_allclose(ang, np.deg2rad(np.arange(-30, 31, 10)))
    np.testing.assert_allclose(sc, ref, rtol=1e-12)


def test_choose_heading_prefers_the_straight_path_on_a_tie():
    ang = np.deg2rad(np.arange(-30, 31, 5.0))
    sc = np.ones_like(ang)
    k, best = choose_heading(ang, sc, 0.3, 30.0)
    assert ang[k] == 0.0 and best == 1.0
    sc[2] = 2.0  # a much better path wins despite its turn
    k, _ = choose_heading(ang, sc, 0.3, 30.0)
    assert k == 2


def test_ridge_field_patches_match_the_whole_image():
    """Patch-wise responses (cached tiles with margins) equal the whole-image one away
    from the image border."""
    rng = np.random.default_rng(1)
    from scipy.ndimage import gaussian_filter

    img = gaussian_filter(rng.standard_normal((300, 420)), 2.0)
    field = RidgeField(lambda r0, r1, c0, c1: _window(img, r0, r1, c0, c1), 3.0,
                       img.shape)
    whole = hessian_ridge(img, 3.0)
    rows = rng.uniform(20, 280, 200)
    cols = rng.uniform(20, 400, 200)
    from scipy.ndimage import map_coordinates

    ref = map_coordinates(whole, [rows, cols], order=1)
    np.testing.assert_allclose(field.sample(rows, cols), ref, atol=1e-9)
    assert np.all(field.sample(np.array([-5.0]), np.array([10.0])) == 0.0)


def _window(img, r0, r1, c0, c1):
    out = np.full((r1 - r0, c1 - c0), np.nan)
    rr0, rr1 = max(0, r0), min(img.shape[0], r1)
    cc0, cc1 = max(0, c0), min(img.shape[1], c1)
    out[rr0 - r0:rr1 - r0, cc0 - c0:cc1 - c0] = img[rr0:rr1, cc0:cc1]
    # outside the raster: edge values (as the tracer's nan-filled channel is filled)
    ok = np.isfinite(out)
    return np.where(ok, out, np.nan)


# ----------------------------------------------------------------------------------
# the tracer
# ----------------------------------------------------------------------------------
def _road_with_crossing(n=200, w=12.0, end_col=None):
    """A bright road along the rows' diagonal direction (20 deg from the columns),
    a brighter, wider road crossing it at 70 deg, and noise; the truth line."""
    rng = np.random.default_rng(5)
    base = 0.2 + 0.03 * rng.standard_normal((n, n))
    road = _bar(n, w, 20.0)
    cross = _bar(n, 1.3 * w, 90.0, centre=(n - 1) / 2 + 30)
    img = base + 0.5 * road + 0.6 * cross * (1 - road)
    _rr, cc = np.mgrid[0:n, 0:n]
    if end_col is not None:
        img = np.where((cc > end_col) & (road > 0), base, img)
    # truth: the road's centreline
    t = np.linspace(-200, 200, 2001)
    c0 = (n - 1) / 2
    a = math.radians(20.0)
    truth = np.column_stack([c0 + t * math.sin(a), c0 + t * math.cos(a)])
    inside = np.all((truth > 8) & (truth < n - 9), axis=1)
    if end_col is not None:
        inside &= truth[:, 1] <= end_col
    return img, truth[inside]


def _dist(pts, truth):
    d = np.hypot(pts[:, None, 0] - truth[None, :, 0], pts[:, None, 1] - truth[None, :, 1])
    return d.min(1)


def test_free_trace_holds_the_road_through_a_crossing():
    from horizon.freecurve import trace_free

    img, truth = _road_with_crossing()
    seed = truth[len(truth) // 3]
    c = trace_free(img, (float(seed[0]), float(seed[1])), scale=12.0)
    pts = np.column_stack([c.row, c.col])
    d = _dist(pts, truth)
    assert np.mean(d <= 3.0) > 0.95, np.percentile(d, [50, 90, 100])
    # both ends reach the image edge: it went through the crossing
    assert c.stop_reason == {"forward": "edge", "backward": "edge"}
    cover = _dist(truth, pts)
    assert np.mean(cover <= 3.0) > 0.9


def test_free_trace_stops_where_the_road_ends():
    from horizon.freecurve import trace_free

    img, truth = _road_with_crossing(end_col=150)
    seed = truth[len(truth) // 2]
    c = trace_free(img, (float(seed[0]), float(seed[1])), scale=12.0)
    ends = [c.col[c.branch == b] for b in (1, -1)]
    reasons = set(c.stop_reason.values())
    assert reasons & {"faded", "threshold"}, c.stop_reason
    # no end runs on for more than two segments beyond the end of the road
    beyond = max(float(np.max(e)) for e in ends if e.size) - 150
    assert beyond < 2 * c.params.segment_length, beyond


def test_free_curve_recording(tmp_path):
    from rerun.chunk import RrdReader

    from horizon.freecurve import trace_free
    from horizon.log import Recorder

    img, truth = _road_with_crossing()
    seed = truth[len(truth) // 3]
    path = tmp_path / "f.rrd"
    with Recorder(path) as rec:
        c = trace_free(np.stack([img, img, 0.5 * img]), (float(seed[0]), float(seed[1])),
                       scale=12.0, recorder=rec)
    summary = RrdReader(path).stream().collect().summary()
    for e in ("/free_curve/raster_px/image", "/free_curve/raster_px/curve",
              "/free_curve/raster_px/seed", "/free_curve/map/curve",
              "/free_curve/profile/similarity", "/free_curve/log", "/free_curve/summary"):
        assert e in summary, e
    assert RrdReader(path).blueprints()
    assert len(c) > 50


def test_cli_records_free_curves(tmp_path, capsys):
    from rerun.chunk import RrdReader

    from horizon.cli import main
    from tests.raster_fixtures import write_tif

    img, truth = _road_with_crossing()
    tif = write_tif(tmp_path / "road.tif", np.stack([img, img, img]).astype(np.float32))
    seed = truth[len(truth) // 3]
    rrd = tmp_path / "road.rrd"
    x = 500000 + 10 * (seed[1] + 0.5)
    y = 4000000 - 10 * (seed[0] + 0.5)
    rc = main(["trace", str(tif), "--seed", f"x={x:.2f},y={y:.2f}",
               "--out", str(tmp_path / "road.nc"), "--rrd", str(rrd)])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "raster defaults" in out  # --rrd does not turn the derived parameters off
    assert "/free_curve/raster_px/curve" in RrdReader(rrd).stream().collect().summary()


def _painted_road(n=160, w=20.0):
    """RGB: a grey road w px wide along the columns with a dashed white centre line
    and solid white edge lines, on a green verge with noise."""
    rng = np.random.default_rng(2)
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    d = np.abs(rr - n / 2)
    img = np.empty((3, n, n))
    # a verge close to the asphalt's grey: the paint is the strongest line
    for b, (verge, asphalt) in enumerate(((0.30, 0.36), (0.34, 0.36), (0.28, 0.38))):
        img[b] = np.where(d < w / 2, asphalt, verge)
    paint = ((d < 0.9) & (np.mod(cc, 24) < 12)) | (np.abs(d - (w / 2 - 2)) < 0.6)
    img[:, paint] = 0.9
    return img + 0.02 * rng.standard_normal(img.shape)


def test_paint_inside_a_road_does_not_set_its_width():
    """Lane paint wins the bands' scale search; the seed colour's band gives the
    road's width (and the tracer then follows its membership ridge)."""
    import horizon.freecurve.feature as F
    from horizon.freecurve import measure_feature

    img = _painted_road()
    f = measure_feature(img, (80.0, 80.0))
    assert f.width == pytest.approx(20.0, rel=0.25), f
    assert f.guide_colour is not None and f.kind == "ridge"
    assert f.to_dict()["guide"] == "membership"
    old = F.COLOUR_RESCUE
    try:
        F.COLOUR_RESCUE = False
        fine = measure_feature(img, (80.0, 80.0))
    finally:
        F.COLOUR_RESCUE = old
    assert fine.width < 10.0  # what the paint gives without the colour's band


def test_a_step_between_two_colours_stays_an_edge():
    from horizon.freecurve import measure_feature

    rng = np.random.default_rng(4)
    img = np.empty((3, 120, 120))
    cc = np.arange(120)[None, :]
    for b, (left, right) in enumerate(((0.2, 0.6), (0.5, 0.3), (0.1, 0.4))):
        img[b] = np.where(cc < 60, left, right) + 0.02 * rng.standard_normal((120, 120))
    f = measure_feature(img, (60.0, 60.0))
    assert f.kind == "edge" and f.guide_colour is None
