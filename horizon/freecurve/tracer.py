"""The tangent-frame march: strips resampled along the curve, runs of the compiled 2-D
march in them, tangent updates, stops and loop closure."""

from __future__ import annotations

import math

import numpy as np

from ..errors import DataError
from ..params import TraceParams
from ..tracing.march import (
    _choose_demean,
    _global_coefficients,
    _kernel_args,
    _run_march,
    _snap_event,
)
from .feature import (
    COLOUR_ACCEPT,
    COLOUR_SMOOTH,
    COLOUR_TURN_MAX,
    COLOUR_TURNS,
    RasterFeature,
    _nan_gauss,
    colour_membership,
)
from .raster import _Raster
from .ridge import (
    FADE_SHARE,
    LOOK_BEND,
    LOOK_TURN_MAX,
    LOOK_TURN_PENALTY,
    LOOK_TURN_STEP,
    RidgeField,
    band_path_scores,
    band_scores,
    choose_heading,
    path_scores,
)

#: Lines are traced on the ridge response of their scale (False: on the smoothed band
#: combination, as before).
RIDGE_GUIDE = True
#: The look-ahead reaches LOOK_SEGMENTS segment lengths, at most LOOK_REACH_MAX px.
LOOK_SEGMENTS = 3
LOOK_REACH_MAX = 120
#: A run whose points stray more than this share of the width across the look-ahead
#: heading has left the feature (see ``_Tracer._left_path``).
LEAVE_SHARE = 0.5
#: The learnt model's look-ahead (see ``_Tracer._look_band``): the largest turn
#: (degrees) searched, the band score a path needs to count as on the feature, the
#: profile offsets (shares of the width) of the band's inner part and of its
#: surroundings (plus BAND_OUT_GAP px), and the distance (px: at least BAND_COAST_MIN, else
#: BAND_COAST_SHARE widths) the curve goes on through unsupported stretches (a shadow,
#: a car, tree cover, a junction) before it stops there ("faded").
BAND_TURN_MAX = 45.0
BAND_REACH_MIN = 24.0
BAND_REACH_SHARE = 2.0
#: The look-ahead reach (px) of a learnt edge (a shore has no width to scale it by:
#: the measured edge width is the BAND_EDGE_OFFSET floor). Chosen by a sweep (16-64 px)
#: on the generated land/water boundaries of benchmarks/accuracy_rasters.py (kind
#: "edge", tuning seeds 0-3 only; benchmarks/results/accuracy_rasters_edge_sweep.md).
BAND_EDGE_REACH = 48.0
BAND_ACCEPT = 0.3
BAND_INNER = 0.35
BAND_OUTER = 0.75
BAND_OUT_GAP = 3.0
BAND_EDGE_OFFSET = 4.0
BAND_COAST_MIN = 48.0
BAND_COAST_SHARE = 2.5
#: When a run strays from the look-ahead heading (``_left_path``), keep the run if the
#: membership profile supports its points at least as well as the straight bridge
#: along the heading (the heading was off, the march followed the band); False: always
#: bridge. Chosen on the tuning scenes of benchmarks/accuracy_rasters.py (seeds 0-3,
#: benchmarks/freecurve_dev.py): meanders 0.73/0.75 -> 0.90/0.88.
LEAVE_VERIFY = True
#: Crossings (learnt lines): when the look-ahead turns by more than JCT_TURN degrees from
#: the history tangent (the chord of the last max(BAND_REACH_MIN, JCT_HISTORY_SHARE
#: widths) px), or finds no support, the straight continuation is tested over a longer
#: look-ahead of max(2 BAND_REACH_MIN, JCT_REACH_SHARE widths) px (headings within
#: +-JCT_FAN degrees of the history tangent): the band's inner part must be feature all
#: the way (mean inner score >= JCT_INNER: a junction box is road) and the band with its
#: sides must be found again over the last look-ahead reach (>= BAND_ACCEPT). Then the
#: curve goes straight through (JCT_TURN = None: never). JCT_TURN chosen on the tuning
#: scenes (seeds 0-3, benchmarks/freecurve_dev.py; 20 and 30 alike): streets 0.68/0.62
#: -> 0.72/0.71 (a turn onto the crossing street at a zebra crossing).
JCT_TURN: float | None = 20.0
JCT_HISTORY_SHARE = 2.0
JCT_REACH_SHARE = 4.0
JCT_FAN = 10.0
JCT_INNER = 0.5
#: Line ends at a crossing (learnt lines): where the crossing rule fires (JCT_TURN) and
#: finds no straight continuation, the line is taken to end at a T-junction or a
#: roundabout when (1) along the history tangent the band's inner part stays feature
#: for at most TEND_REACH_SHARE widths beyond the look-ahead reach (the crossing
#: line), then (2) over the next max(BAND_COAST_MIN, TEND_BEYOND_SHARE widths) no
#: stretch of TEND_AGAIN_SHARE widths within +-JCT_FAN degrees is feature again (3/4
#: of it with an inner score >= JCT_INNER: the far side is not the road under a crown,
#: it is a kerb, a block, an island), and (3) from the crossing's centre the band goes on to BOTH
#: sides (some heading TEND_SIDE_MIN..TEND_SIDE_MAX degrees from the tangent on each
#: side scores >= BAND_ACCEPT over TEND_SIDE_SHARE widths; an L corner goes on to one
#: side only). Then the curve is bridged to the crossing's centre and stops
#: ("junction") instead of turning onto the crossing line. TEND_STOP = False: never.
TEND_STOP = True
TEND_REACH_SHARE = 2.0
TEND_BEYOND_SHARE = 3.0
TEND_AGAIN_SHARE = 2.0
TEND_SIDE_MIN = 55.0
TEND_SIDE_MAX = 125.0
TEND_SIDE_SHARE = 2.0
TEND_SIDE_OUTER = True
#: The running width stays within these shares of the width at the seed.
BAND_WIDTH_RANGE = (0.5, 2.0)
#: The model is refitted with samples of the verified curve every so many px (at
#: least BAND_UPDATE_MIN, else BAND_UPDATE_SHARE widths; BAND_UPDATE = False: never).
BAND_UPDATE = True
BAND_UPDATE_MIN = 32.0
BAND_UPDATE_SHARE = 2.0


