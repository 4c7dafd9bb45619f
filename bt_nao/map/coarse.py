"""The source's simplified map: 30 x 30 fine cells (30 cm, one robot step) per coarse cell.

Coarse cell ``(I, J)`` is centred at ``(0.3 I, 0.3 J)`` m and covers fine cells ``i`` in
``[30 I - 15, 30 I + 15)`` (same for ``j``). Its state follows the source's rules, tried in the
order it writes them (section 3.5, "Condición de final"); the first that holds wins:

1. free (O) if all its fine cells are O;
2. obstacle (H) if all are O or H (so all-H is H, and one H among O makes the cell H);
3. suspected free (XO) if all are O or XO;
4. suspected obstacle (XH) if all are H or XH (all-H was already taken by rule 2);
5. unknown (X) otherwise (any X, or a mix such as O with XH, or XO with H).

Each coarse cell depends only on the set of states present in its block, so a block is reduced
to a 5-bit presence mask (bitwise OR of ``1 << state``) and looked up in a 32-entry table. Fine
tiles hold whole coarse cells, so one fine tile maps to one ``k x k`` coarse tile (reshape), and
``update`` recomputes only the tiles changed since the last update.
"""

from __future__ import annotations

import numpy as np

from bt_nao.map import tiles as _t
from bt_nao.map.cells import COARSE_CELLS, RESOLUTION, Cell
from bt_nao.map.grid import TILE_OFFSET, TiledMap
from bt_nao.map.tiles import TileKey

CoarseKey = tuple[int, int]


def _rule(present: int) -> Cell:
    """The coarse state for a block whose present states have the bit mask ``present``."""
    def only(*cells: Cell) -> bool:
        allowed = sum(1 << c for c in cells)
        return present & ~allowed == 0

    if present == 1 << Cell.O:
        return Cell.O
    if only(Cell.O, Cell.H):
        return Cell.H
    if only(Cell.O, Cell.XO):
        return Cell.XO
    if only(Cell.H, Cell.XH):
        return Cell.XH
    return Cell.X


RULE_LUT = np.array([_rule(m) for m in range(32)], dtype=np.uint8)
"""Coarse state by presence mask (index 0, no cell at all, never occurs)."""


def classify(blocks: np.ndarray) -> np.ndarray:
    """Coarse states of fine cells shaped ``[..., 30, ..., 30]`` reduced over the block axes:
    ``blocks`` of shape ``(a, 30, b, 30)`` gives an ``(a, b)`` array of coarse states."""
    present = np.bitwise_or.reduce(np.left_shift(np.uint8(1), blocks), axis=(1, 3))
    return RULE_LUT[present]


def classify_block(cells: np.ndarray) -> Cell:
    """The coarse state of one block of fine cells (any shape, e.g. 30 x 30)."""
    present = int(np.bitwise_or.reduce(np.left_shift(np.uint8(1), np.asarray(cells, dtype=np.uint8)), axis=None))
    return Cell(int(RULE_LUT[present]))


class CoarseMap:
    """The coarse view of a ``TiledMap``, kept up to date incrementally.

    Reads bring the view up to date first, so it is never stale; ``update`` also reports which
    coarse cells changed since the previous ``update`` (including changes a read pulled in).
    """

    def __init__(self, fine: TiledMap) -> None:
        self.fine = fine
        self.per_tile = fine.tile_cells // COARSE_CELLS
        self._tiles: dict[TileKey, np.ndarray] = {}
        self._seen = -1
        self._pending: set[CoarseKey] = set()

    def update(self) -> set[CoarseKey]:
        """Recompute the coarse tiles whose fine tiles changed since the last update; returns the
        coarse cells ``(I, J)`` whose state changed since the previous call to ``update``."""
        self._sync()
        changed, self._pending = self._pending, set()
        return changed

    def _sync(self) -> None:
        if self.fine.version == self._seen:
            return
        k = self.per_tile
        for key in self.fine.changed_since(self._seen):
            fresh = classify(self.fine.tile(key).reshape(k, COARSE_CELLS, k, COARSE_CELLS))
            old = self._tiles.get(key)
            diff = np.argwhere(fresh != (old if old is not None else 0))
            self._pending.update((k * key[0] + int(a), k * key[1] + int(b)) for a, b in diff)
            self._tiles[key] = fresh
        self._seen = self.fine.version

    def state(self, i: int, j: int) -> Cell:
        """The state of coarse cell ``(I, J)``."""
        self._sync()
        tile = self._tiles.get((i // self.per_tile, j // self.per_tile))
        return Cell.X if tile is None else Cell(int(tile[i % self.per_tile, j % self.per_tile]))

    def read(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        """A dense uint8 copy of the half-open coarse box, indexed ``[I, J]``."""
        self._sync()
        return _t.read_box(self._tiles, self.per_tile, 0, i0, j0, i1, j1)

    @staticmethod
    def cell_of(x: float, y: float) -> CoarseKey:
        """The coarse cell containing the map-frame point; ValueError on NaN/inf."""
        i, j = TiledMap.cell_index(x, y)
        return ((i + TILE_OFFSET) // COARSE_CELLS, (j + TILE_OFFSET) // COARSE_CELLS)

    @staticmethod
    def centre(i: int, j: int) -> tuple[float, float]:
        """The map-frame centre of coarse cell ``(I, J)``."""
        return (i * COARSE_CELLS * RESOLUTION, j * COARSE_CELLS * RESOLUTION)

    @staticmethod
    def fine_box(i: int, j: int) -> tuple[int, int, int, int]:
        """The half-open box of fine cells that coarse cell ``(I, J)`` covers."""
        return (COARSE_CELLS * i - TILE_OFFSET, COARSE_CELLS * j - TILE_OFFSET,
                COARSE_CELLS * i + TILE_OFFSET, COARSE_CELLS * j + TILE_OFFSET)

    def bounds(self) -> tuple[int, int, int, int] | None:
        """The half-open box of coarse cells overlapping the fine map's bounds (a superset of the
        non-X coarse cells), or None for an empty map."""
        b = self.fine.bounds()
        if b is None:
            return None
        i0, j0, i1, j1 = b
        return ((i0 + TILE_OFFSET) // COARSE_CELLS, (j0 + TILE_OFFSET) // COARSE_CELLS,
                (i1 - 1 + TILE_OFFSET) // COARSE_CELLS + 1, (j1 - 1 + TILE_OFFSET) // COARSE_CELLS + 1)
