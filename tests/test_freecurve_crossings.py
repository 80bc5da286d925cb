"""The learnt-model tracer at crossings and where a run strays from its heading
(horizon.freecurve.tracer: _straight_through, _history_tangent, _run_on_band;
horizon.freecurve.ridge.band_run_score): kernels against plain-NumPy references and
the decisions on small membership images."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from horizon.freecurve.ridge import band_run_score
from horizon.freecurve.tracer import _End, _Tracer


def _bilinear(img: np.ndarray, r: float, c: float) -> float:
    """Plain bilinear interpolation (edge values beyond the image)."""
    h, w = img.shape
    r = min(max(r, 0.0), h - 1.0)
    c = min(max(c, 0.0), w - 1.0)
    r0, c0 = min(math.floor(r), h - 2), min(math.floor(c), w - 2)
    fr, fc = r - r0, c - c0
    return float((1 - fr) * (1 - fc) * img[r0, c0] + (1 - fr) * fc * img[r0, c0 + 1]
                 + fr * (1 - fc) * img[r0 + 1, c0] + fr * fc * img[r0 + 1, c0 + 1])


def _sampler(img: np.ndarray):
    from scipy.ndimage import map_coordinates

    def sample(rows, cols):
        rows = np.asarray(rows, float)
        return map_coordinates(img, [rows.ravel(), np.asarray(cols, float).ravel()], order=1,
                               mode="nearest").reshape(rows.shape)
    return sample


def _band_run_score_reference(img, rows, cols, inner, outer):
    """Point by point: the tangent by central differences (one-sided at the ends), the
    normal (-t_col, t_row), the profile samples, the band score, their mean from the
    second point on."""
    n = len(rows)
    out = []
    for i in range(1, n):
        a, b = max(i - 1, 0), min(i + 1, n - 1)
        tr, tc = rows[b] - rows[a], cols[b] - cols[a]
        nrm = math.hypot(tr, tc)
        nr, nc = -tc / nrm, tr / nrm
        p = [_bilinear(img, rows[i] + k * nr, cols[i] + k * nc) for k in (0.0, inner, -inner)]
        score = sum(p) / 3.0
        if outer is not None:
            score -= 0.5 * (_bilinear(img, rows[i] + outer * nr, cols[i] + outer * nc)
                            + _bilinear(img, rows[i] - outer * nr, cols[i] - outer * nc))
        out.append(score)
    return float(np.mean(out))


@pytest.mark.parametrize("outer", [None, 11.0])
def test_band_run_score_matches_a_numpy_reference(outer):
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(4)
    img = np.clip(gaussian_filter(rng.uniform(size=(90, 100)), 3.0) * 4 - 1.5, 0, 1)
    s = np.linspace(0, 1, 40)
    rows = 45 + 25 * np.sin(2.5 * s) - 10 * s
    cols = 15 + 70 * s + 6 * np.cos(7 * s)
    got = band_run_score(_sampler(img), rows, cols, 3.5, outer)
    assert got == pytest.approx(_band_run_score_reference(img, rows, cols, 3.5, outer),
                                abs=1e-9)


def _membership(kind: str, n: int = 200, w: float = 16.0) -> np.ndarray:
    """1 on the bands, 0 beside them: ``cross`` (a horizontal band at row 100 crossed
    by a vertical one at col 100), ``corner`` (the horizontal band ends at col 100 and
    the vertical one goes on from there), ``tee`` (the horizontal band ends at the
    vertical one)."""
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    horiz = np.abs(rr - 100) <= w / 2
    vert = np.abs(cc - 100) <= w / 2
    if kind == "corner":
        horiz &= cc <= 100 + w / 2
        vert &= rr >= 100 - w / 2
    elif kind == "tee":
        horiz &= cc <= 100
    return (horiz | vert).astype(float)


def _bare_tracer(img: np.ndarray, w: float = 16.0) -> _Tracer:
    """A tracer with just what the crossing decisions read: the running width, the
    feature kind and the membership sampler."""
    tr = object.__new__(_Tracer)
    tr.w_run = w
    tr.feat = SimpleNamespace(kind="line", width=w)
    tr.pfield = SimpleNamespace(sample=_sampler(img))
    tr.side = 0.0
    return tr


def test_straight_through_goes_on_through_a_crossing_only():
    Th = np.array([0.0, 1.0])  # along the columns
    P = np.array([101.5, 84.0])  # just before the junction box, a little off centre
    Ts = _bare_tracer(_membership("cross"))._straight_through(P, Th)
    assert Ts is not None
    assert abs(math.degrees(math.atan2(Ts[1], Ts[0])) - 90.0) <= 5.0
    # a corner (the band turns, nothing goes on straight) and a T (the band ends at
    # the crossing band): no straight continuation
    assert _bare_tracer(_membership("corner"))._straight_through(P, Th) is None
    assert _bare_tracer(_membership("tee"))._straight_through(P, Th) is None


def test_history_tangent_is_the_chord_of_the_last_widths():
    tr = _bare_tracer(_membership("cross"))
    end = _End(np.array([0.0, 0.0]))
    a = math.radians(30.0)
    t = np.arange(1, 80, dtype=float)
    end.r = list(t * math.cos(a))
    end.c = list(t * math.sin(a))
    # a last hook of a few px must not turn the history tangent
    end.r += [end.r[-1] + 3.0, end.r[-1] + 6.0]
    end.c += [end.c[-1] - 1.0, end.c[-1] - 2.0]
    T = np.array([1.0, 0.0])
    Th = tr._history_tangent(end, T)
    span = max(24.0, 2.0 * 16.0)
    r, c = np.asarray(end.r), np.asarray(end.c)
    k = np.where(np.hypot(r - r[-1], c - c[-1]) >= span)[0][-1]
    ref = np.array([r[-1] - r[k], c[-1] - c[k]])
    np.testing.assert_allclose(Th, ref / np.hypot(*ref), atol=1e-12)
    assert abs(math.degrees(math.atan2(Th[1], Th[0])) - 30.0) < 12.0
    # too short a history: the tangent it was given
    short = _End(np.array([0.0, 0.0]))
    short.r, short.c = [1.0, 2.0], [0.0, 0.0]
    np.testing.assert_array_equal(tr._history_tangent(short, T), T)


def test_a_run_that_kept_to_a_bending_band_is_kept_and_one_off_it_is_not():
    n, R, w = 220, 70.0, 14.0
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    ring_d = np.abs(np.hypot(rr - 110, cc - 110) - R)
    img = (ring_d <= w / 2).astype(float)
    tr = _bare_tracer(img, w)
    # from the top of the ring heading along +col; the band bends down (clockwise)
    P = np.array([110.0 - R, 110.0])
    T = np.array([0.0, 1.0])
    ang = np.linspace(0.0, 0.45, 31)[1:]   # 30 points, ~31 px of arc
    on = _End(P)
    on.r = list(110.0 - R * np.cos(ang))
    on.c = list(110.0 + R * np.sin(ang))
    assert tr._run_on_band(on, len(on.r), P, T)
    # the same run pushed outside the band: the straight bridge is no worse
    off = _End(P)
    off.r = list(110.0 - (R + 2.0 * w) * np.cos(ang))
    off.c = list(110.0 + (R + 2.0 * w) * np.sin(ang))
    assert not tr._run_on_band(off, len(off.r), P, T)


def _meander(n=260, w=14.0, amp=40.0, lam=160.0, seed=2):
    """A dark river of width ``w`` meandering left to right (a sine of amplitude
    ``amp`` and wavelength ``lam`` px: bends of radius about one width) through
    green-brown land, 3 bands; its centreline (M, 2)."""
    from scipy.spatial import cKDTree

    x = np.arange(-20, n + 20, 0.25)
    pts = np.c_[130 + amp * np.sin(2 * np.pi * x / lam), x]
    rr, cc = np.mgrid[0:n, 0:n]
    d = cKDTree(pts).query(np.c_[rr.ravel(), cc.ravel()])[0].reshape(n, n)
    rng = np.random.default_rng(seed)
    land = np.array([0.25, 0.4, 0.18])[:, None, None] * (1 + 0.08 * rng.standard_normal((1, n, n)))
    water = np.array([0.1, 0.18, 0.3])[:, None, None] * np.ones((1, n, n))
    img = np.where((d <= w / 2)[None], water, land) + 0.01 * rng.standard_normal((3, n, n))
    return img, pts


@pytest.mark.parametrize("amp,lam,w", [(40.0, 160.0, 14.0), (30.0, 140.0, 10.0)])
def test_tight_meanders_are_followed_bend_after_bend(amp, lam, w):
    """Bends of about one width: the march keeps to the band where the look-ahead's
    straight heading would leave it (the run is kept, not replaced by a bridge)."""
    from scipy.spatial import cKDTree

    from horizon import trace_curve

    img, pts = _meander(amp=amp, lam=lam, w=w)
    k = int(np.argmin(np.abs(pts[:, 1] - 130)))
    c = trace_curve(img, (float(pts[k, 0]), float(pts[k, 1])), mode="free")
    assert c.info["scale"]["channel"] == "model"
    d = cKDTree(pts).query(np.c_[c.row, c.col])[0]
    assert np.mean(d <= 3.0) >= 0.95
    assert c.col.min() < 20 and c.col.max() > 240  # edge to edge through every bend
    assert set(c.stop_reason.values()) == {"edge"}


def test_a_run_onto_a_crossing_street_is_not_kept_but_round_a_corner_it_is():
    """The run turned from the horizontal band onto the vertical one at col 100: at a
    crossing (the horizontal band goes on) it is bridged straight, at a corner (it does
    not) the run is kept."""
    P = np.array([100.0, 90.0])
    T = np.array([0.0, 1.0])
    Th = np.array([0.0, 1.0])
    ang = np.linspace(0.0, math.pi / 2, 31)[1:]   # a quarter circle of radius 10 px
    run_r = list(P[0] + 10.0 * (1 - np.cos(ang)))
    run_c = list(P[1] + 10.0 * np.sin(ang))
    for kind, kept in (("cross", False), ("corner", True)):
        tr = _bare_tracer(_membership(kind))
        end = _End(P)
        end.r, end.c = list(run_r), list(run_c)
        assert tr._run_on_band(end, len(run_r), P, T)
        assert tr._keep_run(end, len(run_r), P, T, Th) is kept
        # without the crossing rule (no history tangent) a supported run is kept
        assert tr._keep_run(end, len(run_r), P, T, None)


def _ring_arm(n: int = 220, w: float = 16.0, R: float = 40.0) -> np.ndarray:
    """A horizontal arm (row 110) from the left edge ending on a ring of radius ``R``
    round (110, 60 + R): 1 on the bands, 0 elsewhere (the island too)."""
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    ring = np.abs(np.hypot(rr - 110, cc - 60 - R) - R) <= w / 2
    arm = (np.abs(rr - 110) <= w / 2) & (cc <= 60)
    return (ring | arm).astype(float)


def _turned(Th: np.ndarray, deg: float) -> np.ndarray:
    a = math.atan2(Th[1], Th[0]) + math.radians(deg)
    return np.array([math.cos(a), math.sin(a)])


def test_line_end_stops_at_a_tee_and_a_roundabout_only():
    Th = np.array([0.0, 1.0])            # along the columns, towards the crossing
    P = np.array([101.5, 84.0])
    Tb = _turned(Th, 40.0)               # the look-ahead turned onto the crossing band
    tee = _bare_tracer(_membership("tee"))._line_end(P, Th, Tb, 0.6)
    # on the crossing band's centre (col 100): 16 px on from col 84
    assert tee is not None and abs(tee - 16.0) <= 2.0, tee
    # the band goes on straight (a crossing), or only to one side (a corner): no end
    assert _bare_tracer(_membership("cross"))._line_end(P, Th, Tb, 0.6) is None
    assert _bare_tracer(_membership("corner"))._line_end(P, Th, Tb, 0.6) is None
    # the look-ahead kept straight on and found support: the rule does not fire
    assert _bare_tracer(_membership("tee"))._line_end(P, Th, Th, 0.6) is None
    # the arm ends on a ring: stop on the ring (col 60), not round it
    ring = _bare_tracer(_ring_arm())._line_end(np.array([110.0, 40.0]), Th, Tb, 0.6)
    assert ring is not None and abs(40.0 + ring - 60.0) <= 3.0, ring


def test_line_end_goes_on_where_the_far_side_is_only_covered():
    # a crossing whose far side lies under a crown 20 px long: the road comes back
    img = _membership("cross")
    rr, cc = np.mgrid[0:200, 0:200]
    img[(np.abs(rr - 100) <= 8) & (cc > 110) & (cc < 130)] = 0.0
    P, Th = np.array([101.5, 84.0]), np.array([0.0, 1.0])
    assert _bare_tracer(img)._line_end(P, Th, _turned(Th, 40.0), 0.6) is None
    # a tee whose far side is nodata (NaN) within the test's reach: left to the edge /
    # nodata stop, not taken for a line end
    img2 = _membership("tee")
    assert _bare_tracer(img2)._line_end(P, Th, _turned(Th, 40.0), 0.6) is not None
    img2[:, 140:] = np.nan
    assert _bare_tracer(img2)._line_end(P, Th, _turned(Th, 40.0), 0.6) is None


def test_trace_stops_on_the_crossing_of_a_tee(monkeypatch):
    """End to end on an RGB raster: a road ending at a crossing road; with the rule the
    end towards it stops there ("junction"), without it the curve turns onto the
    crossing road."""
    import xarray as xr

    from horizon import trace_curve
    from horizon.freecurve import tracer

    n, w = 240, 16.0
    rr, cc = np.mgrid[0:n, 0:n].astype(float)
    rng = np.random.default_rng(3)
    stem = (np.abs(rr - 120) <= w / 2) & (cc <= 170)
    cross = np.abs(cc - 170) <= w / 2
    road = (stem | cross).astype(float)
    grass = np.array([0.2, 0.35, 0.15])[:, None, None]
    asphalt = np.array([0.45, 0.45, 0.47])[:, None, None]
    img = road * asphalt + (1 - road) * grass + 0.02 * rng.standard_normal((3, n, n))
    da = xr.DataArray(img, dims=("band", "y", "x"),
                      coords={"band": [1, 2, 3], "y": np.arange(n, dtype=float),
                              "x": np.arange(n, dtype=float)})

    def run():
        c = trace_curve(da, {"row": 120.0, "col": 90.0})
        fwd = np.asarray(c.branch) == (1 if c.col[-1] > 90 else -1)
        return c, np.c_[c.row[fwd], c.col[fwd]]

    c, pts = run()
    towards = "forward" if c.col[-1] > 90 else "backward"
    assert c.stop_reason[towards] == "junction", c.stop_reason
    assert np.all(np.abs(pts[:, 0] - 120) <= 3.0)          # never onto the crossing road
    assert abs(pts[-1, 1] - 170) <= 4.0, pts[-1]            # stops on its centre
    monkeypatch.setattr(tracer, "TEND_STOP", False)
    c2, pts2 = run()
    assert np.abs(pts2[:, 0] - 120).max() > 3.0 or c2.stop_reason != c.stop_reason
