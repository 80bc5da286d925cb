"""Several horizons at once: traced one by one, then made consistent with each other.

:func:`trace_surfaces` traces one horizon per seed with :func:`horizon.trace_surface`
(the work that is the same for every horizon -- the input array, trace statistics,
validity, the amplitude scale, the thread pool -- done once: ``trace_surface(...,
_shared=)``) and then runs a *joint step* over neighbouring horizons (the seeds are
listed top first, which fixes the order). Before tracing, each seed is placed on the
event its sample names (:func:`seed_on_event`: the extremum nearest the sample in the
aligned stack of its neighbourhood, on a trace whose own data agree), so noise on the
seed's trace does not shift the whole horizon.

00. Joint patch offsets (:func:`horizon.multi_joint.joint_offsets`): every horizon is
   cut into patches at its steps; where the isochron between two neighbours steps as
   one of them changes patch, one of the two took another throw (or cycle) than the
   other. One offset per patch of every horizon, solved for all horizons at once in
   the L1 sense, with a prior that holds confident patches: the less certain horizon
   takes the throw its neighbours take. Moved patches are snapped to their waveform
   and kept only where the data match at least as well.
0. The stack votes (:func:`stack_vote`): every horizon predicts the others through
   their local isochrons, weighted by its confidence; where the certain horizons agree
   on a position that an unsure one did not pick (it skipped a cycle, or missed the
   throw they took across a fault), the unsure one is re-picked there.
1. The isochron (thickness) between neighbours is continuous where both picks are
   sound, also across a fault both take with the same throw. Its local estimate (the
   median over a box of trusted points: confident, unflagged, and connected to the
   seeds' trace without an isochron step, see :func:`continuous_region`) predicts each
   horizon from its neighbour.
2. Where an isochron departs from that estimate by more than ``dev_fraction`` of the
   period, or two horizons come closer than ``min_separation``, one of the two picks
   is wrong (a cycle skip, or one horizon missed a throw its neighbour took): the one
   whose *other* isochron is also off, else the one that gains more correlation with
   its reference waveform by moving, is re-picked at the best match of its reference
   within ``agree_fraction`` of the period of the prediction (flag
   :data:`FLAG_NEIGHBOUR`). The data decide: a trusted pick only moves to a better
   match, and not where that breaks its other isochron.
3. Where one horizon is traced and its neighbour is not (it stopped at a fault, a
   noisy patch), the neighbour is filled the same way.
4. Across faults the isochron does not hold: where a fault dips, one horizon has
   crossed it and its neighbour not yet, and between the two the isochron of two right
   horizons is off by the throw. So the points of a horizon joined to its seed by
   steps its own data allow (:func:`horizon.multi_joint.data_connected`: the seed's
   patch under the tall-window cuts of the global step) are put back where the stages
   above moved them, and every other move is kept only where the tall window of the
   moved trace at its new place matches those points nearby at least as well as at
   its old place (``info["protected_restored"]``, ``info["moves_refused"]``; a refused
   point keeps its pick, flagged :data:`horizon._names.FLAG_SPLIT`: the neighbours
   and the data disagree there).
5. Across each border between the set's fault blocks (the map cut wherever any
   horizon steps) every horizon should take about the same throw: a horizon whose
   isochron to the others changes there by the same amount of at least half a period
   (it ramped across a smeared zone, or skipped a cycle) is moved by it beyond the
   border; with a single other horizon, the one whose move its data favour
   (:func:`horizon.multi_throws.set_throws`; ``info["throw_moved"]``,
   ``info["throw_blocks"]``, ``info["throw_refused"]``).
6. Finally the order is enforced: wherever two horizons still come closer than
   ``min_separation`` the less confident point is removed, so the result never has a
   crossing or a contact.

Seeds that would force a crossing are refused before anything is traced.
"""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from . import _names
from ._memory import with_small_pages
from .errors import ParameterError, SeedError
from .surface import (
    Surface,
    trace_surface,
)
from .tracing.seeds import _lag_ncc, check_seed_stack, seed_on_event  # noqa: F401

__all__ = ["FLAG_NEIGHBOUR", "Surfaces", "trace_surfaces"]

#: Re-picked or filled from a neighbouring horizon and the isochron between them.
FLAG_NEIGHBOUR = _names.FLAG_NEIGHBOUR

