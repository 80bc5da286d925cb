"""The ridge response of the feature's scale: what keeps a line tracer on the centreline.

A road or a river is a band many pixels wide with structure inside it (lane paint,
cars, glints, shadows across it). Its centreline is the crest of the scale-normalised
Hessian ridge response at the band's scale (Gaussian sigma = width / 2): the inner
structure is finer and averages out, and the crest is one smooth bright line whatever
the marks. The tracer follows that crest (the strips it marches in are sampled from the
response), chooses its heading by looking ahead over the response (the straightest
well-supported path over a few segment lengths: through junctions, past tributaries),
and stops when the response along the best path ahead has faded (the feature ended).

Kernels here take arrays and scalars; :class:`RidgeField` reads the raster in patches
around the curve and caches the response.
"""

from __future__ import annotations

import math

import numpy as np

#: Largest turn (degrees) of the heading searched per look-ahead, and its step.
LOOK_TURN_MAX = 30.0
LOOK_TURN_STEP = 5.0
#: Bend (degrees) of the second half of a look-ahead path against its first half.
LOOK_BEND = 15.0
#: Penalty of a turn, as a share of the best path's score at LOOK_TURN_MAX.
LOOK_TURN_PENALTY = 0.3
#: The feature has ended when the best path ahead scores below this share of the
#: response at the seed (for ``patience`` look-aheads in a row).
FADE_SHARE = 0.4


def hessian_ridge(img: np.ndarray, sigma: float) -> np.ndarray:
    """Scale-normalised bright-ridge strength of a 2-D image.

    ``sigma**2 * max(0, -lambda_min)`` where ``lambda_min`` is the smaller eigenvalue
    of the Hessian of ``img`` smoothed by a Gaussian of ``sigma`` px (scipy
    ``gaussian_filter`` derivatives, ``mode="nearest"``). A bar of width ``w`` and
    contrast 1 peaks at ``sigma = w / 2`` with 0.484 on its centreline.

    Parameters
    ----------
    img : ndarray of float, shape (H, W)
        Finite values (fill invalid pixels before).
    sigma : float
        Gaussian scale (px).

    Returns
    -------
    ndarray of float, shape (H, W)
        Non-negative ridge strength (units of ``img``).
    """
    from scipy.ndimage import gaussian_filter

    hrr = gaussian_filter(img, sigma, order=(2, 0), mode="nearest")
    hcc = gaussian_filter(img, sigma, order=(0, 2), mode="nearest")
    hrc = gaussian_filter(img, sigma, order=(1, 1), mode="nearest")
    lmin = 0.5 * (hrr + hcc) - np.sqrt(0.25 * (hrr - hcc) ** 2 + hrc * hrc)
    return sigma * sigma * np.maximum(0.0, -lmin)


def edge_contrast(img: np.ndarray, sigma: float) -> np.ndarray:
    """Scale-normalised two-sided contrast of a 2-D image: ``sigma * |grad(G_sigma *
    img)|`` (scipy ``gaussian_filter`` derivatives, ``mode="nearest"``). Its crest is
    the boundary between two regions; a unit step gives ``1 / sqrt(2 pi) = 0.399``
    on it at every scale.

    Parameters
    ----------
    img : ndarray of float, shape (H, W)
        Finite values (a membership image: 1 on one side, 0 on the other).
    sigma : float
        Gaussian scale (px).

    Returns
    -------
    ndarray of float, shape (H, W)
    """
    from scipy.ndimage import gaussian_filter

    gr = gaussian_filter(img, sigma, order=(1, 0), mode="nearest")
    gc = gaussian_filter(img, sigma, order=(0, 1), mode="nearest")
    return sigma * np.hypot(gr, gc)


