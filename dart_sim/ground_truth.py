"""Ground truth for evaluating maps: the room's free space rasterised at 1 cm.

A map is expressed in its own frame; ``map_frame`` is that frame's pose in room coordinates
(``stats.json`` ``map_frame``), so a map cell centre ``p`` lies at ``map_frame * p`` in the room.

- ``coverage``: of the ground-truth free cells connected to the start, the fraction whose centre
  falls on a map cell marked O or XO.
- ``false_free_rate``: of the map's O/XO cells, the fraction whose centre lies more than 2 cm inside
  an obstacle or outside the room.
- ``obstacle_iou``: intersection over union, on a ``cell``-sized grid in room coordinates, of the
  cells holding a map H cell and the cells holding a piece of obstacle surface (a non-free cell
  next to free space: the part of a wall or box a robot can find).
"""

from __future__ import annotations

import math

import numpy as np
from scipy import ndimage

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap
from bt_nao.map.cells import CELLS_PER_METRE
from bt_nao.map.cells import RESOLUTION as MAP_RESOLUTION
from dart_sim.raster import free_grid
from dart_sim.rooms import Room

INSIDE_TOLERANCE = 0.02  # an O/XO cell this deep inside an obstacle is still acceptable (m)
FREE_STATES = (int(Cell.O), int(Cell.XO))


