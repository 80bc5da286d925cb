"""The pipeline step: config validation, idempotent re-runs, manifest, example end to end."""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from horizon import pipeline
from horizon.cli import pipeline as pipeline_cli
from horizon.errors import HorizonIOError, ParameterError

ROOT = Path(__file__).resolve().parents[1]
PIPELINES = ROOT / "pipelines"


def _example_module():
    spec = importlib.util.spec_from_file_location("make_example_data",
                                                  PIPELINES / "make_example_data.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def example_data(tmp_path_factory):
    """The example's inputs (smaller volume), written once for this module."""
    d = tmp_path_factory.mktemp("example")
    _example_module().make(d, n_ilines=16, n_xlines=20, n_samples=150)
    return d


@pytest.fixture
def workdir(example_data, tmp_path):
    """A fresh folder with the example data and example.toml."""
    shutil.copytree(example_data, tmp_path, dirs_exist_ok=True)
    shutil.copy(PIPELINES / "example.toml", tmp_path / "example.toml")
    return tmp_path


def _write(tmp_path: Path, text: str, name: str = "cfg.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


BASE = """
inputs = ["data/demo.sgy"]
output = "out/"
seeds = [{name = "s1", iline = 108, xline = 310, twt = 200.0}]
"""


# ------------------------------------------------------------------ validation
@pytest.mark.parametrize("text, exc, words", [
    (('inputs = ["data/missing.sgy"]\noutput = "o/"\nseeds = [{name="a", iline=1, xline=2, '
     'twt=3.0}]'), HorizonIOError, ["inputs", "missing.sgy", "does not exist"]),
    (('inputs = ["data/*.segy"]\noutput = "o/"\nseeds = [{name="a", iline=1, xline=2, '
     'twt=3.0}]'), HorizonIOError, ["inputs", "matches no file"]),
    (BASE + "[params]\nhalf_widht = 3\n", ParameterError,
     ["[params]", "half_widht", "half_window"]),
    (BASE + "[params]\nhalf_window = 500\n", ParameterError, ["[params]", "half_window"]),
    ('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a", iline=108, xline=310}]',
     ParameterError, ["seeds[0] (a)", "missing", "twt"]),
    (('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a", iline="x", xline=3, '
     'twt=1.0}]'), ParameterError, ["seeds[0] (a).iline", "not a number"]),
    (('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a", iline=1, xline=3, '
     'twt=1.0, colour=2}]'), ParameterError, ["seeds[0]", "colour", "allowed"]),
    (('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a b", iline=1, xline=3, '
     'twt=1.0}]'), ParameterError, ["seeds[0].name", "not a valid seed name"]),
    (('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a", kind="plane", iline=1, '
     'xline=3, twt=1.0}]'), ParameterError, ["kind", "'plane'", "'surface'", "'curve'"]),
    ('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds = [{name="a", x=1.0, y=2.0}]',
     ParameterError, ["raster seed", "GeoTIFF"]),
    (BASE + 'colour = "red"\n', ParameterError, ["colour", "unknown key", "allowed"]),
    (BASE + 'combined = "all.zarr"\n', ParameterError, ["exactly one of output"]),
    ('inputs = ["data/demo.sgy"]\noutput = "o/"\n', ParameterError, ["seeds", "missing"]),
    (BASE.replace('output = "out/"', 'output = "out/"\nformat = "csv"'), ParameterError,
     ["format", "'csv'", "'nc'", "'zarr'"]),
    (BASE + "[segy]\ninline_byte = 9\n", ParameterError, ["[segy]", "inline_byte", "iline"]),
    (BASE + 'seeds_csv = "seeds.csv"\n', ParameterError, ["seeds or seeds_csv"]),
    ('inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds_csv = "nope.csv"', HorizonIOError,
     ["seeds_csv", "nope.csv", "does not exist"]),
    ("inputs = [\n", ParameterError, ["not valid TOML"]),
])
def test_bad_config_is_reported_before_any_work(workdir, text, exc, words, capsys):
    cfg = _write(workdir, text)
    with pytest.raises(exc) as info:
        pipeline.load_config(cfg)
    msg = str(info.value)
    assert str(cfg) in msg or "cfg.toml" in msg
    for w in words:
        assert w in msg, (w, msg)
    # the command: one line, exit code 2, nothing written
    assert pipeline_cli.main([str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("horizon: error: ")
    assert not (workdir / "o").exists() and not (workdir / "out").exists()


def test_duplicate_seed_names_and_bad_csv(workdir):
    cfg = _write(workdir, BASE.replace("}]\n", '}, {name = "s1", iline = 1, xline = 2, '
                                              'twt = 3.0}]\n', 1))
    with pytest.raises(ParameterError, match="duplicate seed name"):
        pipeline.load_config(cfg)
    (workdir / "bad.csv").write_text("name,iline,xline,twt\na,1,2,abc\n")
    cfg = _write(workdir, 'inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds_csv = "bad.csv"')
    with pytest.raises(ParameterError, match=r"bad.csv line 2 column twt.*not a number"):
        pipeline.load_config(cfg)
    (workdir / "bad2.csv").write_text("name,inline,xline,twt\na,1,2,3\n")
    cfg = _write(workdir, 'inputs = ["data/demo.sgy"]\noutput = "o/"\nseeds_csv = "bad2.csv"')
    with pytest.raises(ParameterError, match=r"unknown column.*inline"):
        pipeline.load_config(cfg)


def test_bad_command_line(workdir, capsys):
    assert pipeline_cli.main([]) == 2
    assert pipeline_cli.main([str(workdir / "example.toml"), "--workers", "-1"]) == 2
    assert pipeline_cli.main([str(workdir / "nothere.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert all(line.startswith("horizon: error: ") for line in err) and len(err) == 3


def test_config_is_parsed(workdir):
    cfg = pipeline.load_config(workdir / "example.toml")
    assert [p.name for p in cfg.inputs] == ["demo.sgy", "river.tif"]
    kinds = {s.name: (s.kind, s.domain) for s in cfg.seeds}
    assert kinds == {"upper": ("surface", "seismic"), "middle": ("surface", "seismic"),
                     "middle_il": ("curve", "seismic"), "lower_xl": ("curve", "seismic"),
                     "river": ("curve", "raster")}
    assert cfg.params["seismic"].half_window == 6 and cfg.params["seismic"].max_jump == 16
    assert cfg.params["raster"].half_window == 6
    keys = [t.key for t in pipeline.plan(cfg)]
    assert keys == ["demo/upper", "demo/middle", "demo/middle_il", "demo/lower_xl",
                    "river/river"]
    assert cfg.manifest == workdir / "out" / "manifest.json"


# ------------------------------------------------------------------ running
def test_example_end_to_end_then_idempotent(workdir, capsys):
    cfg = workdir / "example.toml"
    assert pipeline_cli.main([str(cfg)]) == 0
    out = capsys.readouterr().out
    assert "done: 5 traced, 0 skipped" in out
    files = sorted(p.name for p in (workdir / "out").iterdir())
    assert files == ["demo__lower_xl.nc", "demo__middle.nc", "demo__middle_il.nc",
                     "demo__upper.nc", "manifest.json", "river__river.nc"]
    m = json.loads((workdir / "out" / "manifest.json").read_text())
    assert m["counts"] == {"ok": 5, "skipped": 0, "error": 0, "total": 5}
    assert m["complete"] and m["run"]["mode"] == "serial"
    for rec in m["items"]:
        assert rec["status"] == "ok" and rec["error"] is None
        assert rec["n_points"] > 10 and 0.5 < rec["coverage"] <= 1.0
        assert rec["mean_similarity"] > 0.8 and rec["time_s"] >= 0
        assert Path(rec["output"]).is_file()

    from horizon import io

    ds = io.read(workdir / "out" / "demo__upper.nc")
    assert ds.attrs["pipeline_key"] == "demo/upper" and ds.attrs["source"].endswith("demo.sgy")
    assert ds.attrs["kind"] == "surface" and np.isfinite(ds["twt"].values).mean() > 0.9
    river = io.read(workdir / "out" / "river__river.nc")
    assert river.attrs["kind"] == "curve" and "x" in river.coords

    mtimes = {p: p.stat().st_mtime_ns for p in (workdir / "out").glob("*.nc")}
    assert pipeline_cli.main([str(cfg)]) == 0
    assert "nothing to do: all 5 outputs exist" in capsys.readouterr().out
    assert {p: p.stat().st_mtime_ns for p in (workdir / "out").glob("*.nc")} == mtimes
    m2 = json.loads((workdir / "out" / "manifest.json").read_text())
    assert m2["counts"] == {"ok": 0, "skipped": 5, "error": 0, "total": 5}
    # figures of a skipped seed are carried over from the run that made it
    assert [r["n_points"] for r in m2["items"]] == [r["n_points"] for r in m["items"]]

    # resumable: a deleted output is redone, the others skipped
    (workdir / "out" / "demo__middle_il.nc").unlink()
    man = pipeline.run(cfg)
    assert man["counts"] == {"ok": 1, "skipped": 4, "error": 0, "total": 5}


def test_seeds_outside_the_data_are_refused_before_any_tracing(workdir, capsys):
    cfg = _write(workdir, """
inputs = ["data/demo.sgy"]
output = "res"
format = "zarr"
seeds = [
  {name = "good", kind = "curve", iline = 108, xline = 310, twt = 200.0},
  {name = "outside", kind = "curve", iline = 999, xline = 310, twt = 200.0},
  {name = "deep", iline = 108, xline = 310, twt = 99999.0},
]
""")
    assert pipeline_cli.main([str(cfg)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "iline=999" in err[0] and "twt=99999" in err[0]
    assert "nothing was traced" in err[0]
    assert not (workdir / "res").exists() or not any((workdir / "res").iterdir())


def test_failed_seed_is_recorded_not_fatal(workdir, capsys):
    cfg = _write(workdir, """
inputs = ["data/demo.sgy"]
output = "res"
format = "zarr"
seeds = [
  {name = "good", kind = "curve", iline = 108, xline = 310, twt = 200.0},
  {name = "bad", kind = "curve", iline = 109, xline = 310, twt = 200.0},
]
""")

    def fn(task):  # one seed fails while tracing (e.g. its data are unusable)
        if task.seed.name == "bad":
            return task.error_record("DataError: no usable data around the seed")
        return pipeline.run_task(task)

    man = pipeline.run(cfg, fn=fn)
    status = {r["seed"]: r["status"] for r in man["items"]}
    assert status == {"good": "ok", "bad": "error"}
    m = json.loads((workdir / "res" / "manifest.json").read_text())
    assert m["counts"] == man["counts"]
    bad = [r for r in m["items"] if r["status"] == "error"]
    assert all(r["error"] and r["n_points"] is None for r in bad)
    assert sorted(p.name for p in (workdir / "res").iterdir()) == ["demo__good.zarr",
                                                                   "manifest.json"]
    # a re-run retries only the failures
    man = pipeline.run(cfg, fn=fn)
    assert man["counts"] == {"ok": 0, "skipped": 1, "error": 1, "total": 2}


def test_combined_store(workdir):
    cfg = _write(workdir, """
inputs = ["data/demo.sgy", "data/river.tif"]
combined = "all.zarr"
seeds_csv = "seeds.csv"
[params]
half_window = 6
""")
    man = pipeline.run(cfg)
    assert man["counts"]["ok"] == 5, man["items"]
    assert (workdir / "manifest.json").is_file()
    groups = pipeline.open_combined(workdir / "all.zarr")
    assert sorted(groups) == ["demo/lower_xl", "demo/middle", "demo/middle_il", "demo/upper",
                              "river/river"]
    assert groups["demo/upper"].attrs["kind"] == "surface"
    assert groups["demo/upper"].attrs["pipeline_seed"]["name"] == "upper"  # JSON decoded
    assert not (workdir / ".all.zarr.staging").exists()
    again = pipeline.run(cfg)
    assert again["counts"]["skipped"] == 5


def test_stale_temporary_outputs_are_removed(workdir):
    cfg = pipeline.load_config(_write(workdir, BASE.replace("seeds = [{", 'kind = "curve"\n'
                                                            "seeds = [{")))
    out = workdir / "out"
    out.mkdir()
    stale = out / ".demo__s1.nc.tmp-0123456789ab"  # as left by a process killed mid-write
    stale.write_bytes(b"partial")
    man = pipeline.run(cfg)
    assert man["counts"]["ok"] == 1
    assert sorted(p.name for p in out.iterdir()) == ["demo__s1.nc", "manifest.json"]


def test_rrd_recordings(workdir):
    cfg = _write(workdir, BASE.replace("seeds = [{", 'kind = "curve"\nrrd = "rec/run.rrd"\n'
                                       "seeds = [{"))
    man = pipeline.run(cfg)
    assert man["counts"]["ok"] == 1, man["items"]
    assert [p.name for p in (workdir / "rec").iterdir()] == ["run-demo__s1.rrd"]
