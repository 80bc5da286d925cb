"""The public surface tracer: one seed, or an existing horizon as a guide.

:func:`trace_surface` calls :func:`horizon.surface.trace_surface` (the flood-fill march
and its global step) or, given ``guide=``, :func:`horizon.guide.trace_guided` (which
itself calls the march). It sits above both, so that neither imports the other back.
"""

from __future__ import annotations

from .._memory import with_small_pages
from ..errors import HorizonError, SeedError
from ..params import TraceParams
from ..surface import Order, Surface
from ..surface import trace_surface as _trace_unguided


@with_small_pages  # numpy's huge pages off while it runs (horizon._memory)
def trace_surface(volume, seed=None, *, params: TraceParams | None = None,
                  event: str = "auto", roi=None, mask=None, order: Order = "both",
                  workers: int | None = None, agree_fraction: float = 0.5,
                  fill_rounds: int = 3, recorder=None, progress=None,
                  guide=None, seed_stack: int = 0) -> Surface:
    """Trace a horizon surface through a 3-D volume from one seed.

    Parameters
    ----------
    volume : xarray.DataArray or ndarray of shape (n_il, n_xl, n_samples)
        A DataArray with dims ``(iline, xline, twt|depth|samples)`` (as
        :func:`horizon.io.open_segy` returns; other dim orders are transposed) or a plain
        array ``(iline, xline, sample)``. NaN samples, dead (all-zero or constant) traces
        and ``mask`` are invalid: tracing stops on them. A lazy DataArray (SEG-Y, MDIO,
        Zarr, dask) is read in bricks, never whole.
    seed : mapping or (int, int, float)
        For a DataArray: ``{"iline": 120, "xline": 1050, "twt": 1504.0}`` in coordinates
        (or an index triple). For an array: ``(i, j, sample)`` in index units (the sample
        may be fractional). The seed is moved to the nearest event of the chosen kind
        within ±2 samples (with ``seed_stack`` > 0, first to the event its
        neighbourhood puts nearest the sample).
    params : TraceParams, optional
        Default ``TraceParams.seismic(event=event)``. With ``scan="by_noise"`` the slope
        scan becomes ``"auto"`` or ``"always"`` from the noise around the seed
        (:func:`horizon.surface.scan_by_noise`; the result's ``params`` say which, and
        ``info["scan_noise_ratio"]`` the ratio). ``params.event`` wins over ``event``
        when both are given.
    event : {"peak", "trough", "zc+", "zc-", "none", "auto"}
        The event followed: a peak, a trough, a +/− or −/+ zero crossing (with
        increasing sample), the waveform only, or ``"auto"`` (default): peak or trough
        after the sign of the traces around the seed stacked along the reflector
        (:func:`horizon.tracing.seeds.volume_polarity`; the seed's own sample where
        that stack is empty). Where that choice is not sure -- the stack overruled the
        seed's sample, or the seed's value smoothed along the dip is within 2 noise
        deviations of 0 or of the other sign -- every traced point without another
        flag is flagged doubt (``FLAG_DOUBT`` = 128), as curves are;
        ``Surface.info["polarity_doubt"]`` says so and ``Surface.info["polarity"]``
        records why (:func:`horizon.tracing.seeds.volume_polarity_doubt`: the seed's
        value, the stack's, the smoothed value in noise deviations, the reason). Both
        are None / False for a given event.
    roi : optional
        Region of interest: an index box ``(il0, il1, xl0, xl1)`` (inclusive), a
        coordinate box ``{"iline": (a, b), "xline": (c, d)}`` (inclusive; either key
        may be left out), or a polygon: a sequence of ``(iline, xline)`` vertices in
        coordinates (index units for an array). Nothing outside is traced, and only the
        region's bounding box is read (the data scale is taken from it).
    mask : ndarray of bool, optional
        True where data must not be used: shape (n_il, n_xl) (whole traces) or the
        volume's shape (samples).
    order : {"both", "iline", "xline"}
        ``"iline"``: backbone along the seed's inline, ribs along crosslines;
        ``"xline"``: the transpose; ``"both"`` (default): both, compared and merged.
    workers : int, optional
        Threads for the perpendicular sections; default ``os.cpu_count()``. The result
        does not depend on it.
    agree_fraction : float
        The two orders disagree (a suspected cycle skip, ``FLAG_DISAGREE`` = 16) where they differ by more
        than this fraction of the dominant period.
    fill_rounds : int
        Rounds of the hole-filling pass (0 disables it).
    progress : callable, optional
        Called as ``progress(done, total)`` from the calling thread as perpendicular
        sections finish (``total`` counts the sections of every order; an estimate
        until the backbones are traced).
    recorder : optional
        An object with a ``log_surface(volume, surface)`` method (e.g. a horizon.log
        recorder); nothing is logged without one.
    guide : optional
        An existing horizon to extend or correct (a grid or point file, a Surface, a
        twt DataArray over (iline, xline), ...): it gives the seeds (``seed`` may then
        be left out) and a prior, and flags 32 / 64 mark where the data disagree with
        it and where its value was used (see :func:`horizon.guide.trace_guided`).
    seed_stack : int
        Half size (traces) of the neighbourhood that places the seed on its event
        (peak or trough; :func:`horizon.tracing.seeds.seed_on_event`): the traces within
        this many inlines and crosslines of the seed are aligned to it by correlation
        and stacked, and the event is the extremum of the seed's polarity nearest the
        given sample on the stack. Where the seed's own trace puts its extremum more
        than half a sample away (noise), the seed moves to the nearest trace (at most
        ``seed_stack`` traces away) whose own snap agrees;
        ``Surface.info["seed_moved"]`` is then ``[d_iline, d_xline, d_sample]`` (index
        units, against the one-trace snap), else None. 0 (default): the one-trace snap
        only. Off by default: on the tuning sets (realistic ``horizon.synthetic``
        volumes) it moved few seeds and did not raise the share within 1 sample; 2 is
        the neighbourhood :func:`horizon.trace_surfaces` uses. Not used with ``guide``.

    Returns
    -------
    Surface
        ``Surface.to_dataset()`` gives the :class:`xarray.Dataset`.

    Raises
    ------
    DataError
        Not a 3-D volume, no valid data, constant data.
    SeedError
        Seed outside the volume or the region of interest, on a dead trace, on NaN or
        masked data, or badly specified.
    ParameterError
        Bad parameters.

    Examples
    --------
    >>> import horizon
    >>> from horizon.synthetic import seismic_volume
    >>> v = seismic_volume(24, 24, 120, n_reflectors=3, noise=0.05, seed=2)
    >>> da = v.to_dataarray()                         # dims (iline, xline, twt)
    >>> il, xl = int(da.iline[12]), int(da.xline[12])
    >>> seed = {"iline": il, "xline": xl, "twt": float(v.horizons[1, 12, 12] * v.dt_ms)}
    >>> ev = "peak" if v.polarity[1] > 0 else "trough"
    >>> surf = horizon.trace_surface(da, seed, event=ev)
    >>> surf.sample_index.shape
    (24, 24)
    >>> ds = surf.to_dataset()                        # dims (iline, xline): twt, flags, ...
    >>> sorted(ds.sizes.items())
    [('iline', 24), ('xline', 24)]
    """
    from .seeds import check_seed_stack

    seed_stack = check_seed_stack(seed_stack)
    kw = {"params": params, "event": event, "roi": roi, "mask": mask, "order": order,
          "workers": workers, "agree_fraction": agree_fraction,
          "fill_rounds": fill_rounds, "recorder": recorder, "progress": progress}
    if guide is not None:
        from ..guide import trace_guided  # only with a guide: not on a first plain call

        return trace_guided(volume, guide, seed, **kw)
    placed, moved, p, polarity = _placed_seed(volume, seed, params, event, seed_stack)
    if placed is not None:
        try:
            # the event the seed was placed on (the tracer would choose the same), and
            # whether that choice was sure
            surf = _trace_unguided(volume, placed, **{**kw, "params": p},
                                   _polarity=polarity)
        except SeedError:
            # the moved seed is outside the region of interest or masked: the user's
            placed, moved = None, None
    if placed is None:
        surf = _trace_unguided(volume, seed, **kw)
    surf.info["seed_moved"] = moved
    return surf


