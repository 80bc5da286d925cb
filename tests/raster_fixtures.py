"""Small generated rasters for the free-direction tracer and GIS output tests."""

from __future__ import annotations

import numpy as np


def ring(h=160, w=160, radius=55.0, width=8.0, noise=0.05, seed=0, centre=None):
    """A bright ring road of ``width`` px on a darker noisy background; returns
    (image (h, w), centre (row, col), radius)."""
    rng = np.random.default_rng(seed)
    cr, cc = centre if centre is not None else (h / 2.0, w / 2.0)
    rr, cc_ = np.mgrid[0:h, 0:w]
    d = np.abs(np.hypot(rr - cr, cc_ - cc) - radius)
    img = 0.3 + 0.5 * np.clip(width / 2.0 + 0.5 - d, 0.0, 1.0) + noise * rng.standard_normal(
        (h, w))
    return img, (cr, cc), radius


def write_tif(path, data, *, crs="EPSG:32618", origin=(500000.0, 4000000.0), res=10.0,
              nodata=None, dtype="float32"):
    """Write (bands, h, w) or (h, w) ``data`` as a GeoTIFF (north-up, ``res`` m)."""
    import rasterio
    from affine import Affine

    arr = np.asarray(data)
    if arr.ndim == 2:
        arr = arr[None]
    kw = {"driver": "GTiff", "width": arr.shape[2], "height": arr.shape[1],
          "count": arr.shape[0], "dtype": dtype}
    if crs is not None:
        kw["crs"] = crs
        kw["transform"] = Affine(res, 0.0, origin[0], 0.0, -res, origin[1])
    if nodata is not None:
        kw["nodata"] = nodata
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", rasterio.errors.NotGeoreferencedWarning)
        with rasterio.open(path, "w", **kw) as dst:
            dst.write(arr.astype(dtype))
    return path
