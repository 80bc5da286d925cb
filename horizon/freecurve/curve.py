"""The result of the any-direction tracer: :class:`FreeCurve`."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import _names
from .._jsonsafe import json_safe
from ..params import TraceParams
from .feature import RasterFeature

#: what each stop reason of a free (any-direction) curve means (defined in _names)
STOP_MEANINGS = _names.FREE_STOP_MEANINGS


@dataclass
class FreeCurve:
    """A curve traced in any direction through a raster.

    Points are ordered from the backward end through the seed to the forward end,
    about one pixel apart.

    Attributes
    ----------
    row, col : ndarray of float, shape (M,)
        Sub-pixel position of each point (pixel indices; pixel centres at integers).
    x, y : ndarray of float, shape (M,)
        Map coordinates of each point in the raster's CRS (pixel units when the raster
        is not georeferenced: ``info["units"] == "pixels"``).
    similarity : ndarray of float, shape (M,)
        Cosine similarity of the window at the point with the previous one along the
        curve (Eq. 9), 1 at the seed.
    anchor_similarity : ndarray of float, shape (M,)
        Similarity with the (slowly updated) seed window.
    flags : ndarray of uint8, shape (M,)
        Bits as for :class:`horizon.Curve` (1 jump, 2 suspect, 4 bridged).
    branch : ndarray of int8, shape (M,)
        -1 backward end, 0 the seed, +1 forward end.
    segment : ndarray of int, shape (M,)
        Index of the segment that gives each point (-1 for the seed).
    seg_origin, seg_tangent, seg_normal : ndarray of shape (K, 2)
        Per segment: origin ``O`` and the unit frame ``(T, N)`` as (row, col).
    seg_coef : ndarray of shape (K, N + 1)
        ``p_k(s) = sum_n seg_coef[k, n] s**n`` (px): the segment is
        ``(row, col)(s) = O_k + s T_k + p_k(s) N_k`` for ``0 < s <= seg_length[k]``.
    seg_length : ndarray of int, shape (K,)
    stop_reason : dict
        ``{"forward": reason, "backward": reason}``, reasons as in
        :data:`STOP_MEANINGS`.
    seed : tuple of float
        (row, col) after snapping to the feature.
    feature : RasterFeature
        What was measured at the seed (kind, width, direction, band weights).
    params : TraceParams
    info : dict
    """

    row: np.ndarray
    col: np.ndarray
    x: np.ndarray
    y: np.ndarray
    similarity: np.ndarray
    anchor_similarity: np.ndarray
    flags: np.ndarray
    branch: np.ndarray
    segment: np.ndarray
    seg_origin: np.ndarray
    seg_tangent: np.ndarray
    seg_normal: np.ndarray
    seg_coef: np.ndarray
    seg_length: np.ndarray
    stop_reason: dict[str, str]
    seed: tuple[float, float]
    feature: RasterFeature
    params: TraceParams
    info: dict[str, Any] = field(default_factory=dict)
    crs_wkt: str | None = None
    spatial_ref: Any = None
    source_attrs: dict[str, Any] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.row.size)

    @property
    def length(self) -> float:
        """Length of the polyline in pixels."""
        return float(np.hypot(np.diff(self.row), np.diff(self.col)).sum())

    @property
    def tangent(self) -> np.ndarray:
        """Unit tangent (d_row, d_col) at each point from the segment polynomials,
        shape (M, 2), oriented from the backward to the forward end."""
        out = np.full((self.row.size, 2), np.nan)
        ok = self.segment >= 0
        if not ok.any():
            return out
        k = self.segment[ok]
        T, Nn = self.seg_tangent[k], self.seg_normal[k]
        O = self.seg_origin[k]
        s = ((self.row[ok] - O[:, 0]) * T[:, 0] + (self.col[ok] - O[:, 1]) * T[:, 1])
        c = self.seg_coef[k]
        d1 = np.zeros_like(s)
        for n in range(1, c.shape[1]):
            d1 += n * c[:, n] * s ** (n - 1)
        v = T + d1[:, None] * Nn
        v /= np.linalg.norm(v, axis=1, keepdims=True)
        v[self.branch[ok] < 0] *= -1.0
        out[ok] = v
        return out

    def evaluate(self, k: int, s) -> np.ndarray:
        """Points (row, col) of segment ``k`` at local parameters ``s`` (px), (n, 2).

        Parameters
        ----------
        k : int
            Segment index.
        s : float or array_like, shape (n,)
            Local arc parameters along the segment (px).

        Returns
        -------
        ndarray, shape (n, 2)
            Points ``(row, col)`` (px).
        """
        s = np.atleast_1d(np.asarray(s, dtype=float))
        c = self.seg_coef[k]
        p = np.zeros_like(s)
        for n in range(c.size):
            p += c[n] * s ** n
        return self.seg_origin[k] + s[:, None] * self.seg_tangent[k] + p[:, None] * \
            self.seg_normal[k]

    def to_dataset(self):
        """The curve as an :class:`xarray.Dataset`.

        Dims ``point`` (M), ``segment`` (K), ``power`` (N + 1), ``frame`` (2: row,
        col). Coordinates ``x``, ``y`` (map, over point) with the raster's CF
        ``spatial_ref`` grid mapping (``crs_wkt``, ``epsg_code``, CF projection
        parameters); data variables ``row``, ``col``, ``similarity``,
        ``anchor_similarity``, ``flags`` (CF ``flag_masks``), ``branch``,
        ``segment_index``, the segment frames and coefficients. Attrs: ``kind =
        "free_curve"``, stop reasons, parameters, the measured feature (``scale``),
        ``units``, ``georeferenced``.

        Returns
        -------
        xarray.Dataset
            As above; :func:`horizon.io.write` stores it as NetCDF / Zarr.
        """
        import xarray as xr

        from ..io.geotiff import cf_grid_mapping
        from ..result import _provenance_attrs

        units = self.info.get("units", "pixels")
        coords: dict[str, Any] = {
            "x": ("point", self.x, {"long_name": "x of the traced curve", "units": units,
                                    "axis": "X"}),
            "y": ("point", self.y, {"long_name": "y of the traced curve", "units": units,
                                    "axis": "Y"}),
        }
        tan = self.tangent
        data_vars = {
            "row": ("point", self.row, {"long_name": "row index (pixel centres at "
                                        "integers)", "units": "pixel"}),
            "col": ("point", self.col, {"long_name": "column index", "units": "pixel"}),
            "similarity": ("point", self.similarity,
                           {"long_name": "cosine similarity to the previous window"}),
            "anchor_similarity": ("point", self.anchor_similarity,
                                  {"long_name": "cosine similarity to the seed window"}),
            "flags": ("point", self.flags.astype(_names.FLAG_DTYPE), _names.flag_attrs()),
            "branch": ("point", self.branch.astype(np.int8),
                       {"long_name": "-1 backward end, 0 seed, 1 forward end"}),
            "segment_index": ("point", self.segment.astype(np.int64)),
            "tangent_row": ("point", tan[:, 0]),
            "tangent_col": ("point", tan[:, 1]),
            "segment_origin": (("segment", "frame"), self.seg_origin),
            "segment_tangent": (("segment", "frame"), self.seg_tangent),
            "segment_normal": (("segment", "frame"), self.seg_normal),
            "coefficients": (("segment", "power"), self.seg_coef),
            "segment_length": ("segment", self.seg_length.astype(np.int64)),
        }
        attrs = {
            "title": "horizon curve (any direction)",
            "kind": "free_curve",
            "mode": "free",
            "seed_index": json.dumps([float(v) for v in self.seed]),
            "seed_xy": json.dumps([float(v) for v in self.info.get("seed_xy", [])]),
            "stop_reason": json.dumps(self.stop_reason),
            "stop_meanings": json.dumps({k: STOP_MEANINGS[k] for k in
                                         set(self.stop_reason.values()) if k in
                                         STOP_MEANINGS}),
            "params": self.params.to_json(),
            "scale": json.dumps(self.feature.to_dict()),
            "info": json.dumps(json_safe(self.info)),
            "units": units,
            "georeferenced": int(bool(self.info.get("georeferenced", False))),
            "coefficients_convention": "(row, col)(s) = segment_origin[k] + s * "
            "segment_tangent[k] + (sum_n coefficients[k, n] s**n) * segment_normal[k], "
            "0 < s <= segment_length[k], pixels",
        }
        if not self.info.get("georeferenced", False):
            attrs["crs_note"] = ("the raster is not georeferenced: x and y are in pixel "
                                 "units")
        attrs.update(_provenance_attrs("horizon.trace_curve", self.source_attrs))
        ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
        ds = ds.assign_coords(frame=("frame", ["row", "col"]))
        if self.spatial_ref is not None or self.crs_wkt:
            sattrs = dict(self.spatial_ref.attrs) if self.spatial_ref is not None else {}
            if self.crs_wkt:
                for k, v in cf_grid_mapping(self.crs_wkt).items():
                    sattrs.setdefault(k, v)
                sattrs["crs_wkt"] = self.crs_wkt
            ds = ds.assign_coords(spatial_ref=xr.Variable((), np.int64(0), sattrs))
            for v in ("x", "y"):
                ds[v].attrs["grid_mapping"] = "spatial_ref"
            ds.attrs["grid_mapping"] = "spatial_ref"
        return ds
