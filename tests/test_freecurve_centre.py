"""Centring a traced line between its sides in the raw bands (freecurve.centre)."""

import numpy as np
import pytest
from scipy.ndimage import gaussian_filter, map_coordinates

from horizon import trace_curve
from horizon.freecurve import centre


def _shadowed_road(width=24.0, shadow=7.0, h=220, w=220, seed=0):
    """Three bands: a grey road of ``width`` px centred on column 110 through
    textured green land (a verge, a field), and a cast shadow (every band x 0.35) over the land left
    of the road and the road's left ``shadow`` px (a tree line's shadow, its penumbra
    3 px). Returns the image and the distance (px) of every pixel from the centreline."""
    rng = np.random.default_rng(seed)
    rr, cc = np.mgrid[0:h, 0:w].astype(float)
    d = np.abs(cc - 110.0)
    mix = (gaussian_filter(rng.standard_normal((h, w)), 6) > 0)[None]
    land = np.where(mix, np.array([0.25, 0.45, 0.15])[:, None, None],
                    np.array([0.3, 0.5, 0.2])[:, None, None])
    land = land + 0.03 * rng.standard_normal((3, h, w))
    road = np.array([0.45, 0.45, 0.5])[:, None, None] + 0.01 * rng.standard_normal((3, h, w))
    img = np.where((d <= width / 2)[None], road, land)
    shade = gaussian_filter((cc < 110.0 - width / 2 + shadow).astype(float), 3.0)
    img = img * (1.0 - 0.65 * shade)[None]
    return np.clip(img, 0.001, None), d


def _sampler(img):
    def sample(rows, cols):
        return np.stack([map_coordinates(b, [rows.ravel(), cols.ravel()], order=1,
                                         mode="constant", cval=np.nan).reshape(rows.shape)
                         for b in img])
    return sample


def test_edge_shifts_finds_the_midpoint_between_the_two_sides():
    vv = np.arange(-25.0, 25.01, 0.5)
    # a box from -8 to +12 (the curve 2 px left of the box's centre), two bands
    box = ((vv >= -8.0) & (vv <= 12.0)).astype(float)
    prof = np.stack([box, 0.5 * box])[None]
    assert centre.edge_shifts(prof, vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)
    # searched within +-reach of +-w/2 only: a stronger edge farther out is not taken
    prof2 = prof.copy()
    prof2[0, 0] += 3.0 * (vv >= 20.0)
    assert centre.edge_shifts(prof2, vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)
    # a station with invalid samples is not judged
    prof3 = prof.copy()
    prof3[0, 1, 3] = np.nan
    assert np.isnan(centre.edge_shifts(prof3, vv, 20.0, 5.0)[0])


def test_a_curve_on_the_lit_part_moves_to_the_road_centre():
    img, _ = _shadowed_road()
    # the lit part of the road is 17 px, centred 3.5 px right of the road's centre
    rows = np.arange(10.0, 210.0)
    rc = np.stack([rows, np.full(rows.size, 113.5)], 1)
    sh, N = centre.centre_on_edges(_sampler(img), rc, 24.0)
    new = rc + sh[:, None] * N
    err = np.abs(new[:, 1] - 110.0)
    # most points onto the centre (where the land beside the shadowed side has the
    # road's colour, the shadow's own boundary can be the stronger edge)
    assert np.mean(err < 1.0) >= 0.5 and np.median(err) < 2.0
    # a curve already on the centre stays there
    rc0 = np.stack([rows, np.full(rows.size, 110.0)], 1)
    sh0, N0 = centre.centre_on_edges(_sampler(img), rc0, 24.0)
    assert np.median(np.abs((rc0 + sh0[:, None] * N0)[:, 1] - 110.0)) < 1.0


