"""Pin the tracers' outputs: trace a fixed set of cases and save, or compare, every array.

A refactor of the kernels must leave every trace bit-identical (or within 1e-9 with a
stated reason). This script traces curves (every preset, faults, noise, both directions,
every optimiser, demean on/off, spline degree 0-3, with recording), tracks (the
``for_tracks`` preset with the motion gate and re-acquisition) and surfaces (small
volumes, one with a fault), through the public API, with fixed seeds.

Usage::

    python benchmarks/pin_traces.py save /tmp/pin_before.npz
    python benchmarks/pin_traces.py compare /tmp/pin_before.npz [/tmp/pin_after.npz]
    python benchmarks/pin_traces.py --faulted save /tmp/pin_faulted.npz

``--faulted`` pins another set instead: 20 faulted sections of the layered (realistic)
mode of ``horizon.synthetic`` (1-3 faults, normal and reverse, dipping, zones 1-8 traces
wide, noise 0-0.5), traced with the seismic defaults and again with the plane-parallel
view summed in (``horizon.faults_plane.PLANE = "sum"``): the points, flags, confidence
and every fault jump (the section-wide global step and the plane view, which the default
set does not reach).
``--point-solve`` pins the point-level least-squares solve (:func:`horizon.lsqsurf.lsq_solve`,
off by default): 4 small faulted layered volumes of ``horizon.synthetic``, traced with
``horizon.globalsurf.POINT_SOLVE = "after"`` and ``"replace"`` (sample index, flags,
confidence, and what each solve reported).
``compare`` with one file traces now and compares against it; with two it compares the
files. It prints the largest absolute difference per case (NaN patterns must match) and
exits 1 when a case differs by more than 1e-9.
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

import numpy as np

os.environ.setdefault("NUMBA_NUM_THREADS", "1")

from horizon import TraceParams, trace_curve, trace_surface, trace_track
from horizon.synthetic import (
    Fault,
    lane_image,
    particle_stack,
    seismic_section,
    seismic_volume,
)

TOL = 1e-9


def _curve_cases():
    sec = seismic_section(160, 220, shape="folded", seed=1)
    noisy = seismic_section(160, 220, shape="dipping", noise=0.4, seed=2)
    fault = seismic_section(160, 220, shape="dipping", fault_throw=9.0, fault_trace=80, seed=3)
    seed_t = 70
    r = 2
    cases = {}

    def seed_of(s, k=r):
        return (seed_t, float(s.horizons[k, seed_t]))

    cases["seismic"] = (sec.data, seed_of(sec), TraceParams.seismic())
    cases["seismic_noise"] = (noisy.data, seed_of(noisy), TraceParams.seismic())
    cases["seismic_fault"] = (fault.data, seed_of(fault), TraceParams.seismic())
    cases["seismic_fault_bridge"] = (fault.data, seed_of(fault),
                                     TraceParams.seismic(bridge_gaps=True, scan="auto"))
    gap = sec.data.copy()
    gap[90:98] = 0.02 * np.random.default_rng(9).standard_normal((8, gap.shape[1]))
    cases["bridge_gap"] = (gap, seed_of(sec), TraceParams(bridge_gaps=True, patience=5))
    cases["seismic_gap_bridge"] = (gap, seed_of(sec), TraceParams.seismic(bridge_gaps=True,
                                                                          patience=5))
    cases["default"] = (sec.data, seed_of(sec), TraceParams())
    cases["default_record"] = (sec.data, seed_of(sec, 1), TraceParams(record=True))
    cases["paper"] = (sec.data, seed_of(sec), TraceParams.paper())
    cases["paper_noise"] = (noisy.data, seed_of(noisy), TraceParams.paper())
    for opt in ("newton", "adam", "rmsprop"):
        for dm in ("cosine", "pearson"):
            cases[f"opt_{opt}_{dm}"] = (noisy.data, seed_of(noisy, 1),
                                        TraceParams(optimizer=opt, similarity=dm,
                                                    event="peak", event_weight=0.3))
    cases["adam_exp_record"] = (sec.data, seed_of(sec), TraceParams(
        optimizer="adam", schedule="exponential", record=True, iterations=20))
    for om in range(4):
        cases[f"omega{om}"] = (sec.data, seed_of(sec), TraceParams(spline_degree=om,
                                                                   scan="always"))
    for d in ("forward", "backward"):
        cases[f"dir_{d}"] = (fault.data, seed_of(fault), TraceParams.seismic(direction=d))
    cases["zc_abs"] = (sec.data, seed_of(sec), TraceParams(event="zc+", event_weight=0.5,
                                                           continuity="abs", degree=3))
    cases["scan_auto_jump"] = (fault.data, seed_of(fault), TraceParams(
        scan="auto", max_jump=12, max_length=60))
    for lighting in ("bright", "dim"):
        lane = lane_image(lighting=lighting, seed=4)
        k = len(lane.along) // 2
        seed = (int(lane.along[k]), float(lane.across[k]))
        cases[f"lines_{lighting}"] = (lane.image, seed, TraceParams.lines())
    return cases


def _track_cases():
    out = {}
    for name, noise, p in (
            ("tracks", 0.3, TraceParams.for_tracks()),
            ("tracks_noisy", 0.7, TraceParams.for_tracks()),
            ("tracks_clean", 0.0, TraceParams.for_tracks()),
            ("tracks_noreacq", 0.5, TraceParams.for_tracks(reacquire=0.0, motion_gate=0.0)),
            ("tracks_default", 0.1, TraceParams(half_window=4, degree=2, optimizer="adam",
                                                similarity="pearson", event="peak",
                                                event_weight=0.3)),
            ("tracks_rms_record", 0.2, TraceParams.for_tracks(optimizer="rmsprop",
                                                              record=True))):
        st = particle_stack(40, 32, diffusion=1.5, noise=noise, seed=5)
        out[name] = (st.stack, st.seed, p)
    # a particle that jumps beyond the scan half-way: re-acquisition
    rng = np.random.default_rng(4)
    path = 14.0 + np.cumsum(rng.normal(0, 0.8, (30, 2)), axis=0)
    path[0] = 14.0
    path = np.clip(path, 14, 26)
    path[15:] += np.array([9.0, 7.0])
    rng = np.random.default_rng(5)
    yy, xx = np.mgrid[0:40, 0:40].astype(float)
    blobs = np.exp(-((yy - path[:, :1, None]) ** 2 + (xx - path[:, 1:, None]) ** 2) / 4.5)
    blobs += 0.05 * rng.standard_normal(blobs.shape)
    out["tracks_jump"] = (blobs, (0, *path[0]), TraceParams.for_tracks(reacquire=14.0))
    return out


def _surface_cases():
    out = {}
    vol = seismic_volume(24, 26, 120, shape="folded", n_reflectors=3, seed=6)
    seed = (11, 12, float(vol.horizons[2, 11, 12]))
    out["surface"] = (vol.data, seed, {})
    out["surface_f64_noise"] = (seismic_volume(20, 22, 120, n_reflectors=3, noise=0.3, dtype=np.float64,
                                               seed=7).data, None, {"order": "iline"})
    fv = seismic_volume(24, 24, 140, shape="dipping", n_reflectors=3, fault_throw=8.0,
                        fault_iline=12, seed=8)
    out["surface_fault"] = (fv.data, (6, 12, float(fv.horizons[1, 6, 12])), {})
    return out


def _faulted_cases():
    """20 faulted layered sections: (data, seed, name)."""
    from horizon.errors import HorizonError

    out = []
    for i in range(20):
        rng = np.random.default_rng(1000 + i)
        faults = []
        for _ in range(int(rng.integers(1, 4))):
            faults.append(Fault(float(rng.uniform(5, 30)),
                                kind=str(rng.choice(["normal", "reverse"])),
                                dip=float(rng.uniform(0.0, 0.8) * rng.choice([-1, 1])),
                                width=float(rng.integers(1, 9)),
                                position=float(rng.uniform(40, 140))))
        noise = float(rng.choice([0.0, 0.2, 0.5]))
        shape = str(rng.choice(["dipping", "folded", "sinusoidal"]))
        try:
            s = seismic_section(180, 221, shape=shape, n_reflectors=4, noise=noise, seed=rng,
                                reflectivity="layered", faults=faults)
        except HorizonError:
            continue
        k = int(np.argmax(np.isfinite(s.horizons).sum(1)))
        h = s.horizons[k]
        t = next((t for t in (30, 150, 60, 120, 90) if np.isfinite(h[t])), None)
        if t is None:
            continue
        out.append((s.data, (t, float(h[t])), f"faulted{i:02d}_{noise:g}"))
    return out


def _faults_plane_module():
    """The module holding the plane-parallel view's knob ``PLANE`` (moved out of
    horizon.faults into horizon.faults_plane)."""
    try:
        import horizon.faults_plane as M
    except ImportError:
        import horizon.faults as M
    return M


def trace_faulted() -> dict[str, np.ndarray]:
    """The faulted set's arrays (defaults and ``PLANE = "sum"``), keyed ``case/array``."""
    warnings.simplefilter("ignore")
    M = _faults_plane_module()
    out = {}
    cases = _faulted_cases()
    for mode in ("default", "sum"):
        old = M.PLANE
        if mode == "sum":
            M.PLANE = "sum"
        try:
            for data, seed, name in cases:
                c = trace_curve(data, seed, axis=0, params=TraceParams.seismic())
                key = f"{name}_{mode}"
                out[f"{key}/along"] = np.asarray(c.along)
                out[f"{key}/across"] = np.asarray(c.across)
                out[f"{key}/flags"] = np.asarray(c.flags)
                out[f"{key}/confidence"] = np.asarray(
                    c.confidence if c.confidence is not None else np.zeros(0))
                js = c.fault_jumps
                out[f"{key}/jumps_num"] = np.array(
                    [[j.position, j.zone[0], j.zone[1], j.throw, j.margin, j.split,
                      j.retraced, j.direction] for j in js], float).reshape(-1, 8)
                out[f"{key}/jumps_text"] = np.array(
                    [repr((tuple(j.candidates), sorted(j.info.items()))) for j in js]
                    or [""])
        finally:
            M.PLANE = old
    return out


