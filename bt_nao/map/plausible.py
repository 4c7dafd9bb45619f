"""Whether a received map change could be a real observation: it must be observation-sized and
lie next to what the receiver has mapped or next to where its sender stands.

Without a team key a bit-flipped copy of a real update still decodes (LCM has no checksum), and
one flipped exponent bit moves a coordinate by a power of two: 1.5 m becomes 6, 24 or 98 304 m,
a 2 m echo a 128 m free strip. Such a mark is false, and because every planner's window spans
the map's bounds, one mark 100 m off made a robot plan over 300 x 300 coarse cells at every
step (the flood test crawled for 25 minutes). Real marks are contiguous: a robot senses from
where it stands, on ground it has mapped, and in four runs (the default room at the default and
``nao`` levels, two HouseExpo plans; their first 3 000 simulated s) no update spanned more than
6.6 m and every one overlapped or touched a tile its receiver already held (the largest gap
3 cm). So a received change is
*implausible* when

- its box spans more than ``max_span`` (15 m), or
- it lies more than ``max_gap`` (2 m, in x or y) from every allocated tile of the receiver's map
  and from every position its sender last reported (a robot starting far from the others is
  placed by its pose messages).

A receiver whose map is empty and who knows no sender position has nothing to judge by and
accepts what is observation-sized. Refusing a real change loses nothing for good: the map sync
offers the tile again once its neighbours have arrived. What still passes (a flip that moves a
mark by less than the gap, or a flipped cell value) is damage no check can tell from data:
that is what the team key is for (``bt_nao.comms.signing``).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

from bt_nao.map.cells import CELLS_PER_METRE
from bt_nao.map.grid import TiledMap
from bt_nao.map.raster import union_box
from bt_nao.map.tiles import TileKey
from bt_nao.map.updates import MapUpdate
from bt_nao.map.writers import Shapes, shapes_of

Box = tuple[int, int, int, int]  # half-open, fine cells
Point = tuple[float, float]  # map frame, m


@dataclass(frozen=True)
class Plausibility:
    """The limits of a real observation (see the module docstring)."""

    max_span: float = 15.0  # m: the longest side of one change's box
    max_gap: float = 2.0  # m: farthest from a mapped tile or the sender's position


def why_implausible(grid: TiledMap, box: Box, anchors: Iterable[Point] = (),
                    limits: Plausibility = Plausibility()) -> str | None:
    """Why writing the fine-cell ``box`` into ``grid`` is not a real observation, or None when it
    could be one. ``anchors``: the sender's last reported positions."""
    i0, j0, i1, j1 = box
    x0, y0, x1, y1 = (v / CELLS_PER_METRE for v in box)
    where = f"({x0:.2f}..{x1:.2f}, {y0:.2f}..{y1:.2f}) m"
    if max(x1 - x0, y1 - y0) > limits.max_span:
        return f"box {where} spans {x1 - x0:.1f} x {y1 - y0:.1f} m, more than one observation ({limits.max_span:g} m)"
    anchors = list(anchors)
    if not anchors and not len(grid):
        return None  # nothing to judge by
    gap = int(round(limits.max_gap * CELLS_PER_METRE))
    if grid.has_tile_in(i0 - gap, j0 - gap, i1 + gap, j1 + gap):
        return None
    if any(x0 - limits.max_gap <= x <= x1 + limits.max_gap and y0 - limits.max_gap <= y <= y1 + limits.max_gap
           for x, y in anchors):
        return None
    return f"box {where} lies more than {limits.max_gap:g} m from every mapped tile and from its sender"


def why_shapes_implausible(grid: TiledMap, shapes: Shapes, anchors: Iterable[Point] = (),
                           limits: Plausibility = Plausibility()) -> str | None:
    """``why_implausible`` for the cells ``shapes`` would write (None for no shapes)."""
    return why_implausible(grid, union_box(shapes), anchors, limits) if shapes else None


def why_update_implausible(grid: TiledMap, update: MapUpdate, anchors: Iterable[Point] = (),
                           limits: Plausibility = Plausibility()) -> str | None:
    """``why_implausible`` for the cells ``update`` would write (ValueError, naming the field, for
    an invalid update; None for one that writes nothing)."""
    return why_shapes_implausible(grid, shapes_of(update), anchors, limits)


def why_tile_implausible(grid: TiledMap, key: TileKey, anchors: Iterable[Point] = (),
                         limits: Plausibility = Plausibility()) -> str | None:
    """``why_implausible`` for tile ``key`` of ``grid``'s layout; a tile ``grid`` already holds is
    plausible (the key itself was checked when it was first written)."""
    i0, j0 = grid.tile_origin(key)
    side = grid.tile_cells
    return why_implausible(grid, (i0, j0, i0 + side, j0 + side), anchors, limits)