class _Strip:
    """One resampled strip: the combined channel in the local frame."""

    def __init__(self, data, valid, rows, cols):
        self.data = data
        self.valid = valid
        self.rows = rows
        self.cols = cols


class _End:
    """The points of one end as they are traced, with per-segment bookkeeping
    (``seg_first``: index of each segment's first point, ``seg_fail``: whether it
    failed the accept test)."""

    def __init__(self, P0: np.ndarray) -> None:
        self.P0 = P0.copy()
        self.r: list[float] = []
        self.c: list[float] = []
        self.sim: list[float] = []
        self.san: list[float] = []
        self.flags: list[int] = []
        self.seg: list[int] = []
        self.seg_fail: list[bool] = []
        self.seg_first: list[int] = []

    def __len__(self) -> int:
        return len(self.r)

    def last(self) -> np.ndarray:
        return np.array([self.r[-1], self.c[-1]]) if self.r else self.P0.copy()

    def cut(self, i: int) -> None:
        """Drop the points from index ``i`` on, and the segments that start there."""
        for lst in (self.r, self.c, self.sim, self.san, self.flags, self.seg):
            del lst[i:]
        while self.seg_first and self.seg_first[-1] >= i:
            self.seg_first.pop()
            self.seg_fail.pop()

    def trailing_fails(self) -> int:
        fails = 0
        for f in reversed(self.seg_fail):
            if not f:
                break
            fails += 1
        return fails

    def arrays(self) -> dict:
        return {"row": np.asarray(self.r, float), "col": np.asarray(self.c, float),
                "sim": np.asarray(self.sim, float), "san": np.asarray(self.san, float),
                "flags": np.asarray(self.flags, np.uint8),
                "seg": np.asarray(self.seg, np.int64)}


