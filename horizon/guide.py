"""Tracing from an existing horizon: the guide gives the seeds and a prior.

``horizon.trace_surface(volume, guide=surface)`` calls :func:`trace_guided`:

1. The guide (a grid from :func:`horizon.io.open_surface`, a file path, a
   :class:`Surface`, a Dataset or an array of sample indices) is placed on the volume's
   traces and its mean waveform (the *reference*) is taken from the data along it.
2. *Seeds*: the guide point where the data match the reference best (on a coarse
   lattice, at least 6 traces from the guide's own steps, i.e. its faults, and near
   the volume's centre on a tie) seeds the tracer; untraced parts of the guide are seeded again, for a few
   rounds, so one seed stopped by a fault does not leave half the guide untraced.
3. *Prior*: where the traced horizon departs from the guide by more than
   ``agree_fraction`` of the period, the guide, moved to the best match of the
   reference within that distance, replaces the pick (flag :data:`FLAG_FROM_GUIDE`),
   unless the tracer was sure (confident, not flagged) and the data match the
   reference better at the pick than at the guide: then the pick is kept and flagged
   :data:`FLAG_GUIDE_DISAGREE`, which is where an interpreter should look. Guide points the tracer did not reach are filled
   the same way; outside the guide the tracer extends the horizon.
"""

from __future__ import annotations

import math
import os
import time
from typing import NamedTuple

import numpy as np

from . import _names as N
from .errors import DataError
from .surface import FLAG_DISAGREE, FLAG_SUSPECT, Surface

__all__ = ["FLAG_FROM_GUIDE", "FLAG_GUIDE_DISAGREE", "guide_on_volume", "trace_guided"]

#: The data disagree with the guide here (> agree_fraction of the period); the traced
#: value, which the tracer was confident in, is kept.
FLAG_GUIDE_DISAGREE = N.FLAG_GUIDE_DISAGREE
#: The value is the guide moved to the best match of its waveform nearby (the tracer
#: did not reach this point, or was unsure and disagreed with the guide).
FLAG_FROM_GUIDE = N.FLAG_FROM_GUIDE


def guide_on_volume(guide, volume, shape, g) -> np.ndarray:
    """The guide as sample indices ``(n_il, n_xl)`` on the volume's traces (NaN: none).

    Parameters
    ----------
    guide : str, path, Surface, xarray.Dataset / DataArray or ndarray
        A file (read with :func:`horizon.io.open_surface` on the volume), a traced
        surface, a twt (or depth) grid over (iline, xline) with the volume's line
        numbers, or an array of sample indices of shape (n_il, n_xl).
    volume : the volume passed to trace_surface
    shape : tuple
        The volume's array shape.
    g : dict
        The volume's geometry (``surface._prepare_input``).
    """
    ni, nx, _ = shape
    if isinstance(guide, (str, os.PathLike)):
        from .io.grids import open_surface

        if not hasattr(volume, "dims"):
            raise DataError("a guide file needs a volume with iline / xline coordinates "
                            "(a DataArray as open_segy returns) to be placed on")
        guide = open_surface(guide, volume)
    if isinstance(guide, Surface):
        z = np.asarray(guide.sample_index, dtype=float)
        if z.shape != (ni, nx):
            raise DataError(f"the guide surface has shape {z.shape}; the volume has "
                            f"{(ni, nx)} traces")
        return z
    if hasattr(guide, "to_dataset") and not hasattr(guide, "dims"):
        guide = guide.to_dataset()
    if hasattr(guide, "data_vars"):  # a Dataset
        if "sample_index" in guide.data_vars and g["vcoord"] is None:
            guide = guide["sample_index"]
        else:
            v = next((k for k in (N.TWT, N.DEPTH, N.SAMPLES, "sample_index")
                      if k in guide.data_vars), None)
            if v is None:
                raise DataError(f"the guide has no twt / depth variable "
                                f"({sorted(map(str, guide.data_vars))})")
            guide = guide[v]
    if hasattr(guide, "dims"):
        if set(guide.dims) != {N.ILINE, N.XLINE}:
            raise DataError(f"the guide has dims {tuple(map(str, guide.dims))}; expected "
                            "(iline, xline)")
        da = guide.transpose(N.ILINE, N.XLINE)
        il, xl = np.asarray(g["il"]), np.asarray(g["xl"])
        gil, gxl = np.asarray(da[N.ILINE].values), np.asarray(da[N.XLINE].values)
        common_i = np.isin(il, gil).sum()
        common_x = np.isin(xl, gxl).sum()
        if common_i == 0 or common_x == 0:
            raise DataError(f"the guide's lines (iline {gil.min():g}..{gil.max():g}, xline "
                            f"{gxl.min():g}..{gxl.max():g}) do not overlap the volume's "
                            f"(iline {il.min():g}..{il.max():g}, xline {xl.min():g}.."
                            f"{xl.max():g})")
        vals = np.asarray(da.reindex({N.ILINE: il, N.XLINE: xl}).values, dtype=float)
        if da.name == "sample_index" or g["vcoord"] is None:
            return vals
        c = np.asarray(g["vcoord"], dtype=float)
        return np.interp(vals, c, np.arange(c.size), left=np.nan, right=np.nan) * np.where(
            np.isfinite(vals), 1.0, np.nan)
    z = np.asarray(guide, dtype=float)
    if z.shape != (ni, nx):
        raise DataError(f"a guide array must have the volume's trace shape {(ni, nx)}; got "
                        f"{z.shape}")
    return z