# the joint step lives in its own module; these names stay reachable here
from .multi_rebuild import rebuild as _rebuild  # noqa: F401 - guide, multi_reseed
from .multi_rebuild import set_arrays
from .multi_joint import (  # noqa: F401 - re-exported: the joint step's public pieces
    continuous_region,
    joint_step,
    stack_vote,
)


@dataclass
class Surfaces:
    """Several traced horizons, ordered top to bottom, that never cross.

    Attributes
    ----------
    surfaces : list of Surface
        One per horizon, after the joint step.
    names : list of str
    independent : list of Surface
        The horizons as traced alone (before the joint step), for comparison.
    info : dict
        Timings and counts of the joint step (``offset_patches``, ``offset_moved``,
        ``voted``, ``vote_filled``, ``repicked``, ``filled``, ``protected_restored``,
        ``moves_refused``, ``throw_moved``, ``throw_blocks``, ``throw_refused``,
        ``throw_split``, ``removed_for_order``; per horizon), and ``seeds_moved`` (per seed, see ``trace_surfaces(seed_stack=)``).
    """

    surfaces: list[Surface]
    names: list[str]
    independent: list[Surface] = field(default_factory=list, repr=False)
    info: dict = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.surfaces)

    def __getitem__(self, k) -> Surface:
        if isinstance(k, str):
            return self.surfaces[self.names.index(k)]
        return self.surfaces[k]

    def _stack(self, name: str) -> np.ndarray:
        return np.stack([getattr(s, name) for s in self.surfaces])

    @property
    def sample_index(self) -> np.ndarray:
        """(n_horizons, n_il, n_xl) sub-sample positions, NaN where not traced."""
        return self._stack("sample_index")

    @property
    def similarity(self) -> np.ndarray:
        """(n_horizons, n_il, n_xl)."""
        return self._stack("similarity")

    @property
    def confidence(self) -> np.ndarray:
        """(n_horizons, n_il, n_xl)."""
        return self._stack("confidence")

    @property
    def flags(self) -> np.ndarray:
        """(n_horizons, n_il, n_xl) uint8 bit fields (surface flags plus 16)."""
        return self._stack("flags")

    @property
    def vertical(self) -> np.ndarray:
        """(n_horizons, n_il, n_xl) in the volume's vertical units."""
        return self._stack("vertical")

    def crossings(self) -> int:
        """Number of (trace, neighbour pair) where the lower horizon is not below.

        Returns
        -------
        int
            The count; 0 for correctly ordered horizons.
        """
        z = self.sample_index
        with np.errstate(invalid="ignore"):
            return int(np.sum(np.diff(z, axis=0) <= 0))

    def to_dataset(self):
        """The horizons as one :class:`xarray.Dataset` over ``(horizon, iline, xline)``.

        Every per-point variable of :meth:`Surface.to_dataset` (twt, sample_index,
        amplitude, similarity, confidence, dips, flags, backbone), plus ``isochron``
        over ``(interval, iline, xline)``, and per horizon ``event`` and ``period``.

        Returns
        -------
        xarray.Dataset
            As above; :func:`horizon.io.write` stores it.
        """
        import xarray as xr

        parts = [s.to_dataset() for s in self.surfaces]
        ds = xr.concat(parts, dim=xr.DataArray(self.names, dims="horizon", name="horizon"),
                       data_vars="all", coords="minimal", compat="override",
                       combine_attrs="drop_conflicts")
        ds["event"] = ("horizon", [s.event for s in self.surfaces])
        ds["period"] = ("horizon", [float(p.attrs["period"]) for p in parts])
        ds["period"].attrs["units"] = parts[0].attrs.get("period_units", "")
        for k in ("seed", "seed_index", "event", "period", "period_samples", "info",
                  "params"):
            ds.attrs.pop(k, None)
        ds.attrs["seeds"] = json.dumps([json.loads(p.attrs["seed"]) for p in parts])
        ds.attrs["params"] = json.dumps([json.loads(p.attrs["params"]) for p in parts])
        ds.attrs["title"] = "horizon surfaces"
        ds.attrs["kind"] = "surfaces"
        ds.attrs["method"] = ("each horizon traced from its seed; joint step: the stack "
                              "votes (confidence-weighted predictions through the "
                              "isochrons), the isochron prior between neighbours re-picks "
                              "uncertain points; points joined to their seed by steps the "
                              "data allow are kept, other moves checked by tall windows; "
                              "order enforced (no crossing, no contact)")
        from ._jsonsafe import json_safe

        ds.attrs["info"] = json.dumps(json_safe(self.info))
        # per horizon, why its polarity (event="auto") is sure or not (Surface.info)
        ds.attrs["polarity"] = json.dumps(json_safe([s.info.get("polarity")
                                                     for s in self.surfaces]))
        if len(self) > 1:
            from .surface_attributes import isochrons

            ds["isochron"] = isochrons(ds)
        return ds