def _take(free_map: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """``free_map[i, j]`` broadcast, False wherever an index is -1 (outside the map)."""
    padded = np.zeros((free_map.shape[0] + 1, free_map.shape[1] + 1), dtype=bool)
    padded[:-1, :-1] = free_map  # index -1 reads the padding row/column
    return padded[i, j]


class GroundTruth:
    """The free space of ``room`` at ``resolution`` with the evaluation measures."""

    def __init__(self, room: Room, resolution: float = 0.01):
        self.room = room
        self.resolution = resolution
        self.grid = free_grid(room, resolution, margin_cells=max(4, int(math.ceil(0.1 / resolution))))
        self._depth: np.ndarray | None = None
        self._labels: np.ndarray | None = None
        self._reach_cell: tuple[int, int] | None = None
        self._reach_mask = np.zeros((0, 0), dtype=bool)
        self._reach_total = 0

    @property
    def free(self) -> np.ndarray:
        """The boolean free raster ``[ix, iy]``."""
        return self.grid.cells

    def free_area(self) -> float:
        """The free area (m^2)."""
        return float(self.grid.cells.sum()) * self.resolution**2

    def reachable(self, start_xy: tuple[float, float]) -> np.ndarray:
        """The free cells 4-connected to the cell of ``start_xy`` (ValueError if it is not free)."""
        ix, iy = self.grid.index(*start_xy)
        cells = self.grid.cells
        if not (0 <= ix < cells.shape[0] and 0 <= iy < cells.shape[1]) or not cells[ix, iy]:
            raise ValueError(f"start {start_xy}: not in the free space of {self.room.source}")
        if self._labels is None:
            self._labels, _ = ndimage.label(cells)
        return self._labels == self._labels[ix, iy]

    def reachable_area(self, start_xy: tuple[float, float]) -> float:
        """The free area connected to ``start_xy`` (m^2)."""
        return float(self.reachable(start_xy).sum()) * self.resolution**2

    def _centres(self, mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        ix, iy = np.nonzero(mask)
        r = self.resolution
        return self.grid.x0 + (ix + 0.5) * r, self.grid.y0 + (iy + 0.5) * r

    @staticmethod
    def _lookup(array: np.ndarray, i0: int, j0: int, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
        """Map states at map-frame points (X where outside the array)."""
        i = np.floor(mx * CELLS_PER_METRE).astype(np.int64) - i0  # the map's own indexing rule
        j = np.floor(my * CELLS_PER_METRE).astype(np.int64) - j0
        ok = (i >= 0) & (i < array.shape[0]) & (j >= 0) & (j < array.shape[1])
        out = np.full(mx.shape, int(Cell.X), dtype=np.uint8)
        out[ok] = array[i[ok], j[ok]]
        return out

    def coverage(self, tmap: TiledMap, map_frame: Pose2D, start_xy: tuple[float, float]) -> float:
        """Fraction of the free cells connected to ``start_xy`` that the map marks O or XO."""
        reach, total = self._reach_cached(start_xy)
        if tmap.bounds() is None or total == 0:
            return 0.0
        array, i0, j0 = tmap.to_array()
        free_map = (array == int(Cell.O)) | (array == int(Cell.XO))
        inv = map_frame.inverse()
        c, s = math.cos(inv.theta), math.sin(inv.theta)
        if abs(s) < 1e-12 or abs(c) < 1e-12:
            # a frame turned by a multiple of 90 degrees maps grid rows and columns to map rows
            # and columns: look up per axis (same arithmetic as below, a fraction of the work)
            xs, ys = self.grid.centres_x(), self.grid.centres_y()
            if abs(s) < 1e-12:
                ci = self._axis_index(inv.x + c * xs - s * 0.0, i0, free_map.shape[0])
                cj = self._axis_index(inv.y + s * 0.0 + c * ys, j0, free_map.shape[1])
                hit = _take(free_map, ci[:, None], cj[None, :])
            else:
                ci = self._axis_index(inv.x + c * 0.0 - s * ys, i0, free_map.shape[0])
                cj = self._axis_index(inv.y + s * xs + c * 0.0, j0, free_map.shape[1])
                hit = _take(free_map, ci[None, :], cj[:, None])
            return float((hit & reach).sum()) / total
        rx, ry = self._centres(reach)
        mx, my = inv.x + c * rx - s * ry, inv.y + s * rx + c * ry
        states = self._lookup(array, i0, j0, mx, my)
        return float(np.isin(states, FREE_STATES).sum()) / total

    def _reach_cached(self, start_xy: tuple[float, float]) -> tuple[np.ndarray, int]:
        """The reachable mask for the start's cell and its size (the last one is kept)."""
        cell = self.grid.index(*start_xy)
        if self._reach_cell != cell:
            mask = self.reachable(start_xy)
            self._reach_cell, self._reach_mask, self._reach_total = cell, mask, int(mask.sum())
        return self._reach_mask, self._reach_total

    @staticmethod
    def _axis_index(coords: np.ndarray, offset: int, size: int) -> np.ndarray:
        """Map cell indices (relative to the array, -1 where outside it) of map-frame coordinates."""
        i = np.floor(coords * CELLS_PER_METRE).astype(np.int64) - offset
        return np.where((i >= 0) & (i < size), i, -1)

    def _inside_depth(self) -> np.ndarray:
        """Per cell, how deep (m) its centre lies inside the non-free region (0 for free cells)."""
        if self._depth is None:
            self._depth = ndimage.distance_transform_edt(~self.grid.cells) * self.resolution
        return self._depth

    def false_free_rate(self, tmap: TiledMap, map_frame: Pose2D) -> float:
        """Fraction of the map's O/XO cells lying more than 2 cm inside an obstacle or outside."""
        if tmap.bounds() is None:
            return 0.0
        array, i0, j0 = tmap.to_array()
        fi, fj = np.nonzero(np.isin(array, FREE_STATES))
        if len(fi) == 0:
            return 0.0
        mx = (fi + i0 + 0.5) * MAP_RESOLUTION
        my = (fj + j0 + 0.5) * MAP_RESOLUTION
        c, s = math.cos(map_frame.theta), math.sin(map_frame.theta)
        rx, ry = map_frame.x + c * mx - s * my, map_frame.y + s * mx + c * my
        r = self.resolution
        gi = np.floor((rx - self.grid.x0) / r).astype(np.int64)
        gj = np.floor((ry - self.grid.y0) / r).astype(np.int64)
        depth = self._inside_depth()
        ok = (gi >= 0) & (gi < depth.shape[0]) & (gj >= 0) & (gj < depth.shape[1])
        bad = ~ok  # outside the raster's margin: outside the room by more than the margin
        bad[ok] = depth[gi[ok], gj[ok]] > INSIDE_TOLERANCE
        return float(bad.sum()) / len(fi)

    def obstacle_iou(self, tmap: TiledMap, map_frame: Pose2D, cell: float = 0.05) -> float:
        """IoU of map H cells and obstacle surface, both binned on a ``cell`` grid (room frame)."""
        free = self.grid.cells
        surface = ~free & ndimage.binary_dilation(free, structure=ndimage.generate_binary_structure(2, 1))
        sx, sy = self._centres(surface)
        truth = set(zip(np.floor(sx / cell).astype(np.int64).tolist(), np.floor(sy / cell).astype(np.int64).tolist(), strict=True))
        found: set[tuple[int, int]] = set()
        if tmap.bounds() is not None:
            array, i0, j0 = tmap.to_array()
            hi, hj = np.nonzero(array == int(Cell.H))
            mx = (hi + i0 + 0.5) * MAP_RESOLUTION
            my = (hj + j0 + 0.5) * MAP_RESOLUTION
            c, s = math.cos(map_frame.theta), math.sin(map_frame.theta)
            rx, ry = map_frame.x + c * mx - s * my, map_frame.y + s * mx + c * my
            found = set(zip(np.floor(rx / cell).astype(np.int64).tolist(), np.floor(ry / cell).astype(np.int64).tolist(), strict=True))
        union = truth | found
        return len(truth & found) / len(union) if union else 1.0
