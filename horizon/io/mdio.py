"""MDIO and Zarr seismic volumes: open them lazily, convert SEG-Y to them.

An MDIO v1 store (the ``multidimio`` package) is a Zarr group whose post-stack 3-D
variable ``amplitude`` has dims ``(inline, crossline, time | depth)`` and coordinates
``cdp_x``, ``cdp_y`` over ``(inline, crossline)``, chunked (128³ by default).
:func:`open_seismic_zarr` opens such a store, or any Zarr store holding one 3-D
seismic variable, with ``xarray.open_zarr`` (dask-backed, in the store's chunks: nothing
is read until asked for) and renames the dims to horizon's / segysak's: ``inline`` ->
``iline``, ``crossline`` -> ``xline``, ``time`` -> ``twt``; ``depth`` stays. Reading
needs no ``multidimio``: an MDIO store is Zarr underneath.

:func:`convert` writes a SEG-Y as ``.mdio`` (with MDIO's own ingestion,
``mdio.segy_to_mdio``, when ``multidimio`` is installed; otherwise with xarray in MDIO's
v1 layout, so MDIO and horizon read it alike) or as ``.zarr`` (horizon's names, chunks
of 64 x 64 traces x all samples), chunk by chunk (memory stays bounded), atomically.
"""

from __future__ import annotations

import contextlib
import os
import warnings
from pathlib import Path

import numpy as np
import xarray as xr

from horizon import _names as N
from horizon.errors import HorizonIOError

from ._util import atomic_write, check_target, display

__all__ = ["convert", "is_seismic_store", "open_seismic_zarr"]

#: store dim name -> horizon dim name
RENAME = {"inline": N.ILINE, "crossline": N.XLINE, "time": N.TWT, "twt": N.TWT,
          "depth": N.DEPTH, "iline": N.ILINE, "xline": N.XLINE, "samples": N.SAMPLES,
          "sample": N.SAMPLES}
LATERAL = ({"inline", "iline"}, {"crossline", "xline"})
VERTICAL = {"time", "twt", "depth", "samples", "sample"}
EXPECTED = ("(inline, crossline, time|depth) as MDIO writes, or (iline, xline, "
            "twt|depth|samples)")
#: chunks of a converted .zarr: 64 x 64 traces, all samples (a trace is read whole)
ZARR_CHUNKS = (64, 64, -1)
#: chunks of a converted .mdio: MDIO's post-stack default
MDIO_CHUNKS = (128, 128, 128)


def _seismic_var(ds: xr.Dataset, var: str | None):
    """The name of the 3-D seismic variable, or None."""
    def fits(v):
        dims = set(map(str, ds[v].dims))
        return (ds[v].ndim == 3 and any(dims & s for s in LATERAL[:1])
                and any(dims & s for s in LATERAL[1:]) and bool(dims & VERTICAL))

    if var is not None:
        return var if var in ds.data_vars and fits(var) else None
    if "amplitude" in ds.data_vars and fits("amplitude"):
        return "amplitude"
    cands = [str(v) for v in ds.data_vars if fits(v)]
    return cands[0] if len(cands) == 1 else None


def _open_zarr(path) -> xr.Dataset:
    p = Path(path)
    if not p.exists():
        raise HorizonIOError(f"{display(path)}: no such store — check the path")
    if not p.is_dir():
        raise HorizonIOError(f"{display(path)}: is a file, not a Zarr/MDIO store (a "
                             "directory)")
    try:
        with warnings.catch_warnings():  # stores without consolidated metadata: fine
            warnings.simplefilter("ignore", RuntimeWarning)
            return xr.open_zarr(p, consolidated=None, chunks={}, mask_and_scale=True)
    except Exception as exc:
        raise HorizonIOError(f"{display(path)}: could not be read as Zarr "
                             f"({type(exc).__name__}: {exc}) — the store is corrupt, "
                             "incomplete or of another format") from exc


