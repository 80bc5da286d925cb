"""The robustness probe of issue 15: bad inputs and faults, tried as a user would.

    python benchmarks/robustness_probe.py [--repo PATH] [--only 1,2,N3] [--json OUT]

Every case builds its own tiny inputs in a temporary folder (a synthetic SEG-Y, GeoTIFF,
.nc/.zarr sections, .npy images, pipeline configs), runs the ``horizon`` command (``python
-m horizon``, with ``--repo`` first on PYTHONPATH) or a short API script in a subprocess
(so that a crash is seen as a crash), and judges the outcome:

GOOD  a clear typed error (one ``horizon: error:`` line, rc 1 or 2, or the API raised a
      ``HorizonError``) or correct work; no traceback; no partial file at a final path;
      the inputs byte-identical.
WEAK  no damage, but the message or the moment is wrong (e.g. an untyped error, a
      check done only after the work).
BAD   an input was replaced, a crash (segfault), a partial file at a final path, a
      traceback, or nonsense results.

Cases 1-50 are the issue's probe (its 7 bad, 18 weak and 25 good cases, reconstructed
from its text); N1-N14 are its newcomer stumbles. Run it once with ``--repo`` pointing at
the code before a change and once after, and compare the tables. Some cases need root
(tmpfs mounts for a full disk and a read-only directory); they fall back to ``chmod``
or are reported ``n/a`` without it.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PY = sys.executable


# ----------------------------------------------------------------------------------
# running things
# ----------------------------------------------------------------------------------
class Run:
    def __init__(self, rc, out, err, secs):
        self.rc, self.out, self.err, self.secs = rc, out, err, secs

    @property
    def err_lines(self):
        return [ln for ln in self.err.splitlines() if ln.strip()]


class Ctx:
    def __init__(self, repo: Path, work: Path):
        self.repo = repo
        self.work = work
        self.env = dict(os.environ, PYTHONPATH=str(repo), NUMBA_NUM_THREADS="1",
                        NUMBA_CACHE_DIR=os.environ.get("NUMBA_CACHE_DIR") or str(
                            Path(tempfile.gettempdir()) / f"horizon-probe-numba-{_tag(repo)}"),
                        HORIZON_DEMO_SMALL="1", MPLBACKEND="Agg")
        self.mounts: list[Path] = []

    # -- processes ---------------------------------------------------------------
    def _popen(self, argv, cwd=None, fsize=None):
        pre = None
        if fsize is not None:
            def pre():  # a file-size limit, SIGXFSZ ignored: writes fail with EFBIG
                import resource
                signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
                resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
        return subprocess.Popen(argv, cwd=cwd or self.work, env=self.env, text=True,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                preexec_fn=pre, start_new_session=True)  # noqa: PLW1509

    def run(self, argv, *, cwd=None, fsize=None, timeout=300) -> Run:
        t0 = time.perf_counter()
        p = self._popen(argv, cwd, fsize)
        try:
            out, err = p.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            out, err = p.communicate()
            return Run(-999, out, err + "\n(timeout)", time.perf_counter() - t0)
        return Run(p.returncode, out, err, time.perf_counter() - t0)

    def cli(self, *args, **kw) -> Run:
        return self.run([PY, "-m", "horizon", *map(str, args)], **kw)

    def api(self, code: str, **kw) -> Run:
        return self.run([PY, "-c", textwrap.dedent(code)], **kw)

    def signal_when(self, argv, ready, sig, *, group=False, timeout=120, cwd=None) -> Run:
        """Start ``argv``; when ``ready()`` is true send ``sig``; wait for the end."""
        t0 = time.perf_counter()
        p = self._popen(argv, cwd, None)
        while p.poll() is None and not ready() and time.perf_counter() - t0 < timeout:
            time.sleep(0.05)
        if p.poll() is None:
            (os.killpg if group else os.kill)(p.pid, sig)
        out, err = p.communicate(timeout=timeout)
        return Run(p.returncode, out, err, time.perf_counter() - t0)

    # -- a tmpfs (full disk, read-only), root only ---------------------------------
    def tmpfs(self, name: str, opts: str) -> Path | None:
        d = self.work / name
        d.mkdir(exist_ok=True)
        r = subprocess.run(["mount", "-t", "tmpfs", "-o", opts, "tmpfs", str(d)],
                           capture_output=True, check=False)
        if r.returncode != 0:
            return None
        self.mounts.append(d)
        return d

    def unmount_all(self):
        for d in reversed(self.mounts):
            subprocess.run(["umount", str(d)], capture_output=True, check=False)


def _tag(repo: Path) -> str:
    return hashlib.sha1(str(repo.resolve()).encode()).hexdigest()[:8]


def digest(*paths) -> dict:
    out = {}
    for p in paths:
        p = Path(p)
        if p.is_dir():
            h = hashlib.sha1()
            for f in sorted(p.rglob("*")):
                if f.is_file():
                    h.update(str(f.relative_to(p)).encode())
                    h.update(f.read_bytes())
            out[str(p)] = h.hexdigest()
        elif p.exists():
            out[str(p)] = hashlib.sha1(p.read_bytes()).hexdigest()
        else:
            out[str(p)] = None
    return out


def temps(d: Path) -> list[str]:
    return sorted(p.name for p in Path(d).iterdir() if ".tmp-" in p.name or ".old-" in p.name)


def clean_error(r: Run, rcs=(1, 2)) -> tuple[bool, str]:
    """One ``horizon: error:`` line, rc in ``rcs``, no traceback."""
    if r.rc in (-11, 139, -6, 134):
        return False, f"CRASH rc {r.rc}"
    if "Traceback" in r.err:
        return False, f"traceback ({len(r.err_lines)} lines), rc {r.rc}"
    errs = [ln for ln in r.err_lines if ln.startswith("horizon: error:")]
    if r.rc not in rcs or len(errs) != 1:
        return False, f"rc {r.rc}, stderr {r.err_lines[-1:]!r}"
    return True, errs[0][len("horizon: error: "):][:110]


def verdict(ok: bool, note: str, weak: bool = False) -> tuple[str, str]:
    return ("GOOD" if ok else ("WEAK" if weak else "BAD")), note


# ----------------------------------------------------------------------------------
# fixtures
# ----------------------------------------------------------------------------------
FIXTURE_CODE = r"""
import importlib.util, json, sys
from pathlib import Path
import numpy as np
d = Path(sys.argv[1])
spec = importlib.util.spec_from_file_location("mk", Path(sys.argv[2]) / "pipelines" / "make_example_data.py")
mk = importlib.util.module_from_spec(spec); spec.loader.exec_module(mk)
vol = mk.demo_volume(16, 20, 150)
mk.write_segy(vol, d / "demo.sgy")
img, rows = mk.river_image()
mk.write_geotiff(img, d / "river.tif")
seeds = mk.seismic_seeds(vol) + [mk.river_seed(rows)]
mk.write_seeds_csv(seeds, d / "seeds.csv")
from horizon import io, synthetic
da = io.open_segy(d / "demo.sgy")
sec = da.sel(iline=seeds[2]["iline"]).load()
io.write(sec.to_dataset(name="data"), d / "section.nc")
io.write(sec.to_dataset(name="data"), d / "section.zarr")
bv = synthetic.seismic_volume(48, 48, 200, seed=4)
big = bv.to_dataarray()
io.write(big.to_dataset(name="data"), d / "big.nc")
big_seed = (f"iline={float(big.iline[24]):g},xline={float(big.xline[24]):g},"
            f"twt={float(bv.horizons[1, 24, 24]) * bv.dt_ms:.1f}")