def test_trace_curve_centres_only_with_the_setting_on(monkeypatch):
    img, d = _shadowed_road()
    # the road's width given: the sides are searched near +-width/2 of the curve (a
    # width measured on the lit part alone, 17 px, would not reach the shadowed side)
    monkeypatch.setattr(centre, "CENTRE_EDGES", False)
    off = trace_curve(img, (110.0, 113.0), mode="free", scale=24.0)
    assert "centred" not in off.info
    monkeypatch.setattr(centre, "CENTRE_EDGES", True)
    on = trace_curve(img, (110.0, 113.0), mode="free", scale=24.0)
    assert on.info["scale"]["channel"] == "model"
    assert "centred" in on.info
    # the same path, moved across it only
    assert on.row.size == off.row.size
    np.testing.assert_allclose(on.row, off.row, atol=1.0)
    err_off = np.median(np.abs(off.col - 110.0))
    err_on = np.median(np.abs(on.col - 110.0))
    assert err_on < err_off
    assert err_on < 1.5
    # map coordinates follow the moved points
    x, _ = np.asarray(on.x), np.asarray(on.y)
    assert np.all(np.isfinite(x))


def test_short_curves_and_no_width_are_left_alone():
    img, _ = _shadowed_road()
    rc = np.array([[10.0, 110.0], [11.0, 110.0], [12.0, 110.0]])
    sh, _ = centre.centre_on_edges(_sampler(img), rc, 24.0)
    assert np.all(sh == 0.0)
    rows = np.arange(10.0, 60.0)
    rc = np.stack([rows, np.full(rows.size, 110.0)], 1)
    sh, _ = centre.centre_on_edges(_sampler(img), rc, 0.0)
    assert np.all(sh == 0.0)


def _avenue_profiles(vv, shadow_at=-4.0, kerb=12.0):
    """Log profiles (1, 3, V) across a grey road from -kerb to +kerb (asphalt 0.34)
    between concrete (0.56, nearly grey: its step is close to a gain too), a building's
    shadow (every band x 0.5) from ``shadow_at`` outward on the left side, and the
    standardising spreads: as ``_log_bands`` gives them."""
    road = np.abs(vv) <= kerb
    raw = np.where(road[None], np.array([0.34, 0.34, 0.36])[:, None],
                   np.array([0.56, 0.55, 0.52])[:, None])
    raw = raw * np.where(vv < shadow_at, 0.5, 1.0)[None]
    vals, scales = centre._log_bands(raw[:, None, :])
    return np.moveaxis(vals, 0, 1), scales


def test_a_cast_shadow_boundary_is_not_taken_for_the_side(monkeypatch):
    vv = np.arange(-30.0, 30.01, 0.5)
    # the curve runs 4 px right of the road's centre (on the lit part): the left side is
    # searched near -12 px, where the shadow's boundary (-8 px from the curve) is a
    # stronger log edge than the shadowed kerb (-16 px)
    prof, scales = _avenue_profiles(vv + 4.0)
    monkeypatch.setattr(centre, "CENTRE_SHADOW", False)
    off = centre.edge_shifts(prof, vv, 24.0, 6.0, scales)[0]
    monkeypatch.setattr(centre, "CENTRE_SHADOW", True)
    on = centre.edge_shifts(prof, vv, 24.0, 6.0, scales)[0]
    assert on == pytest.approx(-4.0, abs=0.75)
    assert abs(off + 4.0) > 1.5
    # without the spreads (bands not logged) the strongest edge is kept
    assert centre.edge_shifts(prof, vv, 24.0, 6.0, None)[0] == pytest.approx(off)


