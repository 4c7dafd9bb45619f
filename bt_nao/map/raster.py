"""Rasterising rectangles onto the 1 cm grid: a cell belongs to a shape when its centre does.

A ``Rect`` is given in its own frame: origin ``(ox, oy)``, unit axis ``(ux, uy)`` for ``u`` and the
left-hand normal ``(-uy, ux)`` for ``v``; it holds the points with ``u0 <= u <= u1`` and
``v0 <= v <= v1``. Shapes are evaluated with numpy over their bounding boxes, in blocks of at
most ``BLOCK`` x ``BLOCK`` cells so that a long shape never needs one huge temporary array.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from bt_nao.geometry import angle_between
from bt_nao.map.cells import CELLS_PER_METRE, Cell

if TYPE_CHECKING:
    from bt_nao.map.grid import TiledMap

BLOCK = 1024
EPS = 1e-9  # a centre on an edge (up to float noise) counts as inside, the same way everywhere


@dataclass(frozen=True)
class Rect:
    """An oriented rectangle (see the module docstring)."""

    ox: float
    oy: float
    ux: float
    uy: float
    u0: float
    u1: float
    v0: float
    v1: float

    @staticmethod
    def along(ox: float, oy: float, theta: float, u0: float, u1: float, v0: float, v1: float) -> Rect:
        """The rectangle in the frame at ``(ox, oy)`` whose ``u`` axis points along ``theta``."""
        return Rect(ox, oy, math.cos(theta), math.sin(theta), u0, u1, v0, v1)

    @cached_property
    def cell_box(self) -> tuple[int, int, int, int]:
        """A half-open box of fine cells that contains every cell whose centre is inside."""
        xs, ys = [], []
        for u in (self.u0, self.u1):
            for v in (self.v0, self.v1):
                xs.append(self.ox + u * self.ux - v * self.uy)
                ys.append(self.oy + u * self.uy + v * self.ux)
        # Cell i's centre is (i + 0.5) / 100; one cell of margin absorbs rounding.
        return (math.floor(min(xs) * CELLS_PER_METRE - 0.5), math.floor(min(ys) * CELLS_PER_METRE - 0.5),
                math.floor(max(xs) * CELLS_PER_METRE - 0.5) + 2, math.floor(max(ys) * CELLS_PER_METRE - 0.5) + 2)

    def column_intervals(self, xs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """For cell columns centred at ``xs``: the first and last cell row ``j`` (as floats, empty
        when first > last) whose centre ``(j + 0.5) / 100`` is inside.

        A column meets the rectangle in one interval of y, the intersection of the ``u`` slab and
        the ``v`` slab: solving ``u = dx ux + dy uy`` and ``v = dy ux - dx uy`` for ``dy`` gives
        each slab's bounds as a constant plus a multiple of ``dx``, already in cell units. A zero
        axis component becomes a tiny one, so a slab parallel to the columns yields +-huge
        bounds: the whole column or none of it."""
        ux, uy, s = _nonzero(self.ux), _nonzero(self.uy), CELLS_PER_METRE
        base = s * self.oy - 0.5
        dx = xs - self.ox
        t = dx * (s * ux / uy)
        a, b = base + s * (self.u0 - EPS) / uy - t, base + s * (self.u1 + EPS) / uy - t
        if uy < 0:
            a, b = b, a
        t = dx * (s * uy / ux)
        c, d = base + s * (self.v0 - EPS) / ux + t, base + s * (self.v1 + EPS) / ux + t
        if ux < 0:
            c, d = d, c
        return np.ceil(np.maximum(a, c, out=a), out=a), np.floor(np.minimum(b, d, out=b), out=b)

    def inside(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        """A boolean array over the half-open box: True where the cell centre is inside."""
        return inside_any([self], i0, j0, i1, j1)


def _nonzero(c: float) -> float:
    """``c``, or a tiny stand-in for 0 so that slab bounds never divide by zero."""
    return c if abs(c) > 1e-200 else 1e-200


def _rows(bound: np.ndarray, j0: int, j1: int) -> np.ndarray:
    """Row bounds relative to ``j0``, clipped to just outside ``[0, j1 - j0)``, as float32."""
    bound -= j0
    np.maximum(bound, -1.0, out=bound)
    return np.minimum(bound, float(j1 - j0 + 1), out=bound).astype(np.float32)


def inside_any(rects: list[Rect], i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
    """A boolean array over the half-open box: True where the cell centre is inside any of the
    rectangles (two comparisons per cell and rectangle, see ``Rect.column_intervals``)."""
    xs = (np.arange(i0, i1) + 0.5) / CELLS_PER_METRE
    # Rows relative to j0 in float32: exact for any box a map can hold, and half the memory
    # traffic of float64 in the two full-size comparisons.
    j = np.arange(j1 - j0, dtype=np.float32)
    mask = None
    for rect in rects:
        first, last = rect.column_intervals(xs)
        first, last = _rows(first, j0, j1), _rows(last, j0, j1)
        m = j >= first[:, None]
        m &= j <= last[:, None]
        mask = m if mask is None else np.logical_or(mask, m, out=mask)
    if mask is None:
        return np.zeros((i1 - i0, j1 - j0), dtype=bool)
    return mask


def union_box(shapes: list[tuple[Rect, Cell]]) -> tuple[int, int, int, int]:
    """The half-open cell box covering every shape's ``cell_box``."""
    boxes = [r.cell_box for r, _ in shapes]
    return (min(b[0] for b in boxes), min(b[1] for b in boxes),
            max(b[2] for b in boxes), max(b[3] for b in boxes))


