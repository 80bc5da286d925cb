"""Second traces of a set's horizons from the far side of their seed patch's borders,
and the data arbitrating between the two traces (:func:`reseed_set`; off:
:data:`RESEED`).

Why: on faulted sets the march of a horizon often crosses a fault right at the border
of its seed's patch and goes wrong further inside the far block (it reached those
traces by another path; ``benchmarks/results/setfar.md``: gen2 7.0 h0, right at the
border 0.79, wrong inside 0.22, 3,305 points). A trace started on the border points
continues the right crossing into the block. Where the two traces differ, the one whose
tall windows match those of the border points (and of the seed) better at every window
height wins, unless it makes the isochrons to the set's other horizons step more across
the part's edge than the first trace did.

Runs in :func:`horizon.trace_surfaces` between the horizons traced alone and the joint
step; each horizon is judged on its own data and the set's other horizons as traced
alone.
"""

from __future__ import annotations

import numpy as np

from .result import Surface

#: Run the reseed before the joint step (``trace_surfaces``). On (session 15): the
#: sign is the same in every group measured, faulted dev seeds 8-11 net +154, seeds
#: 12-13 +1514 / -50, held out +944 / -35 with no cell worse; plain sets unchanged (no
#: far patch to reseed); of 10 parts taken 5 gained, 3 wrong to wrong, 2 small ones
#: lost (``benchmarks/results/setreseed.md``). Costs ~1.2x on a set that reseeds.
RESEED = True
#: Smallest far patch (points) reseeded from its border with the seed's patch, and the
#: most patches reseeded per horizon (largest first). Chosen on dev (gen2 / realtexture
#: seeds 8-10, faulted, 21 horizons; ``benchmarks/multi_reseed_dev.py``): 200 / 3 /
#: border 2 gave net -5 points (6 reseeds; the far patches of >= 200 points are few:
#: the seed's patch holds 85-98 % of each map), 50 / 6 / border 4 net +154 (no loss)
MIN_PATCH = 50
MAX_RESEEDS = 6
#: Traces from the seed's patch that count as its border (4-connected dilation)
BORDER = 4
#: Smallest part (points, 4-connected) where the two traces differ by more than the
#: surface's tolerance that is judged
MIN_PART = 30
#: Window half heights, in multiples of the horizon's ``half_window``, at which the
#: second trace must match the references better by :data:`MARGIN` (mean lag-0 NCC)
HEIGHTS = (1, 2, 4)
MARGIN = 0.05
#: Border points used as references (the most confident), and points per part scored
N_REFS = 6
N_SCORED = 150
#: The isochron veto: the part's edge ring (traces) and the step growth (periods)
#: against an other horizon that counts as opposing
RING = 3
ISO_GROW = 0.25
#: When set to a list, every judged part is appended as a dict (development scripts)
RECORD: list | None = None


def _ring(mask: np.ndarray, width: int) -> tuple[np.ndarray, np.ndarray]:
    """The ``width``-trace rings inside and outside ``mask`` (4-connected)."""
    from scipy.ndimage import binary_dilation, binary_erosion

    inner = mask & ~binary_erosion(mask, iterations=width)
    outer = binary_dilation(mask, iterations=width) & ~mask
    return inner, outer


def iso_step(z: np.ndarray, zq: np.ndarray, part: np.ndarray, width: int = RING) -> float:
    """How much the isochron ``z - zq`` steps across the edge of ``part``: the absolute
    difference of its medians on the rings inside and outside (samples); NaN where a
    ring has no point with both horizons."""
    inner, outer = _ring(part, width)
    iso = z - zq
    a, b = iso[inner & np.isfinite(iso)], iso[outer & np.isfinite(iso)]
    if a.size == 0 or b.size == 0:
        return float("nan")
    return float(abs(np.median(a) - np.median(b)))


