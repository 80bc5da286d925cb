"""Conditioning of the data before a march: the B-spline prefilter, the structure-oriented
and Gaussian smoothing choices (``"auto"``: from the noise and contrast around the seed),
NaN-aware smoothing and a robust spread.

Moved out of :mod:`horizon.trace`, which re-imports every name (:mod:`horizon.track`,
:mod:`horizon.surface` and :mod:`horizon.bricks` import them there).
"""

from __future__ import annotations

import warnings

import numpy as np

from ..errors import HorizonWarning
from ..params import TraceParams


def _warn_omega0(p: TraceParams) -> None:
    if p.spline_degree == 0:
        warnings.warn(
            "spline_degree=0 (nearest neighbour) makes the objective a step function with "
            "zero gradient: gradient descent cannot move the curve, only the coarse scan "
            "(scan=True) does. Use spline_degree=2 or 3.",
            HorizonWarning,
            stacklevel=3,
        )


def _prefilter(data: np.ndarray, p: TraceParams, axes: tuple[int, ...]) -> np.ndarray:
    if not p.prefilter or p.spline_degree < 2:
        return data
    from scipy.ndimage import spline_filter1d

    out = data
    for ax in axes:
        out = spline_filter1d(out, order=p.spline_degree, axis=ax, mode="mirror")
    return np.ascontiguousarray(out)


def _dip_smoothing(data, valid, t_seed: int, y_seed: float, p: TraceParams) -> int:
    """Half-length (traces) of the structure-oriented smoothing: ``p.dip_smoothing``,
    or for ``"auto"`` 6 traces where the noise around the seed is heavy."""
    if p.dip_smoothing != "auto":
        return int(p.dip_smoothing)
    from ..structure import noise_ratio

    if not noise_ratio(data, valid, t_seed, y_seed) > NOISY_RATIO:  # NaN: not noisy
        return 0
    if NOISE_SHORT_HALF is not None and noise_ratio(
            data, valid, t_seed, y_seed, half=int(NOISE_SHORT_HALF)) <= NOISY_RATIO_SHORT:
        # the reflector at the seed is coherent in a window of about the march's: the
        # wide reading may be high only because its window holds noise between sparse
        # reflectors (deep sections), which the march never compares (read second: a
        # section the wide reading calls quiet pays nothing for it)
        return 0
    return 6


def _path_smoothing(data, valid, t_seed: int, y_seed: float, dip_half: int) -> int:
    """The half-length (traces) of the dip smoothing to score the confidence with, along
    the traced path only, when the section is traced without the band smoothing and its
    guide (:data:`PATH_CONFIDENCE`): ``dip_half`` where the short ``noise_ratio``
    reading is at most :data:`PATH_CONFIDENCE`, else 0 (the smoothing as decided)."""
    if PATH_CONFIDENCE is None or dip_half <= 0:
        return 0
    from ..structure import noise_ratio

    short = noise_ratio(data, valid, t_seed, y_seed, half=PATH_SHORT_HALF)
    return int(dip_half) if short <= float(PATH_CONFIDENCE) else 0


#: ``noise_ratio`` above which ``dip_smoothing="auto"`` smooths (6 traces): noise of
#: about 0.3 of the peak amplitude on horizon.synthetic sections (the smoothing of a
#: whole section costs several times the march: only where it is needed). Measured there
#: (benchmarks/faults_dev.py sections, faulted and not, 36 horizons): at noise 0.5 P1
#: 0.850 -> 0.964 (half-length 2: 0.948, 4: 0.936), unflagged points right 0.932 ->
#: 0.996; at noise 0.2 no change (0.976 -> 0.975 with 2 or 4). The real F3 inline 362
#: (ratio ~0.47) loses nothing either (0.983 -> 0.986 of picks within 4 ms).
NOISY_RATIO = 0.45

