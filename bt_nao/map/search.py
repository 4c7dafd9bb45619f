"""Spiral search: the nearest coarse cell still to explore, scanning outward from the robot.

The source only says the map is scanned "en espiral desde nuestro centro" until an unknown or
undetermined cell is found. **Decision** (the source gives no finer order): the square spiral
that starts at the robot's cell, steps once toward +x, then turns counter-clockwise, with legs
of length 1, 1, 2, 2, 3, 3, ... Ring ``r`` (Chebyshev distance ``r``) is therefore completed
before ring ``r + 1`` starts: it begins at ``(r, -r + 1)``, runs up the right side to ``(r, r)``,
left along the top, down the left side and right along the bottom to ``(r, -r)``.

``spiral_order`` walks that spiral literally (the reference the tests compare against);
``spiral_rank`` gives each offset its position in closed form, so the search ranks every target
cell of the map at once with numpy and picks the smallest rank (``spiral_first``: the one place
that picks, for ``spiral_search`` and the seed policy's target search alike).
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap


def spiral_order(radius: int) -> list[tuple[int, int]]:
    """Every offset ``(dx, dy)`` with ``max(|dx|, |dy|) <= radius`` in spiral order, by walking
    the spiral leg by leg."""
    total = (2 * radius + 1) ** 2
    out = [(0, 0)]
    x = y = 0
    leg, direction = 1, 0
    steps = ((1, 0), (0, 1), (-1, 0), (0, -1))
    while len(out) < total:
        for _ in range(2):  # two legs per length
            dx, dy = steps[direction]
            for _ in range(leg):
                x, y = x + dx, y + dy
                out.append((x, y))
            direction = (direction + 1) % 4
        leg += 1
    return out[:total]


def spiral_rank(dx: np.ndarray, dy: np.ndarray) -> np.ndarray:
    """The position of each offset in ``spiral_order`` (0 for the centre), vectorised."""
    dx, dy = np.asarray(dx, dtype=np.int64), np.asarray(dy, dtype=np.int64)
    r = np.maximum(np.abs(dx), np.abs(dy))
    along = np.select(
        [(dx == r) & (dy > -r), (dy == r) & (dx < r), (dx == -r) & (dy < r)],
        [dy + r - 1, 3 * r - 1 - dx, 5 * r - 1 - dy],
        default=7 * r - 1 + dx,
    )
    return np.where(r == 0, 0, (2 * r - 1) ** 2 + along)


def spiral_first(dx: np.ndarray, dy: np.ndarray) -> int:
    """The index of the offset ``(dx[k], dy[k])`` that comes first in ``spiral_order`` (offsets
    are distinct, so there is no tie); ValueError when there are none."""
    if len(dx) == 0:
        raise ValueError("spiral_first: no offsets")
    return int(np.argmin(spiral_rank(dx, dy)))


def spiral_search(coarse: CoarseMap, start: tuple[int, int], max_radius: int = 1000,
                  targets: Iterable[Cell] = (Cell.X, Cell.XO, Cell.XH), min_radius: int = 0
                  ) -> tuple[int, int] | None:
    """The first coarse cell in spiral order from ``start`` whose state is in ``targets``, at a
    Chebyshev distance in ``[min_radius, max_radius]``; None if there is none.

    Cells outside the map's bounds are X, so only the bounds (plus one ring of X around them
    when X is a target) are ever read, however large ``max_radius`` is.
    """
    wanted = np.array(sorted({int(Cell(t)) for t in targets}), dtype=np.uint8)
    si, sj = int(start[0]), int(start[1])
    bounds = coarse.bounds() or (si, sj, si, sj)
    pad = 1 if Cell.X in wanted else 0
    b0, c0, b1, c1 = bounds[0] - pad, bounds[1] - pad, bounds[2] - 1 + pad, bounds[3] - 1 + pad
    if b0 > b1:  # empty map and X not wanted: nothing to find
        return None
    # Far enough to cover every cell that could match; every match lies inside that square.
    reach = max(abs(b0 - si), abs(b1 - si), abs(c0 - sj), abs(c1 - sj))
    radius = min(reach, max_radius)
    if radius < min_radius:
        return None
    region = coarse.read(si - radius, sj - radius, si + radius + 1, sj + radius + 1)
    hits = np.argwhere(np.isin(region, wanted))
    if hits.size == 0:
        return None
    dx, dy = hits[:, 0] - radius, hits[:, 1] - radius
    if min_radius > 0:
        keep = np.maximum(np.abs(dx), np.abs(dy)) >= min_radius
        dx, dy = dx[keep], dy[keep]
        if dx.size == 0:
            return None
    best = spiral_first(dx, dy)
    return (si + int(dx[best]), sj + int(dy[best]))
