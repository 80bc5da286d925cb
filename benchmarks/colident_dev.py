"""Long-range waveform identity for surfaces: does a tall window of the column see the
packages that slid a cycle with the march? (issue 11, surfaces right as a whole)

Development only. For each stored surface (``benchmarks/surfanchor_dev.py --store DIR``
kept the final surface, its flags and the global step's inputs; or traced here) two
identities that do not come from marching are measured on a coarse grid of nodes
(``--grid`` traces apart; each node the stack of its cell's traces aligned on the
surface):

* ``column``: each node's tall window (half-height ``--halves`` samples) against the
  seed's (the traces within 2 of the seed, aligned on the surface): the lag of the whole
  column at the horizon;
* ``rgt``: tall-window lags between neighbouring nodes (1 and 2 grid steps along both
  axes), each relative to the surface, integrated by weighted sparse least squares
  (``scipy.sparse.linalg.lsqr``) with the seed's node held at 0 (Wu & Fomel's flattening,
  on the surface's residual): each node's shift relative to the seed.

A node is *accused* where the identity's shift is at least ``--min-shift`` samples; its
points would be moved by the (rounded) shift. Printed per volume and pooled per case:
wrong points (``|z - truth| > 1``) found (accused) and fixed (moved within 1 sample of the
truth), right points wrongly accused, and P1 before / after the move.

Usage::

    python benchmarks/colident_dev.py --store /tmp/sa_store --realistic VTBC,VSMC,V0 --seeds 0,1,2
    python benchmarks/colident_dev.py --store /tmp/sa_store --gen vol,volf --sources realtexture --seeds 5,6,7
"""

from __future__ import annotations

import os

if __name__ == "__main__":
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import argparse
import pickle
import sys
import time
from pathlib import Path

import warnings

import numpy as np

warnings.filterwarnings("ignore", category=RuntimeWarning)

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def volumes(args):
    """Yield ``(label, key, truth (n_il, n_xl), seed (i0, j0), make_da)``; ``make_da()``
    builds the volume's DataArray and seed dict (only when the store lacks it)."""
    if args.realistic:
        from benchmarks.realistic_dev import seeded_volume

        for s in args.seeds:
            for name in args.realistic.split(","):
                for i in range(args.n):
                    got = seeded_volume(name, s, i)
                    if got is None:
                        continue
                    vol, truth, (a, b), seed = got
                    yield (f"{name} s{s} {i}", f"{name}_s{s}_{i}", truth, (a, b),
                           lambda v=vol, sd=seed: (v.to_dataarray(), sd))
    if args.gen:
        from benchmarks import generalise as G

        gargs = argparse.Namespace(volume_shape=(80, 80, 200), large_shape=(150, 150, 250),
                                   f3=args.f3, cache=args.cache)
        for s in args.seeds:
            assert s >= 5, "generalise seeds 0-4 are not development data"
            for src in args.sources.split(","):
                for case in args.gen.split(","):
                    for real, cs in enumerate(G._cases(src, case, args.n, s, gargs)):
                        rng = np.random.default_rng([s, 7, G.SOURCES.index(src),
                                                     list(G.CASES).index(case), real])
                        ch = G._choose(cs, rng, False)
                        if not ch:
                            continue
                        k, (i, j) = ch[0]
                        truth = cs.horizons[k]
                        twt = cs.twt0_ms + cs.dt_ms * float(truth[i, j])
                        seed = {"iline": int(cs.iline0 + i), "xline": int(cs.xline0 + j),
                                "twt": twt}
                        yield (f"{src}/{case} s{s} {real}", f"{src}_{case}_s{s}_{real}",
                               truth, (i, j), lambda c=cs, sd=seed: (c.to_dataarray(), sd))


