"""Result objects of the tracer: :class:`Curve` (2-D) and :class:`Track` (X-Y-T).

Both keep the parametric curve itself (per-segment polynomial coefficients and knots)
next to the sampled points, and convert to an :class:`xarray.Dataset` carrying the
coordinates the user knows (inline/crossline/ms, map x/y) and provenance in attrs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import _names
from ._jsonsafe import json_safe
from ._names import FLAG_BRIDGED, FLAG_JUMP, FLAG_SUSPECT

__all__ = ["FLAG_BRIDGED", "FLAG_JUMP", "FLAG_SUSPECT", "Curve", "Track"]


def _poly_eval(coef: np.ndarray, x: np.ndarray, deriv: int = 0) -> np.ndarray:
    """Evaluate ``sum_n coef[..., n] x**n`` (or its derivative) row by row."""
    n = coef.shape[-1]
    out = np.zeros_like(x, dtype=float)
    for k in range(deriv, n):
        fac = 1.0
        for d in range(deriv):
            fac *= k - d
        out += fac * coef[..., k] * x ** (k - deriv)
    return out


def _stop_meanings(stop_reason: dict) -> dict:
    """What the stop reasons of a result mean (``attrs["stop_reason_meanings"]``)."""
    from ._names import STOP_MEANINGS

    return {r: STOP_MEANINGS.get(r, "") for r in sorted(set(stop_reason.values()))}


@dataclass
class _Axes:
    """How index positions map to the user's coordinates (from a DataArray or none)."""

    along_dim: str = "along"
    across_dim: str = "across"
    along_coord: np.ndarray | None = None
    across_coord: np.ndarray | None = None
    along_aux: dict[str, np.ndarray] = field(default_factory=dict)  # coords over along dim
    scalar_coords: dict[str, Any] = field(default_factory=dict)
    spatial_ref: Any = None  # xarray.DataArray of the CF grid mapping, if any
    attrs: dict[str, Any] = field(default_factory=dict)
    along_units: str = _names.UNITS_INDEX  # units of the along / across coordinates
    across_units: str = _names.UNITS_INDEX

    def along_values(self, idx: np.ndarray) -> np.ndarray:
        if self.along_coord is None:
            return np.asarray(idx)
        return self.along_coord[np.asarray(idx, dtype=int)]

    def across_values(self, pos: np.ndarray) -> np.ndarray:
        if self.across_coord is None:
            return np.asarray(pos, dtype=float)
        c = np.asarray(self.across_coord, dtype=float)
        return np.interp(pos, np.arange(c.size), c, left=np.nan, right=np.nan)

    def across_step(self) -> float:
        if self.across_coord is None or len(self.across_coord) < 2:
            return 1.0
        return float(np.median(np.diff(np.asarray(self.across_coord, dtype=float))))

    def along_step(self) -> float:
        if self.along_coord is None or len(self.along_coord) < 2:
            return 1.0
        return float(np.median(np.diff(np.asarray(self.along_coord, dtype=float))))