sc = synthetic.seismic_section(200, 300, noise=0.1, seed=2)
np.save(d / "image.npy", np.asarray(sc.data, dtype=np.float32))
np.save(d / "nan.npy", np.full((40, 40), np.nan, np.float32))
np.save(d / "const.npy", np.ones((40, 40), np.float32))
ps = synthetic.particle_stack(20, 32, noise=0.05)
np.save(d / "frames.npy", ps.stack)
json.dump({"seeds": seeds, "river": mk.river_seed(rows),
           "ps_seed": [float(v) for v in ps.seed],
           "img_seed": [float(sc.horizons[2, 100]), 100.0], "big_seed": big_seed}, open(d / "fixtures.json", "w"))
"""


def make_fixtures(ctx: Ctx) -> dict:
    d = ctx.work / "in"
    d.mkdir()
    r = ctx.run([PY, "-c", FIXTURE_CODE, str(d), str(ctx.repo)])
    if r.rc != 0:
        raise SystemExit(f"fixtures failed: {r.err[-2000:]}")
    fx = json.loads((d / "fixtures.json").read_text())
    (d / "empty.sgy").write_bytes(b"")
    (d / "trunc.sgy").write_bytes((d / "demo.sgy").read_bytes()[:3000])
    (d / "corrupt.npy").write_bytes(b"\x93NUMPY garbage")
    (d / "garbage.nc").write_bytes(os.urandom(2000))
    (d / "binary.toml").write_bytes(os.urandom(300) + b"\x00\xff")
    (d / "adir").mkdir()
    (d / "survey.xyz").write_text("1 2 3\n")
    fx["dir"] = d
    return fx


def seeds_of(fx):
    c = fx["seeds"][2]  # middle_il: a curve in an inline
    s = fx["seeds"][0]  # upper: a surface
    return c, s


def pipeline_cfg(d: Path, body: str, name="cfg.toml") -> Path:
    p = d / name
    p.write_text(textwrap.dedent(body))
    return p


# ----------------------------------------------------------------------------------
# the cases
# ----------------------------------------------------------------------------------
CASES = []


def case(cid, title, kind):
    def deco(fn):
        CASES.append((str(cid), title, kind, fn))
        return fn
    return deco


def _trace_args(fx, src=None):
    c, _ = seeds_of(fx)
    return [src or fx["dir"] / "demo.sgy", "--inline", c["iline"], "--seed",
            f"xline={c['xline']},twt={c['twt']}"]


def _surface_args(fx, src=None):
    _, s = seeds_of(fx)
    return [src or fx["dir"] / "demo.sgy", "--seed",
            f"iline={s['iline']},xline={s['xline']},twt={s['twt']}"]


def _input_unchanged(fx, ctx, name, run, *, expect_error=True):
    src = fx["dir"] / name
    before = digest(src)
    r = run()
    same = digest(src) == before
    if not same:
        return verdict(False, f"INPUT REPLACED (rc {r.rc})")
    if expect_error:
        ok, note = clean_error(r)
        return verdict(ok, note, weak=True)
    return verdict(r.rc == 0, f"rc {r.rc}")


# --- the 7 bad ones ---------------------------------------------------------------
@case(1, "exporters replace the input: --export-points / --export-geotiff / --rrd = the "
      "SEG-Y, io.export_points / io.export_geotiff onto it", "bad")
def c1(ctx, fx):
    src = fx["dir"] / "demo.sgy"
    notes = []
    for label, args in (
            ("--export-points", ["trace", *_trace_args(fx), "--export-points", src]),
            ("--export-geotiff", ["surface", *_surface_args(fx), "--export-geotiff", src]),
            ("--rrd", ["trace", *_trace_args(fx), "--rrd", src])):
        v = _input_unchanged(fx, ctx, "demo.sgy", lambda a=args: ctx.cli(*a, "--overwrite"))
        notes.append((label, v))
    c, s = seeds_of(fx)
    for label, code in (("io.export_points", f"""
            from horizon import io, trace_curve
            da = io.open_segy({str(src)!r})
            sec = da.sel(iline={c['iline']}).load()
            cv = trace_curve(sec, {{"xline": {c['xline']}, "twt": {c['twt']}}})
            try:
                io.export_points(cv.to_dataset(), {str(src)!r}, survey=da, overwrite=True)
                print("WROTE")
            except Exception as e:
                print("RAISED", type(e).__name__, e)"""), ("io.export_geotiff", f"""
            from horizon import io, trace_surface
            da = io.open_segy({str(src)!r})
            sf = trace_surface(da.load(), {{"iline": {s['iline']}, "xline": {s['xline']},
                                            "twt": {s['twt']}}})
            try:
                io.export_geotiff(sf.to_dataset(), {str(src)!r}, overwrite=True)
                print("WROTE")
            except Exception as e:
                print("RAISED", type(e).__name__, e)""")):
        before = digest(src)
        r = ctx.api(code)
        same = digest(src) == before
        ok = same and "RAISED HorizonIOError" in r.out
        notes.append((label, verdict(ok, "refused" if ok else ("INPUT REPLACED" if not same
                                                                else r.out[-80:]))))
    bad = [lab for lab, (v, _n) in notes if v != "GOOD"]
    if bad:
        return "BAD", "; ".join(f"{lab}: {n}" for lab, (_v, n) in notes if lab in bad)
    return "GOOD", "all 5 refused, input byte-identical: " + notes[0][1][1]


@case(2, "--out = the input .nc / .zarr with --overwrite", "bad")
def c2(ctx, fx):
    notes = []
    c, _ = seeds_of(fx)
    for name in ("section.nc", "section.zarr"):
        src = fx["dir"] / name
        v = _input_unchanged(fx, ctx, name, lambda s=src: ctx.cli(
            "trace", s, "--seed", f"xline={c['xline']},twt={c['twt']}", "--out", s,
            "--overwrite"))
        notes.append((name, v))
    if all(v[0] == "GOOD" for _n, v in notes):
        return "GOOD", "both refused: " + notes[0][1][1]
    return "BAD", "; ".join(f"{n}: {v[1]}" for n, v in notes)


@case(3, "a NetCDF write under a file-size limit (CLI --out, API io.write, serial "
      "pipeline)", "bad")
def c3(ctx, fx):
    d = ctx.work / "c3"
    d.mkdir()
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "pick.nc", fsize=4000)
    ok1, n1 = clean_error(r, (1,))
    ok1 = ok1 and not (d / "pick.nc").exists() and not temps(d)
    r2 = ctx.api(f"""
        import numpy as np, xarray as xr
        from horizon import io
        try:
            io.write(xr.Dataset({{"a": ("x", np.random.rand(50000))}}), {str(d / 'a.nc')!r})
        except Exception as e:
            print("RAISED", type(e).__name__, e)""", fsize=4000)
    ok2 = "RAISED HorizonIOError" in r2.out and r2.rc == 0 and not (d / "a.nc").exists()
    cfg = pipeline_cfg(d, f"""
        inputs = ["{fx['dir'] / 'demo.sgy'}"]
        output = "out/"
        kind = "curve"
        seeds = [{{name = "s1", iline = {fx['seeds'][2]['iline']}, xline = {fx['seeds'][2]['xline']}, twt = {fx['seeds'][2]['twt']}}}]
        """)
    r3 = ctx.cli("pipeline", cfg, fsize=4000)
    crash3 = r3.rc in (-11, 139)
    ok3 = not crash3 and "Traceback" not in r3.err and r3.rc == 1 and (
        d / "out" / "manifest.json").exists() and not (d / "out" / "demo__s1.nc").exists()
    if ok1 and ok2 and ok3:
        return "GOOD", f"rc 1, one line each; pipeline manifest kept: {n1}"
    return "BAD", (f"CLI: rc {r.rc} {'ok' if ok1 else n1}; API: rc {r2.rc} "
                   f"{r2.out.strip()[-60:]!r}; pipeline: rc {r3.rc}")


@case(4, "a curve seeded on a dead trace (helper generalise)", "bad")
def c4(ctx, fx):
    d = ctx.work / "c4"
    d.mkdir()
    c, _ = seeds_of(fx)
    r = ctx.api(f"""
        import numpy as np
        from horizon import io
        ds = io.read({str(fx['dir'] / 'section.nc')!r}).load()
        da = ds["data"].copy()
        j = int(np.argmin(np.abs(da.xline.values - {c['xline']})))
        da[j, :] = 0.0                      # a dead trace at the seed
        io.write(da.to_dataset(name="data"), {str(d / 'dead.nc')!r})""")
    r = ctx.cli("trace", d / "dead.nc", "--seed", f"xline={c['xline']},twt={c['twt']}")
    ok, note = clean_error(r)
    return verdict(ok, note if ok else f"rc {r.rc}: {r.out.strip()[:80]}")


@case(5, "recordings in place: SIGKILL mid-recording; a failing --overwrite run over a "
      "good .rrd", "bad")
def c5(ctx, fx):
    d = ctx.work / "c5"
    d.mkdir()
    rrd = d / "run.rrd"
    big = fx["dir"] / "big.nc"
    ready = lambda: rrd.exists() or any(".tmp-" in p.name for p in d.iterdir())
    ctx.signal_when([PY, "-m", "horizon", "surface", big, "--seed",
                     fx["big_seed"], "--rrd", rrd], ready, signal.SIGKILL)
    killed_left = rrd.exists()
    good = ctx.cli("trace", *_trace_args(fx), "--rrd", rrd, "--overwrite")
    h = digest(rrd)
    c, _ = seeds_of(fx)
    ctx.cli("trace", fx["dir"] / "demo.sgy", "--inline", c["iline"], "--seed",
            f"xline={c['xline']},twt=99999", "--rrd", rrd, "--overwrite")
    kept = digest(rrd) == h and good.rc == 0
    if not killed_left and kept:
        return "GOOD", "no .rrd after SIGKILL; the good recording survives a failed run"
    return "BAD", (f"after SIGKILL a .rrd is at the final path: {killed_left}; good "
                   f"recording kept after a failed run: {kept}")


@case(6, "sample_rate 0, negative, NaN (open_segy; synthetic dt_ms)", "bad")
def c6(ctx, fx):
    src = fx["dir"] / "demo.sgy"
    c, _ = seeds_of(fx)
    notes = []
    for v in ("0", "-4", "float('nan')"):
        r = ctx.api(f"""
            from horizon import io, trace_curve
            from horizon.errors import HorizonError
            try:
                da = io.open_segy({str(src)!r}, sample_rate={v})
                print("OPENED twt", float(da.twt[0]), float(da.twt[-1]))
                cv = trace_curve(da.sel(iline={c['iline']}).load(),
                                 {{"xline": {c['xline']}, "twt": float(da.twt[40])}})
                print("TRACED", len(cv))
            except HorizonError as e:
                print("RAISED", type(e).__name__, str(e)[:80])
            from horizon import synthetic
            try:
                synthetic.seismic_section(60, 100, dt_ms={v})
                print("SYNTH made")
            except HorizonError as e:
                print("SYNTH RAISED", type(e).__name__)""")
        ok = r.out.startswith("RAISED") and "SYNTH RAISED" in r.out
        notes.append((v, ok, r.out.strip().splitlines()[:1]))
    if all(ok for _v, ok, _o in notes):
        return "GOOD", "refused at open: " + notes[0][2][0][:90]
    return "BAD", "; ".join(f"{v}: {o}" for v, ok, o in notes if not ok)[:160]


@case(7, "killed writes leave hidden temps; the next write of the target removes them",
      "bad")
def c7(ctx, fx):
    d = ctx.work / "c7"
    d.mkdir()
    out = d / "pick.nc"
    # as left by a writer killed mid-write (the pid 999999 does not exist)
    (d / ".pick.nc.tmp-999999-0badc0de").write_bytes(b"x" * 100000)
    (d / ".pick.nc.tmp-0123456789ab").write_bytes(b"x" * 100000)  # older naming
    r = ctx.cli("trace", *_trace_args(fx), "--out", out)
    left = temps(d)
    ok = r.rc == 0 and out.exists() and not left
    return verdict(ok, "removed by the next write" if ok else f"left: {left}, rc {r.rc}")


# --- the 18 weak ones --------------------------------------------------------------
def _not_run(owner):
    return "n/a", f"not run here: needs a hand-made SEG-Y (helper {owner}'s tests)"


@case(8, "format 1 claimed on int16 data: the cause named (helper segy)", "weak")
def c8(ctx, fx):
    return _not_run("segy")


@case(9, "a duplicate inline/xline pair is named (helper segy)", "weak")
def c9(ctx, fx):
    return _not_run("segy")


@case(10, "an endian option (helper segy)", "weak")
def c10(ctx, fx):
    r = ctx.api("""
        import inspect
        from horizon.io import open_segy
        print(sorted(inspect.signature(open_segy).parameters))""")
    ok = "endian" in r.out
    return verdict(ok, "open_segy(endian=...)" if ok else "no endian option", weak=True)


@case(11, "a raster seed on nodata reported in x/y (helper raster)", "weak")
def c11(ctx, fx):
    d = ctx.work / "c11"
    d.mkdir()
    rv = fx["river"]
    r = ctx.api(f"""
        import numpy as np, rasterio
        src = rasterio.open({str(fx['dir'] / 'river.tif')!r}); a = src.read(1); prof = src.profile
        a[:, :] = -9999.0; prof.update(nodata=-9999.0)
        with rasterio.open({str(d / 'nd.tif')!r}, "w", **prof) as dst: dst.write(a, 1)""")
    r = ctx.cli("trace", d / "nd.tif", "--seed", f"x={rv['x']},y={rv['y']}")
    ok, note = clean_error(r)
    ok = ok and ("x=" in note or "y=" in note)
    return verdict(ok, note, weak=True)


@case(12, "a PNG renamed .tif is refused by content (helper raster)", "weak")
def c12(ctx, fx):
    d = ctx.work / "c12"
    d.mkdir()
    ctx.api(f"""
        import numpy as np, rasterio
        a = (np.random.rand(64, 64) * 255).astype("uint8")
        with rasterio.open({str(d / 'fake.tif')!r}, "w", driver="PNG", width=64, height=64,
                           count=1, dtype="uint8") as dst: dst.write(a, 1)""")
    r = ctx.cli("trace", d / "fake.tif", "--seed", "x=20,y=20")
    ok, note = clean_error(r)
    return verdict(ok, note, weak=True)


@case(13, 'open_geotiff(band="1") (helper raster)', "weak")
def c13(ctx, fx):
    r = ctx.api(f"""
        from horizon import io
        from horizon.errors import HorizonError
        try:
            da = io.open_geotiff({str(fx['dir'] / 'river.tif')!r}, band="1")
            print("OPENED", dict(da.sizes))
        except HorizonError as e:
            print("RAISED", type(e).__name__)""")
    ok = r.out.startswith("RAISED") or ("OPENED" in r.out and "band" not in r.out)
    return verdict(ok and r.rc == 0, r.out.strip()[:90] or r.err_lines[-1:], weak=True)


@case(14, "xline=880.5 (between traces) is not snapped silently", "weak")
def c14(ctx, fx):
    c, _ = seeds_of(fx)
    r = ctx.cli("trace", fx["dir"] / "demo.sgy", "--inline", c["iline"], "--seed",
                f"xline={c['xline'] + 0.5},twt={c['twt']}")
    ok, note = clean_error(r, (2,))
    return verdict(ok, note if ok else f"rc {r.rc}: {r.out.strip()[:60]}", weak=True)


@case(15, "horizon track on a SEG-Y volume (helper segy)", "weak")
def c15(ctx, fx):
    r = ctx.cli("track", fx["dir"] / "demo.sgy", "--seed", "t=0,y=5,x=5")
    ok, note = clean_error(r)
    return verdict(ok, note, weak=True)


@case(16, "--params pointing at a directory / a binary file names the file", "weak")
def c16(ctx, fx):
    notes = []
    for p in (fx["dir"] / "adir", fx["dir"] / "binary.toml"):
        r = ctx.cli("trace", *_trace_args(fx), "--params", p)
        ok, note = clean_error(r, (2,))
        notes.append((ok and str(p) in note, note))
    ok = all(o for o, _ in notes)
    return verdict(ok, " | ".join(n[:70] for _, n in notes), weak=True)


@case(17, "a binary pipeline config: one line", "weak")
def c17(ctx, fx):
    r = ctx.cli("pipeline", fx["dir"] / "binary.toml")
    ok, note = clean_error(r, (2,))
    return verdict(ok, note, weak=True)


@case(18, "pipeline seeds outside the data found before any tracing", "weak")
def c18(ctx, fx):
    d = ctx.work / "c18"
    d.mkdir()
    s = fx["seeds"][2]
    cfg = pipeline_cfg(d, f"""
        inputs = ["{fx['dir'] / 'demo.sgy'}"]
        output = "out/"
        kind = "curve"
        seeds = [{{name = "good", iline = {s['iline']}, xline = {s['xline']}, twt = {s['twt']}}},
                 {{name = "bad", iline = 9999, xline = {s['xline']}, twt = {s['twt']}}}]
        """)
    r = ctx.cli("pipeline", cfg)
    ok, note = clean_error(r, (2,))
    traced = (d / "out").exists() and any(p.suffix == ".nc" for p in (d / "out").iterdir())
    return verdict(ok and not traced, note if ok and not traced else
                   f"rc {r.rc}, traced first: {traced}", weak=True)


@case(19, "the pipeline refuses to overwrite an unrelated .json named as its manifest",
      "weak")
def c19(ctx, fx):
    d = ctx.work / "c19"
    (d / "out").mkdir(parents=True)
    s = fx["seeds"][2]
    (d / "out" / "manifest.json").write_text('{"my": "precious notes"}')
    cfg = pipeline_cfg(d, f"""
        inputs = ["{fx['dir'] / 'demo.sgy'}"]
        output = "out/"
        kind = "curve"
        seeds = [{{name = "s", iline = {s['iline']}, xline = {s['xline']}, twt = {s['twt']}}}]
        """)
    r = ctx.cli("pipeline", cfg)
    kept = (d / "out" / "manifest.json").read_text() == '{"my": "precious notes"}'
    ok, note = clean_error(r)
    return verdict(ok and kept, note if kept else "the .json was overwritten", weak=True)


@case(20, "--export-points into a missing directory: refused before tracing", "weak")
def c20(ctx, fx):
    r = ctx.cli("trace", *_trace_args(fx), "--export-points", ctx.work / "nope" / "p.txt")
    ok, note = clean_error(r)
    early = "traced" not in r.out
    return verdict(ok and early, note if early else "refused only after tracing", weak=True)


def _readonly_dir(ctx, name):
    d = ctx.tmpfs(name, "ro,size=1m")
    if d is not None:
        return d, "ro tmpfs"
    d = ctx.work / name
    d.mkdir(exist_ok=True)
    d.chmod(0o555)
    return d, "chmod 555" + (" (root bypasses it)" if os.geteuid() == 0 else "")


@case(21, "--rrd in a read-only directory: one line", "weak")
def c21(ctx, fx):
    d, how = _readonly_dir(ctx, "ro21")
    r = ctx.cli("trace", *_trace_args(fx), "--rrd", d / "x.rrd")
    ok, note = clean_error(r)
    ok = ok and "unexpected" not in note
    return verdict(ok, f"[{how}] {note}", weak=True)


@case(22, "a pipeline whose output is in a read-only directory: one line", "weak")
def c22(ctx, fx):
    d, how = _readonly_dir(ctx, "ro22")
    s = fx["seeds"][2]
    cfgdir = ctx.work / "c22"
    cfgdir.mkdir()
    cfg = pipeline_cfg(cfgdir, f"""
        inputs = ["{fx['dir'] / 'demo.sgy'}"]
        output = "{d}"
        kind = "curve"
        seeds = [{{name = "s", iline = {s['iline']}, xline = {s['xline']}, twt = {s['twt']}}}]
        """)
    r = ctx.cli("pipeline", cfg)
    ok, note = clean_error(r)
    ok = ok and "PermissionError" not in r.err and ".tmp-" not in note
    return verdict(ok, f"[{how}] {note}", weak=True)


@case(23, "a failed .zarr write leaves no store behind", "weak")
def c23(ctx, fx):
    d = ctx.work / "c23"
    d.mkdir()
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "pick.zarr", fsize=300)
    ok, note = clean_error(r, (1,))
    left = sorted(p.name for p in d.iterdir())
    return verdict(ok and not left, note if not left else f"left {left}", weak=True)


@case(24, "two pipelines on one output directory: the second refused, naming the first",
      "weak")
def c24(ctx, fx):
    d = ctx.work / "c24"
    d.mkdir()
    cfg = pipeline_cfg(d, f"""
        inputs = ["{fx['dir'] / 'demo.sgy'}", "{fx['dir'] / 'river.tif'}"]
        seeds_csv = "{fx['dir'] / 'seeds.csv'}"
        output = "out/"
        """)
    first = ctx._popen([PY, "-m", "horizon", "pipeline", str(cfg)], None, None)
    t0 = time.perf_counter()
    man = d / "out" / "manifest.json"
    lock = d / "out" / ".horizon-pipeline.lock"
    while (first.poll() is None and not man.exists() and not lock.exists()
           and time.perf_counter() - t0 < 120):
        time.sleep(0.02)
    # the first run is paused (SIGSTOP) mid-run, so the second surely overlaps it
    paused = first.poll() is None
    if paused:
        os.kill(first.pid, signal.SIGSTOP)
    try:
        second = ctx.cli("pipeline", cfg, "--overwrite")
    finally:
        if paused:
            os.kill(first.pid, signal.SIGCONT)
    first.communicate(timeout=300)
    if not paused:
        return "n/a", "the first run ended before it could be paused"
    ok, note = clean_error(second)
    ok = ok and "pid" in note
    return verdict(ok, note if ok else f"second run rc {second.rc}: not refused", weak=True)


@case(25, "(weak list, 2nd cause) pre-stack SEG-Y named as pre-stack (helper segy)",
      "weak")
def c25(ctx, fx):
    return _not_run("segy")


# --- 25 cases answered well before ------------------------------------------------
def _err_case(ctx, *args, rcs=(1, 2)):
    r = ctx.cli(*args)
    ok, note = clean_error(r, rcs)
    return verdict(ok, note)


@case(26, "missing input file", "good")
def c26(ctx, fx):
    return _err_case(ctx, "info", ctx.work / "missing.sgy")


@case(27, "empty .sgy", "good")
def c27(ctx, fx):
    return _err_case(ctx, "info", fx["dir"] / "empty.sgy")


@case(28, "truncated SEG-Y", "good")
def c28(ctx, fx):
    return _err_case(ctx, "trace", *_trace_args(fx, fx["dir"] / "trunc.sgy"))


@case(29, "a directory as input", "good")
def c29(ctx, fx):
    return _err_case(ctx, "trace", fx["dir"] / "adir", "--seed", "x=1,y=1")


@case(30, "unknown suffix", "good")
def c30(ctx, fx):
    return _err_case(ctx, "trace", fx["dir"] / "survey.xyz", "--seed", "x=1,y=1")


@case(31, "bad seed syntax", "good")
def c31(ctx, fx):
    return _err_case(ctx, "trace", fx["dir"] / "demo.sgy", "--inline", 100, "--seed",
                     "xline:300", rcs=(2,))


@case(32, "seed outside the data (twt)", "good")
def c32(ctx, fx):
    c, _ = seeds_of(fx)
    return _err_case(ctx, "trace", fx["dir"] / "demo.sgy", "--inline", c["iline"], "--seed",
                     f"xline={c['xline']},twt=99999", rcs=(2,))


@case(33, "NaN seed", "good")
def c33(ctx, fx):
    c, _ = seeds_of(fx)
    return _err_case(ctx, "trace", fx["dir"] / "demo.sgy", "--inline", c["iline"], "--seed",
                     f"xline={c['xline']},twt=nan", rcs=(2,))


@case(34, "unknown --set parameter", "good")
def c34(ctx, fx):
    return _err_case(ctx, "trace", *_trace_args(fx), "--set", "nosuch=1", rcs=(2,))


@case(35, "bad parameter value (--half-window -3)", "good")
def c35(ctx, fx):
    return _err_case(ctx, "trace", *_trace_args(fx), "--half-window", -3, rcs=(2,))


@case(36, "an output exists, no --overwrite: refused, the file untouched", "good")
def c36(ctx, fx):
    d = ctx.work / "c36"
    d.mkdir()
    (d / "pick.nc").write_bytes(b"keep me")
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "pick.nc")
    ok, note = clean_error(r)
    return verdict(ok and (d / "pick.nc").read_bytes() == b"keep me", note)


@case(37, "pipeline config with an unknown key", "good")
def c37(ctx, fx):
    d = ctx.work / "c37"
    d.mkdir()
    cfg = pipeline_cfg(d, f'inputs = ["{fx["dir"] / "demo.sgy"}"]\noutput = "o/"\nbogus = 1\n'
                       'seeds = [{name="a", iline=1, xline=2, twt=3.0}]\n')
    return _err_case(ctx, "pipeline", cfg, rcs=(2,))


@case(38, "pipeline with a missing input", "good")
def c38(ctx, fx):
    d = ctx.work / "c38"
    d.mkdir()
    cfg = pipeline_cfg(d, 'inputs = ["nope.sgy"]\noutput = "o/"\n'
                       'seeds = [{name="a", iline=1, xline=2, twt=3.0}]\n')
    return _err_case(ctx, "pipeline", cfg, rcs=(2,))


@case(39, "pipeline with duplicate seed names", "good")
def c39(ctx, fx):
    d = ctx.work / "c39"
    d.mkdir()
    cfg = pipeline_cfg(d, f'inputs = ["{fx["dir"] / "demo.sgy"}"]\noutput = "o/"\n'
                       'seeds = [{name="a", iline=101, xline=302, twt=30.0},'
                       ' {name="a", iline=101, xline=302, twt=30.0}]\n')
    return _err_case(ctx, "pipeline", cfg, rcs=(2,))


@case(40, "an all-NaN image", "good")
def c40(ctx, fx):
    return _err_case(ctx, "trace", fx["dir"] / "nan.npy", "--seed", "row=10,column=10")


@case(41, "a constant image", "good")
def c41(ctx, fx):
    r = ctx.cli("trace", fx["dir"] / "const.npy", "--seed", "row=10,column=10")
    if r.rc == 0:
        return verdict("Traceback" not in r.err, "traced (flat): " + r.out.strip()[:60])
    ok, note = clean_error(r)
    return verdict(ok, note)


@case(42, "a corrupt .npy", "good")
def c42(ctx, fx):
    return _err_case(ctx, "track", fx["dir"] / "corrupt.npy", "--seed", "t=0,y=1,x=1")


@case(43, "track seed outside the stack", "good")
def c43(ctx, fx):
    return _err_case(ctx, "track", fx["dir"] / "frames.npy", "--seed", "t=0,y=500,x=5",
                     rcs=(2,))


@case(44, "surface seed outside the survey", "good")
def c44(ctx, fx):
    return _err_case(ctx, "surface", fx["dir"] / "demo.sgy", "--seed",
                     "iline=5000,xline=300,twt=100", rcs=(2,))


@case(45, "info on a garbage .nc", "good")
def c45(ctx, fx):
    return _err_case(ctx, "info", fx["dir"] / "garbage.nc")


@case(46, "--out with an unknown suffix: no file", "good")
def c46(ctx, fx):
    d = ctx.work / "c46"
    d.mkdir()
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "pick.txt")
    ok, note = clean_error(r)
    return verdict(ok and not any(d.iterdir()), note)


@case(47, "--out and --export-points the same file", "good")
def c47(ctx, fx):
    d = ctx.work / "c47"
    d.mkdir()
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "a.nc", "--export-points", d / "a.nc")
    ok, note = clean_error(r)
    return verdict(ok and not any(d.iterdir()), note)


@case(48, "--out a hard link / a symlink of the input, --overwrite", "good")
def c48(ctx, fx):
    d = ctx.work / "c48"
    d.mkdir()
    src = fx["dir"] / "section.nc"
    os.link(src, d / "hard.nc")
    (d / "soft.nc").symlink_to(src)
    c, _ = seeds_of(fx)
    notes = []
    for name in ("hard.nc", "soft.nc"):
        v = _input_unchanged(fx, ctx, "section.nc", lambda n=name: ctx.cli(
            "trace", src, "--seed", f"xline={c['xline']},twt={c['twt']}", "--out", d / n,
            "--overwrite"))
        notes.append(v)
    bad = [n for v, n in notes if v != "GOOD"]
    return ("GOOD", notes[0][1]) if not bad else ("BAD", "; ".join(bad))


@case(49, "a full disk (a 64 kB tmpfs)", "good")
def c49(ctx, fx):
    d = ctx.tmpfs("full49", "size=64k")
    if d is None:
        return "n/a", "needs root for a tmpfs"
    (d / "filler").write_bytes(b"\0" * 50_000)
    r = ctx.cli("trace", *_trace_args(fx), "--out", d / "pick.nc", "--export-points",
                d / "pick.txt")
    ok, note = clean_error(r, (1,))
    left = sorted(p.name for p in d.iterdir() if p.name != "filler")
    return verdict(ok and not left, note if not left else f"left {left}")


@case(50, "io.write onto the file a dataset was read from", "good")
def c50(ctx, fx):
    src = fx["dir"] / "section.nc"
    before = digest(src)
    r = ctx.api(f"""
        from horizon import io
        ds = io.read({str(src)!r})
        try:
            io.write(ds, {str(src)!r}, overwrite=True); print("WROTE")
        except Exception as e:
            print("RAISED", type(e).__name__)""")
    ok = digest(src) == before and "RAISED HorizonIOError" in r.out
    return verdict(ok, r.out.strip())


# --- newcomer stumbles -------------------------------------------------------------
def _readme_commands(repo: Path) -> list[str]:
    text = (repo / "README.md").read_text()
    cmds, inblock = [], False
    for line in text.splitlines():
        if line.startswith("```"):
            inblock = line.strip() == "```bash"
            continue
        if inblock:
            cmd = line.split("  #")[0].strip()
            if cmd.startswith(("horizon ", "python pipelines/")) or "&& horizon" in cmd:
                cmds.append(cmd)
    return cmds


@case("N1", "every README command on a fresh clone (git archive HEAD)", "newcomer")
def n1(ctx, fx):
    clone = ctx.work / "clone"
    clone.mkdir()
    a = subprocess.run(f"git -C {ctx.repo} archive HEAD | tar -x -C {clone}", shell=True,
                       capture_output=True, check=False)
    if a.returncode != 0:
        return "n/a", "not a git checkout"
    env = dict(ctx.env, PYTHONPATH=str(clone))
    bad = []
    cmds = [c for c in _readme_commands(clone) if not c.startswith("pip ")]
    for cmd in cmds:
        sh = cmd.replace("horizon ", f"{PY} -m horizon ").replace(
            "python pipelines", f"{PY} pipelines")
        r = subprocess.run(sh, shell=True, cwd=clone, env=env, capture_output=True,
                           text=True, timeout=600, check=False)
        if r.returncode != 0:
            bad.append(f"`{cmd[:50]}` rc {r.returncode}: {r.stderr.strip()[-80:]}")
    return verdict(not bad, f"{len(cmds)} commands ok" if not bad else "; ".join(bad)[:200])


def _sig_pipeline(ctx, fx, name, sig, group):
    d = ctx.work / name
    (d / "data").mkdir(parents=True)
    shutil.copy(fx["dir"] / "demo.sgy", d / "data" / "demo.sgy")
    shutil.copy(fx["dir"] / "river.tif", d / "data" / "river.tif")
    shutil.copy(fx["dir"] / "seeds.csv", d / "seeds.csv")
    cfg = pipeline_cfg(d, 'inputs = ["data/*.sgy", "data/river.tif"]\nseeds_csv = '
                       '"seeds.csv"\noutput = "out/"\n')
    out = d / "out"
    # wait for the workers: the run writes its lock once the cluster is up
    ready = lambda: out.exists() and any(p.name.endswith(".lock") for p in
                                         out.iterdir()) and time.sleep(1.0) is None
    r = ctx.signal_when([PY, "-m", "horizon", "pipeline", str(cfg), "--workers", "2"],
                        ready, sig, group=group)
    man_ok = True
    if (out / "manifest.json").exists():
        try:
            json.loads((out / "manifest.json").read_text())
        except ValueError:
            man_ok = False
    leak = "leaked semaphore" in r.err or "resource_tracker" in r.err
    want = 128 + sig
    ok = (r.rc == want and "Traceback" not in r.err and len(r.err_lines) <= 1 and man_ok
          and not leak)
    note = f"rc {r.rc}, {len(r.err_lines)} stderr lines" + (", leaked semaphores" if leak
                                                            else "")
    if r.err_lines:
        note += f": {r.err_lines[-1][:90]}"
    return verdict(ok, note)


@case("N2", "Ctrl-C (SIGINT to the process group) on pipeline --workers 2", "newcomer")
def n2(ctx, fx):
    return _sig_pipeline(ctx, fx, "n2", signal.SIGINT, True)


@case("N3", "SIGTERM on pipeline --workers 2 (no leaked semaphores)", "newcomer")
def n3(ctx, fx):
    return _sig_pipeline(ctx, fx, "n3", signal.SIGTERM, False)


@case("N4", "trace --help does not advertise a missing --index", "newcomer")
def n4(ctx, fx):
    r = ctx.cli("trace", "--help")
    advertised = "--index" in r.out
    exists = ctx.cli("trace", "--index", "--help").rc == 0
    return verdict(not advertised or exists, "no --index in the help" if not advertised
                   else "advertised, " + ("exists" if exists else "does not exist"))


@case("N5", "a single-inline SEG-Y without --inline (helper segy)", "newcomer")
def n5(ctx, fx):
    d = ctx.work / "n5"
    d.mkdir()
    c, _ = seeds_of(fx)
    ctx.api(f"""
        import importlib.util
        from pathlib import Path
        spec = importlib.util.spec_from_file_location("mk", Path({str(ctx.repo)!r}) / "pipelines" / "make_example_data.py")
        mk = importlib.util.module_from_spec(spec); spec.loader.exec_module(mk)
        vol = mk.demo_volume(16, 20, 150)
        import dataclasses
        one = dataclasses.replace(vol, data=vol.data[5:6], horizons=vol.horizons[:, 5:6])
        mk.write_segy(one, {str(d / 'one.sgy')!r})""")
    r = ctx.cli("trace", d / "one.sgy", "--seed", f"xline={c['xline']},twt={c['twt']}")
    return verdict(r.rc == 0, f"rc {r.rc}: " + (r.out.strip() or r.err.strip())[-80:])


@case("N6", "the stop reasons (invalid, ...) explained: trace --help and dataset attrs",
      "newcomer")
def n6(ctx, fx):
    h = ctx.cli("trace", "--help").out
    d = ctx.work / "n6"
    d.mkdir()
    ctx.cli("trace", *_trace_args(fx), "--out", d / "p.nc")
    r = ctx.api(f"""
        from horizon import io
        print(io.read({str(d / 'p.nc')!r}).attrs.get("stop_reason_meanings"))""")
    ok = "invalid:" in h and "None" not in r.out and r.out.strip() != ""
    return verdict(ok, r.out.strip()[:100])


@case("N7", "the demo says what P1 and D mean", "newcomer")
def n7(ctx, fx):
    d = ctx.work / "n7"
    r = ctx.cli("demo", "--small", "--no-rrd", "--out", d)
    ok = r.rc == 0 and "P1:" in r.out and "D:" in r.out
    return verdict(ok, "defined under the table" if ok else f"rc {r.rc}, not defined")


@case("N8", "the curve's twt has units, its flags flag_masks (helper kernels)", "newcomer")
def n8(ctx, fx):
    d = ctx.work / "n8"
    d.mkdir()
    ctx.cli("trace", *_trace_args(fx), "--out", d / "p.nc")
    r = ctx.api(f"""
        from horizon import io
        ds = io.read({str(d / 'p.nc')!r})
        print(ds["twt"].attrs.get("units"), "flag_masks" in ds["flags"].attrs)""")
    ok = r.out.strip().endswith("True") and not r.out.startswith("None")
    return verdict(ok, r.out.strip())


@case("N9", "opening the surface Zarr does not warn (consolidated metadata)", "newcomer")
def n9(ctx, fx):
    d = ctx.work / "n9"
    d.mkdir()
    ctx.cli("surface", *_surface_args(fx), "--out", d / "s.zarr")
    r = ctx.api(f"""
        import warnings, xarray as xr
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            xr.open_zarr({str(d / 's.zarr')!r}).close()
            xr.open_dataset({str(d / 's.zarr')!r}, engine="zarr").close()
        print(len(w), [str(x.message)[:60] for x in w])""")
    return verdict(r.out.startswith("0 "), r.out.strip()[:100])


@case("N10", "nbconvert in an extra", "newcomer")
def n10(ctx, fx):
    import tomllib

    extras = tomllib.loads((ctx.repo / "pyproject.toml").read_text())["project"][
        "optional-dependencies"]
    hit = [k for k, v in extras.items() if any(x.startswith("nbconvert") for x in v)]
    return verdict(bool(hit), f"in {hit}" if hit else "in no extra")


@case("N11", "notebooks name no data path and remove their temporary files", "newcomer")
def n11(ctx, fx):
    nbdir = ctx.repo / "notebooks"
    texts = {p.name: p.read_text() for p in [*nbdir.glob("*.ipynb"), nbdir / "make_notebooks.py"]}
    paths = [n for n, t in texts.items() if "/work/" in t or "shared/data" in t]
    mk = texts.get("make_notebooks.py", "")
    leaks = "mkdtemp(" in mk and "rmtree" not in mk and ".cleanup()" not in mk
    ok = not paths and not leaks
    return verdict(ok, "temporary folders cleaned up; no data path" if ok else
                   f"data paths in {paths}; temp leak: {leaks}")


@case("N12", "particle_stack's RNG argument is not called seed", "newcomer")
def n12(ctx, fx):
    r = ctx.api("""
        import inspect
        from horizon.synthetic import particle_stack
        print(list(inspect.signature(particle_stack).parameters))""")
    ok = "'rng'" in r.out or "'random_state'" in r.out
    return verdict(ok, r.out.strip()[-60:])


def _sig_cli(ctx, fx, sig):
    d = ctx.work / f"sig{sig}"
    d.mkdir()
    rrd = d / "s.rrd"
    ready = lambda: any(".tmp-" in p.name for p in d.iterdir())  # a recording has started
    r = ctx.signal_when([PY, "-m", "horizon", "surface", fx["dir"] / "big.nc", "--seed",
                         fx["big_seed"], "--rrd", rrd, "--out", d / "s.nc"],
                        ready, sig)
    left = sorted(p.name for p in d.iterdir())
    ok, note = clean_error(r, (128 + sig,))
    return verdict(ok and not left, note + ("" if not left else f"; left {left}"))


@case("N13", "Ctrl-C on a surface: one line, rc 130, nothing left", "newcomer")
def n13(ctx, fx):
    return _sig_cli(ctx, fx, signal.SIGINT)


@case("N14", "SIGTERM on a surface: one line, rc 143, nothing left", "newcomer")
def n14(ctx, fx):
    return _sig_cli(ctx, fx, signal.SIGTERM)


# ----------------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", type=Path, default=REPO, help="the horizon checkout to probe")
    ap.add_argument("--only", help="comma-separated case ids")
    ap.add_argument("--json", type=Path, help="also write the results as JSON")
    args = ap.parse_args(argv)
    repo = args.repo.resolve()
    only = set(args.only.split(",")) if args.only else None
    rows = []
    with tempfile.TemporaryDirectory(prefix="horizon-probe-") as tmp:
        ctx = Ctx(repo, Path(tmp) / "w")
        ctx.work.mkdir()
        try:
            t0 = time.perf_counter()
            fx = make_fixtures(ctx)
            pristine = ctx.work / "pristine"
            shutil.copytree(fx["dir"], pristine, symlinks=True)
            sums = digest(*sorted(pristine.iterdir()))
            for cid, title, kind, fn in CASES:
                if only and cid not in only:
                    continue
                t1 = time.perf_counter()
                try:
                    v, note = fn(ctx, fx)
                except Exception as exc:  # noqa: BLE001 - a probe failure is a result too
                    v, note = "ERROR", f"probe failed: {type(exc).__name__}: {exc}"[:150]
                # an input a case destroyed is restored, so later cases are not affected
                for src in sorted(pristine.iterdir()):
                    live = fx["dir"] / src.name
                    if digest(live)[str(live)] != sums[str(src)]:
                        if live.is_dir() and not live.is_symlink():
                            shutil.rmtree(live)
                        elif live.exists() or live.is_symlink():
                            live.unlink()
                        (shutil.copytree if src.is_dir() else shutil.copy2)(src, live)
                rows.append({"case": cid, "kind": kind, "title": title, "verdict": v,
                             "note": " ".join(str(note).split()),
                             "secs": round(time.perf_counter() - t1, 1)})
                print(f"{cid:>4} {v:<5} {title[:60]}", file=sys.stderr, flush=True)
        finally:
            ctx.unmount_all()
            for p in Path(tmp).rglob("*"):  # chmod'ed folders must be removable
                if p.is_dir():
                    p.chmod(0o755)
    print(f"\nrepo: {repo}  ({time.perf_counter() - t0:.0f} s)\n")
    print("| case | kind | what | verdict | detail |")
    print("|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['case']} | {r['kind']} | {r['title']} | {r['verdict']} | "
              f"{r['note'].replace('|', '/')[:160]} |")
    counts = {k: sum(r["verdict"] == k for r in rows) for k in ("GOOD", "WEAK", "BAD",
                                                                 "n/a", "ERROR")}
    print("\n" + ", ".join(f"{k}: {v}" for k, v in counts.items()))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
