"""The city / road / river scene generator of the raster benchmarks
(``benchmarks/datasets/city.py``): deterministic, its truth lies on what it drew, and its
GeoTIFF and truth vectors are georeferenced the way GIS readers see them."""

import numpy as np
import pytest

from benchmarks.datasets import city

SIZE = 160
PAVED = ("street", "avenue", "highway", "road", "ring")


@pytest.fixture(scope="module")
def scenes():
    return {k: city.make_scene(k, 5, size=SIZE) for k in city.KINDS}


def _samples(scene, line, offset):
    """Pixel values (4, n) at ``offset`` px to the left of the centreline, on visible
    ground (in the raster, valid, not under a tree / car and not in a shadow)."""
    t = np.gradient(line.rc, axis=0)
    t /= np.hypot(*t.T)[:, None]
    nrm = np.c_[-t[:, 1], t[:, 0]]
    out = []
    for sgn in (-1, 1):
        rc = np.round(line.rc + sgn * offset[:, None] * nrm).astype(int)
        h, w = scene.shape
        ok = (rc[:, 0] >= 0) & (rc[:, 0] < h) & (rc[:, 1] >= 0) & (rc[:, 1] < w)
        r, c = rc[ok].T
        keep = scene.valid[r, c] & ~scene.occluded[r, c] & ~scene.shadow[r, c]
        out.append(scene.image[:, r[keep], c[keep]].astype(float))
    return np.concatenate(out, axis=1)


def test_deterministic_from_the_seed():
    a = city.make_scene("rural", 3, size=128)
    b = city.make_scene("rural", 3, size=128)
    c = city.make_scene("rural", 4, size=128)
    assert np.array_equal(a.image, b.image)
    assert [ln.name for ln in a.lines] == [ln.name for ln in b.lines]
    for la, lb in zip(a.lines, b.lines):
        assert np.array_equal(la.rc, lb.rc) and np.array_equal(la.hw, lb.hw)
    assert not np.array_equal(a.image, c.image)


def _shifted(line, by):
    """The line moved sideways by ``by`` half-widths."""
    t = np.gradient(line.rc, axis=0)
    t /= np.hypot(*t.T)[:, None]
    nrm = np.c_[-t[:, 1], t[:, 0]]
    return city.Line(line.name, line.kind, line.rc + nrm * by * line.hw[:, None], line.hw)


NIR_DARK = ("street", "avenue", "highway", "ring", "river", "canal", "stream")


@pytest.mark.parametrize("kind", city.KINDS)
def test_truth_lies_on_the_drawn_feature(scenes, kind):
    """Along each line, the pixels near the centre are the feature's material and differ
    from those just outside its edges. Fresh asphalt and water are dark in the near
    infrared next to vegetation, soil and concrete: most centre pixels are darker there
    than the surroundings, and far fewer are once the truth is moved sideways by a width
    (a truth shifted, transposed or mis-scaled fails this)."""
    scene = scenes[kind]
    assert scene.image.dtype == np.uint8 and scene.image.shape == (4, SIZE, SIZE)
    checked = 0
    for ln in scene.lines:
        inner = _samples(scene, ln, 0.4 * ln.hw)
        outer = _samples(scene, ln, ln.hw + 4.0)
        if inner.shape[1] < 40 or outer.shape[1] < 40:
            continue
        lum_in = np.median(inner[:3].mean(0))
        if ln.kind in PAVED:
            assert 15 < lum_in < 130, (ln.name, lum_in)
        if ln.kind in ("river", "canal"):
            assert lum_in < 70, (ln.name, lum_in)
        diff = np.abs(np.median(inner[:3], axis=1) - np.median(outer[:3], axis=1)).max()
        assert diff > 8, (ln.name, diff)
        if ln.kind in NIR_DARK:
            thr = 0.75 * np.median(outer[3])

            def dark_share(line, thr=thr):
                v = _samples(scene, line, 0.4 * line.hw)[3]
                return np.mean(v < thr) if v.size >= 40 else 0.0
            true = dark_share(ln)
            moved = max(dark_share(_shifted(ln, 2.0)), dark_share(_shifted(ln, -2.0)))
            assert true >= 0.6 and true > moved + 0.25, (ln.name, true, moved)
        checked += 1
    assert checked >= 1


def test_widths_and_junctions(scenes):
    g = scenes["grid"]
    assert len(g.junctions) >= 1
    for ln in g.lines:
        assert np.all((ln.hw * 2 >= 10) & (ln.hw * 2 <= 40)), ln.name
        assert np.allclose(np.hypot(*np.diff(ln.rc, axis=0).T), city.STEP, atol=1e-6)
    # each junction lies on both of its lines
    for a, b, r, c in g.junctions:
        for name in (a, b):
            d = np.hypot(*(g.line(name).rc - [r, c]).T).min()
            assert d < 1.0
    widths = [2 * np.median(ln.hw) for s in scenes.values() for ln in s.lines]
    assert min(widths) < 10 and max(widths) > 25


def test_nodata_corner_is_zero_and_only_there():
    s = city.make_scene("river", 2, size=SIZE, nodata=True)
    assert (~s.valid).any() and s.valid.any()
    assert np.all(s.image[:, ~s.valid] == 0)
    assert np.all(s.image[:, s.valid] > 0)


def test_geotiff_and_truth_vectors(tmp_path, scenes):
    import pyogrio
    import rasterio
    import shapely
    from pyproj import CRS

    from horizon.io import open_geotiff

    scene = scenes["highway"]
    path = scene.write(tmp_path, "hw")
    with rasterio.open(path) as src:
        assert src.crs == rasterio.crs.CRS.from_string(scene.crs)
        assert src.crs.is_projected
        assert src.count == 4 and src.nodata == 0
        assert np.array_equal(src.read(), scene.image)
        # pixel (row, col) centre -> map, as the truth uses it
        x, y = src.transform @ (20 + 0.5, 10 + 0.5)
        assert np.allclose(scene.to_map(10, 20), (x, y))
    da = open_geotiff(path, band=[1, 2, 3])
    assert da.dims == ("band", "y", "x")
    assert np.allclose(da.x.values, scene.to_map(0, np.arange(SIZE))[0])
    assert np.allclose(da.y.values, scene.to_map(np.arange(SIZE), 0)[1])
    assert CRS.from_wkt(da.attrs["crs"]).to_epsg() == int(scene.crs.split(":")[1])
    truth = tmp_path / "hw_truth.gpkg"
    info = pyogrio.read_info(truth, layer="centrelines")
    assert info["features"] == len(scene.lines)
    assert CRS.from_user_input(info["crs"]).to_epsg() == int(scene.crs.split(":")[1])
    _, _, geom, fields = pyogrio.raw.read(truth, layer="centrelines")
    names = list(fields[0])
    ln = scene.line("highway")
    g = shapely.from_wkb(geom[names.index("highway")])
    xy = np.asarray(g.coords)
    r, c = scene.to_pixel(xy[:, 0], xy[:, 1])
    assert np.allclose(np.c_[r, c], ln.rc[::4][: len(r)], atol=1e-6)


def test_landsat_like_texture_is_used():
    """A texture array changes the ground (and only from the given array: no file read)."""
    rng = np.random.default_rng(0)
    tex = np.stack([np.kron(rng.uniform(20, 200, (20, 20)), np.ones((10, 10))) for _ in range(3)]).astype(np.float32)
    a = city.make_scene("rural", 1, size=128)
    b = city.make_scene("rural", 1, size=128, texture=tex)
    assert not np.array_equal(a.image, b.image)
    assert city.landsat_texture("/nonexistent/file.tif") is None
