"""NetCDF / Zarr writing and reading, atomic, with JSON-safe attributes and provenance.

Attribute convention
--------------------
NetCDF accepts only strings, numbers and numeric arrays as attributes. Before writing,
every attribute (of the dataset, its data variables and coordinates) whose value is a
``bool``, ``None``, ``dict``, ``list`` or ``tuple`` is replaced by its JSON text
(``True`` -> ``"true"``, ``{"a": 1}`` -> ``'{"a": 1}'``), and the names of the
attributes so encoded are listed, as a JSON list, in the attribute
``horizon_json_attrs`` of the same object. :func:`read` decodes exactly those back
(tuples come back as lists) and removes the marker, so a dataset written and read back
has the same attributes. Strings, numbers and numeric arrays are stored as they are.
The same encoding is used for Zarr, so both stores read back alike.

Provenance convention
---------------------
``attrs["source"]`` (on the dataset or on a variable) holds the path, or a list of
paths, of the input files the data came from (the readers set it; :func:`provenance`
helps derived results carry it). :func:`write` refuses to write onto any of them.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import xarray as xr

from horizon import _names as N
from horizon._jsonsafe import json_safe
from horizon._provenance import provenance  # the one builder, re-exported here
from horizon.errors import HorizonIOError

from ._util import atomic_write, check_target, display, same_or_inside, write_bytes

__all__ = ["decode_attrs", "encode_attrs", "provenance", "read", "source_paths", "write"]

_KEEP_ENCODING = ("dtype", "_FillValue", "units", "calendar", "scale_factor", "add_offset")


# --------------------------------------------------------------------------------------
# attribute encoding
# --------------------------------------------------------------------------------------
def _needs_json(v) -> bool:
    return v is None or isinstance(v, (bool, np.bool_, dict, list, tuple))


def encode_attrs(attrs: dict) -> dict:
    """Return a copy of ``attrs`` that NetCDF and Zarr accept (see module docstring)."""
    out, encoded = {}, []
    for k, v in attrs.items():
        if k == N.JSON_ATTRS:
            continue
        if _needs_json(v):
            out[k] = json.dumps(json_safe(v), default=str)
            encoded.append(k)
        elif isinstance(v, os.PathLike):
            out[k] = os.fspath(v)
        else:
            out[k] = v
    if encoded:
        out[N.JSON_ATTRS] = json.dumps(encoded)
    return out


def decode_attrs(attrs: dict) -> dict:
    """Inverse of :func:`encode_attrs`."""
    attrs = dict(attrs)
    marker = attrs.pop(N.JSON_ATTRS, None)
    if marker is None:
        return attrs
    try:
        names = json.loads(marker)
    except (TypeError, ValueError):
        return attrs
    for k in names:
        if k in attrs and isinstance(attrs[k], str):
            try:
                attrs[k] = json.loads(attrs[k])
            except ValueError:
                pass
    return attrs


def _map_attrs(ds: xr.Dataset, fn) -> xr.Dataset:
    ds = ds.copy(deep=False)
    ds.attrs = fn(ds.attrs)
    for name in list(ds.variables):
        ds[name].attrs = fn(ds[name].attrs)
    return ds


# --------------------------------------------------------------------------------------
# provenance / input protection
# --------------------------------------------------------------------------------------
def _paths_in(v) -> list[str]:
    if v is None:
        return []
    if isinstance(v, os.PathLike):
        return [os.fspath(v)]
    if isinstance(v, str):
        s = v.strip()
        if s.startswith("["):
            try:
                return [str(x) for x in json.loads(s)]
            except ValueError:
                return [s]
        return [s] if s else []
    if isinstance(v, (list, tuple)):
        return [p for x in v for p in _paths_in(x)]
    if isinstance(v, dict):
        return [p for k in ("source", "sources", "inputs") for p in _paths_in(v.get(k))]
    return []


def _sources(ds) -> dict[str, str]:
    objs = [ds] + ([ds[v] for v in ds.variables] if isinstance(ds, xr.Dataset) else
                   [ds[c] for c in ds.coords])
    out: dict[str, str] = {}
    for o in objs:
        for where, v in ((f"attrs[{N.SOURCE!r}]", o.attrs.get(N.SOURCE)),
                         ("attrs['provenance']", o.attrs.get("provenance")),
                         ("encoding['source'], the file it was read from",
                          o.encoding.get("source"))):
            for p in _paths_in(v):
                out.setdefault(p, where)
    return out


def source_paths(ds: xr.Dataset | xr.DataArray) -> list[str]:
    """Input file paths recorded in ``attrs["source"]`` (dataset and variables)
    and in xarray's ``encoding["source"]`` (set when a file was opened lazily)."""
    return list(_sources(ds))