def rasterise(shapes: list[tuple[Rect, Cell]], box: tuple[int, int, int, int] | None = None
              ) -> list[tuple[int, int, np.ndarray]]:
    """The shapes as dense uint8 pieces ``(i0, j0, cells)`` (max of each covering shape's state,
    X elsewhere), cropped to their non-X cells; empty pieces are left out. ``box`` is the
    shapes' ``union_box`` if the caller already has it."""
    if not shapes:
        return []
    by_state: dict[int, list[Rect]] = {}
    for rect, state in shapes:
        by_state.setdefault(int(state), []).append(rect)
    i0, j0, i1, j1 = box or union_box(shapes)
    pieces: list[tuple[int, int, np.ndarray]] = []
    for bi in range(i0, i1, BLOCK):
        for bj in range(j0, j1, BLOCK):
            bi1, bj1 = min(bi + BLOCK, i1), min(bj + BLOCK, j1)
            block = None
            for state in sorted(by_state):  # rising states: a later assignment is the max
                rects = [r for r in by_state[state] if r.cell_box[0] < bi1 and r.cell_box[2] > bi
                         and r.cell_box[1] < bj1 and r.cell_box[3] > bj]
                if not rects:
                    continue
                mask = inside_any(rects, bi, bj, bi1, bj1)
                if block is None:  # the usual case, one state: no boolean indexing needed
                    block = mask.view(np.uint8) * np.uint8(state)
                else:
                    block[mask] = state
            if block is None:
                continue
            rows = np.flatnonzero(block.any(axis=1))
            if rows.size:
                cols = np.flatnonzero(block.any(axis=0))
                pieces.append((bi + int(rows[0]), bj + int(cols[0]),
                               block[rows[0]:rows[-1] + 1, cols[0]:cols[-1] + 1]))
    return pieces


def read_inside(grid: TiledMap, rects: list[Rect]) -> np.ndarray:
    """The states (1-D uint8) of the fine cells of ``grid`` (a ``TiledMap``) whose centres lie
    inside any of ``rects``, by the same rule the writers use; empty for no rectangles."""
    if not rects:
        return np.zeros(0, dtype=np.uint8)
    boxes = [r.cell_box for r in rects]
    i0, j0 = min(b[0] for b in boxes), min(b[1] for b in boxes)
    i1, j1 = max(b[2] for b in boxes), max(b[3] for b in boxes)
    return grid.read(i0, j0, i1, j1)[inside_any(rects, i0, j0, i1, j1)]


def nearest_obstacle(grid: TiledMap, x: float, y: float, aim: float, half: float, reach: float) -> float:
    """The distance (m) from ``(x, y)`` to the nearest obstacle cell (H or XH) of ``grid`` whose
    centre lies within ``half`` rad of the direction ``aim`` and nearer than ``reach``; inf when
    there is none (a sonar cone's question: what the map says it should have echoed)."""
    if reach <= 0.0:
        return math.inf
    cells = CELLS_PER_METRE
    i0, j0 = math.floor((x - reach) * cells), math.floor((y - reach) * cells)
    i1, j1 = math.floor((x + reach) * cells) + 1, math.floor((y + reach) * cells) + 1
    window = grid.read(i0, j0, i1, j1)
    oi, oj = np.nonzero((window == Cell.H) | (window == Cell.XH))
    if oi.size == 0:
        return math.inf
    dx, dy = (oi + i0 + 0.5) / cells - x, (oj + j0 + 0.5) / cells - y
    distance = np.hypot(dx, dy)
    inside = (distance < reach) & (angle_between(np.arctan2(dy, dx), aim) <= half)
    return float(distance[inside].min()) if inside.any() else math.inf