def part_scores(vol: np.ndarray, za: np.ndarray, zb: np.ndarray, pts, refs,
                half: int) -> tuple[float, float]:
    """Mean lag-0 tall-window NCC (:func:`horizon.multi_protect.window_ncc`) of the
    points ``pts`` ((ii, jj)) at ``za`` and at ``zb`` against every reference
    ``(i, j, z)`` of ``refs``: ``(score_a, score_b)``, over the pairs where both are
    finite (NaN if none)."""
    from .multi_protect import window_ncc

    ii, jj = pts
    sa, sb = [], []
    for ri, rj, rz in refs:
        n = ii.size
        ia, ja = np.full(n, ri), np.full(n, rj)
        zr = np.full(n, float(rz))
        ca = window_ncc(vol, ii, jj, za[ii, jj], ia, ja, zr, half)
        cb = window_ncc(vol, ii, jj, zb[ii, jj], ia, ja, zr, half)
        ok = np.isfinite(ca) & np.isfinite(cb)
        sa.append(ca[ok])
        sb.append(cb[ok])
    a, b = np.concatenate(sa), np.concatenate(sb)
    if a.size == 0:
        return float("nan"), float("nan")
    return float(a.mean()), float(b.mean())


def judge_part(vol, zc, zn, part, refs, others, half_window, period) -> dict:
    """Whether the second trace ``zn`` replaces ``zc`` on ``part``.

    It must score better than ``zc`` by :data:`MARGIN` at every height of
    :data:`HEIGHTS` (:func:`part_scores` against ``refs``), and the isochron to the
    other horizons (``others``: their surfaces) must not step across the part's edge
    by :data:`ISO_GROW` periods more with it for more of them than it steps less.

    Returns
    -------
    dict
        ``take`` (bool), ``scores`` [(zc, zn) per height], ``iso`` [(zc, zn) per other].
    """
    ii, jj = np.nonzero(part)
    if ii.size > N_SCORED:  # an even spread over the part
        k = np.linspace(0, ii.size - 1, N_SCORED).round().astype(np.int64)
        ii, jj = ii[k], jj[k]
    scores = [part_scores(vol, zc, zn, (ii, jj), refs, max(1, int(h * half_window)))
              for h in HEIGHTS]
    good = all(np.isfinite(a) and np.isfinite(b) and b - a >= MARGIN for a, b in scores)
    zn_full = np.where(part, zn, zc)
    iso = [(iso_step(zc, zq, part), iso_step(zn_full, zq, part)) for zq in others]
    grow = sum(1 for a, b in iso if np.isfinite(a) and np.isfinite(b)
               and b - a > ISO_GROW * period)
    shrink = sum(1 for a, b in iso if np.isfinite(a) and np.isfinite(b)
                 and a - b > ISO_GROW * period)
    return {"take": bool(good and grow <= shrink), "scores": scores, "iso": iso}


def _far_patches(s: Surface, tol: float):
    """The seed's patch of ``s`` (steps > ``tol`` cut) and the far patches that touch it
    (within :data:`BORDER` traces), largest first: ``(seed_patch, [(patch, border)])``."""
    from scipy.ndimage import binary_dilation

    from ._patches import patch_labels

    z = s.sample_index
    i0, j0 = s.seed_index[:2]
    lab, n = patch_labels(np.asarray(z, np.float64), float(tol))
    if lab[i0, j0] < 0:
        return None, []
    seed_p = lab == lab[i0, j0]
    near = binary_dilation(seed_p, iterations=BORDER) & ~seed_p
    out = []
    for b in np.unique(lab[near & (lab >= 0)]):
        p = lab == b
        if p.sum() >= MIN_PATCH:
            out.append((p, p & near))
    out.sort(key=lambda t: -int(t[0].sum()))
    return seed_p, out[:MAX_RESEEDS]


