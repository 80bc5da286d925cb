"""``horizon demo``: synthetic data, every tracer, every output, in one directory."""
from __future__ import annotations

import time
from pathlib import Path

from .options import _recorder, _say


def cmd_demo(args) -> int:
    """Synthetic volume + lane image + particle stack: trace, write, record, score."""
    import numpy as np

    from .. import io, metrics, synthetic, trace_curve, trace_track
    from ..params import TraceParams

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    small = args.small
    t_all = time.perf_counter()
    ni, nx, ns = (40, 40, 160) if small else (80, 80, 200)
    vol = synthetic.seismic_volume(ni, nx, ns, n_reflectors=3 if small else 4, noise=0.1,
                                   fault_throw=6.0, shape="folded", seed=1)
    da = vol.to_dataarray()
    r = 1  # a reflector in the middle
    ev = "peak" if vol.polarity[r] > 0 else "trough"
    rec = None if args.no_rrd else _recorder(str(out / "demo.rrd"))
    rows = []
    mark = [time.perf_counter()]

    n_stages = 4

    def lap() -> float:
        now = time.perf_counter()
        dt, mark[0] = now - mark[0], now
        return dt

    def stage(k: int, text: str) -> None:
        # progress before each stage: a cold first run compiles for a while in each
        # (the tracer then says so on stderr)
        if not args.quiet:
            print(f"demo {k}/{n_stages}: {text}…", flush=True)

    def stage_done() -> None:
        if not args.quiet and rows:
            kind, _where, n, _m, _u, secs_k = rows[-1]
            print(f"         {kind}: {n} points in {secs_k:.1f} s", flush=True)

    # a cold first run: the leaf and track kernels compile in a second process meanwhile
    from .._coldstart import precompile_in_background

    warming = precompile_in_background(("leaves", "leaves-late", "track"))
    try:
        # -- a curve along one crossline-direction section (shows the fault)
        stage(1, f"a curve in a {ni} x {ns} section of a synthetic volume")
        j = nx // 2
        section = da.isel(xline=j)  # dims (iline, twt): the fault cuts it
        i0 = ni // 4
        seed = {"iline": float(da.iline[i0]), "twt": float(vol.horizons[r, i0, j] * vol.dt_ms)}
        p = TraceParams.seismic(event=ev, record=rec is not None)
        curve = trace_curve(section, seed, params=p, recorder=rec)
        m = metrics.curve_metrics(np.arange(ni), vol.horizons[r, :, j], curve.along,
                                  curve.across)
        io.write(curve.to_dataset(), out / "curve.nc", overwrite=True)
        rows.append(("curve", f"xline {int(da.xline[j])}", len(curve), m, "samples", lap()))
        stage_done()

        # -- a surface through the volume
        from ..tracing import surface as mod

        stage(2, f"a surface through the {ni} x {nx} x {ns} volume")
        ii, jj = ni // 3, nx // 2
        sseed = {"iline": float(da.iline[ii]), "xline": float(da.xline[jj]),
                 "twt": float(vol.horizons[r, ii, jj] * vol.dt_ms)}
        surf = mod.trace_surface(da, sseed, event=ev, recorder=rec)
        sds = surf.to_dataset()
        io.write(sds, out / "surface.zarr", overwrite=True)
        est = np.asarray(sds["sample_index"].values, dtype=float).ravel()
        m = metrics.curve_metrics(np.arange(ni * nx), vol.horizons[r].ravel(),
                                  np.arange(ni * nx), est)
        rows.append(("surface", f"{ni}x{nx} grid", int(np.isfinite(est).sum()), m,
                     "samples", lap()))
        stage_done()

        # -- a lane line in a road image
        stage(3, "a lane line in a road image")
        lane = synthetic.lane_image(*((120, 160) if small else (240, 320)), rng=2)
        lp = TraceParams.lines(record=rec is not None)
        lc = trace_curve(lane.image, lane.seed, axis=0, params=lp, recorder=rec)
        m = metrics.curve_metrics(lane.along, lane.across, lc.along, lc.across)
        io.write(lc.to_dataset(), out / "lane.nc", overwrite=True)
        rows.append(("lane", "road image", len(lc), m, "px", lap()))
        stage_done()

        # -- a particle track
        stage(4, "a particle track in an image stack")
        if warming is not None:
            warming.wait()  # its kernels are in the cache now: this loads them
        ps = synthetic.particle_stack(30 if small else 60, 32, noise=0.1, rng=3)
        tp = TraceParams.for_tracks(record=rec is not None)
        tr = trace_track(ps.stack, ps.seed, params=tp, recorder=rec)
        m = metrics.track_metrics(ps.tyx, tr.t, tr.positions)
        io.write(tr.to_dataset(), out / "track.nc", overwrite=True)
        rows.append(("track", f"{ps.stack.shape[0]} frames", len(tr), m, "px", lap()))
        stage_done()
    finally:
        if rec is not None:
            rec.close()
        if warming is not None and warming.poll() is None:  # the demo stopped early
            warming.kill()
    secs = time.perf_counter() - t_all
    _say(args, f"horizon demo: results in {out}/ ({secs:.1f} s)")
    _say(args, f"  {'object':<8} {'where':<16} {'points':>7} {'P1':>6} {'D':>8}"
               f"         {'time':>6}   (P1, D: against the synthetic truth)")
    for kind, where, n, m, unit, secs_k in rows:
        _say(args, f"  {kind:<8} {where:<16} {n:>7} {m.P1:>6.3f} {m.D:>8.3f} {unit:<8} "
                   f"{secs_k:>5.1f}s")
    files = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    _say(args, "  files: " + ", ".join(files))
    _say(args, "  P1: fraction of all true positions traced within 1 sample / pixel of the "
               "truth (1 = every position found and correct; misses count against it);")
    _say(args, "  D:  mean distance between the traced and the true curve where both exist, "
               "in the unit shown (samples or px; 0 = exact).")
    if rec is not None:
        _say(args, f"  view the recording: rerun {out / 'demo.rrd'}")
    return 0