def _refuse_inputs(ds, target: Path) -> None:
    for src, where in _sources(ds).items():
        if same_or_inside(target, src):
            raise HorizonIOError(
                f"{display(target)}: refusing to overwrite {src}, an input of this dataset "
                f"(recorded in {where}) — write to another path")


# --------------------------------------------------------------------------------------
# write / read
# --------------------------------------------------------------------------------------
def _kind(path: Path) -> str:
    suf = path.suffix.lower()
    if suf in (".nc", ".nc4", ".netcdf", ".h5", ".hdf5"):
        return "netcdf"
    if suf == ".zarr":
        return "zarr"
    raise HorizonIOError(f"{display(path)}: unknown store type {suf or '(no suffix)'!r} — "
                         "use a .nc (NetCDF) or .zarr (Zarr) path")


def _prepare(obj) -> xr.Dataset:
    if isinstance(obj, xr.DataArray):
        obj = obj.to_dataset(name=obj.name if obj.name is not None else N.DATA_VAR,
                             promote_attrs=True)
    if not isinstance(obj, xr.Dataset):
        raise TypeError(f"write(dataset=...): expected an xarray Dataset or DataArray, "
                        f"got {type(obj).__name__}")
    ds = _map_attrs(obj, encode_attrs)
    for name in ds.variables:
        enc = ds[name].encoding
        ds[name].encoding = {k: v for k, v in enc.items() if k in _KEEP_ENCODING}
    ds.encoding = {}
    return ds


# Datasets up to this size are encoded to NetCDF in memory and then written with plain
# os.write: when HDF5 itself hits a full disk or a file-size limit, h5netcdf's close of
# the broken file crashes the interpreter (a segfault at exit, rc 139), which no
# try/except can catch. Results (curves, surfaces, tracks) are far below it.
_NETCDF_IN_MEMORY = 512 * 2**20


def _room_check(tmp: Path, nbytes: int) -> None:
    """Refuse a direct (HDF5) write that cannot fit: free space, ``ulimit -f``."""
    import resource
    import shutil

    need = int(nbytes * 1.05) + 2**20
    parent = tmp.parent if str(tmp.parent) else Path(".")
    free = shutil.disk_usage(parent).free
    if need > free:
        raise HorizonIOError(f"{display(tmp.parent)}: not enough free disk space for a "
                             f"~{need / 2**20:.0f} MB NetCDF file ({free / 2**20:.0f} MB "
                             "free); nothing was written")
    soft, _hard = resource.getrlimit(resource.RLIMIT_FSIZE)
    if soft != resource.RLIM_INFINITY and need > soft:
        raise HorizonIOError(f"a ~{need / 2**20:.0f} MB NetCDF file exceeds the file size "
                             f"limit ({soft} bytes, ulimit -f); nothing was written")


def _netcdf_bytes(ds: xr.Dataset) -> memoryview:
    """The NetCDF encoding of a loaded dataset, in memory.

    Inside a Dask worker xarray would take a distributed write lock named after the
    target, which a memory buffer cannot name: the local synchronous scheduler is
    used instead (the data are loaded already, nothing is computed).
    """
    try:
        import dask
    except ImportError:  # pragma: no cover - dask is optional
        return ds.to_netcdf(engine="h5netcdf")
    with dask.config.set(scheduler="synchronous"):
        return ds.to_netcdf(engine="h5netcdf")


