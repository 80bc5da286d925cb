"""Result objects of the tracer: :class:`Curve` (2-D), :class:`Track` (X-Y-T) and
:class:`Surface` (3-D, from :func:`horizon.trace_surface`).

Curve and Track keep the parametric curve itself (per-segment polynomial coefficients and knots)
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
from .params import TraceParams

__all__ = ["FLAG_BRIDGED", "FLAG_JUMP", "FLAG_SUSPECT", "Curve", "Surface", "Track"]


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
    #: Per-point confidence in [0, 1] (with ``fault_consensus``): the calibrated
    #: probability that the point is within 1 sample of the event
    #: (:mod:`horizon.calibration`, from the tall-window match of
    #: :func:`horizon.faults.path_confidence`, the seed-window match, the jumps and
    #: steps passed from the seed); below its threshold the point is flagged doubt.
    #: None without ``fault_consensus``.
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


@dataclass
class Surface:
    """A traced horizon surface ``z(iline, xline)``.

    Attributes
    ----------
    sample_index : ndarray of shape (n_il, n_xl)
        Sub-sample position of the horizon (index units along the vertical axis), NaN
        where not traced.
    similarity : ndarray of shape (n_il, n_xl)
        Tracer quality at each point: mean of the cosine to the previous window and the
        cosine to the (slowly updated) reference window, in [-1, 1]; NaN where not traced.
    confidence : ndarray of shape (n_il, n_xl)
        In [0, 1]: the calibrated probability that the point is within 1 sample of the
        event (:mod:`horizon.calibration`; from the similarity, the agreement of the two
        tracing orders, steps, flags and the doubt rule), below its threshold flagged
        doubt; 0 where not traced.
    flags : ndarray of uint8 of shape (n_il, n_xl)
        Bit field, see :data:`horizon.surface.FLAG_MEANINGS`.
    amplitude : ndarray of shape (n_il, n_xl)
        Amplitude of the input volume at the horizon (cubic interpolation).
    dip_iline, dip_xline : ndarray of shape (n_il, n_xl)
        Dip along the iline / xline axis in vertical units per trace.
    period : float
        Dominant period in samples.
    seed_index : tuple of (int, int, float)
        The seed after snapping to the event, in index units.
    params : TraceParams
    event : str
    info : dict
        Timings, counts, per-order surfaces (``"orders"``), stop statistics;
        ``"polarity_doubt"`` and ``"polarity"`` (with ``event="auto"``: the seed's value,
        the stack's, its strength in noise deviations and why the choice is in doubt,
        :func:`horizon.tracing.seeds.volume_polarity_doubt`; every point is then flagged
        doubt).
    backbone : ndarray of bool of shape (n_il, n_xl)
        The backbone points (the seed's inline and/or crossline, per ``order``).
    untraced_reason : ndarray of uint8 of shape (n_il, n_xl), optional
        Why a point has no value: 0 traced, 1 invalid (dead / masked) trace, 2 outside
        the region of interest, 3 stopped (every march stopped before it), 4 unreachable
        (cut off from the seed by invalid traces); ``horizon._names.REASON_*``.
    """

    sample_index: np.ndarray
    similarity: np.ndarray
    confidence: np.ndarray
    flags: np.ndarray
    amplitude: np.ndarray
    dip_iline: np.ndarray
    dip_xline: np.ndarray
    period: float
    seed_index: tuple
    params: TraceParams
    event: str
    info: dict = field(default_factory=dict)
    backbone: np.ndarray | None = None
    _geom: dict = field(default_factory=dict, repr=False)
    #: ndarray of uint8 (n_il, n_xl) or None: why a point has no value, 0 where it has
    #: (codes and meanings in horizon._names: REASON_*)
    untraced_reason: np.ndarray | None = None

    @property
    def coverage(self) -> float:
        """Fraction of the volume's traces with a horizon value."""
        return float(np.isfinite(self.sample_index).mean())

    @property
    def vertical(self) -> np.ndarray:
        """The horizon in the volume's vertical units (e.g. ms), NaN where not traced."""
        return _index_to_coord(self._geom.get("vcoord"), self.sample_index)

    def to_dataset(self):
        """The surface as an :class:`xarray.Dataset` over ``(iline, xline)``.

        Data variables: the vertical position (named after the volume's vertical
        dimension, ``twt`` / ``depth``, or ``samples`` for a plain array), ``sample_index``,
        ``amplitude``, ``similarity``, ``confidence``, ``dip_iline``, ``dip_xline``,
        ``flags``. Coordinates ``iline``, ``xline`` (and ``cdp_x``, ``cdp_y`` when the
        volume has them). Attrs: params (JSON), seed, event, period, flag meanings and
        provenance.

        Returns
        -------
        xarray.Dataset
            As above, every variable ``(iline, xline)``; :func:`horizon.io.write` stores it.
        """
        import xarray as xr

        g = self._geom
        vdim = g.get("vdim", _names.SAMPLES)
        vunits = g.get("vunits", "samples")
        dims = (_names.ILINE, _names.XLINE)
        coords: dict[str, Any] = {
            _names.ILINE: np.asarray(g.get("il", np.arange(self.sample_index.shape[0]))),
            _names.XLINE: np.asarray(g.get("xl", np.arange(self.sample_index.shape[1]))),
        }
        for name, values in g.get("aux", {}).items():
            coords[name] = (dims, np.asarray(values))
        vert = self.vertical
        dvars = {
            vdim: (dims, vert),
            "sample_index": (dims, self.sample_index),
            "amplitude": (dims, self.amplitude),
            "similarity": (dims, self.similarity),
            "confidence": (dims, self.confidence),
            "dip_iline": (dims, self.dip_iline),
            "dip_xline": (dims, self.dip_xline),
            "flags": (dims, self.flags.astype(_names.FLAG_DTYPE)),
        }
        if self.backbone is not None:
            dvars["backbone"] = (dims, self.backbone.astype(np.uint8))
        if self.untraced_reason is not None:
            dvars[_names.UNTRACED_REASON] = (dims, self.untraced_reason.astype(np.uint8))
        seed_idx = [float(v) for v in self.seed_index]
        seed_coord = {
            _names.ILINE: float(coords[_names.ILINE][int(seed_idx[0])]),
            _names.XLINE: float(coords[_names.XLINE][int(seed_idx[1])]),
            vdim: float(_index_to_coord(g.get("vcoord"), np.array([seed_idx[2]]))[0]),
        }
        period_units = self.period * g.get("vstep", 1.0)
        attrs: dict[str, Any] = {
            "title": "horizon surface",
            "kind": "surface",
            "event": self.event,
            "params": self.params.to_json(),
            "seed": json.dumps(seed_coord),
            "seed_index": json.dumps(seed_idx),
            "period_samples": float(self.period),
            "period": float(period_units),
            "period_units": vunits,
            "vertical_dim": vdim,
            "Conventions": _names.CONVENTIONS,
            "method": "backbone + perpendicular sections in both orders, merged, holes "
                      "filled from neighbours",
            "info": json.dumps(json_safe({k: v for k, v in self.info.items()
                                           if k != "orders"})),
        }
        prov = _provenance(self, g, seed_coord)
        attrs.update(prov)
        ds = xr.Dataset(dvars, coords=coords, attrs=attrs)
        ds[vdim].attrs.update(long_name=f"horizon {vdim}", units=vunits)
        ds["sample_index"].attrs.update(long_name="horizon position", units="samples")
        ds["amplitude"].attrs.update(long_name="amplitude of the volume at the horizon",
                                     units=_names.UNITS_INDEX)
        ds["similarity"].attrs.update(
            long_name="tracer similarity (mean of neighbour and anchor cosine)",
            units=_names.UNITS_INDEX)
        ds["confidence"].attrs.update(long_name="confidence: calibrated probability of "
                                      "being within 1 sample", valid_range=[0.0, 1.0],
                                      units=_names.UNITS_INDEX)
        dip_units = f"{vunits}/trace"
        ds["dip_iline"].attrs.update(long_name="dip along iline axis", units=dip_units)
        ds["dip_xline"].attrs.update(long_name="dip along xline axis", units=dip_units)
        ds["flags"].attrs.update(_names.flag_attrs())
        if self.untraced_reason is not None:
            ds[_names.UNTRACED_REASON].attrs.update(_names.reason_attrs())
        for name in (_names.ILINE, _names.XLINE):
            ds[name].attrs.setdefault("units", _names.UNITS_INDEX)
        for name in list(ds.data_vars) + list(ds.coords):
            # CF: every variable has units (cdp_x / cdp_y in metres unless told)
            ds[name].attrs.setdefault("units", _names.units_of(str(name)))
        return ds


def _provenance(s: Surface, g: dict, seed_coord: dict) -> dict:
    from ._provenance import provenance

    items = {"function": "horizon.trace_surface", "event": s.event}
    if g.get("source"):
        items["source"] = str(g["source"])
    rec = provenance(**items)
    return {k: (v if isinstance(v, (str, int, float)) else json.dumps(json_safe(v)))
            for k, v in rec.items()}


def _index_to_coord(vcoord, idx: np.ndarray) -> np.ndarray:
    idx = np.asarray(idx, dtype=float)
    if vcoord is None:
        return idx.copy()
    c = np.asarray(vcoord, dtype=float)
    if c.size < 2:
        return np.where(np.isfinite(idx), c[0] if c.size else 0.0, np.nan)
    return np.interp(idx, np.arange(c.size), c, left=np.nan, right=np.nan) * np.where(
        np.isfinite(idx), 1.0, np.nan)