# ----------------------------------------------------------------------------------
# seeds
# ----------------------------------------------------------------------------------
def _resolve_seeds(volume, seeds, params_list, stack_radius: int = 0):
    """Seed indices (i, j, s), snapped to their events, before any tracing; per seed the
    seed :func:`seed_on_event` gives (``stack_radius`` > 0), else None; and per seed with
    ``event="auto"`` whether the event chosen is sure
    (:func:`horizon.tracing.seeds.choose_event`, the tracers' one rule), else None."""
    from . import surface as S
    from .bricks import LazyVolume
    from .trace import _is_dataarray, _snap_event

    arr, g = S._prepare_input(volume)
    if isinstance(arr, LazyVolume):
        # the joint / guided steps work on the whole volume (bounded reads: one-horizon
        # trace_surface only)
        arr = arr.read()
    is_da = _is_dataarray(volume)
    out = []
    events = []
    moved = []
    polarity = []
    for k, (seed, p) in enumerate(zip(seeds, params_list)):
        try:
            i0, j0, s0 = S._seed_index(seed, arr.shape, g, is_da)
        except SeedError as exc:
            raise SeedError(f"seed {k + 1}: {exc}") from None
        row = np.asarray(arr[i0, j0], dtype=np.float64)
        if not np.isfinite(row).all():
            row = np.nan_to_num(row)
        ev, rec = p.event, None
        if ev == "auto":  # the tracers' rule: the traces around stacked along the reflector
            from .tracing.seeds import choose_event

            ev, rec = choose_event(arr, i0, j0, s0, p.half_window)
            if ev is None:
                ev = "peak" if row[min(max(round(s0), 0), row.size - 1)] >= 0 else "trough"
        polarity.append(rec)
        s1 = _snap_event(row, s0, p.replace(event=ev)) if ev != "none" else s0
        out.append((i0, j0, float(s1)))
        events.append(ev)
        if stack_radius > 0 and ev in ("peak", "trough"):
            moved.append(seed_on_event(arr, i0, j0, s0, p.replace(event=ev),
                                       radius=stack_radius))
        else:
            moved.append(None)
    return arr, g, out, events, moved, polarity


def _describe_seed(g, k, sd) -> str:
    i0, j0, s0 = sd
    d = g["dims"]
    vc = g["vcoord"]
    z = float(np.interp(s0, np.arange(len(vc)), vc)) if vc is not None else s0
    return f"seed {k + 1} ({d[0]}={g['il'][i0]}, {d[1]}={g['xl'][j0]}, {d[2]}={z:g})"


def check_seed_order(g, seeds_idx, *, min_separation: float, max_dip: float,
                     max_jump: float) -> None:
    """Refuse seeds (listed top first) that force two horizons to cross or touch.

    Horizon ``k`` through its seed ``(i_k, j_k, s_k)`` rises by at most ``max_dip``
    samples per trace plus one fault throw of ``max_jump`` samples, so at the trace
    of a later seed ``m`` it lies at or below ``s_k - max_dip * d - max_jump`` (``d``
    the distance between the seeds' traces in traces, Chebyshev). If seed ``m`` is
    above that by less than ``min_separation``, horizon ``m`` cannot stay below
    horizon ``k``: the pair is refused.

    Raises
    ------
    SeedError
        Naming the pair.
    """
    n = len(seeds_idx)
    for k in range(n):
        for m in range(k + 1, n):
            ik, jk, sk = seeds_idx[k]
            im, jm, sm = seeds_idx[m]
            d = max(abs(ik - im), abs(jk - jm))
            highest_k = sk - max_dip * d - (max_jump if d > 0 else 0.0)
            if sm - highest_k < min_separation:
                what = ("is at or above it on the same trace" if d == 0 else
                        f"is {sk - sm:.3g} samples above it {d} traces away, more than a "
                        f"dip of {max_dip:g} samples per trace"
                        + (f" and a throw of {max_jump:g}" if max_jump else "") +
                        " allow")
                raise SeedError(
                    f"{_describe_seed(g, m, seeds_idx[m])} and "
                    f"{_describe_seed(g, k, seeds_idx[k])} would force horizons {k + 1} and "
                    f"{m + 1} to cross: seed {m + 1} is listed below seed {k + 1} but {what}"
                    f" (min_separation {min_separation:g} samples); list the seeds top first")