def _trace(da, seed):
    import horizon
    from horizon import globalsurf as GS

    cap = []
    orig = GS.global_step

    def hook(z, conf, flags, gather, period, seed_, half_window, tol, **kw):
        if not cap:
            cap.append((z.copy(), conf.copy(), flags.copy(), gather, period, seed_,
                        half_window, tol))
        return orig(z, conf, flags, gather, period, seed_, half_window, tol, **kw)

    GS.global_step = hook
    try:
        t0 = time.process_time()
        surf = horizon.trace_surface(da, seed, workers=1)
        dt = time.process_time() - t0
    finally:
        GS.global_step = orig
    ds = surf.to_dataset()
    return (ds["sample_index"].values, ds["flags"].values, cap[0] if cap else None, dt,
            surf.params.event)


# ---------------------------------------------------------------- identity (NumPy)

def windows(arr, ii, jj, z, h):
    """``(n, 2h + 1)`` windows of the traces ``arr[ii, jj]`` centred on ``z`` (linear
    interpolation), NaN outside the trace."""
    ns = arr.shape[2]
    tr = np.asarray(arr[ii, jj], np.float64)
    pos = z[:, None] + np.arange(-h, h + 1)[None, :]
    inside = (pos >= 0) & (pos <= ns - 1)
    pc = np.clip(pos, 0, ns - 1 - 1e-9)
    k = np.floor(pc).astype(np.int64)
    u = pc - k
    rows = np.arange(tr.shape[0])[:, None]
    w = (1 - u) * tr[rows, k] + u * tr[rows, np.minimum(k + 1, ns - 1)]
    w[~inside] = np.nan
    return w