class _Tracer:
    """The tangent-frame march: strips, runs of the 2-D kernel, bookkeeping."""

    def __init__(self, ras: _Raster, feat: RasterFeature, p: TraceParams, sign: float):
        from ..kernels import curve as KC
        from ..kernels import march as K

        self.K = K
        self.KC = KC
        self.ras = ras
        self.feat = feat
        self.p = p
        self.sign = sign
        if feat.colour is not None or feat.model is not None:
            # the colour channel and the learnt model have their own accept tests (do the points look like the
            # feature?), which a bend or a width change does not fail: the similarity
            # of neighbouring windows no longer stops the march
            self.kargs = _kernel_args(p.replace(stop_threshold=2.0))
        else:
            self.kargs = _kernel_args(p)
        self.W = p.half_window
        self.dt = p.segment_length
        # one segment per strip: measured on rings of radius 55 px (width 8), the
        # median error is 0.06 px with one, 0.8 px with two and 1.0 px with three
        # segments per strip (the later ones drift off the straight strip)
        self.run_segments = 1
        self.overlap = True
        self.L = self.run_segments * self.dt
        self.H = self.W + max(8, math.ceil(p.reacquire) + 2, self.dt)
        sm = 1.0 if p.smoothing == "auto" else float(p.smoothing)
        if p.smoothing_along is None:
            sa = sm
        elif p.smoothing_along == "auto":
            sa = 2.0 * sm
        else:
            sa = float(p.smoothing_along)
        self.sigma = (sa, sm)
        self.pad = (math.ceil(3 * sa) + 1, math.ceil(3 * sm) + 1)
        self.aw_norm = 1.0 / (1.0 + p.anchor_weight)
        self.loop_radius = max(2.0, 0.5 * feat.width if feat.kind != "edge" else 2.0)
        self.closed_at_seed = False
        self.ref = None
        self.amp = 1.0
        self.demean = False
        self.scale = 1.0
        self.peak0 = 0.0
        self.m0 = 1.0
        self.next_seg = 0
        self.segs: list[tuple] = []
        self._last: tuple = ()  # the last run's last segment, for _advance
        # lines (not edges, not the colour channel) are traced on the ridge response of
        # their scale, with a look-ahead for the heading and a fade stop (see .ridge)
        self.ridge = None
        self.pfield = None
        self.side = 0.0
        self.w_run = float(feat.width)
        self.r0 = 0.0
        self.model = feat.model
        if feat.model is not None:
            # the membership itself, for the look-ahead's profile test
            self.pfield = RidgeField(self._line_channel, max(0.7, float(feat.sigma)),
                                     (ras.h, ras.w), response="identity")
            # the learnt model: lines on the ridge of their membership band, edges on
            # the two-sided contrast of the membership (its gradient magnitude)
            self.ridge = RidgeField(self._line_channel, max(0.7, float(feat.sigma)),
                                    (ras.h, ras.w),
                                    response="edge" if feat.kind == "edge" else "ridge")
        elif RIDGE_GUIDE and feat.kind != "edge" and feat.colour is None:
            self.ridge = RidgeField(self._line_channel, max(0.7, float(feat.sigma)),
                                    (ras.h, ras.w))

    def _line_channel(self, r0: int, r1: int, c0: int, c1: int) -> np.ndarray:
        """The feature channel (sign-corrected band combination of the standardised
        bands: brighter = more feature) of pixels ``[r0:r1, c0:c1]``, NaN where every
        band is invalid."""
        f = self.feat
        win = self.ras.window(r0, r1, c0, c1)
        z = (win - f.centre[:, None, None]) / f.spread[:, None, None]
        valid = np.any(np.isfinite(z), axis=0)
        if f.model is not None:
            from .model import window_membership

            chan = window_membership(z, f.centre, f.spread, self.model)
        elif f.guide_colour is not None:
            zs = np.stack([_nan_gauss(b, COLOUR_SMOOTH) for b in z])
            chan = colour_membership(zs, *f.guide_colour)
        else:
            chan = self.sign * np.tensordot(f.weights, np.nan_to_num(z), axes=1)
        return np.where(valid, chan, np.nan)

    def _look_ahead(self, P: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, float]:
        """The heading from ``P`` that the ridge response supports best over the next
        few segments (a small turn preferred), and that path's mean response."""
        reach = float(min(LOOK_REACH_MAX, LOOK_SEGMENTS * self.dt))
        ang, sc = path_scores(self.ridge.sample, P, T, reach, LOOK_TURN_MAX,
                              LOOK_TURN_STEP, LOOK_BEND)
        k, best = choose_heading(ang, sc, LOOK_TURN_PENALTY, LOOK_TURN_MAX)
        b = math.atan2(T[1], T[0]) + float(ang[k])
        return np.array([math.cos(b), math.sin(b)]), best

    def _band_offsets(self, sides: bool = True) -> tuple[float, float | None]:
        """The profile offsets (px) of the band test: its inner part and its
        surroundings (None with ``sides=False``; an edge: both the edge offset)."""
        w = float(self.w_run)
        if self.feat.kind == "edge":
            inner = max(BAND_EDGE_OFFSET, w)
            return inner, inner
        return BAND_INNER * w, (BAND_OUTER * w + BAND_OUT_GAP) if sides else None

    def _look_band(self, P: np.ndarray, T: np.ndarray,
                   sides: bool = True) -> tuple[np.ndarray, float]:
        """The heading from ``P`` whose look-ahead path the membership profile supports
        best (:func:`.ridge.band_path_scores`; a small turn preferred), and that path's
        band score; ``sides=False``: judged on the band's inner part only."""
        w = float(self.w_run)
        reach = float(min(LOOK_REACH_MAX, max(BAND_REACH_MIN, BAND_REACH_SHARE * w)))
        if self.feat.kind == "edge":
            reach = BAND_EDGE_REACH
        inner, outer = self._band_offsets(sides)
        ang, sc = band_path_scores(self.pfield.sample, P, T, reach, BAND_TURN_MAX,
                                   LOOK_TURN_STEP, LOOK_BEND, inner, outer, self.side)
        k, best = choose_heading(ang, sc, LOOK_TURN_PENALTY, BAND_TURN_MAX)
        b = math.atan2(T[1], T[0]) + float(ang[k])
        return np.array([math.cos(b), math.sin(b)]), best

    def _local_width(self, P: np.ndarray, T: np.ndarray) -> None:
        """Measure the line's width on the membership profile across ``P`` (median
        over half a segment along ``T``) and let the running width follow it (within
        BAND_WIDTH_RANGE of the seed's: a river narrows and widens, a tributary or a
        junction must not take over)."""
        from .model import band_run

        w0 = float(self.feat.width)
        V = int(min(96, math.ceil(1.5 * BAND_WIDTH_RANGE[1] * w0) + 4))
        Nn = np.array([-T[1], T[0]])
        vv = np.arange(-V, V + 1, dtype=float)
        uu = np.arange(-max(2, self.dt // 2), 1, dtype=float)
        rows = P[0] + vv[:, None] * Nn[0] + uu[None, :] * T[0]
        cols = P[1] + vv[:, None] * Nn[1] + uu[None, :] * T[1]
        prof = np.median(self.pfield.sample(rows, cols), axis=1)
        run = band_run(prof, vv)
        if run is None or run[0] is None or run[1] is None or run[0] > 0 or run[1] < 0:
            return
        wl = float(np.clip(run[1] - run[0], BAND_WIDTH_RANGE[0] * w0,
                           BAND_WIDTH_RANGE[1] * w0))
        self.w_run = 0.5 * self.w_run + 0.5 * wl

    def _update_model(self, end: _End, n_back: int) -> None:
        """Refit the model with samples across the last ``n_back`` points of ``end``
        (the feature's and its surroundings' colour and texture there), and drop the
        cached responses."""
        from scipy.ndimage import map_coordinates

        from .model import model_features, update_model

        if n_back < 4 or self.feat.model.samples_f is None:
            return
        r = np.asarray(end.r[-n_back:])
        c = np.asarray(end.c[-n_back:])
        tr, tc = np.gradient(r), np.gradient(c)
        nrm = np.hypot(tr, tc)
        ok = nrm > 1e-9
        r, c, tr, tc = r[ok], c[ok], tr[ok] / nrm[ok], tc[ok] / nrm[ok]
        nr, nc = -tc, tr
        w = float(self.w_run)
        if self.feat.kind == "edge":
            reach = max(8.0, 5.0 * w)
            vf = -self.side * np.linspace(3.0, reach, 6)
            vb = self.side * np.linspace(3.0, reach, 6)
        else:
            vf = np.linspace(-BAND_INNER * w, BAND_INNER * w, 5)
            lo = 0.5 * w + 2.0
            hi = lo + max(16.0, 1.5 * w)
            side = np.linspace(lo, hi, 4)
            vb = np.concatenate([-side, side])
        pts_f = (r[:, None] + vf[None] * nr[:, None], c[:, None] + vf[None] * nc[:, None])
        pts_b = (r[:, None] + vb[None] * nr[:, None], c[:, None] + vb[None] * nc[:, None])
        allr = np.concatenate([pts_f[0].ravel(), pts_b[0].ravel()])
        allc = np.concatenate([pts_f[1].ravel(), pts_b[1].ravel()])
        r0, r1 = math.floor(allr.min()) - 8, math.ceil(allr.max()) + 9
        c0, c1 = math.floor(allc.min()) - 8, math.ceil(allc.max()) + 9
        f = self.feat
        win = self.ras.window(r0, r1, c0, c1)
        z = (win - f.centre[:, None, None]) / f.spread[:, None, None]
        valid = np.any(np.isfinite(z), axis=0)
        feats = model_features(z)

        def at(rr, cc):
            coords = [rr.ravel() - r0, cc.ravel() - c0]
            inside = map_coordinates(valid.astype(float), coords, order=0, mode="constant")
            X = np.stack([map_coordinates(b, coords, order=1, mode="nearest")
                          for b in feats], 1)
            return X[inside > 0.5]

        Xf, Xb = at(*pts_f), at(*pts_b)
        if Xf.shape[0] < 10 or Xb.shape[0] < 10:
            return
        self.model = update_model(f.model, self.model, Xf, Xb)
        self.pfield._patches = []
        if self.ridge is not None:
            self.ridge._patches = []

    # -- strips -------------------------------------------------------------------
    def strip(self, P: np.ndarray, T: np.ndarray, L: int) -> _Strip:
        Nn = np.array([-T[1], T[0]])
        pu, pv = self.pad
        u = np.arange(-pu, L + pu + 1, dtype=float)
        v = np.arange(-self.H - pv, self.H + pv + 1, dtype=float)
        uu, vv = np.meshgrid(u, v, indexing="ij")
        rows = P[0] + uu * T[0] + vv * Nn[0]
        cols = P[1] + uu * T[1] + vv * Nn[1]
        bands = self.ras.sample(rows, cols)
        f = self.feat
        z = (bands - f.centre[:, None, None]) / f.spread[:, None, None]
        # a pixel is nodata when every band is (GDAL masks each band on its own: a
        # dark-water pixel with 0 in one band is not a hole); a missing band counts at
        # its typical value
        valid = np.any(np.isfinite(z), axis=0)
        if self.ridge is not None:
            # the ridge response of the feature's scale: one smooth crest on the
            # centreline whatever the marks inside the band (see .ridge); it is
            # already smooth at the feature's scale
            chan = np.where(valid, self.ridge.sample(rows, cols), np.nan)
        elif f.colour is not None:
            zs = np.stack([_nan_gauss(b, COLOUR_SMOOTH) for b in z])
            chan = colour_membership(zs, *f.colour)
        else:
            chan = self.sign * np.tensordot(f.weights, np.nan_to_num(z), axes=1)
        chan = np.where(valid, chan, np.nan)
        if self.ridge is None and (self.sigma[0] > 0 or self.sigma[1] > 0):
            sm = _nan_gauss(chan, self.sigma)
            chan = np.where(valid, sm, np.nan)
        sl = (slice(pu, pu + L + 1), slice(pv, pv + 2 * self.H + 1))
        chan = chan[sl]
        valid = valid[sl] & np.isfinite(chan)
        data = np.where(valid, chan, 0.0) * (1.0 / self.scale)
        if self.p.prefilter and self.p.spline_degree >= 2:
            from scipy.ndimage import spline_filter1d

            data = spline_filter1d(data, order=self.p.spline_degree, axis=1, mode="mirror")
        return _Strip(np.ascontiguousarray(data, dtype=np.float64),
                      np.ascontiguousarray(valid).view(np.uint8), rows[sl], cols[sl])

    def snap_seed(self, r: float, c: float) -> tuple[float, float]:
        """Set the data scale, similarity mode, reference window and event scale at
        the seed; move the seed onto the feature's peak (lines)."""

        P = np.array([r, c])
        T = np.array(self.feat.tangent)
        s = self.strip(P, T, self.L)
        vals = s.data[s.valid.astype(bool)]
        spread = float(np.std(vals)) if vals.size > 8 else 0.0
        if not np.isfinite(spread) or spread <= 1e-12:
            raise DataError(f"the raster is constant around the seed "
                            f"({self.ras.describe_xy(r, c)}); there is no feature to trace")
        self.scale = spread
        s.data /= spread
        W = self.W
        patch = np.where(s.valid[:, self.H - 3 * W: self.H + 3 * W + 1].astype(bool),
                         s.data[:, self.H - 3 * W: self.H + 3 * W + 1], np.nan)
        self.demean = _choose_demean(self.p, patch)
        if self.feat.kind == "edge" and self.ridge is None:
            # onto the steepest point of the step within a few pixels
            row = s.data[0]
            g = np.abs(np.gradient(row))
            j0, j1 = max(0, self.H - 4), min(row.size, self.H + 5)
            y = float(j0 + int(np.argmax(g[j0:j1])))
        else:
            y = _snap_event(s.data[0], float(self.H), self.p)
        if abs(y - self.H) > 0:
            Nn = np.array([-T[1], T[0]])
            P = P + (y - self.H) * Nn
            s = self.strip(P, T, self.L)
        self.ref = np.empty(2 * W + 1)
        self.amp = float(self.KC.seed_window(s.data[0], float(self.H), W, self.p.spline_degree,
                                            max(self.p.spline_degree, 1), self.demean,
                                            self.ref))
        self.ref0 = self.ref.copy()
        # the channel's value on the feature at the seed: the accept test of the colour
        # channel compares the traced points with it
        self.peak0 = float(np.max(s.data[0, max(0, self.H - 2): self.H + 3]))
        if self.feat.colour is not None:
            b0 = self.ras.sample(np.array([[P[0]]]), np.array([[P[1]]]))
            z0 = (b0 - self.feat.centre[:, None, None]) / self.feat.spread[:, None, None]
            self.m0 = float(colour_membership(z0, *self.feat.colour)[0, 0])
        if self.ridge is not None:
            self.r0 = float(self.ridge.sample(np.array([P[0]]), np.array([P[1]]))[0])
        return float(P[0]), float(P[1])

    # -- one end ------------------------------------------------------------------
    def branch(self, P: np.ndarray, T: np.ndarray, other: dict | None):
        """Trace one end from ``P`` along ``T``; returns its points (dict of arrays)
        and why it stopped."""
        p = self.p
        self.ref = self.ref0.copy()
        end = _End(P)
        max_pts = p.max_length if p.max_length is not None else 8 * (self.ras.h + self.ras.w)
        other_pts = None
        if other is not None and other["row"].size:
            other_pts = np.stack([other["row"], other["col"]], 1)
        reason = None
        stalls = 0
        turns = 0
        fades = 0
        fade_from = None
        coast, every = self._start_end(T)
        updated_at = 0
        while reason is None:
            if len(end) >= max_pts:
                reason = "max_length"
                break
            Th = None
            if self.pfield is not None:
                if self.feat.kind != "edge":
                    self._local_width(P, T)
                Tb, best = self._look_band(P, T)
                Th, Ts = self._crossing(end, P, T, Tb, best)
                stop_at = self._line_end(P, Th, Tb, best) if Ts is None else None
                if stop_at is not None:
                    self._end_on_crossing(end, P, Th, stop_at)
                    reason = "junction"
                    break
                if Ts is not None:
                    T = Ts
                    fade_from = None
                elif best < BAND_ACCEPT:
                    # no path ahead is supported (a shadow, a car, a crossing): coast
                    # on the heading where the band's inner part leads (through a
                    # crossing: the sides are feature too), the straightest in a tie
                    if self.feat.kind != "edge":
                        T, _ = self._look_band(P, T, sides=False)
                    fade_from = len(end) if fade_from is None else fade_from
                    if len(end) - fade_from >= coast:
                        # no support for the coasting distance: drop what was traced
                        # since the support ended
                        end.cut(fade_from)
                        reason = "faded"
                        break
                else:
                    T = Tb
                    fade_from = None
                    if BAND_UPDATE and len(end) - updated_at >= every:
                        self._update_model(end, len(end) - updated_at)
                        updated_at = len(end)
            elif self.ridge is not None and self.r0 > 0:
                T, best = self._look_ahead(P, T)
                fades = fades + 1 if best < FADE_SHARE * self.r0 else 0
                if fades >= p.patience:
                    reason = "faded"
                    break
            L = int(min(self.L, max_pts - len(end)))
            Q, u_end = self._strip_start(P, T, end)
            Ls = L + math.ceil(u_end)
            s = self.strip(Q, T, Ls)
            run = _run_march(self.K, s.data, s.valid, 0, float(self.H), 1, Ls, 0.0,
                             self.ref, self.demean, self.amp, p, self.kargs)
            kstop = run["stop"]
            Nn = np.array([-T[1], T[0]])
            n = self._commit(run, s, Q, T, u_end, end)
            if n > 0 and self.ridge is not None and self._left_path(end, n, P, T) and \
                    not self._keep_run(end, n, P, T, Th):
                # the march left the path the ridge response supports (onto a brighter
                # crossing road, a tributary, a shadow's edge): go on along that path,
                # flagged as bridged, and let the look-ahead and the fade stop decide
                end.cut(len(end) - n)
                n = self._bridge(P, T, end)
            if n > 0:
                P, T = self._advance(run, Q, T, n, end)
                hit = self._loop_hit(end.r, end.c, n, other_pts)
                if hit is not None:
                    cut, self.closed_at_seed = hit
                    end.cut(cut)
                    reason = "loop"
                    break
                stalls = 0
            fails = end.trailing_fails()
            if fails >= p.patience or kstop == "threshold":
                if fails > 0 and kstop != "threshold":
                    end.cut(end.seg_first[-fails])
                if self.feat.colour is not None and turns < COLOUR_TURNS:
                    # the colour channel: look for the feature's continuation from the
                    # last accepted point, the least turn first (a bend too sharp for
                    # the segment, a junction, a shadow across it), and go on there
                    Pc = end.last()
                    Tn = self._continuation(Pc, T)
                    if Tn is not None:
                        turns += 1
                        P, T = Pc, Tn
                        end.seg_fail = [False] * len(end.seg_fail)
                        continue
                reason = "threshold"
                break
            if kstop == "diverged":
                reason = "diverged"
                break
            if kstop == "invalid" or (kstop in ("edge",) and n == 0):
                why = self._why_invalid(P, T)
                if why is not None:
                    reason = why
                    break
            if n == 0:
                stalls += 1
                if stalls >= 2:
                    reason = self._why_invalid(P, T) or "diverged"
                    break
                # turn towards the side the curve was leaving by and try again
                T = np.array([T[0] + 0.5 * Nn[0], T[1] + 0.5 * Nn[1]])
                T /= np.linalg.norm(T)
        return end.arrays(), reason

    def _end_on_crossing(self, end: _End, P: np.ndarray, Th: np.ndarray,
                         stop_at: float) -> None:
        """End the trace on the crossing line's centre, ``stop_at`` px along ``Th`` from
        ``P`` (:meth:`_line_end`): bridged to it when ahead, cut back to it when the last
        segment ran past it."""
        if stop_at >= 1.0:
            self._bridge(P, Th, end, round(stop_at))
        elif stop_at < 0.0:
            # the last segment ran past the crossing's centre: back to it
            along = (np.asarray(end.r) - P[0]) * Th[0] + \
                (np.asarray(end.c) - P[1]) * Th[1]
            lo = max(0, len(end) - 2 * self.dt)
            past = lo + np.where(along[lo:] > stop_at)[0]
            end.cut(int(past[0]) if past.size else len(end))

    def _start_end(self, T: np.ndarray) -> tuple[float, float]:
        """Reset what each end starts from (the edge's side, the running width, the
        seed's model); returns the coasting distance and the model-update spacing (px)."""
        if self.feat.kind == "edge":
            # the learnt edge's feature side is left of the seed's tangent
            self.side = 1.0 if float(T @ np.asarray(self.feat.tangent)) >= 0 else -1.0
        coast = max(BAND_COAST_MIN, BAND_COAST_SHARE * float(self.feat.width))
        self.w_run = float(self.feat.width)
        if self.feat.model is not None and self.model is not self.feat.model:
            # each end starts from the seed's model
            self.model = self.feat.model
            self.pfield._patches = []
            if self.ridge is not None:
                self.ridge._patches = []
        every = max(BAND_UPDATE_MIN, BAND_UPDATE_SHARE * float(self.feat.width))
        return coast, every

    def _crossing(self, end: _End, P: np.ndarray, T: np.ndarray, Tb: np.ndarray,
                  best: float):
        """The crossing rule (:data:`JCT_TURN`) at ``P`` (heading ``T``), where the
        look-ahead found ``Tb`` with band score ``best`` -> ``(Th, Ts)``: the history
        tangent ``Th`` (None with the rule off or on an edge feature) and the heading
        straight through ``Ts`` where the look-ahead is unsupported or turns by more than
        :data:`JCT_TURN` degrees and the band goes on straight beyond (else None)."""
        if JCT_TURN is None or self.feat.kind == "edge":
            return None, None
        Th = self._history_tangent(end, T)
        turn = math.degrees(math.acos(float(np.clip(Tb @ Th, -1.0, 1.0))))
        if best < BAND_ACCEPT or turn > JCT_TURN:
            # a crossing (the sides are feature), a zebra, a shadow: does the band go on
            # straight beyond it?
            return Th, self._straight_through(P, Th)
        return Th, None

    def _strip_start(self, P: np.ndarray, T: np.ndarray, end: _End):
        """Where the next strip starts, and the end point's distance along it.

        The strip starts one segment back on the committed curve, so the new segment
        is fitted with the continuity term (slope, curvature at its knot) against the
        one before it, as in one long march; only points beyond the current end are
        new."""
        n_have = len(end)
        back = min(self.dt, n_have) if self.overlap else 0
        if back > 0:
            Q = np.array([end.r[-back - 1] if back < n_have else end.P0[0],
                          end.c[-back - 1] if back < n_have else end.P0[1]])
        else:
            Q = P
        if float((P - Q) @ T) < 0.0:
            # after a turn the committed point one segment back may lie ahead
            # along the new tangent: start the strip at the end itself
            Q = P
        return Q, float((P - Q) @ T)

    def _commit(self, run: dict, s: _Strip, Q: np.ndarray, T: np.ndarray, u_end: float,
                end: _End) -> int:
        """Append the run's points beyond the current end (and their segments) to
        ``end``; returns how many."""
        H, dt = self.H, self.dt
        nrun, nseg = run["n_pts"], run["n_seg"]
        Nn = np.array([-T[1], T[0]])
        kall = np.arange(1, nrun + 1)
        k = kall[kall > u_end + 1e-9]
        n = int(k.size)
        if n == 0:
            return 0
        v = run["pos"][k] - H
        rr = Q[0] + k * T[0] + v * Nn[0]
        cc = Q[1] + k * T[1] + v * Nn[1]
        a = _global_coefficients(run["seg_coef"][:nseg], run["seg_y0"][:nseg], 1, dt)
        base_pts = len(end)
        for j in range(nseg):
            st, ln = int(run["seg_start"][j]), int(run["seg_len"][j])
            ids = np.arange(st + 1, st + ln + 1)
            ids = ids[ids > u_end + 1e-9]
            if ids.size == 0:
                continue
            coef = a[j].copy()
            coef[0] -= H
            self.segs.append((Q + st * T, T.copy(), Nn.copy(), coef, ln))
            end.seg_fail.append(self._segment_fails(run, s, ids))
            end.seg_first.append(base_pts + int(np.searchsorted(k, ids[0])))
            end.seg.extend([self.next_seg] * int(ids.size))
            self.next_seg += 1
        end.r.extend(rr.tolist())
        end.c.extend(cc.tolist())
        end.sim.extend(run["sim_nb"][k].tolist())
        end.san.extend(run["sim_an"][k].tolist())
        end.flags.extend(run["flags"][k].tolist())
        self._last = (a[nseg - 1], float(run["seg_len"][nseg - 1]), rr, cc)
        return n

    def _left_path(self, end: _End, n: int, P: np.ndarray, T: np.ndarray) -> bool:
        """Whether the newest ``n`` points stray more than LEAVE_SHARE of the feature
        width (at least 3 px) across the heading ``T`` from ``P``."""
        Nn = np.array([-T[1], T[0]])
        d = (np.asarray(end.r[-n:]) - P[0]) * Nn[0] + (np.asarray(end.c[-n:]) - P[1]) * Nn[1]
        return bool(np.max(np.abs(d)) > max(3.0, LEAVE_SHARE * float(self.feat.width)))

    def _history_tangent(self, end: _End, T: np.ndarray) -> np.ndarray:
        """The chord direction of the last max(BAND_REACH_MIN, JCT_HISTORY_SHARE widths)
        px of ``end`` (``T`` while the end is shorter than half of that)."""
        span = max(BAND_REACH_MIN, JCT_HISTORY_SHARE * float(self.w_run))
        n = len(end)
        if n < 2:
            return T
        r = np.asarray(end.r)
        c = np.asarray(end.c)
        back = np.hypot(r - r[-1], c - c[-1])
        far = np.where(back >= span)[0]
        if far.size:
            k = int(far[-1])
        elif back.max() >= 0.5 * span:
            k = 0
        else:
            return T
        ch = np.array([r[-1] - r[k], c[-1] - c[k]])
        nrm = float(np.hypot(*ch))
        return ch / nrm if nrm > 1e-9 else T

    def _straight_through(self, P: np.ndarray, Th: np.ndarray) -> np.ndarray | None:
        """The heading within +-JCT_FAN degrees of ``Th`` along which the band goes on
        straight from ``P`` (see JCT_TURN), the best-supported one; or None."""
        w = float(self.w_run)
        reach = float(min(LOOK_REACH_MAX, max(BAND_REACH_MIN, BAND_REACH_SHARE * w)))
        reach2 = max(2.0 * BAND_REACH_MIN, JCT_REACH_SHARE * w)
        inner, outer = self._band_offsets()
        ang = np.deg2rad(np.arange(-JCT_FAN, JCT_FAN + 1e-9, 2.5))
        a = math.atan2(Th[1], Th[0]) + ang
        t = np.arange(1.0, reach2 + 1.0)
        rows = P[0] + t[None, :] * np.cos(a)[:, None]
        cols = P[1] + t[None, :] * np.sin(a)[:, None]
        s_in = band_scores(self.pfield.sample, rows, cols, a[:, None], inner, None).mean(-1)
        farm = t >= reach2 - reach
        s_far = band_scores(self.pfield.sample, rows[:, farm], cols[:, farm], a[:, None],
                            inner, outer).mean(-1)
        ok = (s_in >= JCT_INNER) & (s_far >= BAND_ACCEPT)
        if not ok.any():
            return None
        k = int(np.argmax(np.where(ok, s_far, -np.inf)))
        return np.array([math.cos(a[k]), math.sin(a[k])])

    def _keep_run(self, end: _End, n: int, P: np.ndarray, T: np.ndarray,
                  Th: np.ndarray | None) -> bool:
        """Whether a run that strayed from the heading ``T`` is kept (LEAVE_VERIFY): the
        membership supports it (``_run_on_band``) and, with the crossing rule on (``Th``,
        the history tangent, given), the band does not also go on straight from ``P``
        (then the run turned onto a crossing street: bridge straight instead)."""
        if not LEAVE_VERIFY or self.pfield is None or not self._run_on_band(end, n, P, T):
            return False
        return Th is None or self._straight_through(P, Th) is None

    def _run_on_band(self, end: _End, n: int, P: np.ndarray, T: np.ndarray) -> bool:
        """Whether the membership profile supports the newest ``n`` points of ``end``
        (band score along them, each across its own tangent) at least as well as the
        straight bridge of ``n`` points from ``P`` along ``T`` would be, and at least
        BAND_ACCEPT: a run that strayed from a wrong heading yet kept to the band."""
        from .ridge import band_run_score

        rr = np.concatenate([[P[0]], np.asarray(end.r[-n:], float)])
        cc = np.concatenate([[P[1]], np.asarray(end.c[-n:], float)])
        k = np.arange(1, n + 1, dtype=float)
        inner, outer = self._band_offsets()
        s_run = band_run_score(self.pfield.sample, rr, cc, inner, outer, self.side)
        s_bridge = band_run_score(self.pfield.sample, np.r_[P[0], P[0] + k * T[0]],
                                  np.r_[P[1], P[1] + k * T[1]], inner, outer, self.side)
        return bool(s_run >= BAND_ACCEPT and s_run >= s_bridge)

    def _line_end(self, P: np.ndarray, Th: np.ndarray | None, Tb: np.ndarray,
                  best: float) -> float | None:
        """Whether the line ends at a crossing line ahead of ``P`` (:data:`TEND_STOP`):
        the distance (px) along the history tangent ``Th`` to the crossing's centre, or
        None (no crossing rule here, or the line does not end)."""
        if not TEND_STOP or Th is None:
            return None
        turn = math.degrees(math.acos(float(np.clip(Tb @ Th, -1.0, 1.0))))
        if best >= BAND_ACCEPT and turn <= JCT_TURN:
            return None
        w = float(self.w_run)
        inner, outer = self._band_offsets()
        reach = float(min(LOOK_REACH_MAX, max(BAND_REACH_MIN, BAND_REACH_SHARE * w)))
        run_max = reach + TEND_REACH_SHARE * w
        beyond = max(BAND_COAST_MIN, TEND_BEYOND_SHARE * w)
        ang = np.deg2rad(np.arange(-JCT_FAN, JCT_FAN + 1e-9, 2.5))
        a = math.atan2(Th[1], Th[0]) + ang
        # from 1.5 widths back: a segment may end past the crossing line's centre
        t = np.arange(-math.ceil(1.5 * w), run_max + beyond + 1.0)
        rows = P[0] + t[None, :] * np.cos(a)[:, None]
        cols = P[1] + t[None, :] * np.sin(a)[:, None]
        s_in = band_scores(self.pfield.sample, rows, cols, a[:, None], inner, None)
        if not np.isfinite(s_in).all():
            return None   # the raster's edge or nodata ahead: the edge stop decides
        low = (s_in[ang.size // 2] < JCT_INNER) & (t >= 0)
        if not low.any():
            return None
        e = float(t[int(np.argmax(low))])        # the far side of the crossing line
        if e > run_max:
            return None
        # (2) the feature does not come back ahead, on any heading: no stretch of
        # TEND_AGAIN_SHARE widths starting within ``beyond`` of ``e`` is mostly (3/4)
        # feature (the road beyond a crown runs on along the heading; the far side of a
        # roundabout or a street beyond a block crosses it within about one width)
        k = max(2, round(TEND_AGAIN_SHARE * w))
        seg = (t >= e) & (t <= e + beyond + k)
        kern = np.ones(k) / k
        for row in s_in:
            on = (row[seg] >= JCT_INNER).astype(float)
            if np.convolve(on, kern, mode="valid").max(initial=0.0) >= 0.75:
                return None
        # the crossing line's centre: halfway across the stretch before ``e`` where the
        # band's sides are feature too (the crossing line beside the band)
        Nn = np.array([-Th[1], Th[0]])
        tc = t[t <= e]
        side_m = 0.5 * (self.pfield.sample(P[0] + tc * Th[0] + outer * Nn[0],
                                           P[1] + tc * Th[1] + outer * Nn[1])
                        + self.pfield.sample(P[0] + tc * Th[0] - outer * Nn[0],
                                             P[1] + tc * Th[1] - outer * Nn[1]))
        on = np.asarray(side_m) >= JCT_INNER
        if on.any():
            last = int(np.where(on)[0][-1])
            first = last
            while first > 0 and on[first - 1]:
                first -= 1
            c_at = 0.5 * float(tc[first] + tc[last])
        else:
            c_at = e - 0.5 * w
        # (3) from the crossing's centre the band goes on to both sides
        C = P + c_at * Th
        side_ang = np.deg2rad(np.arange(TEND_SIDE_MIN, TEND_SIDE_MAX + 1e-9, 10.0))
        ts = np.arange(0.5 * w, (0.5 + TEND_SIDE_SHARE) * w + 1.0)
        base = math.atan2(Th[1], Th[0])
        for sgn in (1.0, -1.0):
            b = base + sgn * side_ang
            rr = C[0] + ts[None, :] * np.cos(b)[:, None]
            cc = C[1] + ts[None, :] * np.sin(b)[:, None]
            sc = np.nan_to_num(band_scores(self.pfield.sample, rr, cc, b[:, None], inner,
                                           outer if TEND_SIDE_OUTER else None),
                               nan=0.0).mean(-1)
            if sc.max() < (BAND_ACCEPT if TEND_SIDE_OUTER else JCT_INNER):
                return None
        return c_at

    def _bridge(self, P: np.ndarray, T: np.ndarray, end: _End, n: int | None = None) -> int:
        """One straight segment of ``n`` (default ``dt``) points from ``P`` along ``T``
        (flag 4, bridged; similarity carried over from the last point)."""
        dt = self.dt if n is None else int(n)
        k = np.arange(1, dt + 1, dtype=float)
        rr, cc = P[0] + k * T[0], P[1] + k * T[1]
        coef = np.zeros(self.p.degree + 1)
        self.segs.append((P.copy(), T.copy(), np.array([-T[1], T[0]]), coef, dt))
        end.seg_fail.append(False)
        end.seg_first.append(len(end))
        end.seg.extend([self.next_seg] * dt)
        self.next_seg += 1
        last_sim = end.sim[-1] if end.sim else 1.0
        last_san = end.san[-1] if end.san else 1.0
        end.r.extend(rr.tolist())
        end.c.extend(cc.tolist())
        end.sim.extend([last_sim] * dt)
        end.san.extend([last_san] * dt)
        end.flags.extend([4] * dt)
        self._last = (coef, float(dt), rr, cc)
        return dt

    def _segment_fails(self, run: dict, s: _Strip, ids: np.ndarray) -> bool:
        """Whether the segment of the run's points ``ids`` fails the accept test."""
        p = self.p
        q = (run["sim_nb"][ids] + p.anchor_weight * run["sim_an"][ids]) * self.aw_norm
        bridged = bool(np.any(run["flags"][ids] & 4))
        if self.feat.model is not None:
            # the look-ahead's profile test accepts or stops the curve (_look_band)
            return False
        if self.feat.colour is None:
            return bool(1.0 - q.mean() > p.stop_threshold or bridged)
        off = False
        if self.peak0 > 0:
            # the colour channel says how much the points look like the feature: a
            # curve that left it onto its surroundings fails however alike its
            # neighbouring windows are
            j_ = np.clip(np.round(run["pos"][ids]).astype(int), 0, s.data.shape[1] - 1)
            on = float(np.mean(s.data[ids, j_])) / self.peak0
            off = on < COLOUR_ACCEPT
        return bool(off or bridged)

    def _advance(self, run: dict, Q: np.ndarray, T: np.ndarray, n: int, end: _End):
        """The next start and tangent after a run that added ``n`` points, and the
        reference window's slow update (``anchor_rate``)."""
        p, dt = self.p, self.dt
        Nn = np.array([-T[1], T[0]])
        c_last, s_end, rr, cc = self._last
        # the tangent from the last segment (end slope), steadied by the chord of the
        # last segment length
        d1 = sum(m * c_last[m] * s_end ** (m - 1) for m in range(1, c_last.size))
        t_end = T + d1 * Nn
        m = min(n, dt)
        start = np.array([rr[-m - 1], cc[-m - 1]]) if n > m else Q
        chord = np.array([rr[-1], cc[-1]]) - start
        tn = t_end / np.linalg.norm(t_end) + chord / max(np.linalg.norm(chord), 1e-9)
        if np.linalg.norm(tn) > 1e-9:
            T = tn / np.linalg.norm(tn)
        P = np.array([rr[-1], cc[-1]])
        alpha = 1.0 - (1.0 - p.anchor_rate) ** n
        if alpha > 0:
            s2 = self.strip(P, T, 1)
            cur = np.empty(2 * self.W + 1)
            self.KC.seed_window(s2.data[0], float(self.H), self.W, p.spline_degree,
                                max(p.spline_degree, 1), self.demean, cur)
            ref = (1 - alpha) * self.ref + alpha * cur
            nr = np.linalg.norm(ref)
            if nr > 0:
                self.ref = ref / nr
        return P, T

    def _continuation(self, P: np.ndarray, T: np.ndarray) -> np.ndarray | None:
        """The direction from ``P`` within +-COLOUR_TURN_MAX of ``T`` along which the
        pixels look most like the feature (mean colour membership over a ray one
        feature width long and half a width across, less a small penalty per degree of
        turn), or None when no direction reaches ``COLOUR_ACCEPT`` of the seed."""
        f = self.feat
        ang = np.deg2rad(np.arange(-COLOUR_TURN_MAX, COLOUR_TURN_MAX + 1e-9, 7.5))
        ca, sa = np.cos(ang), np.sin(ang)
        D = np.stack([ca * T[0] - sa * T[1], sa * T[0] + ca * T[1]], 1)  # (A, 2)
        Nd = np.stack([-D[:, 1], D[:, 0]], 1)
        reach = max(8.0, f.width)
        t = np.arange(2.0, reach + 2.0, 1.0)
        v = np.linspace(-0.25 * f.width, 0.25 * f.width, 5)
        rows = P[0] + t[None, :, None] * D[:, 0, None, None] + v[None, None, :] * \
            Nd[:, 0, None, None]
        cols = P[1] + t[None, :, None] * D[:, 1, None, None] + v[None, None, :] * \
            Nd[:, 1, None, None]
        bands = self.ras.sample(rows, cols)
        z = (bands - f.centre[:, None, None, None]) / f.spread[:, None, None, None]
        m = colour_membership(z, *f.colour)
        m = np.where(np.any(np.isfinite(z), axis=0), m, 0.0)
        score = m.mean(axis=(1, 2)) / max(self.m0, 1e-9)
        score_pen = score - 0.1 * np.abs(ang) / np.deg2rad(COLOUR_TURN_MAX)
        k = int(np.argmax(score_pen))
        if score[k] < COLOUR_ACCEPT:
            return None
        return D[k] / np.linalg.norm(D[k])

    def _why_invalid(self, P: np.ndarray, T: np.ndarray) -> str | None:
        """Why the curve cannot go on from P along T: "edge", "nodata", or None."""
        W = self.W
        Nn = np.array([-T[1], T[0]])
        reach = np.arange(0, self.dt + 1, dtype=float)
        vv = np.arange(-W - 1, W + 2, dtype=float)
        uu, vg = np.meshgrid(reach, vv, indexing="ij")
        rows = P[0] + uu * T[0] + vg * Nn[0]
        cols = P[1] + uu * T[1] + vg * Nn[1]
        outside = (rows < 0) | (rows > self.ras.h - 1) | (cols < 0) | (cols > self.ras.w - 1)
        vals = self.ras.sample(rows, cols)
        bad = ~np.any(np.isfinite(vals), axis=0)
        first_out = np.where(outside.any(1))[0]
        first_bad = np.where((bad & ~outside).any(1))[0]
        if first_out.size and (not first_bad.size or first_out[0] <= first_bad[0]):
            return "edge"
        if first_bad.size:
            return "nodata"
        return None

    def _loop_hit(self, pts_r, pts_c, n_new, other_pts):
        """The index where the newest ``n_new`` points first come back within
        ``loop_radius`` of the curve traced before (excluding the last stretch, which
        the curve is still on), and whether that was at the seed; or None."""
        n_all = len(pts_r)
        excl = int(3 * max(self.W, self.dt))
        if n_all <= excl:
            return None
        pts = np.stack([np.asarray(pts_r), np.asarray(pts_c)], 1)
        for i in range(max(n_all - n_new, excl), n_all):
            prev = pts[: i - excl]
            if other_pts is not None:
                prev = np.concatenate([prev, other_pts])
            if prev.size == 0:
                continue
            d = np.hypot(prev[:, 0] - pts[i, 0], prev[:, 1] - pts[i, 1])
            if d.min() <= self.loop_radius:
                j = int(np.argmin(d))
                # back at the start of this end (j among its first points): the loop
                # is closed through the seed, and the other end has nothing to add
                at_seed = j < excl
                return i, bool(at_seed)
        return None