def reseed_horizon(vol, arr, g, s: Surface, others, agree_fraction: float) -> tuple:
    """One horizon's reseeds (:func:`reseed_set`): ``(z, conf, flags, info)``."""
    from scipy.ndimage import label

    from .surface import trace_surface

    tol = agree_fraction * s.period
    z = np.array(s.sample_index, np.float64, copy=True)
    conf = np.array(s.confidence, copy=True)
    flags = np.array(s.flags, copy=True)
    info = {"reseeds": 0, "parts": 0, "taken": 0, "points": 0}
    seed_p, far = _far_patches(s, tol)
    hw = s.params.half_window
    i0, j0, s0 = s.seed_index
    for _p, border in far:
        bi, bj = np.nonzero(border & np.isfinite(z))
        if bi.size == 0:
            continue
        order = np.argsort(-conf[bi, bj], kind="stable")[:N_REFS]
        ri, rj = int(bi[order[0]]), int(bj[order[0]])
        # ``arr`` an ndarray: the seed is an index triple whatever the caller's volume
        new = trace_surface(arr, (ri, rj, float(z[ri, rj])),
                            params=s.params.replace(event=s.event), mask=seed_p, workers=1,
                            agree_fraction=agree_fraction, _shared={"input": (arr, g)})
        info["reseeds"] += 1
        zn = new.sample_index
        with np.errstate(invalid="ignore"):
            differ = (np.abs(zn - z) > tol) & ~seed_p
        lab, n = label(differ)
        refs = [(int(bi[k]), int(bj[k]), float(z[bi[k], bj[k]])) for k in order]
        refs.append((int(i0), int(j0), float(s0)))
        for q in range(1, n + 1):
            part = lab == q
            if part.sum() < MIN_PART:
                continue
            info["parts"] += 1
            rec = judge_part(vol, z, zn, part, refs, others, hw, s.period)
            if RECORD is not None:
                RECORD.append({"seed": (ri, rj), "part": np.nonzero(part), "zc": z[part],
                               "zn": zn[part], **rec})
            if rec["take"]:
                z[part] = zn[part]
                conf[part] = new.confidence[part]
                flags[part] = new.flags[part]
                info["taken"] += 1
                info["points"] += int(part.sum())
    return z, conf, flags, info


def reseed_set(run, single: list[Surface], arrays=None) -> tuple[list[Surface], list[dict]]:
    """Every horizon of a set reseeded from the far side of its seed patch's borders.

    Per horizon, its surface is cut into patches at steps of more than
    ``agree_fraction`` of its period; each far patch of at least :data:`MIN_PATCH`
    points that touches the seed's patch (the :data:`MAX_RESEEDS` largest) is traced
    again (:func:`horizon.trace_surface`, the seed's patch masked) from its most
    confident point within :data:`BORDER` traces of the seed's patch. Each 4-connected
    part of at least :data:`MIN_PART` points where the two traces differ by more than
    that tolerance is judged by :func:`judge_part`: references are the border's
    :data:`N_REFS` most confident points and the seed.

    Parameters
    ----------
    run : horizon.multi._Run
        The call's volume, amplitudes (n_il, n_xl, n_samples), geometry and
        ``agree_fraction``.
    single : list of Surface
        The horizons traced alone, top first.
    arrays : (ndarray, ndarray), optional
        :func:`horizon.multi_rebuild.set_arrays` of ``run.arr`` (computed here if not
        given).

    Returns
    -------
    (list of Surface, list of dict)
        The horizons with the parts taken from their second traces (the others
        unchanged objects), and per horizon ``reseeds``, ``parts`` (judged), ``taken``
        and ``points``.
    """
    from .multi_rebuild import rebuild as _rebuild
    from .multi_rebuild import set_arrays

    arr = run.arr
    vol, valid_arr = set_arrays(arr) if arrays is None else arrays
    out, infos = [], []
    for k, s in enumerate(single):
        others = [t.sample_index for m, t in enumerate(single) if m != k]
        z, c, f, info = reseed_horizon(vol, arr, run.g, s, others, run.agree_fraction)
        infos.append(info)
        out.append(_rebuild(s, vol, z, c, f, valid_arr) if info["taken"] else s)
    return out, infos
