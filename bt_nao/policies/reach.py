"""Reachability on the coarse map: the region a route can reach from the robot, the candidate
targets in it, frontier cells and route distances (the policies' target searches)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from scipy import ndimage

from bt_nao.behaviours.context import RobotContext
from bt_nao.map import Cell
from bt_nao.map.cells import COARSE_CELLS
from bt_nao.map.grid import nonzero_box
from bt_nao.map.route import PASSABLE, STOP_AT

FOUR = ndimage.generate_binary_structure(2, 1)
EIGHT = ndimage.generate_binary_structure(2, 2)


@dataclass
class Region:
    """A window of the coarse map around the robot with what a route can reach."""

    states: np.ndarray
    i0: int
    j0: int
    start: tuple[int, int]  # window indices of the robot's cell
    reach: np.ndarray  # cells a route can cross from the robot (4-connected component)
    candidates: np.ndarray  # reachable cells still to explore (given-up cells read as H)

    def cell(self, a: int, b: int) -> tuple[int, int]:
        return (self.i0 + int(a), self.j0 + int(b))


def region(ctx: RobotContext, passable=PASSABLE, stop_at=STOP_AT,
           opened: set[tuple[int, int]] | frozenset = frozenset()) -> Region:
    """The reachable part of the coarse map (``opened`` cells read as free) and the candidate
    targets in it.

    A diagonal route step needs both orthogonal neighbours passable, so 4-connectivity is
    exactly what ``plan_route`` can reach; a candidate is a cell to explore (X, XO, XH) inside
    that component or 4-adjacent to it (a route may end on a cell it cannot cross)."""
    coarse = ctx.planning_map(opened)
    s = ctx.coarse_cell()
    b = coarse.bounds() or (s[0], s[1], s[0] + 1, s[1] + 1)
    i0, j0 = min(b[0], s[0]) - 1, min(b[1], s[1]) - 1
    i1, j1 = max(b[2], s[0] + 1) + 1, max(b[3], s[1] + 1) + 1
    states = coarse.read(i0, j0, i1, j1)
    start = (s[0] - i0, s[1] - j0)
    allowed = np.isin(states, [int(c) for c in passable])
    allowed[start] = True
    labels, _ = ndimage.label(allowed, structure=FOUR)
    reach = labels == labels[start]
    near = ndimage.binary_dilation(reach, structure=FOUR)
    candidates = near & np.isin(states, [int(c) for c in stop_at])
    return Region(states, i0, j0, start, reach, candidates)


def frontier_cells(ctx: RobotContext, reg: Region) -> np.ndarray:
    """Per cell of the region's window: True where a candidate coarse cell holds a frontier, a
    fine unknown (X) cell 4-adjacent to a fine free or suspected-free (O, XO) one: something a
    robot there can still reveal; False off the candidates. The unknown part of a cell
    straddling a wall lies behind the wall's obstacle marks (H), so it is no frontier.

    Only the candidates' bounding box of the fine map is read: the window spans every mark, and
    one mark far off (a teammate's corrupt update, 100 m away) made every tick read 400 MB."""
    front = np.zeros(reg.states.shape, dtype=bool)
    box = nonzero_box(reg.candidates)
    if box is None:
        return front
    a0, b0, a1, b1 = box
    k = COARSE_CELLS
    i0, j0 = k * (reg.i0 + a0) - k // 2, k * (reg.j0 + b0) - k // 2
    w, h = a1 - a0, b1 - b0
    fine = ctx.map.read(i0 - 1, j0 - 1, i0 + w * k + 1, j0 + h * k + 1)
    known = (fine == Cell.O) | (fine == Cell.XO)
    near = known[:-2, 1:-1] | known[2:, 1:-1] | known[1:-1, :-2] | known[1:-1, 2:]
    unknown_near = (fine[1:-1, 1:-1] == Cell.X) & near
    front[a0:a1, b0:b1] = unknown_near.reshape(w, k, h, k).any(axis=(1, 3)) & reg.candidates[a0:a1, b0:b1]
    return front


def geodesic(reg: Region) -> np.ndarray:
    """Steps from the robot's cell to every cell of the reachable component (4-connected BFS);
    candidates just outside it get their best neighbour's steps + 1; inf elsewhere."""
    w, h = reg.reach.shape
    dist = np.full((w, h), np.inf)
    dist[reg.start] = 0.0
    queue = deque([reg.start])
    reach = reg.reach
    while queue:
        a, b = queue.popleft()
        d = dist[a, b] + 1.0
        for na, nb in ((a + 1, b), (a - 1, b), (a, b + 1), (a, b - 1)):
            if 0 <= na < w and 0 <= nb < h and reach[na, nb] and dist[na, nb] == np.inf:
                dist[na, nb] = d
                queue.append((na, nb))
    outside = reg.candidates & ~reach
    if outside.any():
        padded = np.pad(dist, 1, constant_values=np.inf)
        best = np.minimum.reduce([padded[2:, 1:-1], padded[:-2, 1:-1], padded[1:-1, 2:], padded[1:-1, :-2]])
        dist = np.where(outside, best + 1.0, dist)
    return dist
