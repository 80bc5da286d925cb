"""The one provenance builder of every result (curves, tracks, surfaces, stores) and the
package version.

The version comes from the installed distribution's metadata, not from
``horizon/__init__``: so modules that record provenance do not import the package root
back (no import circle).
"""

from __future__ import annotations

import datetime as _dt
import os
from functools import lru_cache
from typing import Any

__all__ = ["provenance", "version"]


@lru_cache(maxsize=1)
def version() -> str:
    """The installed version of horizon (``"0.1.0"`` when running from a source tree
    that was never installed)."""
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as _dist_version

    try:
        return _dist_version("horizon")
    except PackageNotFoundError:  # pragma: no cover - source tree, not installed
        return "0.1.0"


def provenance(**items: Any) -> dict:
    """A provenance record for ``attrs``: software, version, UTC time and ``items``.

    Parameters
    ----------
    **items
        Anything worth recording, e.g. ``function="horizon.trace_curve"``,
        ``source="f3.sgy"`` (the input path, or a list of paths, which
        :func:`horizon.io.write` will then refuse to overwrite), ``seed=...``. Values
        may be dicts or lists: :func:`horizon.io.write` stores them as JSON.

    Returns
    -------
    dict
        ``{"software": "horizon", "horizon_version": "0.1.0",
        "created": "2026-01-01T12:00:00+00:00", **items}``; paths given as
        ``os.PathLike`` are turned into strings.

    Examples
    --------
    >>> rec = provenance(function="horizon.trace_curve", source="line.sgy")
    >>> rec["software"], rec["function"], rec["source"]
    ('horizon', 'horizon.trace_curve', 'line.sgy')
    """
    rec: dict[str, Any] = {
        "software": "horizon",
        "horizon_version": version(),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }
    for k, v in items.items():
        if isinstance(v, os.PathLike):
            v = os.fspath(v)
        elif isinstance(v, (list, tuple)):
            v = [os.fspath(x) if isinstance(x, os.PathLike) else x for x in v]
        rec[k] = v
    return rec