# ----------------------------------------------------------------------------------
# public entry point
# ----------------------------------------------------------------------------------
@with_small_pages  # numpy's huge pages off while it runs (horizon._memory)
def trace_surfaces(volume, seeds, *, params=None, event="auto", names=None,
                   min_separation: float = 1.0, max_dip: float = 1.0, joint: bool = True,
                   isochron_radius: int = 3, rounds: int = 3, agree_fraction: float = 0.5,
                   seed_stack: int = 2, recorder=None, progress=None,
                   **kwargs) -> Surfaces:
    """Trace several horizons, one seed each, that never cross.

    Parameters
    ----------
    volume : xarray.DataArray or ndarray of shape (n_il, n_xl, n_samples)
        As for :func:`horizon.trace_surface`.
    seeds : sequence
        One seed per horizon, **top first**, each in a form :func:`trace_surface`
        accepts (a coordinate mapping or an index triple).
    params : TraceParams or sequence of TraceParams, optional
        For every horizon, or one per horizon.
    event : str or sequence of str
        As for :func:`trace_surface`, or one per horizon.
    names : sequence of str, optional
        Horizon names (default ``h1``, ``h2``, ...).
    min_separation : float
        Smallest thickness between neighbours, in samples (they never touch).
    max_dip : float
        Largest dip (samples per trace) assumed when checking the seeds' order before
        tracing (see :func:`check_seed_order`).
    joint : bool
        Run the joint step (isochron prior). False: only enforce the order.
    isochron_radius : int
        Half size (traces) of the box over which the isochron's local median is taken.
    rounds : int
        Rounds of the joint step.
    agree_fraction : float
        As for :func:`trace_surface`; also the isochron departure (fraction of the
        period) beyond which a point is re-picked.
    seed_stack : int
        Half size (lines) of the neighbourhood stacked to place each seed on its event
        (:func:`seed_on_event`): where the seed's own trace puts the extremum more than
        half a sample from where the aligned stack of its neighbours puts the one
        nearest the given sample, the seed moves to the nearest trace (at most this
        many lines away) that agrees (``info["seeds_moved"]``: (d_iline, d_xline,
        d_sample) per seed, index units, or None). 0: the seeds as given.
    recorder : optional
        A :class:`horizon.log.Recorder`: every final horizon is logged.
    progress : callable, optional
        ``progress(done, total)`` in horizons.
    **kwargs
        Passed to :func:`trace_surface` (``roi``, ``mask``, ``order``, ``workers``,
        ``fill_rounds``).

    Returns
    -------
    Surfaces
        ``.sample_index`` of shape (n_horizons, n_il, n_xl); ``.to_dataset()`` over
        ``(horizon, iline, xline)``.

    Raises
    ------
    SeedError
        A seed is bad, or two seeds would force a crossing (named), before tracing.
    ParameterError
        Bad arguments.
    """
    t0 = time.perf_counter()
    seed_stack = check_seed_stack(seed_stack)
    seeds, plist, names = _check_surfaces_args(seeds, params, event, names, min_separation,
                                               max_dip)
    arr, g, seeds_idx, _events, on_event, polarity = _resolve_seeds(volume, seeds, plist,
                                                                    int(seed_stack))
    seeds, seeds_moved = _seeds_on_event(arr, seeds, seeds_idx, on_event, plist, _events)
    # a moved seed is traced on the event chosen at the user's seed, and that choice's
    # doubt goes with it (as trace_surface(seed_stack > 0) does); the others choose it
    # themselves
    plist = [p.replace(event=e) if (m is not None and p.event == "auto") else p
             for p, e, m in zip(plist, _events, seeds_moved)]
    polarity = [r if m is not None else None for r, m in zip(polarity, seeds_moved)]
    check_seed_order(g, seeds_idx, min_separation=float(min_separation),
                     max_dip=float(max_dip),
                     max_jump=float(max(p.max_jump for p in plist)))
    t_check = time.perf_counter()
    run = _Run(volume, arr, g, agree_fraction, kwargs)
    from . import multi_global, multi_reseed

    check = bool(multi_global.GLOBAL_CHECK and joint and len(seeds) >= 2)
    single = _trace_each(run, seeds, plist, progress, polarity, keep_before=check)
    t_trace = time.perf_counter()
    arrays = set_arrays(arr)  # once for every stage below
    start, extra, held = _before_joint(run, single, check, arrays,
                                       bool(multi_reseed.RESEED and joint))
    t_reseed = time.perf_counter()
    final, info = _joint(run, single, float(min_separation), int(isochron_radius),
                         int(rounds) if joint else 0, start, held, arrays)
    info.update(extra)
    if "reseed" in extra:
        info["seconds_reseed"] = t_reseed - t_trace
    t_end = time.perf_counter()
    info.update(seconds=t_end - t0, seconds_check=t_check - t0,
                seconds_trace=t_trace - t_check, seconds_joint=t_end - t_reseed,
                seconds_per_horizon=[s.info.get("seconds") for s in single],
                crossings_before=int(np.sum(np.diff(np.stack([s.sample_index for s in
                                                              single]), axis=0) <= 0)),
                joint=bool(joint), seeds_moved=seeds_moved)
    res = Surfaces(surfaces=final, names=names, independent=single, info=info)
    if recorder is not None and hasattr(recorder, "log_surface"):
        for name, s in zip(names, final):
            recorder.log_surface(volume, s, name=f"surface_{name}")
    return res