def test_a_colour_step_or_a_brightening_step_is_a_side(monkeypatch):
    monkeypatch.setattr(centre, "CENTRE_SHADOW", True)
    vv = np.arange(-20.0, 20.01, 0.5)
    m = 4
    # a gain step darker outward (x 0.5 on every band): a shadow's boundary, to the right
    dark = np.log(np.where(vv > 0, 0.5, 1.0)[None] * np.array([0.3, 0.3, 0.3])[:, None])
    j = int(np.argmin(np.abs(vv)))
    assert centre._gain_step(dark, j, 1, m)
    assert not centre._gain_step(dark, j, -1, m)     # brighter going left: a side
    # a colour change of the same brightness step: grey road to green verge
    verge = np.log(np.where(vv > 0, 1.0, 0.0)[None] * (np.array([0.1, 0.3, 0.05]) -
                   np.array([0.3, 0.3, 0.3]))[:, None] + 0.3)
    assert not centre._gain_step(verge, j, 1, m)
    # the strongest edge near the side is kept when it is not a shadow's boundary
    G = np.exp(-0.5 * ((vv - 10.0) / 1.0) ** 2) + 0.5 * np.exp(-0.5 * ((vv - 14.0) / 1.0) ** 2)
    flat = np.zeros((3, vv.size))
    assert centre._side_edge(G, flat, vv, 12.0, 4.0) == pytest.approx(10.0)


def _band_membership(col0, col1):
    """A membership field: 1 between columns ``col0`` and ``col1``, 0 elsewhere."""
    def memb(rows, cols):
        return ((cols >= col0) & (cols <= col1)).astype(float)
    return memb


def test_centring_only_where_the_width_is_trusted(monkeypatch):
    img, _ = _shadowed_road()
    rows = np.arange(10.0, 210.0)
    rc = np.stack([rows, np.full(rows.size, 113.5)], 1)
    monkeypatch.setattr(centre, "CENTRE_TRUST", 1.3)
    T, N = centre._frame(rc, 24.0)
    # a membership run of 17 px against a width of 24 (ratio 1.41): not trusted; 21 px is
    ok = centre.trusted_stations(_band_membership(105.0, 122.0), rc, N, 24.0)
    assert not ok.any()
    ok = centre.trusted_stations(_band_membership(103.0, 124.0), rc, N, 24.0)
    assert ok.all()
    # an unbounded run (the membership covers the whole profile) is not trusted
    assert not centre.trusted_stations(_band_membership(0.0, 219.0), rc, N, 24.0).any()
    # untrusted everywhere: no point moves; trusted: the same shifts as without the test
    sh0, _ = centre.centre_on_edges(_sampler(img), rc, 24.0, _band_membership(105.0, 122.0))
    assert np.all(sh0 == 0.0)
    sh1, _ = centre.centre_on_edges(_sampler(img), rc, 24.0, _band_membership(103.0, 124.0))
    monkeypatch.setattr(centre, "CENTRE_TRUST", None)
    sh2, _ = centre.centre_on_edges(_sampler(img), rc, 24.0, _band_membership(103.0, 124.0))
    np.testing.assert_allclose(sh1, sh2)
    assert np.median(np.abs(sh2)) > 1.0
    # too few trusted stations: the curve is left as traced
    monkeypatch.setattr(centre, "CENTRE_TRUST", 1.3)
    monkeypatch.setattr(centre, "CENTRE_TRUST_SHARE", 0.5)
    half = lambda r, c: np.where(r < 60.0, _band_membership(103.0, 124.0)(r, c), 0.0)  # noqa: E731
    sh3, _ = centre.centre_on_edges(_sampler(img), rc, 24.0, half)
    assert np.all(sh3 == 0.0)


def test_a_station_whose_sides_are_not_a_width_apart_is_not_judged(monkeypatch):
    vv = np.arange(-25.0, 25.01, 0.5)
    box = ((vv >= -8.0) & (vv <= 12.0)).astype(float)      # sides 20 px apart
    prof = np.stack([box, 0.5 * box])[None]
    monkeypatch.setattr(centre, "CENTRE_PAIR", 1.15)
    # width 20: both sides found 20 px apart, judged (the curve 2 px off the centre)
    assert centre.edge_shifts(prof, vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)
    # a narrower box (a marking, a shadow's boundary taken for a side): 13 px for 20
    narrow = ((vv >= -4.0) & (vv <= 9.0)).astype(float)
    prof2 = np.stack([narrow, 0.5 * narrow])[None]
    assert np.isnan(centre.edge_shifts(prof2, vv, 20.0, 5.0)[0])
    monkeypatch.setattr(centre, "CENTRE_PAIR", None)
    assert np.isfinite(centre.edge_shifts(prof2, vv, 20.0, 5.0)[0])