def _point_solve_cases():
    """4 small faulted layered volumes: (data, seed, name)."""
    from horizon.errors import HorizonError

    out = []
    for i in range(8):
        rng = np.random.default_rng(2000 + i)
        faults = [Fault(float(rng.uniform(8, 25)), kind=str(rng.choice(["normal", "reverse"])),
                        dip=float(rng.uniform(0.0, 0.5)), width=float(rng.integers(1, 5)),
                        position=(float(rng.uniform(16, 24)), float(rng.uniform(16, 24))),
                        azimuth=float(rng.uniform(0, 360)))]
        noise = float(rng.choice([0.0, 0.2]))
        try:
            v = seismic_volume(40, 40, 160, shape=str(rng.choice(["dipping", "folded"])),
                               n_reflectors=3, noise=noise, seed=rng, reflectivity="layered",
                               faults=faults, amplitude_fold=6.0, dip=0.1)
        except HorizonError:
            continue
        k = int(np.argmax(np.isfinite(v.horizons).reshape(v.horizons.shape[0], -1).sum(1)))
        h = v.horizons[k]
        seed = next(((a, b) for a, b in ((8, 8), (30, 30), (8, 30), (30, 8))
                     if np.isfinite(h[a, b])), None)
        if seed is None:
            continue
        out.append((v.data, (*seed, float(h[seed])), f"pointsolve{i}_{noise:g}"))
        if len(out) == 4:
            break
    return out


