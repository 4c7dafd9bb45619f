"""Rasterising a room's free space: a cell is free when its centre is inside the outline and in
no box (image rooms: when its centre falls on a free pixel).

Grids are aligned to multiples of the resolution: cell (ix, iy) covers
[x0 + r ix, x0 + r (ix+1)) x [y0 + r iy, y0 + r (iy+1)) with x0, y0 multiples of r, and the
arrays are indexed ``[ix, iy]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from dart_sim.rooms import Box, FreeMask, Room


@dataclass(frozen=True)
class Grid:
    """A boolean raster ``cells[ix, iy]`` whose cell (0, 0) has its lower-left corner at (x0, y0)."""

    cells: np.ndarray
    x0: float
    y0: float
    resolution: float

    def centres_x(self) -> np.ndarray:
        return self.x0 + (np.arange(self.cells.shape[0]) + 0.5) * self.resolution

    def centres_y(self) -> np.ndarray:
        return self.y0 + (np.arange(self.cells.shape[1]) + 0.5) * self.resolution

    def index(self, x: float, y: float) -> tuple[int, int]:
        """The cell containing (x, y) (may be outside the array)."""
        return (int(math.floor((x - self.x0) / self.resolution)), int(math.floor((y - self.y0) / self.resolution)))


def _fill_polygon(poly: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """Cells whose centres (xs along axis 0, ys along axis 1) are inside the polygon (scanlines)."""
    out = np.zeros((len(xs), len(ys)), dtype=bool)
    ax, ay = poly[:, 0], poly[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    for j, yc in enumerate(ys):
        crossing = (ay > yc) != (by > yc)
        if not crossing.any():
            continue
        xi = ax[crossing] + (yc - ay[crossing]) * (bx[crossing] - ax[crossing]) / (by[crossing] - ay[crossing])
        xi.sort()
        # cells with centre strictly inside [xi[2k], xi[2k+1]) are interior (even-odd rule)
        lo = np.searchsorted(xs, xi[0::2], side="left")
        hi = np.searchsorted(xs, xi[1::2], side="left")
        for a, b in zip(lo, hi, strict=True):
            out[a:b, j] = True
    return out


def _clear_box(grid: Grid, box: Box) -> None:
    """Mark the cells whose centres are inside ``box`` as not free (in place)."""
    r = grid.resolution
    corners = box.corners()
    i0 = max(int(math.floor((corners[:, 0].min() - grid.x0) / r)), 0)
    i1 = min(int(math.ceil((corners[:, 0].max() - grid.x0) / r)) + 1, grid.cells.shape[0])
    j0 = max(int(math.floor((corners[:, 1].min() - grid.y0) / r)), 0)
    j1 = min(int(math.ceil((corners[:, 1].max() - grid.y0) / r)) + 1, grid.cells.shape[1])
    if i0 >= i1 or j0 >= j1:
        return
    cx = grid.x0 + (np.arange(i0, i1) + 0.5) * r
    cy = grid.y0 + (np.arange(j0, j1) + 0.5) * r
    inside = box.contains(cx[:, None], cy[None, :])
    grid.cells[i0:i1, j0:j1] &= ~inside


def _sample_mask(fm: FreeMask, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    """The free mask sampled at cell centres (nearest pixel), False outside the image."""
    ix = np.floor((xs - fm.origin[0]) / fm.resolution).astype(int)
    iy = np.floor((ys - fm.origin[1]) / fm.resolution).astype(int)
    okx = (ix >= 0) & (ix < fm.mask.shape[0])
    oky = (iy >= 0) & (iy < fm.mask.shape[1])
    out = np.zeros((len(xs), len(ys)), dtype=bool)
    sub = fm.mask[np.ix_(ix[okx], iy[oky])]
    out[np.ix_(np.flatnonzero(okx), np.flatnonzero(oky))] = sub
    return out


def free_grid(room: Room, resolution: float, margin_cells: int = 2) -> Grid:
    """The room's free space at ``resolution`` (interior of the outline minus the boxes)."""
    xmin, ymin, xmax, ymax = room.bounds()
    x0 = (math.floor(xmin / resolution) - margin_cells) * resolution
    y0 = (math.floor(ymin / resolution) - margin_cells) * resolution
    nx = int(math.ceil((xmax - x0) / resolution)) + margin_cells
    ny = int(math.ceil((ymax - y0) / resolution)) + margin_cells
    xs = x0 + (np.arange(nx) + 0.5) * resolution
    ys = y0 + (np.arange(ny) + 0.5) * resolution
    if room.free_mask is not None:
        cells = _sample_mask(room.free_mask, xs, ys)
    else:
        cells = _fill_polygon(np.asarray(room.outline, dtype=float), xs, ys)
    grid = Grid(cells, x0, y0, resolution)
    for box in room.boxes:
        _clear_box(grid, box)
    return grid


def farthest_free_point(room: Room, resolution: float = 0.02) -> tuple[float, float]:
    """The centre of the free cell farthest from any non-free cell (first such cell on ties)."""
    grid = free_grid(room, resolution)
    if not grid.cells.any():
        raise ValueError(f"{room.source}: the room has no free space")
    dist = ndimage.distance_transform_edt(grid.cells)
    ix, iy = np.unravel_index(int(np.argmax(dist)), dist.shape)
    return (float(grid.x0 + (ix + 0.5) * resolution), float(grid.y0 + (iy + 0.5) * resolution))


def clearance_field(room: Room, resolution: float = 0.02) -> tuple[Grid, np.ndarray]:
    """The free grid and, per cell, a lower bound on the distance (m) from any point of the cell to
    any obstacle: the distance between its centre and the nearest non-free cell centre, minus
    half a diagonal (the point within its cell), minus a diagonal and a half (an obstacle's edge
    may pass through free-labelled cells next to the nearest non-free centre)."""
    grid = free_grid(room, resolution)
    dist = ndimage.distance_transform_edt(grid.cells) * resolution - 2.0 * resolution * math.sqrt(2.0)
    return grid, np.where(grid.cells, dist, -1.0)