def is_seismic_store(path) -> bool:
    """True when ``path`` is a Zarr store holding a 3-D seismic variable (not a result
    written by :func:`horizon.io.write`)."""
    try:
        ds = _open_zarr(path)
    except HorizonIOError:
        return False
    try:
        if ds.attrs.get("software") == "horizon" and ds.attrs.get("kind") != "volume":
            return False
        return _seismic_var(ds, None) is not None
    finally:
        ds.close()


def open_seismic_zarr(path: str | os.PathLike, *, var: str | None = None) -> xr.DataArray:
    """Open a post-stack 3-D volume from an MDIO or Zarr store, lazily.

    Parameters
    ----------
    path : str or path-like
        The store (a directory, ``.mdio`` or ``.zarr``).
    var : str, optional
        The variable; default ``amplitude`` (MDIO) or the store's only 3-D variable
        with seismic dims.

    Returns
    -------
    xarray.DataArray
        Dask-backed in the store's chunks, dims ``(iline, xline, twt|depth|samples)``;
        coords ``iline``, ``xline``, the vertical axis and ``cdp_x``, ``cdp_y`` when
        the store has them. ``attrs["source"]`` is the store's absolute path.

    Raises
    ------
    HorizonIOError
        Not a readable store, or no variable with the expected dims (the message names
        the store, the dims found and the dims expected).
    """
    ds = _open_zarr(path)
    name = _seismic_var(ds, var)
    if name is None:
        found = {str(v): tuple(map(str, ds[v].dims)) for v in ds.data_vars}
        what = f"variable {var!r}" if var is not None else "no 3-D seismic variable"
        if var is not None and var not in ds.data_vars:
            what = f"no variable {var!r}"
        found_txt = "; ".join(f"{k}{v}" for k, v in found.items()) or "no variables"
        raise HorizonIOError(
            f"{display(path)}: {what} with the expected dims — found {found_txt}; "
            f"expected {EXPECTED}")
    da = ds[name]
    keep = set(map(str, da.dims)) | {"cdp_x", "cdp_y"}
    da = da.drop_vars([c for c in da.coords if str(c) not in keep])
    da = da.rename({d: RENAME[str(d)] for d in da.dims if str(d) in RENAME})
    vdim = next(d for d in map(str, da.dims) if d in (N.TWT, N.DEPTH, N.SAMPLES))
    da = da.transpose(N.ILINE, N.XLINE, vdim)
    if vdim in da.coords and not da[vdim].attrs.get("units"):
        unit = {N.TWT: "ms", N.DEPTH: "m"}.get(vdim)
        if unit:
            da[vdim].attrs["units"] = unit
    da.name = N.DATA_VAR
    da.attrs = {**{k: v for k, v in ds.attrs.items() if isinstance(v, (str, int, float))},
                **{k: v for k, v in da.attrs.items() if isinstance(v, (str, int, float))},
                "source": os.path.abspath(path),
                "format": "mdio" if "apiVersion" in ds.attrs or name == "amplitude"
                else "zarr"}
    return da


# --------------------------------------------------------------------------------------
# convert
# --------------------------------------------------------------------------------------
def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.resolve() == b.resolve() or (b.exists() and os.path.samefile(a, b))
    except OSError:
        return False


def _mdio_layout(da: xr.DataArray) -> xr.Dataset:
    """A SEG-Y DataArray as an MDIO v1 post-stack dataset (names, chunks, trace mask)."""
    vdim = str(da.dims[-1])
    mvert = "time" if vdim == N.TWT else "depth"
    out = da.rename({N.ILINE: "inline", N.XLINE: "crossline", vdim: mvert})
    out = out.chunk(dict(zip(out.dims, MDIO_CHUNKS, strict=True)))
    ds = out.to_dataset(name="amplitude")
    ds["amplitude"].attrs = {"long_name": "amplitude"}
    if "cdp_x" in ds.coords:
        ds["trace_mask"] = np.isfinite(ds["cdp_x"])
    ds.attrs = {"name": "PostStack3D" + mvert.capitalize(), "surveyType": "3D",
                "gatherType": "stacked", "source": str(da.attrs.get("source", "")),
                "writer": "horizon (xarray, MDIO v1 layout; multidimio not installed)"}
    return ds


