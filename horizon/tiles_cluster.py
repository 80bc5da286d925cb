"""How a tiled surface's volume is cut and dealt out to a Dask cluster: the tile length
of each kind (a whole number of the store's chunks, enough tiles per worker:
:func:`_tile_length`), the worker that runs each tile at every stage (:func:`_home`),
and the results of tile futures gathered as they come, a failure naming its tile
(:func:`_gather`).

Apart: small rules without state, shared by the section engine and the statistics pass
(:mod:`horizon.tiles_engine`) and the global step's reads (:mod:`horizon.tiles_global`).
"""

from __future__ import annotations

from .bricks import brick_length, chunk_aligned

#: a stage over the whole volume is cut into at least this many tiles per worker
TILES_PER_WORKER = 4


def _tile_length(shape, axis: int, itemsize: int, chunks, n_workers: int | None,
                 tile_bytes: int | None) -> int:
    """Sections per tile of kind ``axis``: about ``tile_bytes`` (default
    :data:`~horizon.bricks.BRICK_BYTES`), at least :data:`TILES_PER_WORKER` tiles per
    worker when the tile size is not given, a whole number of the store's chunks."""
    budget_len = brick_length(shape, axis, itemsize, tile_bytes)
    length = budget_len
    n = shape[1] if axis == 0 else shape[0]
    chunk = None if chunks is None else chunks[1 - axis]
    if n_workers and tile_bytes is None:
        length = max(1, min(length, -(-n // (TILES_PER_WORKER * n_workers))))
        if chunk is not None and length < chunk <= budget_len:
            length = chunk  # a small volume: one chunk per tile, not parts of chunks
    return chunk_aligned(length, n, chunk)


def _gather(client, futs: dict, describe) -> dict:
    """Results of ``{key: (label, future)}`` as they come; a failure names its tile."""
    from distributed import as_completed

    out = {}
    try:
        for fut in as_completed([f for _, f in futs.values()], loop=client.loop):
            label, _ = futs[fut.key]
            try:
                out[label] = fut.result()
            except Exception as exc:
                raise describe(label, exc) from exc
            fut.release()
    except BaseException:
        for _, f in futs.values():
            f.cancel()
        raise
    return out


def _worker_addresses(client) -> list[str]:
    return sorted(client.scheduler_info().get("workers", {}))


def _home(addrs: list[str], k: int, n_tiles: int) -> dict:
    """Where tile ``k`` of ``n_tiles`` runs: the same worker at every stage (consecutive
    tiles on one worker), so its cached tiles are found; any other if it is gone."""
    if not addrs:
        return {}
    return {"workers": [addrs[min(k * len(addrs) // max(n_tiles, 1), len(addrs) - 1)]],
            "allow_other_workers": True}
