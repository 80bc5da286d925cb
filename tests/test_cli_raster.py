"""The trace command on GeoTIFFs: raster defaults, vector outputs, early checks."""

from __future__ import annotations

import numpy as np
import pytest

from horizon.cli import main
from tests.raster_fixtures import ring, write_tif


@pytest.fixture(scope="module")
def tif(tmp_path_factory):
    img, (cr, cc), rad = ring()
    img[:10, :10] = -9999.0
    path = write_tif(tmp_path_factory.mktemp("c") / "ring.tif", np.stack([img, img, img]),
                     nodata=-9999.0)
    x = 500000 + 10 * (cc + rad + 0.5)
    y = 4000000 - 10 * (cr + 0.5)
    return path, x, y


def test_trace_geotiff_uses_raster_defaults_and_writes_gis_files(tif, tmp_path, capsys):
    path, x, y = tif
    rc = main(["trace", str(path), "--seed", f"x={x},y={y}", "--out", str(tmp_path / "c.gpkg"),
               "--export-points", str(tmp_path / "c.csv")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "raster defaults" in out and "ridge" in out
    assert (tmp_path / "c.gpkg").stat().st_size > 0
    assert (tmp_path / "c.csv").read_text().startswith("x,y,row,col")


def test_missing_export_directory_is_refused_before_any_output(tif, tmp_path, capsys):
    path, x, y = tif
    rc = main(["trace", str(path), "--seed", f"x={x},y={y}", "--out", str(tmp_path / "c.nc"),
               "--export-points", str(tmp_path / "nodir" / "c.csv")])
    err = capsys.readouterr().err
    assert rc == 1 and "does not exist" in err
    assert not (tmp_path / "c.nc").exists()


def test_seed_on_nodata_is_named_in_map_coordinates(tif, capsys):
    path, _, _ = tif
    rc = main(["trace", str(path), "--seed", "x=500025,y=3999975"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "x=500025, y=3.99998e+06" in err and "nodata (value -9999)" in err