def test_a_side_at_its_window_end_is_not_judged(monkeypatch):
    vv = np.arange(-25.0, 25.01, 0.5)
    # width 20, reach 5: the left side is searched in [-15, -5]. The box's sides are at
    # -8 and +12; a stronger step at -4.5 (a car just inside the kerb) has its flank
    # at the window's inner end, where the window's strongest sample then lies
    box = ((vv >= -8.0) & (vv <= 12.0)).astype(float)
    car = box + 3.0 * ((vv >= -4.5) & (vv <= 0.0))
    prof = np.stack([car, 0.5 * car])[None]
    monkeypatch.setattr(centre, "CENTRE_LOCAL", None)
    off = centre.edge_shifts(prof, vv, 20.0, 5.0)[0]
    assert off == pytest.approx(0.5 * (-5.0 + 12.0), abs=0.3)      # the window's end
    monkeypatch.setattr(centre, "CENTRE_LOCAL", 0.0)
    assert np.isnan(centre.edge_shifts(prof, vv, 20.0, 5.0)[0])
    # a side that is a maximum inside the window is judged as without the test
    plain = np.stack([box, 0.5 * box])[None]
    assert centre.edge_shifts(plain, vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)
    # a maximum 0.5 px inside the inner end: judged with no margin, not with 1 px
    near = ((vv >= -5.5) & (vv <= 14.5)).astype(float)
    prof2 = np.stack([near, 0.5 * near])[None]
    assert centre.edge_shifts(prof2, vv, 20.0, 5.0)[0] == pytest.approx(4.5, abs=0.3)
    monkeypatch.setattr(centre, "CENTRE_LOCAL", 1.0)
    assert np.isnan(centre.edge_shifts(prof2, vv, 20.0, 5.0)[0])
    assert centre.edge_shifts(plain, vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)


def test_sides_of_unequal_strength_are_not_judged(monkeypatch):
    vv = np.arange(-25.0, 25.01, 0.5)
    # a step up of 1 at -8 and down by ``drop`` at +12
    def prof(drop):
        p = (vv >= -8.0).astype(float) - drop * (vv > 12.0)
        return np.stack([p, 0.5 * p])[None]
    monkeypatch.setattr(centre, "CENTRE_BALANCE", 0.5)
    assert centre.edge_shifts(prof(0.8), vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)
    assert np.isnan(centre.edge_shifts(prof(0.3), vv, 20.0, 5.0)[0])
    monkeypatch.setattr(centre, "CENTRE_BALANCE", None)
    assert centre.edge_shifts(prof(0.3), vv, 20.0, 5.0)[0] == pytest.approx(2.0, abs=0.5)


def _keep_near_judged_ref(st, sh, reach):
    """Plain loop: an unjudged station farther than ``reach`` from every judged one -> 0."""
    out = sh.copy()
    js = [s for s, v in zip(st, sh) if np.isfinite(v)]
    for k, (s, v) in enumerate(zip(st, sh)):
        if not np.isfinite(v) and js and min(abs(s - j) for j in js) > reach:
            out[k] = 0.0
    return out


def test_keep_near_judged_against_a_plain_loop():
    rng = np.random.default_rng(3)
    for _ in range(20):
        st = np.cumsum(rng.integers(1, 4, 60))
        sh = np.where(rng.random(60) < 0.4, np.nan, rng.normal(0, 2, 60))
        for reach in (0.0, 2.0, 5.0, 30.0):
            np.testing.assert_array_equal(centre._keep_near_judged(st, sh, reach),
                                          _keep_near_judged_ref(st, sh, reach))
    allnan = np.full(5, np.nan)
    assert np.isnan(centre._keep_near_judged(np.arange(5), allnan, 1.0)).all()