def _lattice(mask: np.ndarray, n: int = 12) -> tuple[np.ndarray, np.ndarray]:
    ni, nx = mask.shape
    si, sx = max(1, ni // n), max(1, nx // n)
    I, J = np.meshgrid(np.arange(si // 2, ni, si), np.arange(sx // 2, nx, sx), indexing="ij")
    I, J = I.ravel(), J.ravel()
    keep = mask[I, J]
    if not keep.any():
        I, J = np.nonzero(mask)
        return I, J
    return I[keep], J[keep]


def _away_from_steps(gz: np.ndarray, mask: np.ndarray, step: float = 3.0,
                     dist: float = 6.0) -> np.ndarray:
    """``mask`` restricted to points at least ``dist`` traces from a lateral step of the
    guide larger than ``step`` samples (its faults), where there are such points: an
    interpreter seeds away from faults, and so does the tracer."""
    from scipy.ndimage import distance_transform_edt

    steps = np.zeros(gz.shape, bool)
    with np.errstate(invalid="ignore"):
        di = np.abs(np.diff(gz, axis=0)) > step
        dj = np.abs(np.diff(gz, axis=1)) > step
    steps[:-1] |= di
    steps[1:] |= di
    steps[:, :-1] |= dj
    steps[:, 1:] |= dj
    if not steps.any():
        return mask
    far = mask & (distance_transform_edt(~steps) >= dist)
    return far if far.any() else mask


def _best_seed(vol, gz, mask, ref, radius, g) -> tuple[int, int, float] | None:
    from ._repick import match_reference

    mask = _away_from_steps(gz, mask)
    ii, jj = _lattice(mask)
    if ii.size == 0:
        return None
    pos, ncc = match_reference(vol, ii, jj, gz[ii, jj], ref, radius)
    score = np.where(np.isfinite(pos), ncc, -np.inf)
    # the volume's centre wins ties: a seed in the middle reaches most of it
    ci, cj = (mask.shape[0] - 1) / 2, (mask.shape[1] - 1) / 2
    dist = np.hypot(ii - ci, jj - cj) / max(mask.shape)
    k = int(np.argmax(score - 0.05 * dist))
    if not np.isfinite(score[k]):
        return None
    return int(ii[k]), int(jj[k]), float(pos[k])


def _extend_from_edge(volume, gz, have, allowed, picks, vol, ref, radius, tol,
                      surf, agree_fraction, kwargs, seeds_used) -> int:
    """Re-trace the part outside the guide from a seed on the guide's edge; returns the
    number of points replaced. ``picks`` is ``(Z, C, F, Q)``: sample index, confidence,
    flags and similarity of the guided surface, updated in place."""
    from scipy.ndimage import binary_dilation

    from . import surface as S

    Z, C, F, Q = picks

    outside = allowed & ~have
    if outside.sum() < max(4, 0.01 * outside.size):
        return 0
    edge = have & binary_dilation(outside, iterations=3)
    with np.errstate(invalid="ignore"):
        sound = edge & np.isfinite(Z) & (np.abs(Z - gz) <= tol) & (
            (F & (FLAG_GUIDE_DISAGREE | FLAG_DISAGREE | FLAG_SUSPECT)) == 0)
    if not sound.any():
        return 0
    sd = _best_seed(vol, np.where(sound, Z, np.nan), sound, ref, radius, None)
    if sd is None:
        return 0
    extra = S.trace_surface(volume, sd, params=surf.params, event=surf.event,
                            agree_fraction=agree_fraction, **kwargs)
    band = edge & np.isfinite(Z)  # inside the guide: Z is the guided result there

    def agreement(z):
        with np.errstate(invalid="ignore"):
            return float(np.mean(np.abs(z[band] - Z[band]) <= tol)) if band.any() else 0.0

    # the trace that continues the guided horizon better at the edge wins outside it
    if agreement(extra.sample_index) <= agreement(surf.sample_index):
        return 0
    take = outside & np.isfinite(extra.sample_index)
    Z[take], C[take], F[take], Q[take] = (extra.sample_index[take], extra.confidence[take],
                                          extra.flags[take], extra.similarity[take])
    seeds_used.append([float(v) for v in extra.seed_index])
    return int(take.sum())


class _Guided(NamedTuple):
    """The guide on the volume and what is matched against it."""

    gz: np.ndarray  # guide sample index per trace (NaN: none), shape (n_il, n_xl)
    have: np.ndarray  # bool: a guide point inside the region traced
    vol: np.ndarray  # the volume, NaN replaced by 0
    ref: np.ndarray  # the reference wavelet along the guide
    radius: int  # samples searched around the guide
    g: dict  # the volume's geometry


def _guide_region(guide, volume, arr: np.ndarray, g: dict, kwargs: dict):
    """``(gz, have, allowed)``: the guide's sample index on the volume (NaN outside it),
    where it has a point in the region traced, and that region (roi and mask)."""
    from . import surface as S

    gz = guide_on_volume(guide, volume, arr.shape, g)
    ns = arr.shape[2]
    gz = np.where((gz >= 0) & (gz <= ns - 1), gz, np.nan)
    allowed = np.ones(arr.shape[:2], bool)
    if kwargs.get("roi") is not None:
        allowed &= S._roi_mask(kwargs["roi"], arr.shape[:2], g)
    m = kwargs.get("mask")
    if m is not None and np.asarray(m).shape == arr.shape[:2]:
        allowed &= ~np.asarray(m, bool)
    have = np.isfinite(gz) & allowed
    if not have.any():
        raise DataError("the guide has no point inside the volume (or the region of "
                        "interest)")
    return gz, have, allowed


def _seed_the_holes(volume, gd: _Guided, surf, picks, rounds: int, agree_fraction: float,
                    kwargs: dict, seeds_used: list) -> None:
    """Up to ``rounds`` extra traces from the best guide point the tracer has not
    reached; their picks fill ``picks`` (``(Z, C, F, Q)``, in place) where it had none."""
    from . import surface as S

    Z, C, F, Q = picks
    n_guide = int(gd.have.sum())
    for _ in range(rounds):
        holes = gd.have & ~np.isfinite(Z)
        if holes.sum() < max(4, 0.01 * n_guide):
            break
        sd = _best_seed(gd.vol, gd.gz, holes, gd.ref, gd.radius, gd.g)
        if sd is None:
            break
        extra = S.trace_surface(volume, sd, params=surf.params, event=surf.event,
                                agree_fraction=agree_fraction, **kwargs)
        new = ~np.isfinite(Z) & np.isfinite(extra.sample_index)
        if not new.any():
            break
        Z[new], C[new], F[new], Q[new] = (extra.sample_index[new], extra.confidence[new],
                                          extra.flags[new], extra.similarity[new])
        seeds_used.append([float(v) for v in extra.seed_index])


def _apply_prior(vol, gz, have, ref, picks, tol: float, limits: tuple[float, float, float]):
    """The guide as the prior: where the pick disagrees with the guide by more than
    ``tol`` samples (or is missing), the guide's best match within ``tol`` replaces it,
    unless the tracer was sure and the data support its pick better. ``limits`` is
    ``(c_min, min_ncc, ncc_margin)``. Updates ``picks`` (``(Z, C, F, Q)``) in place;
    returns the number of points replaced and where pick and guide still disagree."""
    from ._repick import match_reference

    Z, C, F, _ = picks
    c_min, min_ncc, ncc_margin = limits
    rad = max(1, math.ceil(tol))
    with np.errstate(invalid="ignore"):
        dz = np.abs(Z - gz)
        disagree = np.isfinite(dz) & (dz > tol)
    unsure = (C < c_min) | ((F & (FLAG_DISAGREE | FLAG_SUSPECT)) != 0)
    replace_m = (disagree & have) | (have & ~np.isfinite(Z))
    n_replaced = 0
    if replace_m.any():
        ii, jj = np.nonzero(replace_m)
        pos, ncc = match_reference(vol, ii, jj, gz[ii, jj], ref, rad)
        # the traced pick stays only where the tracer was sure AND the data support it
        # better than the guide's position (the guide is the prior: a tie is its)
        _, ncc_t = match_reference(vol, ii, jj, Z[ii, jj], ref, 0)
        with np.errstate(invalid="ignore"):
            ok = np.isfinite(pos) & (ncc >= min_ncc) & (np.abs(pos - gz[ii, jj]) <= tol)
            keep_trace = np.isfinite(Z[ii, jj]) & ~unsure[ii, jj] & (
                np.nan_to_num(ncc_t, nan=-1.0) > ncc + ncc_margin)
        ok &= ~keep_trace
        ii, jj = ii[ok], jj[ok]
        Z[ii, jj] = pos[ok]
        F[ii, jj] = FLAG_FROM_GUIDE
        C[ii, jj] = 0.5 * np.clip(ncc[ok], 0.0, 1.0)
        n_replaced = int(ok.sum())
    with np.errstate(invalid="ignore"):
        still = np.isfinite(Z) & np.isfinite(gz) & (np.abs(Z - gz) > tol)
    F[still] |= FLAG_GUIDE_DISAGREE
    return n_replaced, still


def trace_guided(volume, guide, seed=None, *, params=None, event: str = "auto",
                 agree_fraction: float = 0.5, guide_rounds: int = 3, c_min: float = 0.5,
                 min_ncc: float = 0.3, ncc_margin: float = 0.05, recorder=None,
                 **kwargs) -> Surface:
    """Trace a horizon guided by an existing one (see the module docstring).

    Parameters
    ----------
    volume
        As for :func:`horizon.trace_surface`.
    guide
        See :func:`guide_on_volume`.
    seed : optional
        A seed to start from; default: the guide point that matches the data best.
    params, event, agree_fraction
        As for :func:`trace_surface`.
    guide_rounds : int
        Extra seeds placed in parts of the guide the tracer has not reached.
    c_min : float
        Traced points below this confidence (or flagged) yield to the guide.
    min_ncc : float
        Smallest correlation with the reference for a guide point to be used.
    ncc_margin : float
        Where pick and guide disagree, the pick is kept only when the tracer was sure
        and its correlation with the reference beats the guide's by this margin.
    **kwargs
        Passed to :func:`trace_surface` (roi, mask, order, workers, fill_rounds,
        progress).

    Returns
    -------
    Surface
        ``info["guide"]`` counts the seeds, the points taken from the guide and the
        points where the data disagree with it; flags 32 and 64 mark them.
    """
    from . import surface as S
    from ._repick import reference_wavelet
    from .bricks import LazyVolume
    from .multi_rebuild import rebuild as _rebuild
    from .params import TraceParams

    t0 = time.perf_counter()
    arr, g = S._prepare_input(volume)
    if isinstance(arr, LazyVolume):
        # the joint / guided steps work on the whole volume (bounded reads: one-horizon
        # trace_surface only)
        arr = arr.read()
    gz, have, allowed = _guide_region(guide, volume, arr, g, kwargs)
    p = params if params is not None else TraceParams.seismic(event=event)
    vol = arr if np.isfinite(arr).all() else np.nan_to_num(arr)
    W = p.half_window
    ref = reference_wavelet(vol, gz, have, W)
    if ref is None:
        raise DataError("the volume has no signal along the guide")
    radius = max(2, W // 2)
    if seed is None:
        seed = _best_seed(vol, gz, have, ref, radius, g)
        if seed is None:
            raise DataError("no guide point matches the data; check the guide is on this "
                            "volume (and in its vertical units)")
    surf = S.trace_surface(volume, seed, params=p, event=event,
                           agree_fraction=agree_fraction, **kwargs)
    seeds_used = [[float(v) for v in surf.seed_index]]
    picks = (surf.sample_index.copy(), surf.confidence.copy(), surf.flags.astype(N.FLAG_DTYPE),
             surf.similarity.copy())
    _seed_the_holes(volume, _Guided(gz, have, vol, ref, radius, g), surf, picks,
                    guide_rounds, agree_fraction, kwargs, seeds_used)
    # the prior
    tol = agree_fraction * surf.period
    n_replaced, still = _apply_prior(vol, gz, have, ref, picks, tol,
                                     (c_min, min_ncc, ncc_margin))
    # beyond the guide only the tracer speaks: trace again from the guide's edge (so the
    # tracer need not cross, e.g., a fault between the first seed and the edge) and
    # keep, outside the guide, the trace that continues the guided horizon best at the
    # edge
    n_extended = _extend_from_edge(volume, gz, have, allowed, picks, vol, ref,
                                   radius, tol, surf, agree_fraction, kwargs, seeds_used)
    Z, C, F, Q = picks
    valid_arr = arr if np.isfinite(arr).all() else np.where(np.isfinite(arr), arr, np.nan)
    base = _rebuild(surf, vol, Z, C, F, valid_arr)
    # the tracer's similarity where it traced (also by the extra seeds)
    sim = np.where(np.isfinite(Q) & np.isfinite(Z) & ((F & FLAG_FROM_GUIDE) == 0), Q,
                   np.nan)
    info = dict(base.info)
    info["guide"] = {
        "points": int(have.sum()), "seeds": seeds_used, "from_guide": n_replaced,
        "extended_from_edge": n_extended,
        "disagree": int(still.sum()), "tolerance_samples": float(tol),
        "seconds": time.perf_counter() - t0,
    }
    out = Surface(sample_index=base.sample_index, similarity=sim,
                  confidence=base.confidence, flags=base.flags, amplitude=base.amplitude,
                  dip_iline=base.dip_iline, dip_xline=base.dip_xline, period=base.period,
                  seed_index=base.seed_index, params=base.params, event=base.event,
                  info=info, backbone=base.backbone, _geom=base._geom)
    if recorder is not None and hasattr(recorder, "log_surface"):
        recorder.log_surface(volume, out)
    return out
