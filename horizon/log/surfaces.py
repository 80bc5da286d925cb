"""Recording surfaces: the mesh, the map, the sections through the seed, profiles."""
from __future__ import annotations

import json
from functools import partial

import numpy as np

from ._draw import (
    _FLAG_COLORS,
    _is_dataarray,
    _runs,
    _seismic_rgb,
    colormap,
)


def _surface_grid(ds):
    """``(d0, d1, zvar, z, c0, c1, conf)``: the grid dims of a surface dataset, its
    vertical variable and values, the grid coordinates and the confidence."""
    idims = [d for d in ds.dims if d not in ("point", "segment", "power")]
    d0, d1 = (idims + ["iline", "xline"])[:2] if len(idims) < 2 else idims[:2]
    if "iline" in ds.dims and "xline" in ds.dims:
        d0, d1 = "iline", "xline"
    zvar = next((v for v in ("twt", "depth", "samples", "z") if v in ds.data_vars), None)
    if zvar is None:
        raise ValueError(f"surface dataset has no twt/depth variable "
                         f"({sorted(map(str, ds.data_vars))})")
    z = np.asarray(ds[zvar].transpose(d0, d1).values, dtype=float)
    ni, nx = z.shape
    c0 = (np.asarray(ds[d0].values, dtype=float) if d0 in ds.coords
          else np.arange(ni, dtype=float))
    c1 = (np.asarray(ds[d1].values, dtype=float) if d1 in ds.coords
          else np.arange(nx, dtype=float))
    conf = (np.asarray(ds["confidence"].transpose(d0, d1).values, dtype=float)
            if "confidence" in ds.data_vars else np.ones_like(z))
    return d0, d1, zvar, z, c0, c1, conf


def _mesh(c0, c1, z):
    """``(verts, ok, tris)``: the grid's vertices (c0, c1, z), which are traced, and the
    triangles between traced vertices (indices into the traced ones)."""
    ni, nx = z.shape
    G0, G1 = np.meshgrid(c0, c1, indexing="ij")
    verts = np.stack([G0, G1, z], axis=-1).reshape(-1, 3)
    ok = np.isfinite(z).reshape(-1)
    new = np.full(ok.size, -1, dtype=np.int64)
    new[ok] = np.arange(int(ok.sum()))
    idx = np.arange(ni * nx).reshape(ni, nx)
    tris = []
    if ni > 1 and nx > 1:
        a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
        c, d = idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
        for t in (np.stack([a, b, d], 1), np.stack([a, d, c], 1)):
            t = t[ok[t].all(axis=1)]
            tris.append(new[t])
    tris = np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)
    return verts, ok, tris


def _surface_view(rrb, *, root, zvar, have_sections, have_map, have_profiles):
    """The blueprint of one surface."""
    s3 = f"{root}/3d"
    # the interpreter's layout: 3-D and the map of the surface; the sections
    # through the seed with the pick; similarity and flags along them
    left = [rrb.Spatial3DView(origin=f"/{s3}", name=f"{root}: 3-D")]
    if have_map:
        left.append(rrb.Spatial2DView(origin=f"/{root}/map_px",
                                      name=f"{root}: map ({zvar})"))
    cols = [rrb.Vertical(*left)]
    if have_sections:
        cols.append(rrb.Vertical(
            rrb.Spatial2DView(origin=f"/{root}/inline_px",
                              name=f"{root}: inline with the pick"),
            rrb.Spatial2DView(origin=f"/{root}/xline_px",
                              name=f"{root}: crossline with the pick")))
    side = []
    if have_profiles:
        side += [rrb.TimeSeriesView(origin=f"/{root}/along_inline",
                                    name=f"{root}: along the inline"),
                 rrb.TimeSeriesView(origin=f"/{root}/along_xline",
                                    name=f"{root}: along the crossline")]
    side.append(rrb.TextLogView(origin=f"/{root}/log", name=f"{root}: log"))
    cols.append(rrb.Vertical(*side))
    shares = [2, 2, 1.5][:len(cols)] if have_sections else [2, 1.5]
    return rrb.Horizontal(*cols, column_shares=shares, name=root)