def _to_netcdf(ds: xr.Dataset, tmp: Path) -> None:
    nbytes = int(ds.nbytes)
    if nbytes <= _NETCDF_IN_MEMORY:
        write_bytes(tmp, _netcdf_bytes(ds.load()))
        return
    _room_check(tmp, nbytes)
    ds.to_netcdf(tmp, engine="h5netcdf")


def _to_zarr(ds: xr.Dataset, tmp: Path) -> None:
    import warnings

    # consolidated metadata: xr.open_zarr(path) with its defaults then opens the store
    # without a "failed to open with consolidated metadata" warning; zarr itself warns
    # that consolidation is not (yet) in the v3 spec, which is not the user's concern
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*[Cc]onsolidated metadata.*")
        ds.to_zarr(tmp, mode="w-", consolidated=True, zarr_format=3)


def write(dataset: xr.Dataset | xr.DataArray, path: str | os.PathLike, *,
          overwrite: bool = False) -> Path:
    """Write a dataset to NetCDF (``.nc``, h5netcdf) or Zarr (``.zarr``, v3), atomically.

    The store is written to a hidden temporary sibling and renamed onto ``path`` only
    when complete; an existing ``path`` (with ``overwrite=True``) is deleted only
    after the new one is in place. Attributes are made JSON-safe (see the module
    docstring); lazily loaded data (e.g. from :func:`open_segy`) is read while writing.

    Parameters
    ----------
    dataset : xarray.Dataset or xarray.DataArray
        A DataArray is written as a one-variable dataset (named ``"data"`` if it has
        no name; its attrs become the dataset's).
    path : str or path-like
        Target, ``.nc`` or ``.zarr``.
    overwrite : bool
        Replace an existing ``path``.

    Returns
    -------
    pathlib.Path
        The written path.

    Raises
    ------
    HorizonIOError
        ``path`` exists and ``overwrite`` is False; ``path`` is one of the dataset's
        input files (``attrs["source"]``); unknown suffix; or writing failed (nothing
        is left behind).
    """
    p = Path(path)
    _refuse_inputs(dataset, p)
    kind = _kind(p)
    ds = _prepare(dataset)
    check_target(p, overwrite=overwrite)
    writer = _to_netcdf if kind == "netcdf" else _to_zarr
    atomic_write(p, lambda tmp: writer(ds, tmp), what="NetCDF file" if kind == "netcdf"
                 else "Zarr store")
    return p


def read(path: str | os.PathLike) -> xr.Dataset:
    """Read a dataset written by :func:`write` (lazily), decoding the JSON attributes.

    Parameters
    ----------
    path : str or path
        A ``.nc`` file or ``.zarr`` store written by :func:`write`.

    Returns
    -------
    xarray.Dataset
        Equal to what was written; ``encoding["source"]`` names the file, so
        :func:`write` will not overwrite it with data still read from it.
    """
    p = Path(path)
    kind = _kind(p)
    name = display(path)
    if not p.exists():
        raise HorizonIOError(f"{name}: no such {'file' if kind == 'netcdf' else 'store'} — "
                             "check the path")
    try:
        if kind == "netcdf":
            if p.is_dir():
                raise HorizonIOError(f"{name}: is a directory, expected a NetCDF file")
            if p.stat().st_size == 0:
                raise HorizonIOError(f"{name}: the file is empty (0 bytes); expected NetCDF")
            ds = xr.open_dataset(p, engine="h5netcdf")
        else:
            ds = xr.open_dataset(p, engine="zarr", consolidated=False, chunks=None)
    except HorizonIOError:
        raise
    except Exception as exc:
        raise HorizonIOError(f"{name}: could not be read as "
                             f"{'NetCDF' if kind == 'netcdf' else 'Zarr'} "
                             f"({type(exc).__name__}: {exc}) — the file is corrupt, "
                             "incomplete or of another format") from exc
    ds = _map_attrs(ds, decode_attrs)
    ds.encoding["source"] = os.path.abspath(p)
    return ds
