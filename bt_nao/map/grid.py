"""The fine map: 1 cm cells in square tiles allocated on first write, growing in every direction.

The source kept a list of lists with two offsets and grew it by inserting rows and columns; here
the plane is cut into ``tile_cells x tile_cells`` uint8 tiles kept in a dict, so growing toward
negative or positive x or y only adds tiles and never moves a cell. Tiles align to coarse cells:
tile ``(tx, ty)`` covers fine cells ``i`` in ``[side*tx - 15, side*tx - 15 + side)``, so a tile
holds whole 30 x 30 coarse cells (see ``coarse.py``).

Cells only rise (``cells.Cell`` is a priority order) and every write is an element-wise max, so
writes commute. Every change bumps ``version`` and stamps the tiles it touched, which is what
``changed_since`` (the coarse map's incremental update) and ``digests`` (sync) build on.
Every write validates first and then writes, so on any error the map is unchanged.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np

from bt_nao.map import tiles as _t
from bt_nao.map.cells import CELL_COUNT, CELLS_PER_METRE, COARSE_CELLS, RESOLUTION, Cell
from bt_nao.map.tiles import TileKey

TILE_OFFSET = COARSE_CELLS // 2
"""Fine cells between a tile's first cell and the cell boundary at a multiple of its side: tiles
start on coarse-cell edges, and coarse cell 0 is centred on the origin."""

TILE_OVERHEAD_BYTES = 200
"""Estimated Python overhead per tile (ndarray header, dict entry, key tuple, version stamp)."""


def nonzero_box(arr: np.ndarray) -> tuple[int, int, int, int] | None:
    """The half-open bounding box of the non-zero entries of a 2-D array, or None if all zero."""
    rows = np.flatnonzero(arr.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(arr.any(axis=0))
    return int(rows[0]), int(cols[0]), int(rows[-1]) + 1, int(cols[-1]) + 1


class TiledMap:
    """A sparse, unbounded grid of ``Cell`` values (see the module docstring)."""

    __hash__ = None  # type: ignore[assignment]  # mutable, compared cell-wise

    def __init__(self, tile_cells: int = 120, max_extent_m: float = 200.0) -> None:
        if tile_cells <= 0 or tile_cells % COARSE_CELLS:
            raise ValueError(f"tile_cells must be a positive multiple of {COARSE_CELLS}, got {tile_cells}")
        if not (math.isfinite(max_extent_m) and max_extent_m > 0):
            raise ValueError(f"max_extent_m must be positive and finite, got {max_extent_m}")
        self.tile_cells = int(tile_cells)
        self.max_extent_m = float(max_extent_m)
        self.max_cells = int(round(max_extent_m * CELLS_PER_METRE))
        self.version = 0
        self._tiles: dict[TileKey, np.ndarray] = {}
        self._stamps: dict[TileKey, int] = {}  # version of each tile's last change
        self._digests: dict[TileKey, tuple[int, bytes]] = {}
        self._bounds: tuple[int, int, int, int] | None = None

    # ----- addressing -------------------------------------------------------------------------

    @staticmethod
    def cell_index(x: float, y: float) -> tuple[int, int]:
        """The fine cell ``(i, j)`` containing the map-frame point; ValueError on NaN/inf."""
        if not (math.isfinite(x) and math.isfinite(y)):
            raise ValueError(f"coordinates must be finite, got ({x}, {y})")
        return math.floor(x * CELLS_PER_METRE), math.floor(y * CELLS_PER_METRE)

    @staticmethod
    def cell_centre(i: int, j: int) -> tuple[float, float]:
        """The map-frame centre of fine cell ``(i, j)``."""
        return ((i + 0.5) * RESOLUTION, (j + 0.5) * RESOLUTION)

    def tile_key(self, i: int, j: int) -> TileKey:
        """The key of the tile holding fine cell ``(i, j)``."""
        return (_t.tile_of(i, self.tile_cells, TILE_OFFSET), _t.tile_of(j, self.tile_cells, TILE_OFFSET))

    def tile_origin(self, key: TileKey) -> tuple[int, int]:
        """The fine cell at index ``[0, 0]`` of tile ``key``."""
        return (_t.tile_start(key[0], self.tile_cells, TILE_OFFSET),
                _t.tile_start(key[1], self.tile_cells, TILE_OFFSET))

    # ----- reading ----------------------------------------------------------------------------

    def get(self, i: int, j: int) -> Cell:
        """The state of fine cell ``(i, j)`` (X where nothing was written)."""
        tile = self._tiles.get(self.tile_key(i, j))
        if tile is None:
            return Cell.X
        oi, oj = self.tile_origin(self.tile_key(i, j))
        return Cell(int(tile[i - oi, j - oj]))

    def read(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        """A dense uint8 copy of the half-open box, indexed ``[ix, iy]``, X where unallocated."""
        return _t.read_box(self._tiles, self.tile_cells, TILE_OFFSET, i0, j0, i1, j1)

    def bounds(self) -> tuple[int, int, int, int] | None:
        """The half-open box ``(i0, j0, i1, j1)`` of all non-X cells, or None for an empty map."""
        return self._bounds

    def to_array(self) -> tuple[np.ndarray, int, int]:
        """``(cells, i0, j0)``: the dense map over ``bounds()`` (a 0 x 0 array at 0, 0 if empty)."""
        if self._bounds is None:
            return np.zeros((0, 0), dtype=np.uint8), 0, 0
        i0, j0, i1, j1 = self._bounds
        return self.read(i0, j0, i1, j1), i0, j0

    def counts(self) -> dict[Cell, int]:
        """How many cells of each state lie inside ``bounds()`` (all zero for an empty map)."""
        totals = np.zeros(CELL_COUNT, dtype=np.int64)
        for tile in self._tiles.values():
            totals += np.bincount(tile.ravel(), minlength=CELL_COUNT)[:CELL_COUNT]
        if self._bounds is None:
            return {c: 0 for c in Cell}
        i0, j0, i1, j1 = self._bounds
        totals[Cell.X] = (i1 - i0) * (j1 - j0) - int(totals[1:].sum())
        return {c: int(totals[c]) for c in Cell}

    def tile_keys(self) -> list[TileKey]:
        """The keys of the allocated tiles, sorted."""
        return sorted(self._tiles)

    def has_tile_in(self, i0: int, j0: int, i1: int, j1: int) -> bool:
        """Whether an allocated tile overlaps the half-open box of fine cells."""
        if i1 <= i0 or j1 <= j0 or not self._tiles:
            return False
        a0, b0 = self.tile_key(i0, j0)
        a1, b1 = self.tile_key(i1 - 1, j1 - 1)
        if (a1 - a0 + 1) * (b1 - b0 + 1) > len(self._tiles):  # fewer tiles than keys in the box
            return any(a0 <= a <= a1 and b0 <= b <= b1 for a, b in self._tiles)
        return any((a, b) in self._tiles for a in range(a0, a1 + 1) for b in range(b0, b1 + 1))

    def tile(self, key: TileKey) -> np.ndarray:
        """A copy of tile ``key`` (all X if it is not allocated)."""
        tile = self._tiles.get(key)
        if tile is None:
            return np.zeros((self.tile_cells, self.tile_cells), dtype=np.uint8)
        return tile.copy()

    def stamp(self, key: TileKey) -> int:
        """The map version of tile ``key``'s last change (0 if it never changed)."""
        return self._stamps.get(key, 0)

    def changed_since(self, version: int) -> set[TileKey]:
        """The keys of the tiles changed after ``version`` (a value ``version`` once had)."""
        return {k for k, stamp in self._stamps.items() if stamp > version}

    def digests(self) -> dict[TileKey, bytes]:
        """A 16-byte BLAKE2b digest of each allocated tile; recomputed only for changed tiles."""
        out: dict[TileKey, bytes] = {}
        for key, tile in self._tiles.items():
            stamp = self._stamps[key]
            cached = self._digests.get(key)
            if cached is None or cached[0] != stamp:
                cached = (stamp, hashlib.blake2b(tile.tobytes(), digest_size=16).digest())
                self._digests[key] = cached
            out[key] = cached[1]
        return out

    def memory_bytes(self) -> int:
        """Bytes held by the cells plus an estimated fixed overhead per tile."""
        return sum(t.nbytes for t in self._tiles.values()) + len(self._tiles) * TILE_OVERHEAD_BYTES

    def __len__(self) -> int:
        """The number of allocated tiles."""
        return len(self._tiles)

    def __eq__(self, other: object) -> bool:
        """Cell-wise equality (an all-X tile equals an unallocated one; tile size is irrelevant)."""
        if not isinstance(other, TiledMap):
            return NotImplemented
        if self._bounds != other._bounds:
            return False
        if self.tile_cells != other.tile_cells:
            return bool(np.array_equal(self.to_array()[0], other.to_array()[0]))
        zero = np.zeros((self.tile_cells, self.tile_cells), dtype=np.uint8)
        for key in self._tiles.keys() | other._tiles.keys():
            if not np.array_equal(self._tiles.get(key, zero), other._tiles.get(key, zero)):
                return False
        return True

    def __repr__(self) -> str:
        return f"TiledMap(tiles={len(self._tiles)}, bounds={self._bounds}, version={self.version})"

    # ----- writing ----------------------------------------------------------------------------

    def check_extent(self, i0: int, j0: int, i1: int, j1: int) -> None:
        """Raise ValueError (naming ``max_extent_m``) if writing non-X cells into the half-open box
        would make the map wider or taller than ``max_extent_m``; return None otherwise."""
        if self._bounds is not None:
            b0, c0, b1, c1 = self._bounds
            i0, j0, i1, j1 = min(i0, b0), min(j0, c0), max(i1, b1), max(j1, c1)
        if i1 - i0 > self.max_cells or j1 - j0 > self.max_cells:
            raise ValueError(
                f"write would make the map {(i1 - i0) * RESOLUTION:.2f} m x {(j1 - j0) * RESOLUTION:.2f} m,"
                f" beyond max_extent_m={self.max_extent_m}"
            )

    def merge_array(self, i0: int, j0: int, array: np.ndarray) -> set[TileKey]:
        """Max-merge a dense array of cell values whose ``[0, 0]`` is cell ``(i0, j0)``.

        Returns the keys of the tiles that changed. ValueError (map unchanged) for an array that
        is not 2-D or holds a value that is not a ``Cell``, or for a write beyond ``max_extent_m``.
        """
        arr = np.asarray(array)
        if arr.ndim != 2:
            raise ValueError(f"expected a 2-D array, got shape {arr.shape}")
        if arr.size and (arr.min() < 0 or arr.max() >= CELL_COUNT):
            raise ValueError(f"cell values must be in 0..{CELL_COUNT - 1}, got {arr.min()}..{arr.max()}")
        box = nonzero_box(arr)
        if box is None:
            return set()
        a0, b0, a1, b1 = box
        i0, j0 = int(i0) + a0, int(j0) + b0
        self.check_extent(i0, j0, i0 + a1 - a0, j0 + b1 - b0)
        return self.merge_validated(i0, j0, arr[a0:a1, b0:b1].astype(np.uint8, copy=False))

    def raise_mask(self, i0: int, j0: int, mask: np.ndarray, state: Cell) -> set[TileKey]:
        """Raise to ``state`` every cell where ``mask`` is true (``mask[0, 0]`` is cell
        ``(i0, j0)``). Returns the keys of the tiles that changed; ValueError as ``merge_array``."""
        state = Cell(state)
        mask = np.asarray(mask, dtype=bool)
        return self.merge_array(i0, j0, mask.astype(np.uint8) * np.uint8(state))

    def raise_cells(self, i: np.ndarray, j: np.ndarray, state: Cell) -> set[TileKey]:
        """Raise the cells ``(i[k], j[k])`` to ``state``. Returns the keys of the tiles that
        changed; ValueError (map unchanged) for mismatched shapes or a write beyond the extent."""
        state = Cell(state)
        i = np.asarray(i, dtype=np.int64).ravel()
        j = np.asarray(j, dtype=np.int64).ravel()
        if i.shape != j.shape:
            raise ValueError(f"i and j differ in length: {i.size} != {j.size}")
        if i.size == 0 or state is Cell.X:
            return set()
        self.check_extent(int(i.min()), int(j.min()), int(i.max()) + 1, int(j.max()) + 1)
        side = self.tile_cells
        tx, ty = (i + TILE_OFFSET) // side, (j + TILE_OFFSET) // side
        li, lj = (i + TILE_OFFSET) - tx * side, (j + TILE_OFFSET) - ty * side
        order = np.lexsort((ty, tx))
        tx, ty, li, lj = tx[order], ty[order], li[order], lj[order]
        starts = np.flatnonzero(np.r_[True, (tx[1:] != tx[:-1]) | (ty[1:] != ty[:-1])])
        ends = np.r_[starts[1:], tx.size]
        changed: set[TileKey] = set()
        for s, e in zip(starts, ends, strict=True):
            key = (int(tx[s]), int(ty[s]))
            tile = self._tiles.get(key)
            if tile is None:
                tile = self._tiles[key] = np.zeros((side, side), dtype=np.uint8)
            if (tile[li[s:e], lj[s:e]] < state).any():
                tile[li[s:e], lj[s:e]] = np.maximum(tile[li[s:e], lj[s:e]], state)
                changed.add(key)
        self._grow_bounds(int(i.min()), int(j.min()), int(i.max()) + 1, int(j.max()) + 1)
        self._stamp(changed)
        return changed

    def merge_tile(self, key: TileKey, array: np.ndarray) -> bool:
        """Max-merge one whole tile; True if any cell rose. ValueError (map unchanged) for a wrong
        shape, a value that is not a ``Cell`` or a write beyond ``max_extent_m``."""
        arr = np.asarray(array)
        if arr.shape != (self.tile_cells, self.tile_cells):
            raise ValueError(f"tile {key} must be {self.tile_cells} x {self.tile_cells}, got {arr.shape}")
        i0, j0 = self.tile_origin((int(key[0]), int(key[1])))
        return bool(self.merge_array(i0, j0, arr))

    def merge(self, other: TiledMap) -> set[TileKey]:
        """Max-merge ``other`` into this map in place. Returns the keys of the tiles that changed;
        ValueError (map unchanged) if the result would exceed ``max_extent_m``."""
        if other._bounds is None:
            return set()
        if other.tile_cells != self.tile_cells:
            arr, i0, j0 = other.to_array()
            return self.merge_array(i0, j0, arr)
        self.check_extent(*other._bounds)
        changed: set[TileKey] = set()
        for key, tile in list(other._tiles.items()):
            if self._merge_into(key, (slice(None), slice(None)), tile):
                changed.add(key)
        self._grow_bounds(*other._bounds)
        self._stamp(changed)
        return changed

    def copy(self) -> TiledMap:
        """An independent copy (same cells, version and tile stamps)."""
        dup = TiledMap(self.tile_cells, self.max_extent_m)
        dup.version = self.version
        dup._tiles = {k: t.copy() for k, t in self._tiles.items()}
        dup._stamps = dict(self._stamps)
        dup._digests = dict(self._digests)
        dup._bounds = self._bounds
        return dup

    # ----- internals --------------------------------------------------------------------------

    def merge_validated(self, i0: int, j0: int, arr: np.ndarray) -> set[TileKey]:
        """``merge_array`` without its checks, for callers that already made sure that ``arr`` is
        a 2-D uint8 array of cell values whose edge rows and columns hold non-X cells and that
        ``check_extent`` accepts its box. Returns the keys of the tiles that changed."""
        i1, j1 = i0 + arr.shape[0], j0 + arr.shape[1]
        changed: set[TileKey] = set()
        for key in _t.overlapping(i0, j0, i1, j1, self.tile_cells, TILE_OFFSET):
            in_tile, in_box = _t.overlap(key, i0, j0, i1, j1, self.tile_cells, TILE_OFFSET)
            if self._merge_into(key, in_tile, arr[in_box]):
                changed.add(key)
        self._grow_bounds(i0, j0, i1, j1)
        self._stamp(changed)
        return changed

    def _merge_into(self, key: TileKey, in_tile: tuple[slice, slice], values: np.ndarray) -> bool:
        """Max-merge ``values`` into ``tile[in_tile]``, allocating the tile only if a cell rises."""
        tile = self._tiles.get(key)
        if tile is None:
            if not values.any():
                return False
            tile = self._tiles[key] = np.zeros((self.tile_cells, self.tile_cells), dtype=np.uint8)
        view = tile[in_tile]
        if not (values > view).any():
            return False
        np.maximum(view, values, out=view)
        return True

    def _grow_bounds(self, i0: int, j0: int, i1: int, j1: int) -> None:
        # Callers pass boxes whose edge rows/columns hold non-X cells after the write.
        if self._bounds is None:
            self._bounds = (i0, j0, i1, j1)
        else:
            b0, c0, b1, c1 = self._bounds
            self._bounds = (min(i0, b0), min(j0, c0), max(i1, b1), max(j1, c1))

    def _stamp(self, changed: set[TileKey]) -> None:
        if changed:
            self.version += 1
            for key in changed:
                self._stamps[key] = self.version