def trace_point_solve() -> dict[str, np.ndarray]:
    """The point-solve set's arrays (``POINT_SOLVE`` "after" and "replace"), keyed
    ``case/array``; ``calls`` / ``moved`` count what :func:`horizon.lsqsurf.lsq_solve`
    did, so that a set the solve never reaches shows."""
    import horizon.globalsurf as GS
    import horizon.lsqsurf as LS

    warnings.simplefilter("ignore")
    out = {}
    real = LS.lsq_solve
    log = []

    def counted(*a, **k):
        info = real(*a, **k)
        log.append((info["iterations"], info["pairs"], info["moved_points"]))
        return info

    old = GS.POINT_SOLVE
    LS.lsq_solve = counted
    try:
        for mode in ("after", "replace"):
            GS.POINT_SOLVE = mode
            for data, seed, name in _point_solve_cases():
                log.clear()
                s = trace_surface(data, seed, workers=1)
                key = f"{name}_{mode}"
                out[f"{key}/sample_index"] = np.asarray(s.sample_index)
                out[f"{key}/flags"] = np.asarray(s.flags)
                out[f"{key}/confidence"] = np.asarray(s.confidence)
                out[f"{key}/solves"] = np.array(log, float).reshape(-1, 3)
                print(key, "lsq_solve (iterations, pairs, moved):", log)
    finally:
        GS.POINT_SOLVE = old
        LS.lsq_solve = real
    return out