def test_a_shift_is_not_carried_across_a_long_unjudged_stretch(monkeypatch):
    img, _ = _shadowed_road()
    rows = np.arange(10.0, 210.0)
    rc = np.stack([rows, np.full(rows.size, 113.5)], 1)

    def fake(profiles, vv, width, reach, scales=None):
        # every station judged at +3 px but those of the curve's points 60-140
        S = profiles.shape[0]
        idx = np.arange(S) * max(1, round(max(2.0, 0.25 * width)))
        return np.where((idx >= 60) & (idx <= 140), np.nan, 3.0)

    monkeypatch.setattr(centre, "edge_shifts", fake)
    monkeypatch.setattr(centre, "CENTRE_PAIR", 1.15)
    sh, _ = centre.centre_on_edges(_sampler(img), rc, 24.0)
    assert np.allclose(sh, 3.0)                    # interpolated across the stretch
    monkeypatch.setattr(centre, "CENTRE_GAP", 1.0)
    sh, _ = centre.centre_on_edges(_sampler(img), rc, 24.0)
    assert np.allclose(sh[:40], 3.0, atol=0.05) and np.allclose(sh[-40:], 3.0, atol=0.05)
    assert np.abs(sh[90:111]).max() < 0.05         # 80 px unjudged: 0 in its middle
    # a stretch shorter than a width is still interpolated
    monkeypatch.setattr(centre, "CENTRE_GAP", 4.0)
    sh, _ = centre.centre_on_edges(_sampler(img), rc, 24.0)
    assert np.allclose(sh, 3.0)


def _boxes(pairs, vv):
    """Profiles (S, 2, V): at station k a box from pairs[k][0] to pairs[k][1] px."""
    return np.stack([np.stack([b, 0.5 * b]) for b in
                     (((vv >= a) & (vv <= c)).astype(float) for a, c in pairs)])


def test_a_curve_whose_sides_do_not_keep_their_gap_is_not_centred(monkeypatch):
    vv = np.arange(-25.0, 25.01, 0.5)
    # two parallel sides 16 px apart (the seed width 20 is off), the curve off the centre
    # by -2..+2 px, and one station whose right side is a mark 12 px from the left one
    steady = [(-8.0 + d, 8.0 + d) for d in (-2.0, -1.0, 0.0, 1.0, 2.0, 1.0, 0.0)] + [(-8.0, 4.0)]
    prof = _boxes(steady, vv)
    monkeypatch.setattr(centre, "CENTRE_SPREAD", 0.12)
    sh = centre.edge_shifts(prof, vv, 20.0, 5.0)
    np.testing.assert_allclose(sh[:7], [-2.0, -1.0, 0.0, 1.0, 2.0, 1.0, 0.0], atol=0.3)
    # the curve's own gap (16 px) judges the stations, not the seed width
    monkeypatch.setattr(centre, "CENTRE_SELF", 1.15)
    sh = centre.edge_shifts(prof, vv, 20.0, 5.0)
    assert np.isfinite(sh[:7]).all() and np.isnan(sh[7])
    monkeypatch.setattr(centre, "CENTRE_PAIR", 1.15)     # 16 px against 20: not judged
    assert np.isnan(centre.edge_shifts(prof, vv, 20.0, 5.0)).all()
    monkeypatch.setattr(centre, "CENTRE_PAIR", None)
    monkeypatch.setattr(centre, "CENTRE_SELF", None)
    # sides that wander (cars, texture): the gap's IQR is far above 0.12 of its median
    loose = [(-5.0, 5.0), (-7.0, 7.0), (-9.0, 9.0), (-11.0, 11.0), (-13.0, 13.0),
             (-15.0, 15.0), (-6.0, 12.0), (-12.0, 6.0)]
    prof2 = _boxes(loose, vv)
    assert np.isnan(centre.edge_shifts(prof2, vv, 20.0, 5.0)).all()
    monkeypatch.setattr(centre, "CENTRE_SPREAD", None)
    assert np.isfinite(centre.edge_shifts(prof2, vv, 20.0, 5.0)).all()
