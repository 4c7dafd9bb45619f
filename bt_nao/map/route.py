"""Routes on the coarse map: shortest path, cut at the first cell still to explore, as moves.

The source plans on the 30 cm grid ("casillas transitables de manera unitaria por el robot"),
and if the path meets another unknown or undetermined cell on the way, the path is cut there
and that cell becomes the new target; the kept path is turned into straight segments, each one
turn and one walk. Decisions where the source is silent:

- 8-connected grid (a step is 1, a diagonal step sqrt 2), and a diagonal step only between two
  passable orthogonal neighbours, so the 30 cm robot never cuts the corner of an obstacle cell.
- Passable by default: O, XO and X (never H or XH). X and XO can be planned through because the
  path is cut at the first of them anyway; the start and the target cell are always allowed (the
  robot stands on the first; the second may be a suspected obstacle to go and check).
- "Unknown or undetermined" = X, XO or XH: the cut happens at the first such cell after the start.
- The search runs on the map's coarse bounds plus one ring around them (and around start and
  target): beyond that everything is X, which the route could only enter to be cut at once.
Dijkstra runs in C (``scipy.sparse.csgraph``) on a graph built with numpy.
"""

from __future__ import annotations

import math
from collections.abc import Collection, Iterable
from dataclasses import dataclass, field
from itertools import pairwise

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import dijkstra

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap

PASSABLE = (Cell.O, Cell.XO, Cell.X)
STOP_AT = (Cell.X, Cell.XO, Cell.XH)
CENTRE_TOLERANCE = 0.03  # m: a robot this close to its cell's centre starts the route where it is
STEPS = ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1))


@dataclass
class Route:
    """A planned path over coarse cells ``cells`` (start first, ``target`` last)."""

    cells: list[tuple[int, int]]
    target: tuple[int, int]
    cut: bool
    waypoints: list[tuple[float, float]] = field(default_factory=list)
    # The start cell is passable (a robot standing off its centre may go to the centre first).
    centre_first: bool = False

    @property
    def cost(self) -> float:
        """The path length in coarse steps (1 per straight step, sqrt 2 per diagonal)."""
        return float(sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in pairwise(self.cells)))

    def moves(self, start: Pose2D, via_centre: bool = False) -> list[tuple[float, float]]:
        """``(turn, walk)`` per straight segment, from the robot's actual pose ``start``: the turn
        (radians, counter-clockwise, relative to the heading at that point) then the walk (m).
        The robot is already in the start cell, whose centre is ``waypoints[0]``: the first
        segment goes from the pose itself to the first corner, or, with ``via_centre`` when the
        robot stands more than ``CENTRE_TOLERANCE`` off the centre, to the centre first, so the
        path is walked between cell centres as planned (a straight line from an off-centre pose
        to the first corner can cut the corner of an obstacle cell)."""
        x, y, heading = start.x, start.y, start.theta
        out: list[tuple[float, float]] = []
        points = self.waypoints[1:]
        if via_centre and len(self.waypoints) > 1 \
                and math.hypot(self.waypoints[0][0] - x, self.waypoints[0][1] - y) > CENTRE_TOLERANCE:
            points = self.waypoints
        for wx, wy in points:
            distance = math.hypot(wx - x, wy - y)
            if distance < 1e-9:
                continue
            direction = math.atan2(wy - y, wx - x)
            out.append((wrap_angle(direction - heading), distance))
            x, y, heading = wx, wy, direction
        return out


def compress(cells: list[tuple[int, int]]) -> list[tuple[int, int]]:
    """The cells where a straight run starts or ends: the first, each corner and the last."""
    if len(cells) <= 2:
        return list(cells)
    out = [cells[0]]
    for a, b, c in zip(cells, cells[1:], cells[2:], strict=False):
        if (b[0] - a[0], b[1] - a[1]) != (c[0] - b[0], c[1] - b[1]):
            out.append(b)
    out.append(cells[-1])
    return out