def path_scores(sample, P: np.ndarray, T: np.ndarray, reach: float, turn_max: float,
                turn_step: float, bend: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean response along two-piece look-ahead paths from ``P`` around heading ``T``.

    A path turns by ``a`` (degrees, ``-turn_max..turn_max`` in ``turn_step``), runs
    ``reach / 2`` px, bends by ``b`` in ``{-bend, 0, bend}`` and runs another
    ``reach / 2`` px (1 px steps); its score is the mean of ``sample`` (a callable
    ``(rows, cols) -> values`` of any shape) along it, and the score of a turn is that of
    its best bend (a path opening over a few segment lengths).

    Returns
    -------
    angles : ndarray, shape (A,)
        The turns (radians, positive: from T towards N = (-T[1], T[0])).
    scores : ndarray, shape (A,)
    """
    ang = np.deg2rad(np.arange(-turn_max, turn_max + 1e-9, turn_step))
    bends = np.deg2rad(np.array([-bend, 0.0, bend]))
    half = max(2, round(reach / 2))
    t = np.arange(1, half + 1, dtype=float)
    base = math.atan2(T[1], T[0])  # T = (cos base, sin base) in (row, col)
    a1 = base + ang  # (A,)
    r1 = P[0] + t[None, :] * np.cos(a1)[:, None]  # (A, n)
    c1 = P[1] + t[None, :] * np.sin(a1)[:, None]
    a2 = a1[:, None] + bends[None, :]  # (A, 3)
    r2 = r1[:, -1, None, None] + t[None, None, :] * np.cos(a2)[..., None]  # (A, 3, n)
    c2 = c1[:, -1, None, None] + t[None, None, :] * np.sin(a2)[..., None]
    s1 = np.asarray(sample(r1, c1)).mean(-1)  # (A,)
    s2 = np.asarray(sample(r2, c2)).mean(-1)  # (A, 3)
    return ang, 0.5 * (s1 + s2.max(-1))


def band_scores(sample, rows, cols, heading, inner: float, outer: float | None,
                side: float = 0.0) -> np.ndarray:
    """How much the points ``(rows, cols)`` with headings ``heading`` (radians, from
    the row axis towards the column axis; broadcastable to ``rows``) sit on the feature
    of a membership ``sample`` (a callable ``(rows, cols) -> values`` in [0, 1]),
    judged on the profile across them.

    A line (``side == 0``): ``mean(p(c), p(c + inner N), p(c - inner N)) - mean(p(c +
    outer N), p(c - outer N))``: the band's inner part is feature and the sides beyond
    it are not (a narrower tributary fails the first, a crossing road or a widening
    into the surroundings the second; a branch from one side costs half);
    ``outer=None``: the inner part only (where the band is, through a crossing). An edge (``side = +-1``, the feature on the side of
    ``-side N``): ``p(c - side inner N) - p(c + side inner N)``, the two-sided contrast.
    ``N = (-sin, cos)`` of the heading in (row, col). Values in [-1, 1], shape of
    ``rows``.
    """
    nr = -np.sin(heading) * np.ones_like(rows)
    nc = np.cos(heading) * np.ones_like(rows)
    if side != 0.0:
        a = sample(rows - side * inner * nr, cols - side * inner * nc)
        b = sample(rows + side * inner * nr, cols + side * inner * nc)
        return np.asarray(a) - np.asarray(b)
    c0 = np.asarray(sample(rows, cols))
    ip = np.asarray(sample(rows + inner * nr, cols + inner * nc))
    im = np.asarray(sample(rows - inner * nr, cols - inner * nc))
    if outer is None:
        return (c0 + ip + im) / 3.0
    op = np.asarray(sample(rows + outer * nr, cols + outer * nc))
    om = np.asarray(sample(rows - outer * nr, cols - outer * nc))
    return (c0 + ip + im) / 3.0 - 0.5 * (op + om)


def band_run_score(sample, rows: np.ndarray, cols: np.ndarray, inner: float,
                   outer: float | None, side: float = 0.0) -> float:
    """Mean :func:`band_scores` along a polyline ``(rows, cols)`` (shape (n,), n >= 2),
    each point judged across the polyline's own local tangent (central differences;
    the first and last point one-sided); the first point (where the polyline starts
    from) is not counted."""
    rows = np.asarray(rows, dtype=float)
    cols = np.asarray(cols, dtype=float)
    heading = np.arctan2(np.gradient(cols), np.gradient(rows))
    return float(np.mean(band_scores(sample, rows[1:], cols[1:], heading[1:], inner, outer,
                                     side)))


def band_path_scores(sample, P: np.ndarray, T: np.ndarray, reach: float, turn_max: float,
                     turn_step: float, bend: float, inner: float, outer: float | None,
                     side: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`path_scores` with :func:`band_scores` along the two-piece look-ahead
    paths: the turn whose path the membership profile supports best.

    Returns
    -------
    angles : ndarray, shape (A,)
        The turns (radians, positive: from T towards N = (-T[1], T[0])).
    scores : ndarray, shape (A,)
        Mean band score of each turn's best path.
    """
    ang = np.deg2rad(np.arange(-turn_max, turn_max + 1e-9, turn_step))
    bends = np.deg2rad(np.array([-bend, 0.0, bend]))
    half = max(2, round(reach / 2))
    t = np.arange(1, half + 1, dtype=float)
    base = math.atan2(T[1], T[0])
    a1 = base + ang
    r1 = P[0] + t[None, :] * np.cos(a1)[:, None]
    c1 = P[1] + t[None, :] * np.sin(a1)[:, None]
    a2 = a1[:, None] + bends[None, :]
    r2 = r1[:, -1, None, None] + t[None, None, :] * np.cos(a2)[..., None]
    c2 = c1[:, -1, None, None] + t[None, None, :] * np.sin(a2)[..., None]
    # the heading as an angle from the row axis: N = (-sin a, cos a) in (row, col)
    s1 = band_scores(sample, r1, c1, a1[:, None], inner, outer, side).mean(-1)
    s2 = band_scores(sample, r2, c2, a2[..., None], inner, outer, side).mean(-1)
    return ang, 0.5 * (s1 + s2.max(-1))


