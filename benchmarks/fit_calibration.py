"""Fit the calibrated per-point confidence (:mod:`horizon.calibration`) on the tuning source.

ONLY ``horizon.synthetic`` sections and volumes (plain and with a vertical fault), the
faulted sections of ``benchmarks/faults_dev.py`` (dipping planes, wide zones) and the
realistic dev mode of ``benchmarks/realistic_dev.py`` (``faults_dev.py --realistic``,
``globalsurf_dev.py --realistic``: layered reflectivity, dipping faults with drag and
tips, coherent noise), built from seeds of their own stream: the reported figures come
from the independent sources of ``benchmarks/generalise.py``. Every realisation is traced with the defaults from one
seed on a true horizon; the per-point features the tracer computes
(:func:`horizon.calibration.curve_features`, :func:`~horizon.calibration.surface_features`)
are recorded with the label "within 1 sample of the truth". A logistic model (L2,
standardised features) is fitted per kind (curves, surfaces); its threshold is the
lowest probability at which every tuning group keeps unflagged points within 1 sample
at least ``--target`` of the time. The coefficients are written to
``horizon/_calibration_table.py``.

Usage::

    python benchmarks/fit_calibration.py [--n 16] [--kinds curve,surface]
        [--cache /tmp/calib.npz] [--no-write] [--validate /tmp/calib_seed1.npz]
    python benchmarks/fit_calibration.py --check --kinds curve   # the stored model, no fit

``--kinds curve`` refits the curve model only and writes the surface model back as the
table holds it (and the other way round). Each model also keeps its calibration table
(probability bucket -> share of the tuning points within 1 sample), which
``python -m horizon calibration`` prints.
"""

from __future__ import annotations

import argparse
import itertools
import pprint
import sys
from pathlib import Path

import numpy as np

if __package__ in (None, ""):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import horizon
from horizon import _names
from horizon import calibration as CAL

TABLE = Path(__file__).resolve().parents[1] / "horizon" / "_calibration_table.py"
_OTHER = ~np.uint16(_names.FLAG_DOUBT)


class _Recorder:
    """Wraps a feature function of :mod:`horizon.calibration` and keeps its last output."""

    def __init__(self, name):
        self.name = name
        self.fn = getattr(CAL, name)
        self.last = None

    def __call__(self, *a, **kw):
        self.last = self.fn(*a, **kw)
        return self.last

    def __enter__(self):
        setattr(CAL, self.name, self)
        return self

    def __exit__(self, *exc):
        setattr(CAL, self.name, self.fn)


