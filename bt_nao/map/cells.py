"""The five cell states of the source document, their priority order, colours and PGM values.

The states form a total priority order ``X < XO < XH < H < O`` (a design decision recorded in
``design/seed-in-english.md``): a cell only ever rises and merging two maps is the element-wise
maximum, so every copy converges whatever the order, duplication or timing of updates. The
integer values are that order, which is what lets the grid store cells as plain ``uint8``.
"""

from __future__ import annotations

from enum import IntEnum

import numpy as np


class Cell(IntEnum):
    """A cell state; comparison is the priority order (higher wins a conflict)."""

    X = 0  # unknown, the initial state
    XO = 1  # suspected free, not verified
    XH = 2  # suspected obstacle, not verified
    H = 3  # obstacle, confirmed
    O = 4  # noqa: E741  free, confirmed (a robot stood on it or walked through it)


RESOLUTION = 0.01
"""Metres per fine cell (1 cm, the NAO's smallest move)."""

CELLS_PER_METRE = 100
"""``1 / RESOLUTION`` as an exact integer: indexing multiplies by it (``0.03 * 100 == 3.0``,
while ``0.03 / 0.01`` is ``2.999...``)."""

COARSE_CELLS = 30
"""Fine cells per side of one coarse cell (30 cm, one robot step)."""

COARSE_SIZE = COARSE_CELLS * RESOLUTION
"""Metres per side of one coarse cell."""

COLOURS: dict[Cell, tuple[int, int, int]] = {
    Cell.X: (128, 128, 128),  # mid grey
    Cell.XO: (192, 192, 192),  # light grey
    Cell.XH: (64, 64, 64),  # dark grey
    Cell.H: (0, 0, 0),  # black
    Cell.O: (255, 255, 255),  # white
}
"""The source document's display colours (RGB)."""

PGM_VALUES: dict[Cell, int] = {
    Cell.O: 254,
    Cell.XO: 230,
    Cell.X: 205,
    Cell.XH: 77,
    Cell.H: 0,
}
"""Pixel values of the ``map_server`` export (``design/interfaces.md`` section 3)."""

CELL_COUNT = len(Cell)

# Lookup tables indexed by cell value, for vectorised conversion.
COLOUR_LUT = np.array([COLOURS[Cell(v)] for v in range(CELL_COUNT)], dtype=np.uint8)
PGM_LUT = np.array([PGM_VALUES[Cell(v)] for v in range(CELL_COUNT)], dtype=np.uint8)
PGM_INVERSE = np.full(256, 255, dtype=np.uint8)  # 255 marks a pixel value that is no state
for _cell, _value in PGM_VALUES.items():
    PGM_INVERSE[_value] = int(_cell)