def convert(src: str | os.PathLike, dst: str | os.PathLike, *, overwrite: bool = False,
            segy_kwargs: dict | None = None, progress=None) -> Path:
    """Convert a SEG-Y to MDIO (``.mdio``) or Zarr (``.zarr``), atomically.

    Parameters
    ----------
    src : path
        The SEG-Y file (read lazily; memory stays bounded by a few chunks).
    dst : path
        ``*.mdio`` or ``*.zarr``. Never the input; an existing ``dst`` only with
        ``overwrite``.
    overwrite : bool
    segy_kwargs : dict, optional
        Passed to :func:`horizon.io.open_segy` (header byte locations, ...).
    progress : callable, optional
        ``progress(message)`` for status lines.

    Returns
    -------
    pathlib.Path
        ``dst``. The store is written to a temporary sibling and moved into place, so
        nothing half-written is ever left at ``dst``.
    """
    from .segy import open_segy

    src_p, dst_p = Path(src), Path(dst)
    suf = dst_p.suffix.lower()
    if suf not in (".mdio", ".zarr"):
        raise HorizonIOError(f"{display(dst)}: unknown output type {suf or '(none)'!r} — "
                             "expected .mdio or .zarr")
    if _same_file(src_p, dst_p):
        raise HorizonIOError(f"{display(dst)}: is the input file; choose another output")
    check_target(dst_p, overwrite=overwrite)
    da = open_segy(src_p, **(segy_kwargs or {}))
    try:
        if da.ndim != 3:
            raise HorizonIOError(f"{display(src)}: is a 2-D line (dims {tuple(da.dims)}); "
                                 "convert writes 3-D post-stack volumes")
        use_mdio = suf == ".mdio" and _mdio_available() and not segy_kwargs

        def write(tmp: Path) -> None:
            if use_mdio:
                _ingest_with_mdio(src_p, tmp, str(da.dims[-1]))
                return
            if suf == ".mdio":
                ds = _mdio_layout(da)
            else:
                chunks = dict(zip(da.dims, ZARR_CHUNKS, strict=True))
                ds = da.chunk(chunks).to_dataset(name=N.DATA_VAR)
                ds.attrs = {k: v for k, v in da.attrs.items()
                            if isinstance(v, (str, int, float))}
                ds.attrs["kind"] = "volume"
            for v in ds.variables.values():
                v.encoding.pop("chunks", None)
                v.encoding.pop("preferred_chunks", None)
            ds.to_zarr(tmp, mode="w", consolidated=False, compute=True)

        if progress is not None:
            progress(f"converting {display(src)} {dict(da.sizes)} -> {display(dst)}"
                     + (" (MDIO ingestion)" if use_mdio else ""))
        atomic_write(dst_p, write, what="MDIO store" if suf == ".mdio" else "Zarr store")
    finally:
        da.close()
    return dst_p


def _mdio_available() -> bool:
    try:
        with _mdio_deprecations():
            import mdio  # noqa: F401
    except ImportError:
        return False
    return True


@contextlib.contextmanager
def _mdio_deprecations():
    """MDIO 1.1 imports ``numcodecs.zarr3``, which numcodecs 0.16 deprecates (MDIO's
    use, not ours: nothing to fix here); any other warning still shows."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The numcodecs.zarr3 module is deprecated",
                                category=DeprecationWarning)
        yield


def _ingest_with_mdio(src: Path, dst: Path, vdim: str) -> None:
    """MDIO's own SEG-Y ingestion (SEG-Y rev 1 header locations)."""
    with _mdio_deprecations():
        import mdio
        from mdio.builder.template_registry import get_template
        from segy.standards import get_segy_standard

        template = get_template("PostStack3DDepth" if vdim == N.DEPTH else "PostStack3DTime")
        mdio.segy_to_mdio(get_segy_standard(1.0), template, src, dst, overwrite=False)
