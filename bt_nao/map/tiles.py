"""Square tiles in a dict: the addressing shared by the fine map and the coarse map.

A tile store keeps ``side x side`` uint8 arrays keyed by ``(tx, ty)``; tile ``(tx, ty)`` covers
cells ``i`` in ``[side*tx - offset, side*tx - offset + side)`` (same for ``j``). Missing tiles
read as 0 (``Cell.X``). Arrays are indexed ``[i, j]``.
"""

from __future__ import annotations

import numpy as np

TileKey = tuple[int, int]


def tile_of(index: int, side: int, offset: int) -> int:
    """The tile coordinate holding cell ``index``."""
    return (index + offset) // side


def tile_start(t: int, side: int, offset: int) -> int:
    """The first cell index of tile coordinate ``t``."""
    return side * t - offset


def overlapping(i0: int, j0: int, i1: int, j1: int, side: int, offset: int) -> list[TileKey]:
    """Keys of every tile that overlaps the half-open box (empty list for an empty box)."""
    if i1 <= i0 or j1 <= j0:
        return []
    txs = range(tile_of(i0, side, offset), tile_of(i1 - 1, side, offset) + 1)
    tys = range(tile_of(j0, side, offset), tile_of(j1 - 1, side, offset) + 1)
    return [(tx, ty) for tx in txs for ty in tys]


def overlap(key: TileKey, i0: int, j0: int, i1: int, j1: int, side: int, offset: int
            ) -> tuple[tuple[slice, slice], tuple[slice, slice]]:
    """The slices ``(in_tile, in_box)`` where tile ``key`` and the box overlap (both non-empty
    when ``key`` comes from ``overlapping``)."""
    ti0 = tile_start(key[0], side, offset)
    tj0 = tile_start(key[1], side, offset)
    a0, a1 = max(i0, ti0), min(i1, ti0 + side)
    b0, b1 = max(j0, tj0), min(j1, tj0 + side)
    return (
        (slice(a0 - ti0, a1 - ti0), slice(b0 - tj0, b1 - tj0)),
        (slice(a0 - i0, a1 - i0), slice(b0 - j0, b1 - j0)),
    )


def read_box(tiles: dict[TileKey, np.ndarray], side: int, offset: int,
             i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
    """A dense copy of the half-open box ``[i0, i1) x [j0, j1)``, 0 where no tile exists."""
    if i1 < i0 or j1 < j0:
        raise ValueError(f"empty or inverted box ({i0}, {j0}, {i1}, {j1})")
    out = np.zeros((i1 - i0, j1 - j0), dtype=np.uint8)
    candidates = overlapping(i0, j0, i1, j1, side, offset)
    # A huge box over a sparse map: walk the allocated tiles instead of the box's tile range.
    if len(candidates) > len(tiles):
        t0i, t1i = tile_of(i0, side, offset), tile_of(i1 - 1, side, offset)
        t0j, t1j = tile_of(j0, side, offset), tile_of(j1 - 1, side, offset)
        candidates = [k for k in tiles if t0i <= k[0] <= t1i and t0j <= k[1] <= t1j]
    for key in candidates:
        tile = tiles.get(key)
        if tile is not None:
            in_tile, in_box = overlap(key, i0, j0, i1, j1, side, offset)
            out[in_box] = tile[in_tile]
    return out
