"""Faults of the layered generator: planes with drag zones, tips and growth, and the
truth through them (output depths ``z'`` with ``z' - d(x, z') = event``, NaN where there
are none or several).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from horizon.errors import ParameterError

# --------------------------------------------------------------------------- faults


@dataclass(frozen=True)
class Fault:
    """A fault plane with a zone of drag, in array-index units.

    Parameters
    ----------
    throw : float
        Throw magnitude in samples (> 0), at the fault's centre.
    kind : {"normal", "reverse"}
        Normal: the hanging wall (the block above the plane) moves down; reverse: up.
    dip : float
        Horizontal run of the plane per sample of depth, traces per sample (0 = vertical).
        In sections the sign gives the direction: positive = the plane moves to larger
        trace index as it deepens. In volumes ``dip >= 0`` and ``azimuth`` gives it.
    width : float
        Zone width in traces (>= 1); the throw ramps smoothly from 0 to full across it
        (drag). ``1`` is a sharp plane.
    position : float or tuple of float
        Where the plane is at ``depth``: a trace index (sections) or ``(iline, xline)``
        indices (volumes). None = the middle of the section / volume.
    depth : float, optional
        Sample index at which the plane passes through ``position`` (default: middle).
    azimuth : float
        Volumes: the direction the plane dips toward (the hanging-wall side), degrees from
        the iline-index axis towards the xline-index axis. Ignored in sections.
    length : float, optional
        Volumes: half-length along strike, traces, of the throw profile
        ``throw * (1 - (u / length)^2)^2`` (``u`` along strike from ``position``), so the
        throw dies out at two tips; None = constant throw along strike (no tip).
    growth : float
        Change of the throw with depth, share of ``throw`` per 100 samples (a growth
        fault: positive = larger throw deeper); the throw at output depth ``z`` is
        ``throw * max(0, 1 + growth * (z - depth) / 100)``. 0 = constant.
    damage : float
        Amplitude loss in the fault zone, 0..1: the clean image is multiplied by
        ``1 - damage * exp(-s^2 / (2 h^2))`` (``s`` the distance from the zone's centre,
        traces, ``h = max(width / 2, 1)``), as fault zones image poorly. The truth keeps
        following the deformation (inside a dimmed zone it may sit slightly off the
        extremum). 0 = none.
    """

    throw: float
    kind: str = "normal"
    dip: float = 0.3
    width: float = 1.0
    position: object = None
    depth: float | None = None
    azimuth: float = 0.0
    length: float | None = None
    growth: float = 0.0
    damage: float = 0.0

    def check(self, ndim: int) -> None:
        """Raise ``ParameterError`` when a field is out of range.

        Parameters
        ----------
        ndim : int
            2 for a section, 3 for a volume (decides the form of ``position``).
        """
        if not (np.isfinite(self.throw) and self.throw > 0):
            raise ParameterError(f"Fault throw must be a finite number of samples > 0, got "
                                 f"{self.throw}; use kind='reverse' for the other sense")
        if self.kind not in ("normal", "reverse"):
            raise ParameterError(f"Fault kind must be 'normal' or 'reverse', got {self.kind!r}")
        if not np.isfinite(self.dip) or (ndim == 3 and self.dip < 0):
            raise ParameterError(f"Fault dip must be finite (and >= 0 in volumes, with "
                                 f"azimuth giving the direction), got {self.dip}")
        if not (np.isfinite(self.width) and self.width >= 1):
            raise ParameterError(f"Fault width must be >= 1 trace, got {self.width}")
        if self.length is not None and not self.length > 0:
            raise ParameterError(f"Fault length must be > 0 traces or None, got {self.length}")
        if not (np.isfinite(self.growth) and abs(self.growth) <= 5):
            raise ParameterError(f"Fault growth must be a share per 100 samples within "
                                 f"+-5, got {self.growth}")
        if not (np.isfinite(self.damage) and 0 <= self.damage <= 1):
            raise ParameterError(f"Fault damage must be in [0, 1], got {self.damage}")
        if self.position is not None:
            p = np.atleast_1d(np.asarray(self.position, dtype=np.float64))
            if p.size != ndim - 1 or not np.all(np.isfinite(p)):
                raise ParameterError(f"Fault position must be {ndim - 1} finite index(es), "
                                     f"got {self.position}")


def _ramp(s, width):
    """Share of the throw at signed distance ``s`` (traces, > 0 on the hanging wall)."""
    if width <= 1:
        return (s >= 0).astype(np.float64)
    r = np.clip(s / width + 0.5, 0.0, 1.0)
    return r * r * (3.0 - 2.0 * r)  # smoothstep: drag bends the layers into the plane


def _signed_distance(fault, coords, z, n_samples, ndim):
    """Horizontal distance (traces) of output points from the plane, > 0 on the hanging
    wall; with the along-strike coordinate (volumes, else None) and the plane's depth."""
    zc = (n_samples - 1) / 2.0 if fault.depth is None else float(fault.depth)
    if ndim == 2:
        xf = float(fault.position) + fault.dip * (z - zc)
        side = 1.0 if fault.dip >= 0 else -1.0
        return side * (coords[..., 0] - xf), None, zc
    i0, j0 = (float(v) for v in fault.position)
    az = np.deg2rad(fault.azimuth)
    di, dj = coords[..., 0] - i0, coords[..., 1] - j0
    s = di * np.cos(az) + dj * np.sin(az) - fault.dip * (z - zc)
    return s, -di * np.sin(az) + dj * np.cos(az), zc