def choose_heading(angles: np.ndarray, scores: np.ndarray, penalty: float,
                   turn_max: float) -> tuple[int, float]:
    """The turn to take: the best score less ``penalty * best * |a| / turn_max`` (a
    straight path wins a tie: through a junction, past a tributary). Returns its
    index and its (unpenalised) score."""
    best = float(np.max(scores))
    pen = scores - penalty * max(best, 0.0) * np.abs(angles) / np.deg2rad(turn_max)
    k = int(np.argmax(pen))
    return k, float(scores[k])


class RidgeField:
    """The ridge response of a raster's feature channel at one scale, computed in
    patches around the curve and cached (the last few).

    ``channel(r0, r1, c0, c1)`` gives the feature channel (brighter = more feature) of
    the pixels ``[r0:r1, c0:c1]``, NaN where invalid.
    """

    PATCH = 192  # interior edge of a patch (px); the margin is 4 sigma

    def __init__(self, channel, sigma: float, shape: tuple[int, int],
                 response: str = "ridge") -> None:
        self.channel = channel
        self.response = response
        self.sigma = float(sigma)
        self.h, self.w = shape
        self.margin = math.ceil(4.0 * self.sigma) + 2
        self._patches: list[tuple[int, int, np.ndarray]] = []

    def _patch_for(self, r: float, c: float) -> tuple[int, int, np.ndarray]:
        P = self.PATCH
        for pr, pc, arr in self._patches:
            if pr <= r < pr + P and pc <= c < pc + P:
                return pr, pc, arr
        pr = int(math.floor(r / P) * P)
        pc = int(math.floor(c / P) * P)
        m = self.margin
        raw = self.channel(pr - m, pr + P + m + 1, pc - m, pc + P + m + 1)
        ok = np.isfinite(raw)
        fill = float(np.median(raw[ok])) if ok.any() else 0.0
        filled = np.where(ok, raw, fill)
        if self.response == "identity":
            arr = filled[m:-m, m:-m]
        elif self.response == "edge":
            arr = edge_contrast(filled, self.sigma)[m:-m, m:-m]
        else:
            arr = hessian_ridge(filled, self.sigma)[m:-m, m:-m]
        self._patches.append((pr, pc, arr))
        if len(self._patches) > 6:
            self._patches.pop(0)
        return pr, pc, arr

    def sample(self, rows, cols) -> np.ndarray:
        """Bilinear samples of the response at (row, col) positions (0 outside the
        raster), shape of ``rows``."""
        from scipy.ndimage import map_coordinates

        rows = np.asarray(rows, dtype=float)
        cols = np.asarray(cols, dtype=float)
        out = np.zeros(rows.shape)
        inside = (rows >= 0) & (rows <= self.h - 1) & (cols >= 0) & (cols <= self.w - 1)
        if not inside.any():
            return out
        P = self.PATCH
        key_r = np.floor(rows / P).astype(np.int64)
        key_c = np.floor(cols / P).astype(np.int64)
        for kr, kc in {(int(a), int(b)) for a, b in zip(key_r[inside], key_c[inside],
                                                        strict=True)}:
            sel = inside & (key_r == kr) & (key_c == kc)
            pr, pc, arr = self._patch_for(kr * P, kc * P)
            out[sel] = map_coordinates(arr, [rows[sel] - pr, cols[sel] - pc], order=1,
                                       mode="nearest")
        return out