def _placed_seed(volume, seed, params, event, seed_stack):
    """The seed on its event (:func:`horizon.tracing.seeds.place_seed`) as an index
    triple, its move, the parameters with the event resolved and, for ``event="auto"``,
    whether that choice is sure (:func:`horizon.tracing.seeds.volume_polarity_doubt`,
    else None); or four None: trace from the user's seed. Bad seeds and parameters are
    left to the tracer."""
    from .inputs import _is_dataarray
    from .seeds import place_seed
    from .surface_prep import _prepare_input, _seed_index

    none = None, None, None, None
    if seed_stack <= 0 or seed is None:
        return none
    if params is not None and not isinstance(params, TraceParams):
        return none
    try:
        p = params if params is not None else TraceParams.seismic(event=event)
        arr, g = _prepare_input(volume)
        i0, j0, s0 = _seed_index(seed, arr.shape, g, _is_dataarray(volume))
    except HorizonError:
        return none
    if not (0 <= i0 < arr.shape[0] and 0 <= j0 < arr.shape[1]):
        return none
    polarity = None
    if p.event == "auto":  # as the tracer decides it: the event stacked around the seed
        from .seeds import choose_event

        ev, polarity = choose_event(arr, i0, j0, s0, p.half_window)
        if ev is None:
            return none
        p = p.replace(event=ev)
    placed, moved = place_seed(arr, i0, j0, s0, p, seed_stack)
    return placed, moved, p, polarity