def _fault_fields(fault, coords, z, n_samples, ndim):
    """``(share, throw)`` of one fault at output points; coords ``(..., ndim - 1)``."""
    s, u, zc = _signed_distance(fault, coords, z, n_samples, ndim)
    t = (1.0 if fault.kind == "normal" else -1.0) * fault.throw
    if u is not None and fault.length is not None:
        q = np.clip(1.0 - (u / fault.length) ** 2, 0.0, 1.0)
        t = t * q * q
    if fault.growth:
        t = t * np.maximum(0.0, 1.0 + fault.growth * (z - zc) / 100.0)
    return _ramp(s, fault.width), t * np.ones_like(s)


def _displacement(faults, coords, z, n_samples, ndim):
    """Total vertical displacement (samples, positive down) at output ``(coords, z)``."""
    d = np.zeros(np.broadcast(coords[..., 0], z).shape)
    for f in faults:
        share, t = _fault_fields(f, coords, z, n_samples, ndim)
        d += share * t
    return d


def _map_truth(events, faults, lateral, n_samples, ndim, pad):
    """Output positions ``z'`` with ``z' - d(x, z') = event``; NaN unless exactly one."""
    grid = np.arange(-pad, n_samples + pad, 0.5)
    coords = np.stack(np.meshgrid(*[np.arange(m, dtype=np.float64) for m in lateral],
                                  indexing="ij"), axis=-1)
    cz = coords[..., None, :]
    g = grid - _displacement(faults, cz, grid, n_samples, ndim)  # (*lateral, m)
    out = np.full(events.shape, np.nan)
    step = float(grid[1] - grid[0])
    # steepest continuous slope of g (ramps of drag zones); a larger change over one grid
    # cell is a sharp plane's jump, next to which a solution can hide inside the cell
    slope = 1.0 + sum(f.throw * abs(f.dip) * 1.5 / f.width for f in faults if f.width > 1)
    slope += sum(f.throw * abs(f.growth) / 100.0 for f in faults)
    lim = slope * step * 1.0001 + 1e-9
    jumpy = np.abs(np.diff(g, axis=-1)) > lim
    for e in range(events.shape[0]):
        ev = events[e]
        a = g[..., :-1] - ev[..., None]
        b = g[..., 1:] - ev[..., None]
        cross = ((a <= 0) & (b > 0)) | ((a >= 0) & (b < 0))
        hidden = (jumpy & ((np.abs(a) <= lim) | (np.abs(b) <= lim))).any(axis=-1)
        rank = np.cumsum(cross, axis=-1)
        n_valid = np.zeros(ev.shape, dtype=np.int64)
        first = np.full(ev.shape, np.nan)
        for c in range(1, int(rank.max(initial=0)) + 1):
            sel = cross & (rank == c)
            has = sel.any(axis=-1)
            k = np.argmax(sel, axis=-1)
            lo, hi = grid[k], grid[k + 1]
            fa = np.take_along_axis(a, k[..., None], -1)[..., 0]
            for _ in range(30):  # bisection on the exact displacement (to 5e-10 samples)
                mid = 0.5 * (lo + hi)
                fm = mid - _displacement(faults, coords, mid, n_samples, ndim) - ev
                left = np.sign(fm) == np.sign(fa)
                lo = np.where(left, mid, lo)
                fa = np.where(left, fm, fa)
                hi = np.where(left, hi, mid)
            z = 0.5 * (lo + hi)
            res = np.abs(z - _displacement(faults, coords, z, n_samples, ndim) - ev)
            # a sign change across a sharp plane's jump is no solution (the residual there
            # is the jump): only continuous crossings count
            valid = has & (res < 1e-6)
            first = np.where(valid & (n_valid == 0), z, first)
            n_valid += valid
        out[e] = np.where((n_valid == 1) & ~hidden & np.isfinite(ev), first, np.nan)
    return out
