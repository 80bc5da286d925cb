"""The commands on results: ``export``, ``attributes``, ``plot``, ``convert``."""
from __future__ import annotations

import sys
import time
from pathlib import Path

from .options import _load_volume, _multi_paths, _say, _segy_kwargs
from .report import UsageError


def cmd_export(args) -> int:
    from .. import io
    from ..errors import HorizonIOError

    ds = io.read(args.file)
    fmt = args.format
    one_per_file = fmt != "gpkg"
    if "horizon" in ds.dims and args.horizon is None and ds.sizes["horizon"] > 1 and \
            one_per_file:
        names = [str(h) for h in ds["horizon"].values]
        targets = _multi_paths(args.output, names)
    else:
        names = [args.horizon] if args.horizon is not None else [None]
        targets = [Path(args.output)]
    if not args.overwrite:
        for t in targets:
            if t.exists():
                raise HorizonIOError(f"{t} already exists; pass --overwrite to replace it")
    for name, t in zip(names, targets):
        sel = ds
        if fmt == "gpkg" and name is None and "horizon" in ds.dims and ds.sizes["horizon"] > 1:
            raise UsageError("--format gpkg writes one horizon: choose it with --horizon")
        io.export_surface(sel, t, format=fmt, var=args.var, horizon=name,
                          overwrite=args.overwrite)
        _say(args, f"wrote {t}")
    return 0


def cmd_attributes(args) -> int:
    from .. import io
    from ..surface_attributes import attributes

    suffix = Path(args.file).suffix.lower()
    vol = _load_volume(args.volume, args.var)
    if vol.ndim != 3:
        from ..errors import DataError

        raise DataError(f"{args.volume}: expected a 3-D volume, got dims {list(vol.dims)}")
    if not args.overwrite and Path(args.out).exists():
        from ..errors import HorizonIOError

        raise HorizonIOError(f"{args.out} already exists; pass --overwrite to replace it")
    result = io.read(args.file) if suffix in (".nc", ".zarr") else io.open_surface(
        args.file, vol)
    att = attributes(result, vol.load(), window=args.window)
    io.write(att, args.out, overwrite=args.overwrite)
    names = sorted(k for k in att.data_vars)
    _say(args, f"wrote {args.out} ({', '.join(names)})")
    return 0


def cmd_plot(args) -> int:
    from .. import io
    from ..errors import HorizonIOError
    from ..plot import plot_map, plot_section

    out = Path(args.output)
    if out.exists() and not args.overwrite:
        raise HorizonIOError(f"{out} already exists; pass --overwrite to replace it")
    size = None
    if args.size:
        try:
            w, h = (float(x) for x in args.size.lower().split("x"))
        except ValueError:
            raise UsageError(f"--size {args.size!r}: expected WxH in inches, e.g. 12x8") \
                from None
        size = (w, h)
    ds = io.read(args.file)
    if args.section:
        key, sep, val = args.section.partition("=")
        if not sep or key.strip() not in ("iline", "xline"):
            raise UsageError(f"--section {args.section!r}: expected iline=N or xline=N")
        try:
            num = float(val)
        except ValueError:
            raise UsageError(f"--section {args.section!r}: {val!r} is not a number") from None
        if not args.volume:
            raise UsageError("--section needs the VOLUME argument")
        vol = _load_volume(args.volume, args.var)
        kw = {key.strip(): num}
        plot_section(ds, vol, out, size=size or (10.0, 6.0), dpi=args.dpi, **kw)
    else:
        plot_map(ds, out, size=size, dpi=args.dpi)
    _say(args, f"wrote {out}")
    return 0


def cmd_convert(args) -> int:
    from ..io import convert

    t0 = time.perf_counter()
    convert(args.file, args.out, overwrite=args.overwrite,
            segy_kwargs=_segy_kwargs(args, args.file) or None,
            progress=None if args.quiet else (lambda m: print(m, file=sys.stderr)))
    _say(args, f"wrote {args.out} ({time.perf_counter() - t0:.1f} s)")
    return 0
