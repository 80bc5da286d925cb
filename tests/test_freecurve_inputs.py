"""The raster tracer's input checks: seeds in map coordinates to the pixel, seeds too
near the edge for the window, and one pixel-unit convention."""

from __future__ import annotations

import numpy as np
import pytest

from horizon.errors import SeedError
from horizon.freecurve import trace_free
from tests.raster_fixtures import ring, write_tif


def _utm_raster(tmp_path):
    """A 160 x 160 px, 0.25 m raster at a UTM northing of 5.6e6 m, no data in a corner."""
    from horizon.io import open_geotiff

    img, _, _ = ring()
    img[:10, :10] = -9999.0
    path = write_tif(tmp_path / "utm.tif", img, crs="EPSG:32637",
                     origin=(303000.0, 5601256.0), res=0.25, nodata=-9999.0)
    return open_geotiff(path)


def test_seed_errors_print_map_coordinates_to_the_pixel(tmp_path):
    da = _utm_raster(tmp_path)
    with pytest.raises(SeedError) as exc:
        trace_free(da, {"x": 303001.25, "y": 5601255.75})
    assert "seed x=303001.25, y=5601255.75 lies on nodata" in str(exc.value)
    with pytest.raises(SeedError) as exc:
        trace_free(da, {"x": 303712.4, "y": 5601236.8})
    msg = str(exc.value)
    assert "seed x=303712.4, y=5601236.8 is outside the raster" in msg
    # the extent is the outer pixel edges (the seeds accepted), to the metre and below
    assert "x runs from 303000 to 303040, y from 5601216 to 5601256" in msg
    assert "e+" not in msg
    with pytest.raises(SeedError, match=r"\(x=303001.5, y=5601255.75\)"):
        trace_free(da, {"row": 0.5, "col": 5.5})


def test_a_seed_too_near_the_edge_for_the_window_is_a_one_line_error():
    rng = np.random.default_rng(1)
    img = 0.3 + 0.05 * rng.standard_normal((120, 160))
    img[2:7] += 0.5  # a bright road 5 px wide along the top edge
    with pytest.raises(SeedError) as exc:
        trace_free(img, {"row": 4.0, "col": 80.0})
    msg = str(exc.value)
    assert "from the raster's edge" in msg and "half_window=" in msg and "--scale" in msg
    assert "\n" not in msg
    # the same road farther in is traced edge to edge
    img2 = 0.3 + 0.05 * rng.standard_normal((120, 160))
    img2[40:45] += 0.5
    c = trace_free(img2, {"row": 42.0, "col": 80.0})
    assert len(c) > 100


def test_pixel_units_are_rasterios_identity_transform_for_arrays_and_files(tmp_path):
    from horizon.io import open_geotiff

    img, (_cr, cc), rad = ring()
    r, c = 100.0, cc + rad
    # x = column + 0.5, y = row + 0.5 (pixel centres at half-integers), as open_geotiff
    # gives a file without georeferencing
    by_xy = trace_free(img, {"x": c + 0.5, "y": r + 0.5})
    by_rc = trace_free(img, {"row": r, "col": c})
    np.testing.assert_array_equal(by_xy.row, by_rc.row)
    np.testing.assert_allclose(by_rc.x, by_rc.col + 0.5)
    np.testing.assert_allclose(by_rc.y, by_rc.row + 0.5)
    da = open_geotiff(write_tif(tmp_path / "plain.tif", img, crs=None))
    from_file = trace_free(da, {"x": c + 0.5, "y": r + 0.5})
    np.testing.assert_allclose(from_file.x, by_xy.x)
    np.testing.assert_allclose(from_file.y, by_xy.y)