def _edges(allowed: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 8-connected graph over the allowed cells of a region (node = flat index) as
    (sources, destinations, costs)."""
    w, h = allowed.shape
    ids = np.arange(w * h).reshape(w, h)
    rows, cols, costs = [], [], []
    for dx, dy in STEPS:
        # Source cells a = [x0:x1, y0:y1], their neighbours b = a shifted by (dx, dy).
        xa, xb = slice(max(0, -dx), w - max(0, dx)), slice(max(0, dx), w - max(0, -dx))
        ya, yb = slice(max(0, -dy), h - max(0, dy)), slice(max(0, dy), h - max(0, -dy))
        ok = allowed[xa, ya] & allowed[xb, yb]
        if dx and dy:  # no corner cutting: both orthogonal neighbours must be allowed
            ok &= allowed[xb, ya] & allowed[xa, yb]
        rows.append(ids[xa, ya][ok])
        cols.append(ids[xb, yb][ok])
        costs.append(np.full(int(ok.sum()), math.hypot(dx, dy)))
    return np.concatenate(rows), np.concatenate(cols), np.concatenate(costs)


def plan_route(coarse: CoarseMap, start: Pose2D, target: tuple[int, int],
               passable: Iterable[Cell] = PASSABLE, stop_at: Iterable[Cell] = STOP_AT,
               avoid: Collection[tuple[tuple[int, int], tuple[int, int]]] = ()) -> Route | None:
    """The shortest coarse path from the cell under ``start`` to ``target`` through ``passable``
    cells, cut at the first cell after the start whose state is in ``stop_at`` (that cell is then
    the route's target and ``cut`` is True unless it is ``target`` itself). None when the target
    cannot be reached. The steps in ``avoid`` ((from cell, into cell) pairs) are left out of the
    search while a path without them exists."""
    s = coarse.cell_of(start.x, start.y)
    t = (int(target[0]), int(target[1]))
    b = coarse.bounds() or (s[0], s[1], s[0] + 1, s[1] + 1)
    i0, j0 = min(b[0], s[0], t[0]) - 1, min(b[1], s[1], t[1]) - 1
    i1, j1 = max(b[2], s[0] + 1, t[0] + 1) + 1, max(b[3], s[1] + 1, t[1] + 1) + 1
    states = coarse.read(i0, j0, i1, j1)
    allowed = np.isin(states, [int(Cell(c)) for c in passable])
    allowed[s[0] - i0, s[1] - j0] = allowed[t[0] - i0, t[1] - j0] = True
    height = j1 - j0
    size = (i1 - i0) * height

    def node(cell: tuple[int, int]) -> int:
        """The flat index of ``cell`` in the window (-1 outside it)."""
        inside = i0 <= cell[0] < i1 and j0 <= cell[1] < j1
        return (cell[0] - i0) * height + (cell[1] - j0) if inside else -1

    src, dst = node(s), node(t)
    if src == dst:
        return Route([s], s, False, [coarse.centre(*s)])
    tails, heads, cost = _edges(allowed)
    steps = [(node(x), node(y)) for x, y in avoid]
    removed = np.array([x * size + y for x, y in steps if x >= 0 and y >= 0], dtype=np.int64)
    keep = ~np.isin(tails * size + heads, removed) if len(removed) else np.ones(len(tails), dtype=bool)
    dist, pred = dijkstra(csr_matrix((cost[keep], (tails[keep], heads[keep])), shape=(size, size)), directed=True,
                          indices=src, return_predecessors=True)
    if len(removed) and not np.isfinite(dist[dst]):  # no way round them: through them, as before
        dist, pred = dijkstra(csr_matrix((cost, (tails, heads)), shape=(size, size)), directed=True, indices=src,
                              return_predecessors=True)
    if not np.isfinite(dist[dst]):
        return None
    path = [dst]
    while path[-1] != src:
        path.append(int(pred[path[-1]]))
    cells = [(i0 + n // height, j0 + n % height) for n in reversed(path)]
    stops = {int(Cell(c)) for c in stop_at}
    for k, (ci, cj) in enumerate(cells[1:], start=1):
        if int(states[ci - i0, cj - j0]) in stops:
            cells = cells[:k + 1]
            break
    end = cells[-1]
    centre_first = bool(np.isin(states[s[0] - i0, s[1] - j0], [int(Cell(c)) for c in passable]))
    return Route(cells, end, end != t, [coarse.centre(*c) for c in compress(cells)], centre_first)