def _seeds_on_event(arr, seeds, seeds_idx, on_event, plist, events):
    """The seeds handed to the tracer, and ``info["seeds_moved"]``: a seed whose own
    trace puts the event elsewhere than its neighbourhood does (``on_event``, from
    :func:`seed_on_event`) moves to the nearest trace that agrees, snapped to its event
    there; ``seeds_idx`` is updated in place (the order check reads the moved seeds)."""
    seeds = list(seeds)
    seeds_moved = []
    for k, mv in enumerate(on_event):
        i0, j0, s1 = seeds_idx[k]
        if mv is None or (mv[:2] == (i0, j0) and abs(mv[2] - s1) <= 0.5):
            seeds_moved.append(None)
            continue
        from .tracing.march import _snap_event

        row = np.nan_to_num(np.asarray(arr[mv[0], mv[1]], dtype=np.float64))
        seeds[k] = mv
        seeds_idx[k] = (mv[0], mv[1], float(_snap_event(row, mv[2],
                                                        plist[k].replace(event=events[k]))))
        seeds_moved.append([mv[0] - i0, mv[1] - j0, round(mv[2] - s1, 3)])
    return seeds, seeds_moved


class _Run(NamedTuple):
    """What both stages of :func:`trace_surfaces` (:func:`_trace_each`, :func:`_joint`)
    read of the call: the ``volume`` as given, its amplitudes ``arr`` (n_il, n_xl,
    n_samples) and geometry ``g`` (:func:`_resolve_seeds`), the ``agree_fraction`` and
    the ``kwargs`` passed on to :func:`trace_surface`. One bundle, so the stages see the
    same call."""

    volume: Any
    arr: np.ndarray
    g: Any
    agree_fraction: float
    kwargs: dict


def _trace_each(run: _Run, seeds, plist, progress, polarity=None,
                keep_before: bool = False) -> list:
    """Every horizon traced alone (:func:`trace_surface`), top first; ``polarity``: per
    seed, the record of an event chosen before (or None); ``keep_before``: each keeps the
    surface its global step was given in ``info["global_step"]["before"]``
    (:mod:`horizon.multi_global`)."""
    single = []
    # the work that is the same for every horizon (the input array, trace statistics,
    # validity, the amplitude scale) is done once, by the first horizon's call
    shared: dict = {"input": (run.arr, run.g)}
    if keep_before:
        shared["keep_global_before"] = True
    try:
        for k, (seed, p) in enumerate(zip(seeds, plist)):
            single.append(trace_surface(run.volume, seed, params=p,
                                        agree_fraction=run.agree_fraction, _shared=shared,
                                        _polarity=None if polarity is None else polarity[k],
                                        **run.kwargs))
            if progress is not None:
                progress(k + 1, len(seeds))
    finally:
        # the first call may have started a worker pool that the others reused
        if shared.get("pool") is not None:
            shared["pool"].shutdown(wait=True)
    return single