#: Half-window (samples) of a second, short reading of ``noise_ratio`` for
#: ``dip_smoothing="auto"``: at or below :data:`NOISY_RATIO_SHORT` the section is not
#: smoothed, whatever the wide (101-sample) reading says; None (default): off, the wide
#: reading alone. The wide window misreads deep sections with sparse reflectors: on
#: speed.py's 240 x 1001 sections at noise 0.2 it reads 0.41-0.64 (5 of 6 smoothed, for
#: ~30 % of a curve, P1 unchanged), a window of ``half_window + 4`` = 12 reads
#: 0.14-0.30, about what it reads at 301 samples (benchmarks/noise_dev.py, dev
#: sections; benchmarks/results/defspeed6.md)
NOISE_SHORT_HALF = None

#: The short reading (:data:`NOISE_SHORT_HALF`) at or below which the dip smoothing is
#: skipped. Dev (benchmarks/noise_dev.py, 202 sections): of the sections the wide reading
#: smooths, turning the smoothing off cost P1 or the unflagged share on some with short
#: readings of 0.226-0.30 (gen2 at noise 0.2 and 0.5, speed.py's deep sections) and cost
#: nothing on some with 0.19-0.32: no threshold separates them; at 0.20 only readings
#: below every harmful one are skipped
NOISY_RATIO_SHORT = 0.20


def _smoothing_along(data, valid, t_seed, j_seed, p: TraceParams, smooth: float) -> float:
    """The smoothing along the tracing axis (samples): ``p.smoothing_along``, or for
    ``"auto"`` 3 samples where the contrast around the seed is low, else ``smooth``."""
    if p.smoothing_along is None:
        return smooth
    if p.smoothing_along != "auto":
        return float(p.smoothing_along)
    # measured on dim lane images (benchmarks/paper_table2.py): along-axis smoothing of 3
    # samples takes D from ~3.5 to ~2.2 px; on bright ones it costs ~0.1 px, so only
    # where the contrast-to-noise ratio is low
    return 3.0 if _low_contrast(data, valid, t_seed, j_seed, p) else smooth


def _smoothing_sigma(data, valid, t_seed, j_seed, p: TraceParams) -> float:
    """The Gaussian smoothing to apply: the user's, or from the contrast-to-noise ratio."""
    if p.smoothing != "auto":
        return float(p.smoothing)
    return 1.0 if _low_contrast(data, valid, t_seed, j_seed, p) else 0.0


