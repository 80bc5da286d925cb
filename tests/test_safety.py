"""Issue 15: nothing lost, nothing confusing.

Outputs never replace inputs, every write is atomic, write failures and interrupts are
one line, validation happens before any work, pipelines lock their output. Each test is
one edge case on a tiny generated fixture.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from horizon import cli, io, pipeline, synthetic
from horizon._interrupt import Terminated
from horizon.cli import pipeline as pipeline_cli
from horizon.errors import DataError, HorizonIOError, ParameterError, SeedError
from horizon.io import _util

ROOT = Path(__file__).resolve().parents[1]


def _example_module():
    spec = importlib.util.spec_from_file_location(
        "make_example_data", ROOT / "pipelines" / "make_example_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """demo.sgy (16 x 20 x 150), seeds.csv, a section as .nc and an image as .npy."""
    d = tmp_path_factory.mktemp("safety")
    _example_module().make(d, n_ilines=16, n_xlines=20, n_samples=150)
    import csv

    with open(d / "seeds.csv") as fh:
        seeds = {r["name"]: r for r in csv.DictReader(fh)}
    sec = io.open_segy(d / "data" / "demo.sgy").sel(iline=float(seeds["middle_il"]["iline"]))
    io.write(sec.load().to_dataset(name="data"), d / "section.nc")
    sc = synthetic.seismic_section(200, 300, noise=0.05, seed=2)
    np.save(d / "image.npy", np.asarray(sc.data, dtype=np.float32))
    return {"dir": d, "sgy": d / "data" / "demo.sgy", "seeds": seeds,
            "img_seed": f"row={float(sc.horizons[2, 100]):.2f},column=100"}


def _curve_seed(data):
    s = data["seeds"]["middle_il"]
    return s["iline"], f"xline={s['xline']},twt={s['twt']}"


def _one_error_line(capsys) -> str:
    err = [ln for ln in capsys.readouterr().err.splitlines() if ln.strip()]
    assert len(err) == 1, err
    assert err[0].startswith("horizon: error: ") and "Traceback" not in err[0]
    return err[0]


def _digest(p: Path) -> bytes:
    import hashlib

    if p.is_dir():
        h = hashlib.sha1()
        for f in sorted(p.rglob("*")):
            if f.is_file():
                h.update(f.read_bytes())
        return h.digest()
    return hashlib.sha1(p.read_bytes()).digest()


def _subprocess(code: str, *, fsize: int | None = None, cwd=None):
    """Run ``code`` in a fresh interpreter, under a file-size limit if given."""
    pre = None
    if fsize is not None:
        def pre():
            import resource
            import signal

            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, env=env, cwd=cwd, preexec_fn=pre, timeout=300,
                          check=False)


# ------------------------------------------------------------------ atomic writes
def test_failed_write_keeps_the_earlier_file_and_leaves_no_temp(tmp_path):
    target = tmp_path / "a.txt"
    target.write_text("earlier")

    def broken(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(HorizonIOError, match="the disk is full.*earlier file is kept"):
        _util.atomic_write(target, broken, what="text")
    assert target.read_text() == "earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]


def test_stale_temps_of_dead_writers_are_removed_live_ones_kept(tmp_path):
    target = tmp_path / "x.nc"
    dead = tmp_path / ".x.nc.tmp-999999-0badc0de"   # pid 999999 does not exist
    legacy = tmp_path / ".x.nc.tmp-0123456789ab"      # the naming before pids
    live = _util.temp_sibling(target)                 # this process: may be writing
    other = tmp_path / ".y.nc.tmp-999999-0badc0de"    # another target's
    for p in (dead, legacy, live, other):
        p.write_bytes(b"partial")
    _util.atomic_write(target, lambda t: t.write_bytes(b"new"), what="file")
    assert target.read_bytes() == b"new"
    assert not dead.exists() and not legacy.exists()
    assert live.exists() and other.exists()


def test_a_store_moved_aside_by_a_killed_writer_is_put_back(tmp_path):
    target = tmp_path / "s.zarr"
    old = tmp_path / ".s.zarr.old-999999-0badc0de"   # killed between the two renames
    old.mkdir()
    (old / "zarr.json").write_text("{}")
    assert _util.remove_stale_temps(target) == 1
    assert (target / "zarr.json").read_text() == "{}" and not old.exists()


def test_netcdf_write_under_a_file_size_limit_is_one_error_not_a_crash(tmp_path):
    """h5netcdf segfaults closing a file that hit the limit: the bytes are encoded in
    memory and written with plain writes, so the failure is an ordinary error."""
    (tmp_path / "a.nc").write_bytes(b"earlier")
    r = _subprocess(f"""
        import numpy as np, xarray as xr
        from horizon import io
        ds = xr.Dataset({{"a": ("x", np.random.rand(20000))}})
        try:
            io.write(ds, {str(tmp_path / 'a.nc')!r}, overwrite=True)
        except Exception as e:
            print(type(e).__name__, e)
        """, fsize=20000)
    assert r.returncode == 0, r.stderr[-500:]
    assert r.stdout.startswith("HorizonIOError") and "file size limit" in r.stdout
    assert (tmp_path / "a.nc").read_bytes() == b"earlier"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.nc"]


def test_failed_zarr_write_leaves_no_store(tmp_path):
    r = _subprocess(f"""
        import numpy as np, xarray as xr
        from horizon import io
        try:
            io.write(xr.Dataset({{"a": ("x", np.random.rand(20000))}}),
                     {str(tmp_path / 's.zarr')!r})
        except Exception as e:
            print(type(e).__name__, e)
        """, fsize=2000)
    assert r.returncode == 0 and r.stdout.startswith("HorizonIOError"), r.stdout + r.stderr
    assert list(tmp_path.iterdir()) == []


def test_zarr_opens_without_a_consolidated_metadata_warning(tmp_path):
    io.write(xr.Dataset({"a": ("x", np.arange(4.0))}), tmp_path / "s.zarr")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        xr.open_zarr(tmp_path / "s.zarr").close()


# ------------------------------------------------------------------ inputs are never outputs
def test_same_or_inside_by_path_link_and_containment(tmp_path):
    src = tmp_path / "in.nc"
    src.write_bytes(b"data")
    os.link(src, tmp_path / "hard.nc")
    (tmp_path / "soft.nc").symlink_to(src)
    (tmp_path / "store.zarr").mkdir()
    assert _util.same_or_inside(tmp_path / "hard.nc", src)
    assert _util.same_or_inside(tmp_path / "soft.nc", src)
    assert _util.same_or_inside(tmp_path / "store.zarr", tmp_path / "store.zarr" / "a")
    assert not _util.same_or_inside(tmp_path / "other.nc", src)


def test_export_points_refuses_the_input_it_came_from(data, tmp_path):
    from horizon import trace_curve

    il, _ = _curve_seed(data)
    s = data["seeds"]["middle_il"]
    da = io.open_segy(data["sgy"])
    curve = trace_curve(da.sel(iline=float(il)).load(),
                        {"xline": float(s["xline"]), "twt": float(s["twt"])})
    before = _digest(data["sgy"])
    with pytest.raises(HorizonIOError, match="refusing to overwrite"):
        io.export_points(curve.to_dataset(), data["sgy"], survey=da, overwrite=True)
    assert _digest(data["sgy"]) == before


def test_export_geotiff_refuses_an_input_through_a_hard_link(tmp_path):
    grid = xr.Dataset({"twt": (("iline", "xline"), np.ones((3, 4)))},
                      coords={"iline": [1, 2, 3], "xline": [1, 2, 3, 4]})
    src = tmp_path / "in.tif"
    src.write_bytes(b"an input")
    grid.attrs["source"] = str(src)
    os.link(src, tmp_path / "alias.tif")
    with pytest.raises(HorizonIOError, match="refusing to overwrite"):
        io.export_geotiff(grid, tmp_path / "alias.tif", overwrite=True)
    assert src.read_bytes() == b"an input"


@pytest.mark.parametrize("store", ["section.nc", "section_z.zarr"])
def test_cli_out_onto_the_input_store_is_refused(data, store, tmp_path, capsys):
    src = tmp_path / store
    io.write(io.read(data["dir"] / "section.nc").load(), src)
    before = _digest(src)
    _, seed = _curve_seed(data)
    assert cli.main(["trace", str(src), "--seed", seed, "--out", str(src), "--overwrite"]) == 1
    assert "refusing to overwrite" in _one_error_line(capsys)
    assert _digest(src) == before


@pytest.mark.parametrize("flag", ["--export-points", "--rrd"])
def test_cli_exports_onto_the_segy_are_refused(data, flag, capsys):
    il, seed = _curve_seed(data)
    before = _digest(data["sgy"])
    rc = cli.main(["trace", str(data["sgy"]), "--inline", il, "--seed", seed, flag,
                   str(data["sgy"]), "--overwrite"])
    assert rc == 1 and "refusing to overwrite" in _one_error_line(capsys)
    assert _digest(data["sgy"]) == before


def test_cli_outputs_are_checked_before_tracing(data, tmp_path, monkeypatch, capsys):
    import horizon

    def no_tracing(*a, **k):
        raise AssertionError("traced before the outputs were checked")

    monkeypatch.setattr(horizon, "trace_curve", no_tracing)
    rc = cli.main(["trace", str(data["dir"] / "image.npy"), "--seed", data["img_seed"],
                   "--export-points", str(tmp_path / "missing" / "p.txt")])
    assert rc == 1 and "does not exist" in _one_error_line(capsys)


def test_cli_two_outputs_on_one_path_are_refused(data, tmp_path, capsys):
    rc = cli.main(["trace", str(data["dir"] / "image.npy"), "--seed", data["img_seed"],
                   "--out", str(tmp_path / "a.nc"), "--rrd", str(tmp_path / "a.nc")])
    assert rc == 1 and "same file" in _one_error_line(capsys)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ recordings
def test_failed_run_keeps_the_earlier_recording(data, tmp_path, capsys):
    pytest.importorskip("rerun")
    rrd = tmp_path / "run.rrd"
    img = str(data["dir"] / "image.npy")
    assert cli.main(["trace", img, "--seed", data["img_seed"], "--rrd", str(rrd)]) == 0
    good = rrd.read_bytes()
    capsys.readouterr()
    rc = cli.main(["trace", img, "--seed", "row=99999,column=100", "--rrd", str(rrd),
                   "--overwrite"])
    assert rc == 2 and rrd.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.rrd"]


def test_killed_recording_leaves_nothing_at_the_final_path(tmp_path):
    pytest.importorskip("rerun")
    rrd = tmp_path / "k.rrd"
    r = _subprocess(f"""
        import os
        from horizon.log import Recorder
        rec = Recorder({str(rrd)!r})
        rec.rec.log("x", __import__("rerun").TextLog("hello"))
        rec.rec.flush()
        os._exit(9)            # killed: close() never runs
        """)
    assert r.returncode == 9
    assert not rrd.exists()
    from horizon.log import Recorder

    with Recorder(rrd):   # the next recording of the target removes the dead one's temp
        pass
    assert sorted(p.name for p in tmp_path.iterdir()) == ["k.rrd"]


def test_recording_into_a_file_as_directory_is_one_error(tmp_path, capsys):
    pytest.importorskip("rerun")
    (tmp_path / "afile").write_text("x")
    from horizon.log import Recorder

    with pytest.raises(HorizonIOError, match="afile"):
        Recorder(tmp_path / "afile" / "r.rrd")


# ------------------------------------------------------------------ validation first
@pytest.mark.parametrize("rate", [0, -4.0, float("nan")])
def test_sample_rate_is_validated(data, rate):
    with pytest.raises(ParameterError, match="sample_rate"):
        io.open_segy(data["sgy"], sample_rate=rate)


def test_a_constant_twt_axis_is_refused():
    da = xr.DataArray(np.random.rand(30, 40), dims=("xline", "twt"),
                      coords={"xline": np.arange(30), "twt": np.zeros(40)})
    from horizon import trace_curve

    with pytest.raises(DataError, match="twt coordinate is not strictly"):
        trace_curve(da, {"xline": 10, "twt": 0.0})


def test_a_seed_between_two_traces_is_refused(data):
    from horizon import trace_curve

    s = data["seeds"]["middle_il"]
    sec = io.open_segy(data["sgy"]).sel(iline=float(s["iline"])).load()
    with pytest.raises(SeedError, match="not a xline number.*nearest"):
        trace_curve(sec, {"xline": float(s["xline"]) + 0.5, "twt": float(s["twt"])})


@pytest.mark.parametrize("kind", ["dir", "binary"])
def test_params_directory_or_binary_names_the_file(data, tmp_path, kind, capsys):
    p = tmp_path / "p.toml"
    if kind == "dir":
        p.mkdir()
    else:
        p.write_bytes(b"\x00\xff\xfe binary")
    rc = cli.main(["trace", str(data["dir"] / "image.npy"), "--seed", data["img_seed"],
                   "--params", str(p)])
    assert rc == 2 and str(p) in _one_error_line(capsys)


def test_binary_pipeline_config_is_one_line(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(bytes(range(256)))
    assert pipeline_cli.main([str(cfg)]) == 2
    assert str(cfg) in _one_error_line(capsys)


def test_trace_help_names_no_missing_option_and_explains_stops(capsys):
    with pytest.raises(SystemExit):
        cli.build_parser().parse_args(["trace", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "--index" not in text
    for reason in ("end:", "edge:", "threshold:", "invalid:", "max_length:"):
        assert reason in text


def test_results_explain_their_stop_reasons(data):
    from horizon import trace_curve

    img = np.load(data["dir"] / "image.npy")
    row = float(data["img_seed"].split(",")[0].split("=")[1])
    ds = trace_curve(img, [row, 100]).to_dataset()
    meanings = json.loads(ds.attrs["stop_reason_meanings"])
    stops = set(json.loads(ds.attrs["stop_reason"]).values())
    assert set(meanings) == stops and all(meanings.values())


def test_particle_stack_rng_is_not_called_seed():
    a = synthetic.particle_stack(5, 32, rng=7)
    with pytest.warns(DeprecationWarning, match="rng"):
        b = synthetic.particle_stack(5, 32, seed=7)
    np.testing.assert_array_equal(a.stack, b.stack)
    assert len(a.seed) == 3   # .seed is the tracing point


# ------------------------------------------------------------------ pipelines
def _cfg(d: Path, sgy: Path, seeds, **extra) -> Path:
    body = [f'inputs = ["{sgy}"]', 'output = "out/"', 'kind = "curve"']
    body += [f"{k} = {json.dumps(v)}" for k, v in extra.items()]
    body.append("seeds = [" + ", ".join(
        f'{{name = "{n}", iline = {s["iline"]}, xline = {s["xline"]}, twt = {s["twt"]}}}'
        for n, s in seeds.items()) + "]")
    p = d / "cfg.toml"
    p.write_text("\n".join(body) + "\n")
    return p


def test_pipeline_lock_refuses_a_second_run_and_takes_over_a_stale_one(data, tmp_path,
                                                                       capsys):
    cfg = _cfg(tmp_path, data["sgy"], {"a": data["seeds"]["middle_il"]})
    out = tmp_path / "out"
    out.mkdir()
    lock = out / ".horizon-pipeline.lock"
    lock.write_text(json.dumps({"pid": os.getpid(), "host": os.uname().nodename,
                                "started": "earlier", "config": "first.toml"}))
    assert pipeline_cli.main([str(cfg)]) == 1
    line = _one_error_line(capsys)
    assert f"pid {os.getpid()}" in line and "first.toml" in line
    assert not (out / "demo__a.nc").exists() and lock.exists()
    lock.write_text(json.dumps({"pid": 999999, "host": os.uname().nodename,
                                "started": "long ago", "config": "dead.toml"}))
    assert pipeline_cli.main([str(cfg), "-q"]) == 0     # the dead run's lock is taken over
    assert not lock.exists() and (out / "demo__a.nc").exists()


def test_pipeline_refuses_an_unrelated_manifest(data, tmp_path, capsys):
    cfg = _cfg(tmp_path, data["sgy"], {"a": data["seeds"]["middle_il"]})
    (tmp_path / "out").mkdir()
    (tmp_path / "out" / "manifest.json").write_text('{"notes": "mine"}')
    assert pipeline_cli.main([str(cfg)]) == 1
    assert "not a horizon pipeline manifest" in _one_error_line(capsys)
    assert (tmp_path / "out" / "manifest.json").read_text() == '{"notes": "mine"}'


@pytest.mark.parametrize("exc, rc", [(KeyboardInterrupt, 130), (Terminated, 143)])
def test_pipeline_interrupt_saves_the_manifest_and_releases_the_lock(data, tmp_path, exc,
                                                                     rc, capsys, monkeypatch):
    s = data["seeds"]["middle_il"]
    cfg = _cfg(tmp_path, data["sgy"], {"a": s, "b": s})
    calls = []

    def fn(task):
        calls.append(task.key)
        if len(calls) == 2:
            raise exc()
        return pipeline.run_task(task)

    real_run = pipeline.run
    monkeypatch.setattr(pipeline, "run", lambda *a, **k: real_run(*a, fn=fn, **k))
    assert pipeline_cli.main([str(cfg), "-q"]) == rc
    assert "stopped cleanly" in _one_error_line(capsys)
    man = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert man["run"]["interrupted"] is True and man["counts"]["ok"] == 1
    assert not man["complete"]
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["demo__a.nc",
                                                                    "manifest.json"]


def test_serial_pipeline_under_a_file_size_limit_fails_cleanly(data, tmp_path):
    cfg = _cfg(tmp_path, data["sgy"], {"a": data["seeds"]["middle_il"]})
    r = _subprocess(f"""
        import sys
        from horizon.cli import pipeline as pipeline_cli
        sys.exit(pipeline_cli.main([{str(cfg)!r}]))
        """, fsize=6000)
    assert r.returncode == 1, (r.returncode, r.stderr[-800:])
    assert "Traceback" not in r.stderr and "file size limit" in r.stderr
    man = json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert man["counts"]["error"] == 1
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["manifest.json"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_pipeline_in_a_read_only_directory_is_one_line(data, tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        cfg = _cfg(tmp_path, data["sgy"], {"a": data["seeds"]["middle_il"]})
        cfg.write_text(cfg.read_text().replace('output = "out/"', f'output = "{ro}/out"'))
        assert pipeline_cli.main([str(cfg)]) == 1
        line = _one_error_line(capsys)
        assert "not writable" in line and ".tmp-" not in line
    finally:
        ro.chmod(0o755)


def test_cli_interrupt_is_one_line(monkeypatch, capsys):
    def stop(args):
        raise Terminated()

    monkeypatch.setitem(cli.COMMANDS, "info", stop)
    assert cli.main(["info", "x.sgy"]) == 143
    assert "terminated (SIGTERM)" in _one_error_line(capsys)


@pytest.mark.slow
def test_ctrl_c_on_pipeline_with_workers_is_one_line(data, tmp_path):
    """A real Ctrl-C: SIGINT to the whole process group, workers included."""
    pytest.importorskip("distributed")
    import signal
    import time

    seeds = {f"s{i}": data["seeds"]["middle_il"] for i in range(6)}
    cfg = _cfg(tmp_path, data["sgy"], seeds)
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    p = subprocess.Popen([sys.executable, "-m", "horizon", "pipeline", str(cfg), "--workers",
                          "2"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True, start_new_session=True)
    lock = tmp_path / "out" / ".horizon-pipeline.lock"
    t0 = time.monotonic()
    while not lock.exists() and p.poll() is None and time.monotonic() - t0 < 120:
        time.sleep(0.05)
    time.sleep(1.0)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGINT)
    _out, err = p.communicate(timeout=120)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert p.returncode in (0, 130), err
    if p.returncode == 130:
        assert len(lines) == 1 and "stopped cleanly" in lines[0], err
        assert "leaked semaphore" not in err
    json.loads((tmp_path / "out" / "manifest.json").read_text())
    assert not lock.exists()


@pytest.mark.slow
def test_readme_commands_work_on_a_fresh_copy(tmp_path):
    """Every `horizon ...` / `python pipelines/...` command of the README's command
    blocks from "The command line" to "## Layout" (the quick start, the interpreter's
    grids and pictures, big surveys), in order, on the example data they make."""
    import shutil

    shutil.copytree(ROOT / "pipelines", tmp_path / "pipelines",
                    ignore=shutil.ignore_patterns("data", "out", "seeds.csv", "__pycache__"))
    shutil.copy(ROOT / "README.md", tmp_path / "README.md")
    cmds, inblock = [], False
    text = (ROOT / "README.md").read_text()
    text = text[text.index("The command line"):text.index("## Layout")]
    for line in text.splitlines():
        if line.startswith("```"):
            inblock = line.strip() == "```bash"
            continue
        for cmd in line.split("  #")[0].split("; "):
            cmd = cmd.strip()
            if inblock and cmd.startswith(("horizon ", "python pipelines/")):
                cmds.append(cmd)
    assert any(c.startswith("horizon pipeline") for c in cmds)
    assert any(c.startswith("horizon convert") for c in cmds)
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_NUM_THREADS="1")
    for cmd in cmds:
        argv = cmd.split()
        argv = ([sys.executable, "-m", "horizon", *argv[1:]] if argv[0] == "horizon"
                else [sys.executable, *argv[1:]])
        r = subprocess.run(argv, cwd=tmp_path, env=env, capture_output=True, text=True,
                           timeout=600, check=False)
        assert r.returncode == 0, (cmd, r.stderr[-600:])


@pytest.mark.slow
def test_demo_says_what_p1_and_d_mean(tmp_path, capsys):
    assert cli.main(["demo", "--small", "--no-rrd", "--out", str(tmp_path / "d")]) == 0
    out = capsys.readouterr().out
    assert "P1: fraction of all true positions" in out and "D:  mean distance" in out


def test_pipeline_output_not_writable_is_one_line_as_root_too(data, tmp_path, capsys,
                                                               monkeypatch):
    """The same check seen through os.access (root ignores chmod; a read-only mount is
    what os.access reports as not writable)."""
    cfg = _cfg(tmp_path, data["sgy"], {"a": data["seeds"]["middle_il"]})
    (tmp_path / "out").mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda p, mode, **k: False if Path(p) == tmp_path /
                        "out" else real(p, mode, **k))
    assert pipeline_cli.main([str(cfg)]) == 1
    line = _one_error_line(capsys)
    assert "not writable" in line and ".tmp-" not in line
    assert list((tmp_path / "out").iterdir()) == []
