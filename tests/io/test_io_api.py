"""The public surface: open / describe dispatch, __all__, cheap import."""

from __future__ import annotations

import json
import subprocess
import sys

import make_fixtures as mf
import numpy as np
import xarray as xr

import horizon.io as hio


def test_all_names_resolve():
    assert sorted(hio.__all__) == sorted(["open_segy", "open_geotiff", "open", "describe",
                                          "write", "read", "export_points",
                                          "export_geotiff", "export_vector", "describe_vector",
                                          "provenance",
                                          "export_surface", "open_surface",
                                          "open_seismic_zarr", "convert"])
    for name in hio.__all__:
        assert callable(getattr(hio, name)) and getattr(hio, name).__doc__


def test_import_is_cheap():
    code = ("import sys, horizon.io; "
            "print(sorted(m for m in ('segyio', 'rasterio', 'dask') "
            "if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


def test_open_dispatches(fx, tmp_path):
    assert hio.open(fx["cube"]).dims == ("iline", "xline", "twt")
    assert hio.open(fx["raster_crs"]).dims == ("y", "x")
    assert hio.open(fx["multiband"], band=[1, 2]).dims == ("band", "y", "x")
    p = hio.write(hio.open(fx["line2d"]), tmp_path / "l.nc")
    assert isinstance(hio.open(p), xr.Dataset)


def test_describe_segy(fx):
    d = hio.describe(fx["cube"])
    json.dumps(d)  # JSON-safe
    assert d["format"] == "segy" and d["geometry"] == "3d"
    assert d["dims"] == {"iline": 5, "xline": 7, "twt": 64}
    assert d["iline"] == {"min": 100, "max": 104, "step": 1}
    assert d["xline"] == {"min": 200, "max": 212, "step": 2}
    assert d["twt"]["min"] == 100.0 and d["twt"]["max"] == 352.0
    x, _ = mf.cdp_xy(*np.meshgrid(mf.ILINES, mf.XLINES, indexing="ij"))
    assert d["cdp_x"]["min"] == x.min() and d["cdp_x"]["max"] == x.max()
    v = mf.cube_values()
    assert d["value_range"]["min"] >= v.min() and d["value_range"]["max"] <= v.max()
    assert d["crs"] is None
    small = hio.describe(fx["irregular"], n_sample_traces=4)
    assert small["value_range"]["n_traces_sampled"] == 4
    assert small["n_missing_traces"] == len(mf.MISSING)


def test_describe_store(fx, tmp_path):
    p = hio.write(hio.open(fx["raster_crs"]), tmp_path / "r.zarr")
    d = hio.describe(p)
    assert d["format"] == "store" and d["dims"] == {"y": 20, "x": 30}
    assert "UTM" in d["crs"]
    json.dumps(d)


def test_fixture_script(tmp_path):
    out = subprocess.run([sys.executable, mf.__file__, str(tmp_path)], capture_output=True,
                         text=True, check=True).stdout
    assert "cube.sgy" in out and (tmp_path / "multiband.tif").exists()