def _low_contrast(data, valid, t_seed, j_seed, p: TraceParams) -> bool:
    """Whether the contrast around the seed (95th percentile of |value - median| over
    ``±3 segment_length`` x ``±half_window`` samples) is below 4 times the noise (from
    the median absolute difference of neighbouring samples across)."""
    # every step-th difference across (row-major over the (n, m - 1) differences) of
    # about 65k, computed only there: the whole-image difference cost more than the test
    n, m = data.shape
    size = n * (m - 1)
    step = max(1, -(-size // 65536))
    f = np.arange(0, size, step)
    r, c = np.divmod(f, m - 1) if m > 1 else (f, f)
    dv = valid[r, c + 1] & valid[r, c]
    diffs = (data[r, c + 1] - data[r, c])[dv]
    if diffs.size < 16:
        return False
    noise = 1.4826 * float(np.median(np.abs(diffs - np.median(diffs)))) / np.sqrt(2.0)
    W = p.half_window
    L = 3 * p.segment_length
    win = data[max(0, t_seed - L): t_seed + L + 1, max(0, j_seed - W): j_seed + W + 1]
    wv = valid[max(0, t_seed - L): t_seed + L + 1, max(0, j_seed - W): j_seed + W + 1]
    win = win[wv]
    if win.size < 4 or noise <= 0:
        return False
    contrast = float(np.percentile(np.abs(win - np.median(win)), 95))
    return contrast < 4.0 * noise


def _smooth(data, valid, sigma) -> np.ndarray:
    """NaN-aware Gaussian smoothing (normalised convolution over the valid samples);
    ``sigma`` a float or one value per axis (samples)."""
    from .._filters import gaussian

    w = valid.astype(np.float64)
    num = gaussian(np.where(valid, data, 0.0), sigma)  # scipy's gaussian_filter, "nearest"
    den = gaussian(w, sigma)
    out = np.where(den > 1e-6, num / np.maximum(den, 1e-6), 0.0)
    return np.where(valid, out, data)


def _every(index: np.ndarray, k: int) -> np.ndarray:
    """``index % k == 0`` of non-negative integers; a bit mask when ``k`` is a power of
    two (a section of 65-131k samples has k = 2; the division costs several times it)."""
    if k & (k - 1) == 0:
        return (index & (k - 1)) == 0
    return index % k == 0


def _robust_spread(data: np.ndarray, valid: np.ndarray,
                   index: np.ndarray | None = None,
                   samples: int = 65536, all_valid: bool | None = None) -> tuple[float, float]:
    """Standard deviation of the valid samples (from about ``samples`` of them) and one
    valid value (for messages). ``index``: the flat indices (row-major, ascending) of
    the samples to use instead of all valid ones (the same subsample of them: every
    k-th flat position). ``all_valid``: ``valid.all()`` when the caller has it."""
    k = max(1, -(-data.size // samples))
    flat = data.reshape(-1)
    if index is not None:
        sub = flat[index[_every(index, k)]] if k > 1 else flat[index]
        if sub.size < 16:
            sub = flat[index]
        spread = float(np.std(sub))
        if spread == 0.0 and sub.size < index.size:
            sub = flat[index]
            spread = float(np.std(sub))
        return spread, float(sub[0])
    # all valid (the usual section; one test of the contiguous mask): a strided copy,
    # the same values as the mask picks
    if all_valid is None:
        all_valid = bool(valid.all())
    sub = flat[::k].copy() if all_valid else flat[::k][valid.reshape(-1)[::k]]
    if sub.size < 16:
        sub = data[valid]
    spread = float(np.std(sub))
    if spread == 0.0 and sub.size < int(valid.sum()):
        sub = data[valid]
        spread = float(np.std(sub))
    return spread, float(sub[0])


#: Short ``noise_ratio`` reading (half window :data:`PATH_SHORT_HALF`) at or below which
#: a section that ``dip_smoothing="auto"`` smooths is first traced plain (no guide, no
#: band smoothing), its confidence scored on the dip smoothing of a band around the
#: traced path only (the band a guide there would have had), the calibration applied as
#: to a smoothed curve; a curve whose calibrated unflagged share is below
#: :data:`PATH_KEEP` is traced again with the smoothing, in the band around that plain
#: path (the guide it replaces). None (default): off. The pick needs the smoothing on
#: noisy sections only; on fairly clean ones (deep sparse sections at noise 0.2-0.3)
#: only the confidence did (benchmarks/results/defspeed6.md, defspeed7.md)
PATH_CONFIDENCE = None

#: Half window (samples) of the short reading of :data:`PATH_CONFIDENCE` (the march's
#: ``half_window`` 8 + 4, as :data:`NOISE_SHORT_HALF`)
PATH_SHORT_HALF = 12

#: Calibrated unflagged share (points unflagged over points traced) below which a curve
#: traced plain under :data:`PATH_CONFIDENCE` is traced again with the smoothing. Dev
#: (benchmarks/pathconf_dev.py, speed.py's recipes and generalise seed 5, short reading
#: <= 0.35): plain curves whose pick the smoothing changes read 0.00-0.09 (gen2, P1
#: 0.979 -> 0.357 plain), deep sections at noise 0.2 0.95 (the smoothed curves' share),
#: at noise 0.3-0.4 0.08-0.90 with P1 unchanged (the plain march's own features -- its
#: matches, steps, false fault breaks -- lower the calibrated share, not the path
#: confidence): 0.8 keeps the plain curve only where the share stays near the smoothed one
PATH_KEEP = 0.8

#: Median neighbour match of the plain march (both runs, before the fault consensus)
#: below which a curve traced plain under :data:`PATH_CONFIDENCE` stops there and is
#: traced with the smoothing, in the band around that march (which replaces the guide):
#: the fault consensus, the confidence and the calibration of a plain curve the
#: smoothing would replace are not paid for. None: no early exit (:data:`PATH_KEEP`
#: alone). Dev (speed.py's recipes, generalise seed 5; benchmarks/results/defspeed7.md):
#: plain curves kept at their full calibrated share read 0.846-0.884; those that fell
#: back 0.667-0.817, and one 0.877 (gen2, the calibrated share then sends it back)
PATH_MARCH_SIM = 0.83