def node_stacks(arr, z, grid, h):
    """Stacks (mean over the cell's traced points, aligned on ``z``) of every node's
    ``grid x grid`` cell: ``(centres (n, 2), stacks (n, 2h + 1), zc (n,))`` (cells with
    fewer than a quarter of their points traced are left out; ``zc`` the cell's mean
    surface, for the record)."""
    ni, nx = z.shape
    cen, st, zc = [], [], []
    for a in range(0, ni, grid):
        for b in range(0, nx, grid):
            blk = np.isfinite(z[a:a + grid, b:b + grid])
            if blk.sum() < max(1, blk.size // 4):
                continue
            ii, jj = np.nonzero(blk)
            ii, jj = ii + a, jj + b
            w = windows(arr, ii, jj, z[ii, jj], h)
            with np.errstate(invalid="ignore"):
                m = np.nanmean(w, axis=0) if np.isfinite(w).any() else w[0]
            cen.append((a, b))
            st.append(m)
            zc.append(np.nanmean(z[ii, jj]))
    return np.array(cen), np.array(st), np.array(zc)


def lag_ncc(wa, wb, L):
    """Normalised correlation of ``wa`` (n, 2H + 1) with ``wb`` (n, 2H + 1) shifted by
    ``-L .. L`` samples, over the samples both hold (``(n, 2L + 1)``, NaN where fewer
    than half of them); ``wb[k + m]`` against ``wa[k]``: the event at the centre of
    ``wa`` is at ``m`` in ``wb``."""
    n, w = wa.shape
    out = np.full((n, 2 * L + 1), np.nan)
    for mi, m in enumerate(range(-L, L + 1)):
        if m >= 0:
            a, b = wa[:, :w - m], wb[:, m:]
        else:
            a, b = wa[:, -m:], wb[:, :w + m]
        ok = np.isfinite(a) & np.isfinite(b)
        cnt = ok.sum(axis=1)
        a0, b0 = np.where(ok, a, 0.0), np.where(ok, b, 0.0)
        ca = a0.sum(1) / np.maximum(cnt, 1)
        cb = b0.sum(1) / np.maximum(cnt, 1)
        a1 = np.where(ok, a0 - ca[:, None], 0.0)
        b1 = np.where(ok, b0 - cb[:, None], 0.0)
        num = (a1 * b1).sum(1)
        den = np.sqrt((a1 * a1).sum(1) * (b1 * b1).sum(1))
        with np.errstate(invalid="ignore", divide="ignore"):
            c = num / den
        c[(cnt < w // 2) | ~(den > 0)] = np.nan
        out[:, mi] = c
    return out


def best_lag(ncc, L):
    """Sub-sample best lag and its correlation per row (the production step's own
    :func:`horizon.globalsurf_rgt._best`)."""
    from horizon.globalsurf_rgt import _best

    return _best(ncc, L)


def column_identity(arr, z, seed, grid, h, L):
    """Each node's lag against the seed's stack (``column``): ``(centres, shift, ncc)``."""
    cen, st, _ = node_stacks(arr, z, grid, h + L)
    r = 2
    i0, j0 = seed
    ri, rj = np.meshgrid(np.arange(max(i0 - r, 0), min(i0 + r + 1, z.shape[0])),
                         np.arange(max(j0 - r, 0), min(j0 + r + 1, z.shape[1])),
                         indexing="ij")
    ri, rj = ri.ravel(), rj.ravel()
    keep = np.isfinite(z[ri, rj])
    ref = np.nanmean(windows(arr, ri[keep], rj[keep], z[ri[keep], rj[keep]], h), axis=0)
    wa = np.repeat(ref[None, :], len(cen), axis=0)
    wa = np.pad(wa, ((0, 0), (L, L)), constant_values=np.nan)
    ncc = lag_ncc(wa, st, L)
    lag, val = best_lag(ncc, L)
    return cen, lag, val


def rgt_identity(arr, z, seed, grid, h, L, steps=(1, 2), robust=2):
    """Neighbouring nodes' tall-window lags (relative to the surface), integrated by
    weighted least squares with the seed's node at 0: ``(centres, shift, weight sum)``.
    ``robust`` IRLS rounds down-weight pairs whose residual exceeds a quarter of ``L``."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.linalg import lsqr

    cen, st, _ = node_stacks(arr, z, grid, h + L)
    n = len(cen)
    index = {tuple(c): k for k, c in enumerate(cen)}
    pa, pb = [], []
    for k, (a, b) in enumerate(cen):
        for s in steps:
            for da, db in ((s * grid, 0), (0, s * grid)):
                q = index.get((a + da, b + db))
                if q is not None:
                    pa.append(k)
                    pb.append(q)
    pa, pb = np.array(pa, np.int64), np.array(pb, np.int64)
    core = st[pa][:, L:L + 2 * h + 1]
    ncc = lag_ncc(np.pad(core, ((0, 0), (L, L)), constant_values=np.nan), st[pb], L)
    lag, val = best_lag(ncc, L)
    good = np.isfinite(lag) & (val > 0)
    pa, pb, lag, w = pa[good], pb[good], lag[good], val[good] ** 2
    sk = index.get((seed[0] // grid * grid, seed[1] // grid * grid), 0)
    m = len(pa)
    x = np.zeros(n)
    wr = np.ones(m)
    for _ in range(robust + 1):
        ww = np.sqrt(w * wr)
        rows = np.concatenate([np.arange(m), np.arange(m), [m]])
        cols = np.concatenate([pb, pa, [sk]])
        vals = np.concatenate([ww, -ww, [10.0]])
        A = coo_matrix((vals, (rows, cols)), shape=(m + 1, n)).tocsr()
        rhs = np.concatenate([ww * lag, [0.0]])
        x = lsqr(A, rhs, atol=1e-8, btol=1e-8, iter_lim=4000)[0]
        res = np.abs(x[pb] - x[pa] - lag)
        wr = 1.0 / np.maximum(1.0, res / max(0.25 * L, 1.0))
    return cen, x, np.bincount(pa, w, n) + np.bincount(pb, w, n)


def point_shift(shape, cen, shift, grid):
    """Node shifts spread to every point: bilinear between the cell centres (NaN nodes
    and the edges take the nearest node)."""
    ni, nx = shape
    gi, gj = (ni + grid - 1) // grid, (nx + grid - 1) // grid
    S = np.full((gi, gj), np.nan)
    for (a, b), v in zip(cen, shift):
        S[a // grid, b // grid] = v
    # fill NaN nodes from their nearest finite node (a few rounds of neighbours' mean)
    for _ in range(max(gi, gj)):
        bad = ~np.isfinite(S)
        if not bad.any() or bad.all():
            break
        P = np.pad(S, 1, constant_values=np.nan)
        nb = np.stack([P[:-2, 1:-1], P[2:, 1:-1], P[1:-1, :-2], P[1:-1, 2:]])
        with np.errstate(invalid="ignore"):
            m = np.nanmean(nb, axis=0)
        S[bad] = m[bad]
    ci = (np.arange(ni) - (grid - 1) / 2) / grid
    cj = (np.arange(nx) - (grid - 1) / 2) / grid
    ci = np.clip(ci, 0, gi - 1)
    cj = np.clip(cj, 0, gj - 1)
    i0 = np.minimum(np.floor(ci).astype(int), gi - 2 if gi > 1 else 0)
    j0 = np.minimum(np.floor(cj).astype(int), gj - 2 if gj > 1 else 0)
    ui = (ci - i0)[:, None]
    uj = (cj - j0)[None, :]
    i1 = np.minimum(i0 + 1, gi - 1)
    j1 = np.minimum(j0 + 1, gj - 1)
    return ((1 - ui) * (1 - uj) * S[i0][:, j0] + ui * (1 - uj) * S[i1][:, j0]
            + (1 - ui) * uj * S[i0][:, j1] + ui * uj * S[i1][:, j1])


def snap_moves(arr, z, sp, sign, period, min_shift):
    """``z`` moved by ``sp`` where ``|sp| >= min_shift``, each moved point snapped to the
    nearest extremum of the event's sign (``sign`` +1 peak, -1 trough) within a quarter
    period of ``z + sp`` (parabolic sub-sample); points without one stay."""
    z2 = z.copy()
    ns = arr.shape[2]
    r = max(1, int(round(period / 4)))
    ii, jj = np.nonzero(np.isfinite(z) & np.isfinite(sp) & (np.abs(sp) >= min_shift))
    for i, j in zip(ii, jj):
        t = z[i, j] + sp[i, j]
        lo, hi = max(1, int(np.floor(t - r))), min(ns - 2, int(np.ceil(t + r)))
        if hi < lo:
            continue
        tr = sign * np.asarray(arr[i, j, lo - 1:hi + 2], np.float64)
        k = np.arange(1, tr.size - 1)
        ext = k[(tr[k] >= tr[k - 1]) & (tr[k] > tr[k + 1])]
        if not ext.size:
            continue
        pos = ext + lo - 1
        kbest = ext[np.argmin(np.abs(pos - t))]
        y0, y1, y2 = tr[kbest - 1], tr[kbest], tr[kbest + 1]
        den = y0 - 2 * y1 + y2
        d = 0.5 * (y0 - y2) / den if den < 0 else 0.0
        z2[i, j] = kbest + lo - 1 + d
    return z2


def judge_moves(z, z2, truth, min_moved=0.5):
    """Fixed / broken counts of a moved surface ``z2`` against ``z``."""
    ok = np.isfinite(truth)
    right = ok & np.isfinite(z) & (np.abs(z - truth) <= 1.0)
    right2 = ok & np.isfinite(z2) & (np.abs(z2 - truth) <= 1.0)
    moved = np.isfinite(z) & (np.abs(z2 - z) > min_moved)
    return {"moved": int(moved.sum()), "mfixed": int((~right & right2).sum()),
            "mbroken": int((right & ~right2).sum()), "m1": int(right2.sum())}


def judge_flags(z, flags, truth, sp, seed, period, tol):
    """The step as a flag: the points it would move (:func:`move_by_shifts`'s choice)
    flagged instead; counts over the surface's unflagged points."""
    from horizon import globalsurf_rgt as GR
    from horizon._patches import patch_labels

    may = np.isfinite(z) & (np.abs(sp) >= max(GR.MIN_SAMPLES, GR.MIN_SHIFT * period))
    if GR.SCOPE == "seed_patch" and may.any():
        labels, _n = patch_labels(z, float(tol))
        may &= labels == labels[seed]
    ok = np.isfinite(truth) & np.isfinite(z)
    right = ok & (np.abs(z - truth) <= 1.0)
    un = ok & (flags == 0)
    return {"un": int(un.sum()), "un_right": int((un & right).sum()),
            "fl_wrong": int((un & ~right & may).sum()), "fl_right": int((un & right & may).sum())}


def judge(z, truth, cen, shift, grid, min_shift):
    """Counts over the nodes' points: wrong found / fixed, right accused / broken, P1."""
    ok = np.isfinite(truth)
    right = ok & np.isfinite(z) & (np.abs(z - truth) <= 1.0)
    wrong = ok & ~right
    z2 = z.copy()
    acc = np.zeros(z.shape, bool)
    for (a, b), s in zip(cen, shift):
        if np.isfinite(s) and abs(s) >= min_shift:
            acc[a:a + grid, b:b + grid] = True
            z2[a:a + grid, b:b + grid] += np.round(s)
    right2 = ok & np.isfinite(z2) & (np.abs(z2 - truth) <= 1.0)
    return {"n": int(ok.sum()), "wrong": int(wrong.sum()),
            "found": int((wrong & acc).sum()), "fixed": int((wrong & right2).sum()),
            "accused": int((right & acc).sum()), "broken": int((right & ~right2).sum()),
            "r0": int(right.sum()), "r1": int(right2.sum()),
            # wrong points a cycle-ish off (more than 2 samples)
            "wrong2": int((ok & np.isfinite(z) & (np.abs(z - truth) > 2.0)).sum()),
            "found2": int((ok & np.isfinite(z) & (np.abs(z - truth) > 2.0) & acc).sum())}


def add_volume_args(ap: argparse.ArgumentParser) -> None:
    """The options :func:`volumes` reads (which dev volumes, where stored surfaces live);
    shared with ``surfrgt_dev.py``, which replays the same volumes."""
    ap.add_argument("--realistic", default="")
    ap.add_argument("--gen", default="")
    ap.add_argument("--sources", default="synthetic,realtexture,gen2")
    ap.add_argument("--seeds", default="0,1")
    ap.add_argument("--n", type=int, default=1)
    ap.add_argument("--store", type=Path, required=True)
    ap.add_argument("--cache", type=Path, default=Path("/tmp/gc_surfanchor_dev"))
    ap.add_argument("--f3", type=Path, default=Path("/work/shared/data/f3_inline362"))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_volume_args(ap)
    ap.add_argument("--grid", type=int, default=4)
    ap.add_argument("--halves", default="10,40,70,100")
    ap.add_argument("--min-shift", default="0.5",
                    help="comma-separated, periods (at least 2 samples)")
    ap.add_argument("--methods", default="column,rgt")
    ap.add_argument("--scope", default=None, help="globalsurf_rgt.SCOPE")
    ap.add_argument("--tapers", default="none",
                    help="rgt: comma-separated globalsurf_rgt.TAPER values ('none': flat)")
    args = ap.parse_args(argv)
    from horizon import globalsurf_rgt as GR

    args.seeds = [int(s) for s in args.seeds.split(",")]
    if args.scope:
        GR.SCOPE = args.scope
    args.min_shift = [float(x) for x in args.min_shift.split(",")]
    halves = [int(h) for h in args.halves.split(",")]
    methods = args.methods.split(",")
    args.tapers = [None if t == "none" else float(t) for t in args.tapers.split(",")]
    tot = {}
    for label, key, truth, seed, make_da in volumes(args):
        pkl = args.store / f"{key}.pkl"
        if pkl.exists():
            with open(pkl, "rb") as fh:
                z, f, cap, dt, ev = pickle.load(fh)
        else:
            da, sd = make_da()
            z, f, cap, dt, ev = _trace(da, sd)
            args.store.mkdir(parents=True, exist_ok=True)
            with open(pkl, "wb") as fh:
                pickle.dump((z, f, cap, dt, ev), fh)
        gather, period = cap[3], cap[4]
        arr = gather.arr
        L = max(3, int(np.ceil(1.5 * period)))
        p1 = float((np.isfinite(truth) & (np.abs(z - truth) <= 1)).sum()
                   / max(np.isfinite(truth).sum(), 1))
        line = [f"{label:26s} P1 {p1:.3f} T {period:4.1f}"]
        variants = [(m, h, tp) for m in methods for h in halves
                    for tp in (args.tapers if m == "rgt" else [None])]
        for meth, h, tp in variants:
            if True:
                t0 = time.process_time()
                if meth == "column":
                    cen, sh, _ = column_identity(arr, z, seed, args.grid, h, L)
                    sp = point_shift(z.shape, cen, sh, args.grid)
                else:  # the production code (horizon.globalsurf_rgt)
                    GR.HALF, GR.GRID, GR.TAPER = h, args.grid, tp
                    cells, sh, grid = GR.rgt_shifts(z, gather, period, seed)
                    cen = cells * grid
                    sp = GR.spread_shifts(z.shape, cells, sh, grid)
                dt_id = time.process_time() - t0
                for thr in args.min_shift:
                    ms = max(2.0, thr * period)
                    row = judge(z, truth, cen, sh, args.grid, ms)
                    if meth == "column":
                        z2 = snap_moves(arr, z, sp, sign, period, ms)
                    else:
                        z2 = z.copy()
                        GR.MIN_SHIFT = thr
                        GR.move_by_shifts(z2, gather, period, seed, cap[6], sp, cap[7])
                    row.update(judge_moves(z, z2, truth))
                    if meth == "rgt":
                        row.update(judge_flags(z, f, truth, sp, seed, period, cap[7]))
                    row["t"] = dt_id
                    name = f"{meth}{h}{'' if tp is None else f't{tp}'} >={thr}T"
                    line.append(f"{name} {row['found']}/{row['wrong']} acc {row['accused']}"
                                f" | mv {row['moved']} +{row['mfixed']} -{row['mbroken']}")
                    for g in (label.split(" ")[0], "all"):
                        t = tot.setdefault((g, name), {})
                        for kk, v in row.items():
                            t[kk] = t.get(kk, 0) + v
        print(" | ".join(line), flush=True)
    print("\n| set | identity | unflagged | wrong newly flagged | right newly flagged |"
          " unflagged within 1 before -> after |\n|---|---|---|---|---|---|")
    for (g, name), t in tot.items():
        if "un" in t:
            u2 = t["un"] - t["fl_wrong"] - t["fl_right"]
            print(f"| {g} | {name} | {t['un']} | {t['fl_wrong']} | {t['fl_right']} | "
                  f"{t['un_right'] / max(t['un'], 1):.3f} -> "
                  f"{(t['un_right'] - t['fl_right']) / max(u2, 1):.3f} |")
    print("\n| set | identity | wrong | found | fixed | wrong >2 | found >2 | right accused |"
          " moved | fixed | broken | P1 before -> after (moved, snapped) | CPU s |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for (g, name), t in tot.items():
        print(f"| {g} | {name} | {t['wrong']} | {t['found']} | {t['fixed']} | {t['wrong2']} | "
              f"{t['found2']} | {t['accused']} | {t['moved']} | {t['mfixed']} | {t['mbroken']} | "
              f"{t['r0'] / max(t['n'], 1):.3f} -> {t['m1'] / max(t['n'], 1):.3f} | {t['t']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