class _SurfaceLogging:
    """The surface methods of :class:`~horizon.log.Recorder`."""

    def log_surface(self, volume, surface, *, name: str | None = None) -> str:
        """Log a traced surface (anything with ``.to_dataset()``) and its volume.

        The dataset has dims (iline, xline) and variables ``twt`` (or ``depth``),
        ``confidence``, ``flags`` (optional ``backbone``). The horizon is a Mesh3D with
        vertices (iline, xline, twt) coloured by confidence (the 3-D view has z down),
        the flagged grid points and the backbone are Points3D, and the inline and
        crossline through the seed are shown as textured quads in 3-D and as 2-D
        images (pixel units) with the horizon's pick.

        Parameters
        ----------
        volume : ndarray or xarray.DataArray, shape (n_il, n_xl, n_samples)
            The volume the surface was traced in.
        surface : Surface
            The traced surface (or anything with ``.to_dataset()``).
        name : str, optional
            Root entity path (default: ``surface``, then ``surface_2``, ...).

        Returns
        -------
        str
            The root entity path.
        """
        rr = self._rr
        root = self._root("surface", name)
        ds = surface.to_dataset()
        d0, d1, zvar, z, c0, c1, conf = _surface_grid(ds)
        ni, nx = z.shape
        verts, ok, tris = _mesh(c0, c1, z)
        s3 = f"{root}/3d"
        self._surface_3d(s3, ds, d0, d1, (verts, ok, tris), conf)
        seed = self._surface_seed(surface, ds, d0, d1, c0, c1, z)
        bb = self._backbone(surface, ds, d0, d1, verts, ok)
        if bb is None and seed is not None:
            # the tracer's backbone: the seed's inline and crossline
            m = np.zeros((ni, nx), dtype=bool)
            m[seed[0], :] = True
            m[:, seed[1]] = True
            bb = verts[m.reshape(-1) & ok]
        if bb is not None and len(bb):
            self.rec.log(f"{s3}/backbone", rr.Points3D(bb, colors=[(255, 255, 255)],
                                                       radii=0.4), static=True)
        lines: list[tuple[str, str]] = []
        if seed is not None:
            i0, j0, zs = seed
            self.rec.log(f"{s3}/seed", rr.Points3D([[c0[i0], c1[j0], zs]], radii=1.0,
                                                   colors=[(255, 255, 255)], labels=["seed"]),
                         static=True)
            lines.append(("INFO", f"seed {d0}={c0[i0]:g} {d1}={c1[j0]:g} {zvar}={zs:g}"))
            self._sections(root, volume, d0, d1, zvar, c0, c1, z, i0, j0)
        have_map = self._surface_map(root, ds, d0, d1, z, seed)
        have_profiles = self._surface_profiles(root, ds, d0, d1, seed)
        n_ok = int(ok.sum())
        lines.append(("INFO", f"traced {n_ok} of {ni * nx} grid points"))
        summary = "\n".join([
            f"# {root}", f"- grid: {ni} {d0} x {nx} {d1}; traced {n_ok}",
            f"- `{s3}`: ({d0}, {d1}, {zvar}) in the volume's coordinates, {zvar} down",
            f"- `{root}/inline_px`, `{root}/xline_px`: pixel units of the sections",
            f"- mean confidence: {np.nanmean(conf) if n_ok else np.nan:.3f}",
        ])
        self._text(root, lines, summary)
        have_sections = seed is not None

        self._add_view("surface", root, partial(
            _surface_view, root=root, zvar=zvar, have_sections=have_sections,
            have_map=have_map, have_profiles=have_profiles))
        return root

    def _surface_3d(self, s3: str, ds, d0, d1, mesh, conf) -> None:
        """The horizon as a Mesh3D coloured by confidence, and its flagged points."""
        rr = self._rr
        verts, ok, tris = mesh
        self.rec.log(s3, rr.ViewCoordinates.RIGHT_HAND_Z_DOWN, static=True)
        if ok.any():
            vcol = colormap(conf.reshape(-1)[ok], 0.0, 1.0)
            if tris.size:
                self.rec.log(f"{s3}/horizon", rr.Mesh3D(
                    vertex_positions=verts[ok], triangle_indices=tris.astype(np.uint32),
                    vertex_colors=vcol), static=True)
            else:
                self.rec.log(f"{s3}/horizon", rr.Points3D(verts[ok], colors=vcol), static=True)
        if "flags" in ds.data_vars:
            fl = np.asarray(ds["flags"].transpose(d0, d1).values).reshape(-1)
            from .._names import FLAG_DISAGREE, FLAG_JUMP, FLAG_SUSPECT

            # jump, suspect, disagreement (not 'filled')
            sel = ((fl & (FLAG_JUMP | FLAG_SUSPECT | FLAG_DISAGREE)) != 0) & ok
            if sel.any():
                self.rec.log(f"{s3}/flagged", rr.Points3D(verts[sel], colors=[_FLAG_COLORS[2]],
                                                          radii=0.6), static=True)

    def _surface_map(self, root, ds, d0, d1, z, seed) -> bool:
        """Map view (pixels: x = d1 index, y = d0 index) coloured by z, flags marked."""
        rr = self._rr
        ok = np.isfinite(z)
        if not ok.any():
            return False
        lo, hi = float(np.nanmin(z)), float(np.nanmax(z))
        rgb = np.zeros(z.shape + (3,), np.uint8)
        rgb[ok] = colormap(z[ok], lo, hi if hi > lo else lo + 1.0).astype(np.uint8)
        mp = f"{root}/map_px"
        self.rec.log(f"{mp}/image", rr.Image(rgb), static=True)
        if "flags" in ds.data_vars:
            fl = np.asarray(ds["flags"].transpose(d0, d1).values).astype(np.int64)
            for bits, name, colour in ((1, "jumps", _FLAG_COLORS[1]),
                                       (2 | 4, "suspect", _FLAG_COLORS[2]),
                                       (16 | 32 | 64, "neighbour_or_guide", (0, 160, 255))):
                ii, jj = np.nonzero((fl & bits) & ok)
                if ii.size:
                    self.rec.log(f"{mp}/{name}", rr.Points2D(
                        np.column_stack([jj, ii]).astype(float), colors=[colour],
                        radii=0.35), static=True)
        if seed is not None:
            self.rec.log(f"{mp}/seed", rr.Points2D([[seed[1], seed[0]]], radii=0.8,
                                                   colors=[(255, 255, 255)],
                                                   labels=["seed"]), static=True)
        return True

    def _surface_profiles(self, root, ds, d0, d1, seed) -> bool:
        """Similarity, confidence and flag bits along the seed's inline and crossline
        (timeline ``trace``: the index along the line)."""
        rr = self._rr
        if seed is None:
            return False
        i0, j0, _ = seed
        wrote = False
        for label, sel in (("along_inline", {d0: i0}), ("along_xline", {d1: j0})):
            line = ds.isel(sel)
            for var in ("similarity", "confidence"):
                if var not in line.data_vars:
                    continue
                v = np.asarray(line[var].values, dtype=float)
                good = np.isfinite(v)
                if good.any():
                    idx = np.flatnonzero(good)
                    self.rec.send_columns(f"{root}/{label}/{var}",
                                          indexes=[rr.TimeColumn("trace", sequence=idx)],
                                          columns=rr.Scalars.columns(scalars=v[good]))
                    wrote = True
            if "flags" in line.data_vars:
                f = np.asarray(line["flags"].values).astype(np.int64)
                idx = np.arange(f.size)
                for bit, name in ((1, "jump"), (2, "suspect"), (4, "disagree")):
                    self.rec.send_columns(
                        f"{root}/{label}/flag_{name}",
                        indexes=[rr.TimeColumn("trace", sequence=idx)],
                        columns=rr.Scalars.columns(scalars=((f & bit) != 0).astype(float)))
                wrote = True
        return wrote

    @staticmethod
    def _backbone(surface, ds, d0, d1, verts, ok):
        if "backbone" in ds.data_vars:
            m = np.asarray(ds["backbone"].transpose(d0, d1).values).reshape(-1).astype(bool)
            return verts[m & ok]
        bb = getattr(surface, "backbone", None)
        if bb is None:
            return None
        if hasattr(bb, "to_dataset") or isinstance(bb, dict):
            return None
        b = np.asarray(bb, dtype=float)
        if b.ndim == 2 and b.shape[1] == 3:
            return b[np.isfinite(b).all(axis=1)]
        if b.shape == ok.shape or b.size == ok.size:
            return verts[b.reshape(-1).astype(bool) & ok]
        return None

    @staticmethod
    def _surface_seed(surface, ds, d0, d1, c0, c1, z):
        """(iline index, xline index, z value) of the seed, or None."""
        seed = getattr(surface, "seed", None)
        vals = None
        if isinstance(seed, dict) and d0 in seed and d1 in seed:
            i0 = int(np.argmin(np.abs(c0 - float(seed[d0]))))
            j0 = int(np.argmin(np.abs(c1 - float(seed[d1]))))
            vals = (i0, j0)
        elif seed is not None:
            try:
                s = [float(v) for v in seed]
                if len(s) >= 2:
                    vals = (round(s[0]), round(s[1]))
            except (TypeError, ValueError):
                vals = None
        if vals is None:
            for key in ("seed_index", "seed"):
                if key in ds.attrs:
                    try:
                        s = ds.attrs[key]
                        s = json.loads(s) if isinstance(s, str) else s
                        if isinstance(s, dict):
                            vals = (int(np.argmin(np.abs(c0 - float(s[d0])))),
                                    int(np.argmin(np.abs(c1 - float(s[d1])))))
                        else:
                            vals = (round(float(s[0])), round(float(s[1])))
                        break
                    except (TypeError, ValueError, KeyError, IndexError):
                        vals = None
        if vals is None:
            return None
        i0, j0 = vals
        if not (0 <= i0 < z.shape[0] and 0 <= j0 < z.shape[1]):
            return None
        return i0, j0, float(z[i0, j0])

    def _sections(self, root, volume, d0, d1, zvar, c0, c1, z, i0, j0) -> None:
        """Inline and crossline through the seed: 2-D images and textured 3-D quads."""
        rr = self._rr
        if _is_dataarray(volume):
            dims = [str(d) for d in volume.dims]
            if d0 not in dims or d1 not in dims or len(dims) != 3:
                return
            zdim = next(d for d in dims if d not in (d0, d1))
            v = volume.transpose(d0, d1, zdim)
            zc = (np.asarray(v[zdim].values, dtype=float) if zdim in v.coords
                  else np.arange(v.shape[2], dtype=float))
            inl = np.asarray(v.isel({d0: i0}).values, dtype=np.float32)  # (nx, nz)
            xl = np.asarray(v.isel({d1: j0}).values, dtype=np.float32)  # (ni, nz)
        else:
            a = np.asarray(volume)
            if a.ndim != 3:
                return
            zc = np.arange(a.shape[2], dtype=float)
            inl = np.asarray(a[i0], dtype=np.float32)
            xl = np.asarray(a[:, j0], dtype=np.float32)
        if zc.size < 2:
            return
        dz = float(zc[1] - zc[0]) or 1.0
        for label, img, lat, pick, fixed in (("inline", inl, c1, z[i0, :], (0, c0[i0])),
                                             ("xline", xl, c0, z[:, j0], (1, c1[j0]))):
            px = f"{root}/{label}_px"
            self.rec.log(f"{px}/image", rr.Image(np.nan_to_num(img.T)), static=True)
            k = (pick - zc[0]) / dz  # z -> sample index
            pts = np.column_stack([np.arange(pick.size, dtype=float), k])
            good = np.isfinite(pts).all(axis=1)
            if good.any():
                self.rec.log(f"{px}/pick", rr.LineStrips2D([pts[sl] for sl in _runs(good)],
                                                           colors=[(255, 255, 0)], radii=0.5),
                             static=True)
            # textured quad in 3-D at the fixed line, spanning the lateral and z ranges
            l0, l1 = float(lat[0]), float(lat[-1])
            z0, z1 = float(zc[0]), float(zc[-1])
            if fixed[0] == 0:
                q = [[fixed[1], l0, z0], [fixed[1], l1, z0], [fixed[1], l1, z1],
                     [fixed[1], l0, z1]]
            else:
                q = [[l0, fixed[1], z0], [l1, fixed[1], z0], [l1, fixed[1], z1],
                     [l0, fixed[1], z1]]
            self.rec.log(f"{root}/3d/{label}", rr.Mesh3D(
                vertex_positions=q, triangle_indices=[[0, 1, 2], [0, 2, 3]],
                vertex_texcoords=[[0, 0], [1, 0], [1, 1], [0, 1]],
                albedo_texture=_seismic_rgb(img.T)), static=True)