def _sections(n: int, rng):
    """(group, data (n_traces, n_samples), truth (n_h, n_traces)) of the tuning sections."""
    from benchmarks.faults_dev import STEEP, faulted_section
    from horizon.synthetic import seismic_section

    for noise in (0.1, 0.2, 0.35, 0.5):
        for _ in range(n):
            shp = str(rng.choice(["dipping", "folded", "sinusoidal"]))
            thr = float(rng.uniform(5, 40) * rng.choice([-1, 1])) if rng.random() < 0.5 \
                else 0.0
            nt, ns = int(rng.integers(180, 300)), int(rng.integers(240, 340))
            for nr in (6, 5, 4, 3):
                try:
                    s = seismic_section(nt, ns, shape=shp, n_reflectors=nr, noise=noise,
                                        fault_throw=thr, fault_trace=int(nt * rng.uniform(
                                            0.35, 0.65)) if thr else None,
                                    frequency=float(rng.uniform(15, 40)),
                                    dip=float(rng.uniform(0.05, 0.3)),
                                        seed=int(rng.integers(1 << 30)) + 77_000)
                    break
                except horizon.errors.ParameterError:
                    continue
            else:
                continue
            yield (f"sec{noise}{'f' if thr else ''}", s.data, s.horizons)
    for noise in (0.2, 0.5):
        for k in range(max(1, n // 3)):
            for (t, w, d) in STEEP:
                if rng.random() > 0.34:
                    continue
                data, truth, _p, _x0 = faulted_section(
                    seed=5000 + int(rng.integers(1 << 20)), throw=t, width=w, dip=d,
                    noise=noise)
                yield (f"dev{noise}", data, truth)


def _realistic_sections(n: int, seed: int):
    """The realistic dev mode (``benchmarks/realistic_dev.py``: ``horizon.synthetic``
    with layered reflectivity, dipping faults with drag, band-limited + coherent noise),
    its seeds from its own rule."""
    from benchmarks import realistic_dev as RD

    for name in RD.SECTION_CASES:
        for i in range(n):
            sec = RD.section_case(name, 1000 + seed, i)
            ch = RD.choose_seed(sec.horizons, sec.fault_share, sec.data.shape[1],
                                RD._rng_for(1000 + seed, name + "/seed", i))
            if ch is not None:
                yield f"real-{name}", sec.data, sec.horizons, ch


def _realistic_volumes(n: int, seed: int, shape=(64, 64, 180)):
    from benchmarks import realistic_dev as RD

    for name in RD.VOLUME_CASES:
        for i in range(n):
            vol = RD.volume_case(name, 1000 + seed, i, shape)
            ch = RD.choose_seed(vol.horizons, vol.fault_share, vol.data.shape[2],
                                RD._rng_for(1000 + seed, name + "/seed", i))
            if ch is not None:
                yield f"real-{name}", vol.data, vol.horizons, ch


def _volumes(n: int, rng):
    from horizon.synthetic import seismic_volume

    for _ in range(n):
        for thr in (0.0, float(rng.uniform(5, 40) * rng.choice([-1, 1]))):
            shp = str(rng.choice(["dipping", "folded", "sinusoidal"]))
            for nr in (5, 4, 3):
                try:
                    v = seismic_volume(56, 56, 180, shape=shp, n_reflectors=nr,
                                       fault_throw=thr, fault_iline=int(rng.integers(
                                           30, 45)) if thr else None,
                                       frequency=float(rng.uniform(15, 40)),
                                       noise=float(rng.choice([0.2, 0.35])),
                                       seed=int(rng.integers(1 << 30)) + 91_000)
                    break
                except horizon.errors.ParameterError:
                    continue
            else:
                continue
            yield (f"vol{'f' if thr else ''}", v.data, v.horizons)


#: Realistic dev sections per case: n // N_REALISTIC. Chosen by cross-validation on
#: the tuning source alone (fit on the dev stream of --seed 0, evaluated on that of
#: --seed 1, and the other way round; --n 16, 8 realistic realisations per case in the
#: test stream): with n // 5 (3 per case) the unflagged points of 5 of the 26 test
#: groups were within 1 sample less than 98 % of the time (realistic groups 0.981),
#: with n // 2 (8) 2 of 26 (0.990); the unflagged share falls 0.556 -> 0.467
N_REALISTIC = 2


def collect(n: int, seed: int, kinds=("curve", "surface"), n_realistic: int | None = None):
    """Features, absolute errors (samples), groups and other flags of curve and surface
    points; ``n_realistic`` realisations per realistic section case (default n // 2; see
    :data:`N_REALISTIC`)."""
    import xarray as xr

    rng = np.random.default_rng([seed, 4242])
    out = {"curve": ([], [], [], []), "surface": ([], [], [], [])}
    secs = ()
    if "curve" in kinds:
        secs = itertools.chain(((g, d, t, None) for g, d, t in _sections(n, rng)),
                               _realistic_sections(max(1, n // N_REALISTIC)
                                                   if n_realistic is None
                                                   else n_realistic, seed))
    for group, data, truth, chosen in secs:
        da = xr.DataArray(np.asarray(data, np.float32), dims=("xline", "twt"),
                          coords={"xline": np.arange(data.shape[0]),
                                  "twt": 4.0 * np.arange(data.shape[1])})
        picks = [(chosen[0], chosen[1][0])] if chosen else []
        for h in ([] if chosen else rng.permutation(truth.shape[0])[:2]):
            row = truth[h]
            ok = np.isfinite(row) & (row > 12) & (row < data.shape[1] - 13)
            ok[: int(0.15 * row.size)] = False
            ok[int(0.85 * row.size):] = False
            if ok.any():
                picks.append((h, int(rng.choice(np.flatnonzero(ok)))))
        for h, j in picks:
            row = truth[h]
            with _Recorder("curve_features") as rec:
                try:
                    c = horizon.trace_curve(da, {"xline": j, "twt": 4.0 * float(row[j])})
                except horizon.errors.HorizonError:
                    continue
            if rec.last is None:
                continue
            t = row[c.along]
            m = np.isfinite(t)
            F, y, g, fl = out["curve"]
            F.append(rec.last[m])
            y.append(np.abs(c.across[m] - t[m]))
            g.append(np.full(int(m.sum()), group))
            fl.append((c.flags[m].astype(np.uint16) & _OTHER) != 0)
        print(f"  {group}: {sum(a.shape[0] for a in out['curve'][0])} curve points",
              file=sys.stderr, flush=True)
    rng = np.random.default_rng([seed, 4243])  # the volumes' own stream
    vols = ()
    if "surface" in kinds:
        vols = itertools.chain(((g, d, t, None) for g, d, t in _volumes(max(1, n // 2),
                                                                        rng)),
                               _realistic_volumes(max(1, n // 8), seed))
    for group, data, truth, chosen in vols:
        v = xr.DataArray(np.asarray(data, np.float32), dims=("iline", "xline", "twt"),
                         coords={"iline": np.arange(data.shape[0]),
                                 "xline": np.arange(data.shape[1]),
                                 "twt": 4.0 * np.arange(data.shape[2])})
        if chosen:
            h, (i, j) = chosen
            hz = truth[h]
        else:
            h = int(rng.integers(1, max(truth.shape[0] - 1, 2)))
            hz = truth[h]
            ok = np.isfinite(hz) & (hz > 12) & (hz < data.shape[2] - 13)
            ii, jj = np.indices(hz.shape)
            ok &= (ii > 0.15 * hz.shape[0]) & (ii < 0.5 * hz.shape[0])
            ok &= (jj > 0.15 * hz.shape[1]) & (jj < 0.85 * hz.shape[1])
            if not ok.any():
                continue
            i, j = (int(x) for x in np.argwhere(ok)[rng.integers(int(ok.sum()))])
        with _Recorder("surface_features") as rec:
            try:
                s = horizon.trace_surface(v, {"iline": i, "xline": j,
                                              "twt": 4.0 * float(hz[i, j])}, workers=1)
            except horizon.errors.HorizonError:
                continue
        if rec.last is None:
            continue
        z = s.sample_index
        m = np.isfinite(z) & np.isfinite(hz)
        F, y, g, fl = out["surface"]
        F.append(rec.last[m])
        y.append(np.abs(z[m] - hz[m]))
        g.append(np.full(int(m.sum()), group))
        fl.append((s.flags[m].astype(np.uint16) & _OTHER) != 0)
        print(f"  {group}: {sum(a.shape[0] for a in F)} surface points", file=sys.stderr,
              flush=True)
    return {k: tuple(np.concatenate(a) if a else np.zeros(0) for a in v)
            for k, v in out.items()}


def fit_logistic(F, y, l2=1e-3):
    """Weights of an L2 logistic regression on standardised features."""
    from scipy.optimize import minimize

    mean = F.mean(axis=0)
    scale = F.std(axis=0)
    scale[scale < 1e-9] = 1.0
    X = (F - mean) / scale
    yy = y.astype(float)

    def f(wb):
        w, b = wb[:-1], wb[-1]
        s = X @ w + b
        # log(1 + exp(-s)) for y = 1, log(1 + exp(s)) for y = 0
        loss = np.mean(np.logaddexp(0.0, -s) * yy + np.logaddexp(0.0, s) * (1 - yy))
        p = 1.0 / (1.0 + np.exp(-s))
        r = (p - yy) / yy.size
        return loss + l2 * w @ w, np.concatenate([X.T @ r + 2 * l2 * w, [r.sum()]])

    res = minimize(f, np.zeros(X.shape[1] + 1), jac=True, method="L-BFGS-B")
    return {"mean": mean.tolist(), "scale": scale.tolist(),
            "weights": res.x[:-1].tolist(), "bias": float(res.x[-1])}


def fit_model(F, y, split: int) -> dict:
    """Two logistic regressions, one per side of the binary feature ``split`` (the
    uncalibrated doubt rule)."""
    side = F[:, split] > 0.5
    models = []
    for k in (False, True):
        m = side == k
        models.append(fit_logistic(F[m], y[m]) if m.any() and 0 < y[m].mean() < 1 else
                      {"mean": [0.0] * F.shape[1], "scale": [1.0] * F.shape[1],
                       "weights": [0.0] * F.shape[1],
                       "bias": 8.0 if (not m.any() or y[m].mean() >= 1) else -8.0})
    return {"split": int(split), "models": models}


def choose_threshold(prob, y, groups, other, target, top=0.99):
    """The lowest threshold at which every group's unflagged points are right at least
    ``target`` of the time, and the groups left out: those that do not reach the target
    even at ``top`` (their wrong points look right to every feature: a silent failure of
    the tracer that no threshold separates, only flagging nearly everything)."""
    grid = np.linspace(0.0, top, round(top * 1000) + 1)
    need, out = [], []
    for g in np.unique(groups):
        sel = (groups == g) & ~other
        t_g = None
        for t in grid:
            m = sel & (prob >= t)
            if not m.any() or y[m].mean() >= target:
                t_g = float(t)
                break
        if t_g is None:
            out.append(str(g))
        else:
            need.append(t_g)
    return (max(need) if need else top), out


def report(kind, prob, y, groups, other, t, left_out=()):
    print(f"\n{kind}: threshold {t:.3f}; groups that no threshold below 0.99 brings to "
          f"the target (left out): {', '.join(left_out) or 'none'}")
    print("| group | points | unflagged share | unflagged within 1 | all within 1 |")
    print("|---|---|---|---|---|")
    for g in np.unique(groups):
        m = groups == g
        u = m & ~other & (prob >= t)
        print(f"| {g} | {int(m.sum())} | {u.sum() / max(m.sum(), 1):.3f} | "
              f"{y[u].mean() if u.any() else float('nan'):.3f} | {y[m].mean():.3f} |")
    print(CAL.format_table(CAL.bucket_table(prob, y), "P bucket"))


def _rounded(v):
    if isinstance(v, dict):
        return {k: _rounded(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_rounded(x) for x in v]
    return round(v, 6) if isinstance(v, float) else v


def _validate(kind: str, model: dict, path: Path, split: int) -> None:
    """Report ``model`` on the points of another tuning stream (features file ``path``):
    the calibration cross-validated within the tuning source."""
    z = np.load(path, allow_pickle=False)
    if f"{kind}_0" not in z:
        print(f"\n{path}: no {kind} points to validate on")
        return
    F, err, g, other = (z[f"{kind}_{i}"] for i in range(4))
    y, other = err <= 1.0, other.astype(bool)
    prob = CAL.probability(F, model)
    if model.get("keep_old"):
        other = other | (F[:, split] > 0.5)
    print(f"\nvalidation on {path}:")
    report(kind, prob, y, g, other, model["threshold"])


def table_text(models: dict) -> str:
    """The text of ``horizon/_calibration_table.py`` holding ``models`` ({"curve": ...,
    "surface": ...}, None where there is none), their floats rounded to 6 digits."""
    head = ('"""Calibration tables of :mod:`horizon.calibration`: written by '
            "benchmarks/fit_calibration.py\n(fitted on horizon.synthetic and "
            'benchmarks/faults_dev.py only; do not edit by hand)."""\n')
    lines = [head]
    for kind in ("curve", "surface"):
        lines.append(f"{kind.upper()}_MODEL = " + pprint.pformat(
            _rounded(models.get(kind)), width=88, compact=True, sort_dicts=False) + "\n")
    return "\n".join(lines)


def write_table(models: dict, path: Path) -> None:
    """Write :func:`table_text` to ``path`` (a temporary file renamed over it: a
    half-written table would break ``import horizon.calibration``)."""
    tmp = path.with_suffix(".tmp")
    tmp.write_text(table_text(models))
    tmp.replace(path)


def _check(args, kinds, kept) -> int:
    """``--check``: the stored models' report on points collected with them on (a
    setting may decide from the calibrated flags, e.g.
    ``horizon.tracing.conditioning.PATH_CONFIDENCE``'s fallback)."""
    data = collect(args.n, args.seed, kinds, args.n_realistic)
    if args.cache:
        np.savez(args.cache, **{f"{k}_{i}": v[i] for k, v in data.items()
                                for i in range(4)})
    for kind in kinds:
        F, err, g, other = data[kind]
        model = kept[kind]
        if F.size == 0 or model is None:
            continue
        y, other = err <= 1.0, other.astype(bool)
        prob = CAL.probability(F, model)
        if model.get("keep_old"):
            other = other | (F[:, int(model["split"])] > 0.5)
        print(f"\nstored {kind} model on {len(y)} points collected with it on:")
        report(kind, prob, y, g, other, model["threshold"])
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6, help="realisations per group")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--target", type=float, default=0.99,
                    help="unflagged within 1 sample on every tuning group (default 0.99)")
    ap.add_argument("--min-threshold", type=float, default=0.9,
                    help="flag at least the points the model gives less than this "
                         "chance (default 0.9): a group meeting the target without any "
                         "doubt flag on the tuning source does not switch the flag off")
    ap.add_argument("--cache", type=Path, help="features file (.npz): reuse / save")
    ap.add_argument("--no-write", action="store_true", help="do not write the table")
    ap.add_argument("--collect", default="",
                    help="with an existing --cache: kinds (curve,surface) to collect "
                         "again, the others read from it")
    ap.add_argument("--n-realistic", type=int, default=None,
                    help="realisations per realistic dev section case (default n // 2)")
    ap.add_argument("--validate", type=Path,
                    help="features file (.npz) of another tuning stream (e.g. --seed 1 "
                         "--cache F --no-write): report the fitted models on it")
    ap.add_argument("--tables", default="",
                    help="kinds not fitted whose stored calibration table is computed "
                         "again with the model the table holds (coefficients unchanged)")
    ap.add_argument("--check", action="store_true",
                    help="no fit: report the stored models on the points collected with "
                         "them switched on (as the tracer runs; e.g. under "
                         "benchmarks/with_setting.py); writes nothing")
    ap.add_argument("--kinds", default="curve,surface",
                    help="models to fit (curve,surface); the others are written back "
                         "as the table holds them")
    args = ap.parse_args(argv)
    fit = [k for k in args.kinds.split(",") if k in ("curve", "surface")]
    kept = {"curve": CAL.CURVE_MODEL, "surface": CAL.SURFACE_MODEL}
    if args.check:
        return _check(args, fit, kept)
    # features do not depend on the model: collect with the table switched off
    CAL.CURVE_MODEL = CAL.SURFACE_MODEL = None
    tables = [k for k in args.tables.split(",") if k in kept and k not in fit and kept[k]]
    kinds = list(fit) + tables
    data = {}
    if args.cache and args.cache.exists():
        z = np.load(args.cache, allow_pickle=False)
        data = {k: tuple(z[f"{k}_{i}"] for i in range(4)) for k in ("curve", "surface")
                if f"{k}_0" in z}
        kinds = [k for k in fit + tables if k in args.collect.split(",") or k not in data]
    if kinds:
        data.update({k: v for k, v in collect(args.n, args.seed, kinds,
                                             args.n_realistic).items()
                     if k in kinds})
        if args.cache:
            np.savez(args.cache, **{f"{k}_{i}": v[i] for k, v in data.items()
                                    for i in range(4)})
    models = {k: v for k, v in kept.items() if k not in fit}
    for kind in tables:  # the kept model, unchanged but for its table
        F, y, _g, _o = data[kind]
        model = dict(kept[kind])
        split = int(model["split"])
        prob = CAL.probability(F, model)
        if model.get("keep_old"):
            prob = np.where(F[:, split] > 0.5, np.minimum(prob, model["old_cap"]), prob)
        model["table"] = CAL.bucket_table(prob, y <= 1.0)
        models[kind] = model
        print(f"\n{kind}: model kept, its table on {len(y)} tuning points")
        print(CAL.format_table(model["table"], "P bucket"))
    for kind, names in (("curve", CAL.CURVE_FEATURES), ("surface", CAL.SURFACE_FEATURES)):
        if kind not in fit:
            continue
        F, y, g, other = data[kind]
        if F.size == 0:
            continue
        if F.shape[1] != len(names):
            raise SystemExit(f"{args.cache}: {kind} features have {F.shape[1]} columns, "
                             f"{len(names)} expected; collect them again (--collect "
                             f"{kind})")
        y = y <= 1.0  # absolute errors (samples) -> within 1 sample
        other = other.astype(bool)
        split = list(names).index("old_doubt")
        model = fit_model(F, y, split)
        prob = CAL.probability(F, model)
        if kind == "surface":
            # surfaces: the model only adds doubt flags to the old rule's -- 16 tuning
            # volumes with vertical faults only are too few to say which points past a
            # cut-off fault side are right
            model["keep_old"] = True
            model["old_cap"] = float(y[F[:, split] > 0.5].mean())
            other = other | (F[:, split] > 0.5)
        t, left_out = choose_threshold(prob, y, g, other, args.target)
        model["threshold"] = max(t, args.min_threshold)
        model["groups_left_out"] = left_out
        model["features"] = list(names)
        # probability bucket -> share within 1 sample of the tuning points: what the
        # confidence means (python -m horizon calibration prints it)
        conf = prob
        if model.get("keep_old"):  # as horizon.surface reports it
            conf = np.where(F[:, split] > 0.5, np.minimum(prob, model["old_cap"]), prob)
        model["table"] = CAL.bucket_table(conf, y)
        models[kind] = model
        report(kind, prob, y, g, other, model["threshold"], left_out)
        for k, m in enumerate(model["models"]):
            print(f"weights ({'past' if k else 'before'} the old doubt): " + ", ".join(
                f"{n} {w:+.2f}" for n, w in zip(names, m["weights"], strict=True)))
        if args.validate:
            _validate(kind, model, args.validate, split)
    if not args.no_write:
        write_table(models, TABLE)
        print(f"\nwrote {TABLE}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