@dataclass
class Curve:
    """A curve traced through a 2-D array: ``across = y(along)``, piecewise polynomial.

    Attributes
    ----------
    along : ndarray of int, shape (M,)
        Index along the tracing axis of each traced point, increasing.
    across : ndarray of float, shape (M,)
        Sub-sample index across the tracing axis of each point.
    similarity : ndarray of float, shape (M,)
        Cosine similarity between the window at this point and the window at the
        previous point in the tracing direction (the paper's Eq. 9 term), in [-1, 1];
        1 at the seed.
    anchor_similarity : ndarray of float, shape (M,)
        Cosine similarity of the window with the reference (seed) window.
    flags : ndarray of uint8, shape (M,)
        Bit field: :data:`FLAG_JUMP` (a discontinuity was inserted before this point),
        :data:`FLAG_SUSPECT` (sudden similarity drop: suspected cycle skip or fault).
    knots : ndarray of int, shape (K,)
        Origin of each segment's polynomial (the segment end nearest the seed), along
        index.
    ends : ndarray of int, shape (K,)
        The other end of each segment (along index).
    coefficients : ndarray of float, shape (K, N + 1)
        ``y_k(t) = sum_n coefficients[k, n] * (t - knots[k])**n`` in index units, valid
        for ``t`` between ``knots[k]`` and ``ends[k]`` (the knot itself excluded when
        ``jumps[k]``).
    jumps : ndarray of bool, shape (K,)
        Whether the segment starts with a discontinuity (a fault jump).
    segment : ndarray of int, shape (M,)
        Index of the segment whose polynomial gives each point (-1: none).
    tangent : ndarray of float, shape (M,)
        ``dy/dt`` at each point, from the coefficients, in samples per sample.
    curvature : ndarray of float, shape (M,)
        Signed curvature ``y'' / (1 + y'**2)**1.5`` at each point, in 1/sample.
    stop_reason : dict
        ``{"forward": reason, "backward": reason}``; reasons are "threshold", "edge"
        (left the array across the axis), "end" (reached the end of the array along
        it), "invalid" (masked or NaN data), "max_length", "diverged", or "not traced".
    seed : tuple of float
        The seed as (along index, across index) after snapping to the event.
    params : TraceParams
        The parameters used.
    info : dict
        Run information: similarity mode, amplitude scale, timing, iterations.
    history : dict or None
        With ``params.record``: per-segment objective per iteration
        (``"loss"`` (K, E)) and candidate coefficients (``"coef"`` (K, S, N+1)).
    """

    along: np.ndarray
    across: np.ndarray
    similarity: np.ndarray
    anchor_similarity: np.ndarray
    flags: np.ndarray
    knots: np.ndarray
    ends: np.ndarray
    coefficients: np.ndarray
    jumps: np.ndarray
    segment: np.ndarray
    stop_reason: dict[str, str]
    seed: tuple[float, float]
    params: Any
    info: dict[str, Any] = field(default_factory=dict)
    history: dict[str, np.ndarray] | None = None
    _axes: _Axes = field(default_factory=_Axes, repr=False)
    #: Fault crossings decided by consensus (:class:`horizon.faults.Jump`), in order.
    fault_jumps: list = field(default_factory=list)
    #: Per-point confidence in [0, 1] (with ``fault_consensus``; see
    #: :func:`horizon.faults.path_confidence`), else None.
    confidence: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.along.size)

    # -- the parametric curve -------------------------------------------------------
    def evaluate(self, t: np.ndarray | float, deriv: int = 0) -> np.ndarray:
        """Evaluate the piecewise polynomial (or its ``deriv``-th derivative) at ``t``.

        ``t`` is in along-index units (fractional allowed); NaN outside the curve.

        Parameters
        ----------
        t : float or ndarray, any shape
            Along positions (index units).
        deriv : int, default 0
            Derivative order (0: the position itself).

        Returns
        -------
        ndarray, shape of ``t`` (at least 1-D)
            Across position (samples) or its derivative (samples per trace**deriv).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        out = np.full(t.shape, np.nan)
        lo = np.minimum(self.knots, self.ends)
        hi = np.maximum(self.knots, self.ends)
        for k in range(self.knots.size):
            sel = (t >= lo[k]) & (t <= hi[k]) & np.isnan(out)
            if self.jumps[k]:
                sel &= t != self.knots[k]
            if np.any(sel):
                out[sel] = _poly_eval(self.coefficients[k], t[sel] - self.knots[k], deriv)
        return out

    @property
    def tangent(self) -> np.ndarray:
        """dy/dt at each traced point (samples per sample), from the coefficients."""
        return self._eval_points(1)

    @property
    def curvature(self) -> np.ndarray:
        """Signed curvature y'' / (1 + y'^2)^1.5 at each point (1/sample)."""
        d1 = self._eval_points(1)
        d2 = self._eval_points(2)
        return d2 / (1.0 + d1 * d1) ** 1.5

    def _eval_points(self, deriv: int) -> np.ndarray:
        out = np.full(self.along.size, np.nan)
        ok = self.segment >= 0
        if np.any(ok):
            seg = self.segment[ok]
            out[ok] = _poly_eval(
                self.coefficients[seg], self.along[ok] - self.knots[seg], deriv
            )
        return out

    # -- coordinates ----------------------------------------------------------------
    @property
    def along_coords(self) -> np.ndarray:
        """Along positions in the input's coordinates (e.g. crossline numbers)."""
        return self._axes.along_values(self.along)

    @property
    def across_coords(self) -> np.ndarray:
        """Across positions in the input's coordinates (e.g. two-way time in ms)."""
        return self._axes.across_values(self.across)

    def to_dataset(self):
        """The curve as an :class:`xarray.Dataset`.

        Dims ``point`` (M) and ``segment`` (K), ``power`` (N + 1). The along coordinate
        is named after the input's along dimension (e.g. ``xline``) and the across
        position after its across dimension (e.g. ``twt``, in its units), both over
        ``point``; coordinates that lived on the along dimension (``cdp_x``,
        ``cdp_y``) and scalar coordinates (``iline``) are carried; a ``spatial_ref``
        grid mapping is carried for rasters. Index positions, similarities, flags,
        tangent (index units), curvature and the polynomial are data variables;
        parameters, seed and stop reasons are in attrs (JSON strings where needed).

        Returns
        -------
        xarray.Dataset
            As above; :func:`horizon.io.write` stores it as NetCDF / Zarr.
        """
        import xarray as xr

        ax = self._axes
        a_dim, c_dim = ax.along_dim, ax.across_dim
        coords: dict[str, Any] = {
            a_dim: ("point", self.along_coords),
        }
        for name, values in ax.along_aux.items():
            coords[name] = ("point", np.asarray(values)[self.along])
        for name, value in ax.scalar_coords.items():
            coords[name] = value
        data_vars = {
            c_dim: ("point", self.across_coords),
            "along_index": ("point", self.along.astype(np.int64)),
            "across_index": ("point", self.across.astype(float)),
            "similarity": ("point", self.similarity.astype(float)),
            "anchor_similarity": ("point", self.anchor_similarity.astype(float)),
            "flags": ("point", self.flags.astype(_names.FLAG_DTYPE)),
            "tangent": ("point", self.tangent),
            "curvature": ("point", self.curvature),
            "segment_index": ("point", self.segment.astype(np.int64)),
            "knot": ("segment", self.knots.astype(np.int64)),
            "segment_end": ("segment", self.ends.astype(np.int64)),
            "coefficients": (("segment", "power"), self.coefficients),
            "jump": ("segment", self.jumps.astype(np.uint8)),
        }
        attrs = {
            "title": "horizon curve",
            "kind": "curve",
            "Conventions": _names.CONVENTIONS,
            "along_dim": a_dim,
            "across_dim": c_dim,
            "seed_index": json.dumps([float(v) for v in self.seed]),
            "stop_reason": json.dumps(self.stop_reason),
            "stop_reason_meanings": json.dumps(_stop_meanings(self.stop_reason)),
            "params": self.params.to_json(),
            "info": json.dumps(json_safe(self.info)),
            "coefficients_convention": "y(t) = sum_n coefficients[k, n] * (t - knot[k])**n "
            "in index units of the input (along index t, across index y)",
        }
        attrs.update(_provenance_attrs("horizon.trace_curve", ax.attrs))
        # fault crossings decided by consensus: per point (at the first point past each
        # zone) and as records in attrs
        fj = self.fault_jumps
        jt = np.zeros(self.along.size)
        jc = np.full(self.along.size, np.nan)
        for j in fj:
            k = np.flatnonzero(self.along == j.zone[1])
            if k.size:
                jt[k[0]] = j.throw
                jc[k[0]] = j.margin
        if self.confidence is not None:
            data_vars["confidence"] = ("point", np.asarray(self.confidence, float))
        data_vars["jump_throw"] = ("point", jt)
        data_vars["jump_confidence"] = ("point", jc)
        attrs["fault_jumps"] = json.dumps(json_safe([
            {"position": float(j.position), "zone": [int(j.zone[0]), int(j.zone[1])],
             "throw": float(j.throw), "confidence": float(j.margin), "split": bool(j.split),
             "candidate_throws": [float(c) for c in j.candidates],
             "retraced": bool(j.retraced)} for j in fj]))
        ds = xr.Dataset(data_vars, coords=coords, attrs=attrs)
        ds["jump_throw"].attrs.update(
            long_name="throw of the fault crossed just before this point (0: none), against "
                      "the near side's trend", units="across samples")
        ds["jump_confidence"].attrs["long_name"] = (
            "margin of the best consensus throw over the next best (mean correlation)")
        ds[c_dim].attrs.update(long_name=f"{c_dim} of the traced curve", units=ax.across_units)
        ds[a_dim].attrs["units"] = ax.along_units
        if ax.spatial_ref is not None:
            ds = ds.assign_coords(spatial_ref=ax.spatial_ref)
            ds[c_dim].attrs["grid_mapping"] = "spatial_ref"
        ds["similarity"].attrs["long_name"] = "cosine similarity to the previous window"
        ds["anchor_similarity"].attrs["long_name"] = "cosine similarity to the reference window"
        ds["tangent"].attrs["units"] = "across samples per along sample"
        ds["curvature"].attrs["units"] = "1/sample"
        ds["flags"].attrs.update(_names.flag_attrs())
        for name in ("along_index", "across_index", "segment_index", "knot", "segment_end"):
            ds[name].attrs["units"] = "samples" if name != "segment_index" else "1"
        ds["coefficients"].attrs["units"] = "samples per sample**power"
        _fill_units(ds)
        return ds


@dataclass
class Track:
    """A track through an image stack: ``(y(t), x(t))``, piecewise polynomial in t.

    Attributes
    ----------
    t : ndarray of int, shape (M,)
        Frame index of each point, increasing.
    y, x : ndarray of float, shape (M,)
        Sub-pixel row and column of the track in each frame.
    similarity : ndarray of float, shape (M,)
        Cosine similarity of the patch to the previous frame's patch; 1 at the seed.
    anchor_similarity : ndarray of float, shape (M,)
        Cosine similarity of the patch to the reference (seed) patch.
    flags : ndarray of uint8, shape (M,)
        :data:`FLAG_SUSPECT` where the similarity dropped suddenly.
    knots, ends : ndarray of int, shape (K,)
        Segment origins and ends (frame index).
    coef_y, coef_x : ndarray of float, shape (K, N + 1)
        ``y_k(t) = sum_n coef_y[k, n] * (t - knots[k])**n`` (pixels), same for x.
    segment : ndarray of int, shape (M,)
        Segment of each point.
    stop_reason : dict
        As for :class:`Curve`.
    seed : tuple of float
        (t, y, x) after snapping.
    params : TraceParams
    info : dict
    history : dict or None
    """

    t: np.ndarray
    y: np.ndarray
    x: np.ndarray
    similarity: np.ndarray
    anchor_similarity: np.ndarray
    flags: np.ndarray
    knots: np.ndarray
    ends: np.ndarray
    coef_y: np.ndarray
    coef_x: np.ndarray
    segment: np.ndarray
    stop_reason: dict[str, str]
    seed: tuple[float, float, float]
    params: Any
    info: dict[str, Any] = field(default_factory=dict)
    history: dict[str, np.ndarray] | None = None
    _coords: dict[str, Any] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return int(self.t.size)

    def _eval_points(self, coef: np.ndarray, deriv: int) -> np.ndarray:
        out = np.full(self.t.size, np.nan)
        ok = self.segment >= 0
        if np.any(ok):
            seg = self.segment[ok]
            out[ok] = _poly_eval(coef[seg], self.t[ok] - self.knots[seg], deriv)
        return out

    @property
    def velocity(self) -> np.ndarray:
        """(dy/dt, dx/dt) per point, shape (M, 2), pixels per frame, from coefficients."""
        return np.stack([self._eval_points(self.coef_y, 1), self._eval_points(self.coef_x, 1)], 1)

    @property
    def positions(self) -> np.ndarray:
        """(y, x) per point, shape (M, 2)."""
        return np.stack([self.y, self.x], axis=1)

    def to_dataset(self):
        """The track as an :class:`xarray.Dataset` (dims ``point``, ``segment``, ``power``).

        ``t``, ``y``, ``x`` in the stack's coordinates when it was a DataArray
        (else index units), plus the index positions, similarities, velocity and the
        polynomial coefficients; parameters and provenance in attrs.

        Returns
        -------
        xarray.Dataset
            As above; :func:`horizon.io.write` stores it as NetCDF / Zarr.
        """
        import xarray as xr

        c = self._coords
        names = c.get("dims", ("t", "y", "x"))
        tc = c.get("t")
        yc = c.get("y")
        xc = c.get("x")

        def conv(coord, pos):
            if coord is None:
                return np.asarray(pos, dtype=float)
            coord = np.asarray(coord, dtype=float)
            return np.interp(pos, np.arange(coord.size), coord)

        vel = self.velocity
        ds = xr.Dataset(
            {
                names[1]: ("point", conv(yc, self.y)),
                names[2]: ("point", conv(xc, self.x)),
                "t_index": ("point", self.t.astype(np.int64)),
                "y_index": ("point", self.y),
                "x_index": ("point", self.x),
                "similarity": ("point", self.similarity),
                "anchor_similarity": ("point", self.anchor_similarity),
                "flags": ("point", self.flags.astype(_names.FLAG_DTYPE)),
                "velocity_y": ("point", vel[:, 0]),
                "velocity_x": ("point", vel[:, 1]),
                "knot": ("segment", self.knots.astype(np.int64)),
                "segment_end": ("segment", self.ends.astype(np.int64)),
                "coef_y": (("segment", "power"), self.coef_y),
                "coef_x": (("segment", "power"), self.coef_x),
            },
            coords={names[0]: ("point", conv(tc, self.t) if tc is not None else self.t)},
            attrs={
                "title": "horizon track",
                "kind": "track",
                "Conventions": _names.CONVENTIONS,
                "seed_index": json.dumps([float(v) for v in self.seed]),
                "stop_reason": json.dumps(self.stop_reason),
                "stop_reason_meanings": json.dumps(_stop_meanings(self.stop_reason)),
                "params": self.params.to_json(),
                "info": json.dumps(json_safe(self.info)),
            },
        )
        ds.attrs.update(_provenance_attrs("horizon.trace_track", c.get("attrs", {})))
        units = c.get("units", {})
        for name in names:
            ds[name].attrs.setdefault("units", units.get(name, _names.UNITS_INDEX))
        for name in ("t_index", "y_index", "x_index", "knot", "segment_end"):
            ds[name].attrs["units"] = "frames" if name in ("t_index", "knot", "segment_end") \
                else "px"
        for name in ("velocity_y", "velocity_x"):
            ds[name].attrs["units"] = "px per frame"
        for name in ("coef_y", "coef_x"):
            ds[name].attrs["units"] = "px per frame**power"
        ds["flags"].attrs.update(_names.flag_attrs())
        _fill_units(ds)
        return ds


def _fill_units(ds) -> None:
    """CF: every variable has ``units``; what is left is dimensionless (cosines, counts)."""
    for name in list(ds.data_vars) + list(ds.coords):
        if name != _names.SPATIAL_REF:
            ds[name].attrs.setdefault("units", _names.UNITS_INDEX)


def _provenance_attrs(function: str, source_attrs: dict[str, Any]) -> dict[str, Any]:
    """Provenance of a result (:func:`horizon._provenance.provenance`), with the input's
    path when its attrs name one."""
    from ._provenance import provenance

    items: dict[str, Any] = {"function": function}
    for key in (_names.SOURCE, "source_path", "path"):
        if key in source_attrs:
            items["source"] = str(source_attrs[key])
            break
    return provenance(**items)