def _before_joint(run: _Run, single, check: bool, arrays, reseed: bool):
    """The set's stages between the horizons traced alone and the joint step, both off
    by default: the check of each horizon's global step against the set
    (:func:`horizon.multi_global.check_set`, ``check``) and the reseed of far patches
    (:func:`horizon.multi_reseed.reseed_set`, ``reseed``). Returns ``(start, info,
    held)``: the surfaces the joint step starts from (None: ``single``), their counts,
    and the horizons whose points the check put back (to hold after the joint step;
    None: none). ``arrays``: :func:`horizon.multi_rebuild.set_arrays` of ``run.arr``."""
    from . import multi_global, multi_reseed

    start, info, held = None, {}, None
    if check:
        pre = [multi_global.pre_global(s) for s in single]
        for s in single:  # the maps before the step are not kept in the result's info
            multi_global.drop_before(s)
        checked, g_info = multi_global.check_set(single, pre)
        info.update(g_info)
        if any(c is not s for c, s in zip(checked, single)):
            start, held = checked, list(checked)
    if reseed:
        start, info["reseed"] = multi_reseed.reseed_set(run, start or single, arrays)
    return start, info, held


def _joint(run: _Run, single, min_separation, radius, rounds, start=None, held=None,
           arrays=None):
    """The joint step over the horizons traced alone (:func:`joint_step`; ``rounds`` 0:
    only the order enforced), each rebuilt on its final surface: ``(final, info)``.
    ``start``: the surfaces the joint step starts from, if not ``single`` (the rebuild
    compares with ``single``, so points changed before the step are sampled again);
    ``held``: surfaces whose points that differ from ``single`` are held after the step
    (:func:`horizon.multi_global.hold_undone`); ``arrays``:
    :func:`horizon.multi_rebuild.set_arrays` of ``run.arr`` (None: computed here)."""
    arr = run.arr
    events_final = [s.event for s in single]
    allowed = _allowed_traces(arr, run.g, run.kwargs)
    # the joint step reads NaN-free amplitudes; the rebuild's validity keeps the NaNs
    vol, valid_arr = set_arrays(arr) if arrays is None else arrays
    Z, C, F, info = joint_step(vol, single if start is None else start, events_final,
                               allowed=allowed,
                               min_separation=min_separation,
                               agree_fraction=run.agree_fraction, radius=radius,
                               rounds=rounds)
    if held is not None:
        from .multi_global import hold_undone

        hold_undone(Z, C, F, single, held, min_separation, info)
    from .multi_plain import snap_set  # off unless multi_plain.EVENT_SNAP is set

    Z = snap_set(vol, Z, C, F, single, min_separation)
    final = [_rebuild(s, vol, Z[k], C[k], F[k], valid_arr) for k, s in enumerate(single)]
    return final, info


def _check_surfaces_args(seeds, params, event, names, min_separation, max_dip):
    """The seeds, one TraceParams per seed and the names of :func:`trace_surfaces`,
    checked."""
    from .params import TraceParams

    seeds = list(seeds) if not isinstance(seeds, dict) else [seeds]
    if len(seeds) < 1:
        raise SeedError("trace_surfaces needs at least one seed (one per horizon)")
    H = len(seeds)

    def per(x, what):
        if isinstance(x, (list, tuple)):
            if len(x) != H:
                raise ParameterError(f"{what}: {len(x)} given for {H} seeds")
            return list(x)
        return [x] * H

    events = per(event, "event")
    plist = per(params, "params")
    plist = [TraceParams.seismic(event=e) if p is None else p.replace(event=e)
             if (p.event == "auto" and e != "auto") else p for p, e in zip(plist, events)]
    for p in plist:
        if not isinstance(p, TraceParams):
            raise ParameterError(f"params must be TraceParams; got {type(p).__name__}")
    if names is None:
        names = [f"h{k + 1}" for k in range(H)]
    names = [str(n) for n in names]
    if len(names) != H or len(set(names)) != H:
        raise ParameterError(f"names={names!r}: expected {H} distinct names")
    if not (isinstance(min_separation, (int, float)) and min_separation >= 0):
        raise ParameterError(f"min_separation={min_separation!r}: expected a number >= 0")
    if not (isinstance(max_dip, (int, float)) and max_dip >= 0):
        raise ParameterError(f"max_dip={max_dip!r}: expected a number >= 0 (samples/trace)")
    return seeds, plist, names


def _allowed_traces(arr, g, kwargs) -> np.ndarray:
    """The traces the joint step may fill: in the ``roi``, not under the ``mask``."""
    allowed = np.ones(arr.shape[:2], bool)
    if kwargs.get("roi") is not None:
        from .surface import _roi_mask

        allowed &= _roi_mask(kwargs["roi"], arr.shape[:2], g)
    m = kwargs.get("mask")
    if m is not None and np.asarray(m).shape == arr.shape[:2]:
        allowed &= ~np.asarray(m, bool)
    return allowed