def _curve_arrays(c):
    return {"along": c.along, "across": c.across, "similarity": c.similarity,
            "anchor_similarity": c.anchor_similarity, "flags": c.flags, "knots": c.knots,
            "ends": c.ends, "coefficients": c.coefficients, "jumps": c.jumps,
            "segment": c.segment,
            **({f"history_{k}": v for k, v in c.history.items()} if c.history else {})}


def _track_arrays(t):
    return {"t": t.t, "y": t.y, "x": t.x, "similarity": t.similarity,
            "anchor_similarity": t.anchor_similarity, "flags": t.flags, "knots": t.knots,
            "ends": t.ends, "coef_y": t.coef_y, "coef_x": t.coef_x, "segment": t.segment,
            **({f"history_{k}": v for k, v in t.history.items()} if t.history else {})}


def _surface_arrays(s):
    return {"sample_index": s.sample_index, "similarity": s.similarity,
            "confidence": s.confidence, "flags": s.flags, "amplitude": s.amplitude,
            "dip_iline": s.dip_iline, "dip_xline": s.dip_xline}


def trace_all() -> dict[str, np.ndarray]:
    """Every case's arrays, keyed ``case/array``."""
    out = {}
    warnings.simplefilter("ignore")
    for name, case in _curve_cases().items():
        img, seed, p = case[:3]
        c = trace_curve(img, seed, axis=0, params=p)
        for k, v in _curve_arrays(c).items():
            out[f"curve_{name}/{k}"] = np.asarray(v)
        out[f"curve_{name}/stop"] = np.array([c.stop_reason["forward"],
                                              c.stop_reason["backward"]])
    for name, (st, seed, p) in _track_cases().items():
        t = trace_track(st, seed, params=p)
        for k, v in _track_arrays(t).items():
            out[f"{name}/{k}"] = np.asarray(v)
        out[f"{name}/stop"] = np.array([t.stop_reason["forward"], t.stop_reason["backward"]])
    for name, (vol, seed, kw) in _surface_cases().items():
        if seed is None:
            seed = (10, 11, 60.0)
        s = trace_surface(vol, seed, workers=1, **kw)
        for k, v in _surface_arrays(s).items():
            out[f"{name}/{k}"] = np.asarray(v)
    return out


def _diff(a: np.ndarray, b: np.ndarray) -> float:
    if a.shape != b.shape:
        return np.inf
    if a.dtype.kind in "US":
        return 0.0 if np.array_equal(a, b) else np.inf
    a = a.astype(np.float64)
    b = b.astype(np.float64)
    na, nb = np.isnan(a), np.isnan(b)
    if not np.array_equal(na, nb):
        return np.inf
    if not na.all():
        d = np.abs(a[~na] - b[~na])
        return float(d.max()) if d.size else 0.0
    return 0.0


def compare(before: dict, after: dict) -> int:
    cases = sorted({k.split("/")[0] for k in before} | {k.split("/")[0] for k in after})
    bad = 0
    print(f"{'case':32s} {'arrays':>6s} {'max |diff|':>12s}")
    for c in cases:
        keys = sorted({k for k in before if k.startswith(c + "/")}
                      | {k for k in after if k.startswith(c + "/")})
        worst = 0.0
        worst_key = ""
        for k in keys:
            if k not in before or k not in after:
                d = np.inf
            else:
                d = _diff(np.asarray(before[k]), np.asarray(after[k]))
            if d > worst:
                worst, worst_key = d, k
        flag = "" if worst == 0.0 else ("  (<= 1e-9)" if worst <= TOL else f"  DIFFERS {worst_key}")
        bad += worst > TOL
        print(f"{c:32s} {len(keys):6d} {worst:12.3g}{flag}")
    print(f"{len(cases)} cases, {bad} differ by more than {TOL:g}")
    return 1 if bad else 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mode", choices=["save", "compare"])
    ap.add_argument("files", nargs="+")
    ap.add_argument("--faulted", action="store_true",
                    help="the faulted layered set (global step, plane view) instead")
    ap.add_argument("--point-solve", action="store_true",
                    help="the point-level least-squares solve set instead")
    a = ap.parse_args(argv)
    run = trace_faulted if a.faulted else trace_point_solve if a.point_solve else trace_all
    if a.mode == "save":
        out = run()
        np.savez_compressed(a.files[0], **out)
        print(f"saved {len(out)} arrays to {a.files[0]}")
        return 0
    before = dict(np.load(a.files[0]))
    if len(a.files) > 1:
        after = dict(np.load(a.files[1]))
    else:
        after = run()
    return compare(before, after)


if __name__ == "__main__":
    sys.exit(main())
