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
    assert "x=500025, y=3999975" in err and "nodata (value -9999)" in err


def test_seed_errors_give_utm_northings_to_the_pixel(tmp_path, capsys):
    img, _, _ = ring()
    img[:10, :10] = 0.0
    path = write_tif(tmp_path / "utm.tif", np.stack([img, img, img]), crs="EPSG:32637",
                     origin=(303000.0, 5601256.0), res=0.25, nodata=0.0)
    rc = main(["trace", str(path), "--seed", "x=303001.25,y=5601255.75",
               "--out", str(tmp_path / "nd.gpkg")])
    err = capsys.readouterr().err
    assert rc == 2 and "seed x=303001.25, y=5601255.75 lies on nodata (value 0)" in err
    rc = main(["trace", str(path), "--seed", "x=303712.4,y=5601236.8"])
    err = capsys.readouterr().err
    assert rc == 2 and "x runs from 303000 to 303040, y from 5601216 to 5601256" in err
    assert not (tmp_path / "nd.gpkg").exists()


def test_geographic_crs_warns_on_stderr_in_one_line(tmp_path, capsys):
    from horizon.errors import HorizonWarning

    img, (cr, cc), rad = ring()
    path = write_tif(tmp_path / "geo.tif", np.stack([img, img, img]), crs="EPSG:4326",
                     origin=(10.0, 50.0), res=1e-4)
    seed = f"x={10.0 + 1e-4 * (cc + rad + 0.5):.7f},y={50.0 - 1e-4 * (cr + 0.5):.7f}"
    with pytest.warns(HorizonWarning, match="degrees"):  # re-issued to the caller too
        rc = main(["trace", str(path), "--seed", seed])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    lines = [ln for ln in cap.err.splitlines() if ln.startswith("horizon: warning:")]
    assert len(lines) == 1 and "degrees, not metres" in lines[0]
    assert "units: degrees" in cap.out


def _png(path, img):
    import warnings

    import rasterio

    a = (np.clip(img, 0, 1) * 255).astype("uint8")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(path, "w", driver="PNG", width=a.shape[1], height=a.shape[0],
                           count=3, dtype="uint8") as dst:
            dst.write(np.stack([a, a, a]))
    return path


def test_png_is_traced_in_pixel_units_and_both_seed_syntaxes_agree(tmp_path, capsys):
    img, (_cr, cc), rad = ring()
    path = _png(tmp_path / "plain.png", img)
    r, c = 100.0, cc + rad
    rc = main(["trace", str(path), "--seed", f"x={c + 0.5},y={r + 0.5}",
               "--out", str(tmp_path / "a.nc")])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "units: pixels" in out and "x = column + 0.5" in out
    rc = main(["trace", str(path), "--seed", f"row={r},column={c}",
               "--out", str(tmp_path / "b.nc")])
    assert rc == 0
    from horizon import io

    a, b = io.read(tmp_path / "a.nc"), io.read(tmp_path / "b.nc")
    np.testing.assert_array_equal(a["x"].values, b["x"].values)
    a.close()
    b.close()


def test_trace_help_states_the_pixel_convention(capsys):
    assert main(["trace", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "x = column + 0.5, y = row + 0.5" in text and "--geojson-crs" in text


def test_info_describes_a_vector_result(tif, tmp_path, capsys):
    path, x, y = tif
    out = tmp_path / "c.gpkg"
    assert main(["trace", str(path), "--seed", f"x={x},y={y}", "--out", str(out)]) == 0
    capsys.readouterr()
    rc = main(["info", str(out)])
    text = capsys.readouterr().out
    assert rc == 0, text
    assert "layer curve: LineString, 1 feature(s)" in text
    assert "EPSG:32618" in text and "n_points" in text and '"half_window"' in text
    assert main(["info", str(out), "--json"]) == 0
    import json

    d = json.loads(capsys.readouterr().out)
    assert d["layers"]["curve_vertices"]["geometry"] == "Point"


def test_out_geojson_is_wgs84_unless_the_raster_crs_is_asked(tif, tmp_path):
    pyogrio = pytest.importorskip("pyogrio")
    path, x, y = tif
    a, b = tmp_path / "a.geojson", tmp_path / "b.geojson"
    assert main(["trace", str(path), "--seed", f"x={x},y={y}", "--out", str(a), "-q"]) == 0
    assert main(["trace", str(path), "--seed", f"x={x},y={y}", "--out", str(b), "-q",
                 "--geojson-crs", "raster"]) == 0
    assert pyogrio.read_info(a)["crs"] == "EPSG:4326"
    assert pyogrio.read_info(b)["crs"] == "EPSG:32618"
