"""Pictures of traced horizons: map views and sections (matplotlib, optional extra).

:func:`plot_map` draws each horizon as a map over (iline, xline) coloured by time
(or depth), with the flagged points marked: fault jumps (the tracer inserted a
discontinuity), suspect points and disagreements (suspected cycle skips), points
re-picked from a neighbour or the guide, and disagreements with a guide.
:func:`plot_section` draws one inline or crossline of the volume with every horizon's
pick on it. Both return the :class:`matplotlib.figure.Figure` and, given a path,
write a PNG atomically. matplotlib is imported here only (``pip install
'horizon[plot]'``); no pyplot state is used, so this works without a display.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from . import _names as N
from .errors import DataError

__all__ = ["plot_map", "plot_section"]

_VERT = (N.TWT, N.DEPTH, N.SAMPLES)
#: (bit, label, marker, colour) drawn on the maps, in this order
_MARKS = (
    (N.FLAG_SUSPECT | N.FLAG_DISAGREE, "suspect / orders disagree", "o", "#ff8c00"),
    (N.FLAG_NEIGHBOUR | N.FLAG_FROM_GUIDE, "re-picked (neighbour / guide)", "s", "#1f77b4"),
    (N.FLAG_GUIDE_DISAGREE, "disagrees with the guide", "D", "#d62728"),
    (N.FLAG_JUMP, "fault jump", "x", "black"),
)
_LINE_COLOURS = ("#ffd700", "#00e5ff", "#ff4fd8", "#7CFC00", "#ff7f0e", "#ffffff")


def _mpl():
    try:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError as exc:  # pragma: no cover - optional extra
        raise ImportError("pictures need matplotlib: pip install 'horizon[plot]'") from exc
    return matplotlib, Figure, FigureCanvasAgg


def _dataset(result):
    import xarray as xr

    if isinstance(result, (str, os.PathLike)):
        from .io import read

        result = read(result)
    if hasattr(result, "to_dataset") and not isinstance(result, (xr.Dataset, xr.DataArray)):
        result = result.to_dataset()
    if isinstance(result, xr.DataArray):
        result = result.to_dataset(name=result.name or N.TWT, promote_attrs=True)
    if not isinstance(result, xr.Dataset):
        raise DataError(f"expected a traced surface, a Dataset or a result file; got "
                        f"{type(result).__name__}")
    if "horizon" not in result.dims:
        result = result.expand_dims(horizon=["horizon"])
    v = next((k for k in _VERT if k in result.data_vars), None)
    if v is None:
        raise DataError(f"the result has no twt / depth variable "
                        f"({sorted(map(str, result.data_vars))})")
    if N.ILINE not in result.dims or N.XLINE not in result.dims:
        raise DataError(f"the result has dims {tuple(map(str, result.dims))}; expected "
                        "(iline, xline) grids")
    return result, v


def _save(fig, canvas_cls, path, dpi) -> None:
    if path is None:
        return
    from .io._util import atomic_write, check_target

    p = Path(path)
    check_target(p, overwrite=True)
    canvas_cls(fig)
    atomic_write(p, lambda tmp: fig.savefig(tmp, format="png", dpi=dpi), what="PNG")


def _extent(c0, c1):
    """imshow extent so that cell centres sit on the line numbers."""
    d0 = (c0[1] - c0[0]) / 2 if c0.size > 1 else 0.5
    d1 = (c1[1] - c1[0]) / 2 if c1.size > 1 else 0.5
    return (c1[0] - d1, c1[-1] + d1, c0[-1] + d0, c0[0] - d0)


def plot_map(result, path: str | os.PathLike | None = None, *, var: str | None = None,
             size: tuple[float, float] | None = None, dpi: int = 100, cmap: str = "viridis"):
    """Map view of every horizon, coloured by time, with flags and fault jumps marked.

    Parameters
    ----------
    result : Surface, Surfaces, Dataset or path of a result (.nc / .zarr)
    path : str or path-like, optional
        Write a PNG here.
    var : str, optional
        The variable coloured; default twt (or depth).
    size : (width, height) in inches, optional
        Default 5 inches per horizon (up to 3 a row) by 4.5 per row.
    dpi : int
        The PNG has ``size * dpi`` pixels.
    cmap : str
        Matplotlib colour map.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _, Figure, Canvas = _mpl()
    ds, v = _dataset(result)
    v = var or v
    H = ds.sizes["horizon"]
    ncol = min(H, 3)
    nrow = -(-H // ncol)
    size = size or (5.0 * ncol, 4.5 * nrow)
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    c0 = np.asarray(ds[N.ILINE].values, dtype=float)
    c1 = np.asarray(ds[N.XLINE].values, dtype=float)
    names = [str(h) for h in ds["horizon"].values]
    units = ds[v].attrs.get("units", "")
    handles = {}
    for k in range(H):
        ax = fig.add_subplot(nrow, ncol, k + 1)
        z = np.asarray(ds[v].isel(horizon=k).transpose(N.ILINE, N.XLINE).values, dtype=float)
        im = ax.imshow(z, cmap=cmap, extent=_extent(c0, c1), aspect="auto",
                       interpolation="nearest")
        cb = fig.colorbar(im, ax=ax, shrink=0.9)
        cb.set_label(f"{v} ({units})" if units else v)
        if "flags" in ds.data_vars:
            f = np.asarray(ds["flags"].isel(horizon=k).transpose(N.ILINE, N.XLINE).values)
            f = np.where(np.isfinite(z), f, 0).astype(np.int64)
            for bits, label, marker, colour in _MARKS:
                ii, jj = np.nonzero(f & bits)
                if ii.size:
                    h = ax.scatter(c1[jj], c0[ii], s=6 if marker != "x" else 10,
                                   marker=marker, c=colour, linewidths=0.6, label=label)
                    handles[label] = h
        cov = float(np.isfinite(z).mean())
        ax.set_title(f"{names[k]}: {cov:.0%} traced" if H > 1 or names[k] != "horizon"
                     else f"{cov:.0%} traced")
        ax.set_xlabel("xline")
        ax.set_ylabel("iline")
    if handles:
        fig.legend(list(handles.values()), list(handles), loc="outside lower center",
                   ncols=min(len(handles), 2 * ncol), fontsize="small", markerscale=2)
    _save(fig, Canvas, path, dpi)
    return fig


def plot_section(result, volume, path: str | os.PathLike | None = None, *,
                 iline: float | None = None, xline: float | None = None,
                 size: tuple[float, float] = (10.0, 6.0), dpi: int = 100,
                 clip: float = 99.0):
    """One inline (or crossline) of the volume with every horizon's pick on it.

    Parameters
    ----------
    result : Surface, Surfaces, Dataset or path
    volume : xarray.DataArray
        The volume, dims (iline, xline, twt|depth|samples).
    path : optional
        Write a PNG here.
    iline, xline : float
        The line shown (a line number of the volume); exactly one.
    size : (width, height) in inches
    dpi : int
    clip : float
        Percentile of |amplitude| at which the grey scale saturates.

    Returns
    -------
    matplotlib.figure.Figure
    """
    _, Figure, Canvas = _mpl()
    ds, v = _dataset(result)
    if (iline is None) == (xline is None):
        raise DataError("give exactly one of iline= or xline= for the section")
    if not hasattr(volume, "dims") or N.ILINE not in volume.dims or N.XLINE not in volume.dims:
        raise DataError("the section needs the volume as a DataArray with iline / xline dims")
    dim, val = (N.ILINE, iline) if iline is not None else (N.XLINE, xline)
    other = N.XLINE if dim == N.ILINE else N.ILINE
    coords = np.asarray(volume[dim].values, dtype=float)
    hit = np.flatnonzero(np.isclose(coords, float(val)))
    if not hit.size:
        raise DataError(f"{dim} {val:g} is not in the volume ({dim} {coords.min():g}.."
                        f"{coords.max():g})")
    vd = next(d for d in volume.dims if d not in (N.ILINE, N.XLINE))
    sec = volume.isel({dim: int(hit[0])}).transpose(vd, other)
    img = np.asarray(sec.values, dtype=float)
    lat = np.asarray(sec[other].values, dtype=float)
    zc = (np.asarray(sec[vd].values, dtype=float) if vd in sec.coords
          else np.arange(img.shape[0], dtype=float))
    fig = Figure(figsize=size, dpi=dpi, layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    lim = float(np.nanpercentile(np.abs(img), clip)) if np.isfinite(img).any() else 1.0
    dz = (zc[1] - zc[0]) / 2 if zc.size > 1 else 0.5
    dl = (lat[1] - lat[0]) / 2 if lat.size > 1 else 0.5
    ax.imshow(img, cmap="gray_r", vmin=-lim, vmax=lim, aspect="auto",
              extent=(lat[0] - dl, lat[-1] + dl, zc[-1] + dz, zc[0] - dz),
              interpolation="bilinear")
    names = [str(h) for h in ds["horizon"].values]
    if float(val) in set(np.asarray(ds[dim].values, dtype=float)):
        line = ds.sel({dim: ds[dim].values[np.isclose(np.asarray(ds[dim].values, float),
                                                      float(val))][0]})
        seen_jump = seen_bad = False
        for k in range(ds.sizes["horizon"]):
            pick = line[v].isel(horizon=k)
            x = np.asarray(pick[other].values, dtype=float)
            y = np.asarray(pick.values, dtype=float)
            colour = _LINE_COLOURS[k % len(_LINE_COLOURS)]
            ax.plot(x, y, "-", color=colour, lw=1.6, label=names[k])
            if "flags" in line.data_vars:
                f = np.asarray(line["flags"].isel(horizon=k).values).astype(np.int64)
                jump = (f & N.FLAG_JUMP) != 0
                bad = (f & _MARKS[0][0]) != 0
                if jump.any():
                    ax.plot(x[jump], y[jump], "x", color="red", ms=7, mew=1.5,
                            label="fault jump" if not seen_jump else None)
                    seen_jump = True
                if bad.any():
                    ax.plot(x[bad], y[bad], "o", color="#ff8c00", ms=3,
                            label=_MARKS[0][1] if not seen_bad else None)
                    seen_bad = True
        ax.legend(loc="upper right", fontsize="small")
    else:
        ax.text(0.5, 0.02, f"the result has no {dim} {val:g}", transform=ax.transAxes,
                ha="center", color="red")
    ax.set_xlabel(other)
    units = volume[vd].attrs.get("units", "ms" if vd == N.TWT else "") if vd in volume.coords \
        else "samples"
    ax.set_ylabel(f"{vd} ({units})" if units else vd)
    ax.set_title(f"{dim} {val:g}")
    _save(fig, Canvas, path, dpi)
    return fig
