"""Routes: checked against a plain Dijkstra written here, plus the cut rule and the moves."""

from __future__ import annotations

import heapq
import math
from itertools import pairwise

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap
from bt_nao.map.grid import TiledMap
from bt_nao.map.route import compress, plan_route

PASSABLE = {Cell.O, Cell.XO, Cell.X}
STOP = {Cell.X, Cell.XO, Cell.XH}


def coarse_from(cells: dict[tuple[int, int], Cell]) -> CoarseMap:
    fine = TiledMap()
    for (i, j), state in cells.items():
        fine.raise_mask(30 * i - 15, 30 * j - 15, np.ones((30, 30), dtype=bool), state)
    return CoarseMap(fine)


def reference_distances(coarse, start, target, margin=4):
    """Dijkstra over a box ``margin`` cells wider than everything involved, 8-connected, no
    diagonal past a blocked orthogonal neighbour; start and target always allowed."""
    b = coarse.bounds() or (start[0], start[1], start[0] + 1, start[1] + 1)
    lo_i, lo_j = min(b[0], start[0], target[0]) - margin, min(b[1], start[1], target[1]) - margin
    hi_i, hi_j = max(b[2], start[0], target[0]) + margin, max(b[3], start[1], target[1]) + margin

    def ok(c):
        return lo_i <= c[0] <= hi_i and lo_j <= c[1] <= hi_j and (
            c in (start, target) or coarse.state(*c) in PASSABLE)

    dist = {start: 0.0}
    heap = [(0.0, start)]
    while heap:
        d, c = heapq.heappop(heap)
        if d > dist[c]:
            continue
        for dx in (-1, 0, 1):
            for dy in (-1, 0, 1):
                n = (c[0] + dx, c[1] + dy)
                if n == c or not ok(n):
                    continue
                if dx and dy and not (ok((c[0] + dx, c[1])) and ok((c[0], c[1] + dy))):
                    continue
                nd = d + math.hypot(dx, dy)
                if nd < dist.get(n, math.inf) - 1e-12:
                    dist[n] = nd
                    heapq.heappush(heap, (nd, n))
    return dist, ok


STATES = st.sampled_from([Cell.O] * 5 + [Cell.H, Cell.H, Cell.XO, Cell.XH])
SMALL = st.tuples(st.integers(-4, 4), st.integers(-4, 4))


@settings(max_examples=60, deadline=None)
@given(st.dictionaries(SMALL, STATES, max_size=81), SMALL, st.tuples(st.integers(-6, 6), st.integers(-6, 6)))
def test_route_is_a_shortest_path_cut_at_the_first_unknown(cells, start, target):
    coarse = coarse_from(cells)
    dist, ok = reference_distances(coarse, start, target)
    route = plan_route(coarse, Pose2D(*coarse.centre(*start), 0.3), target)
    if target not in dist:
        assert route is None
        return
    assert route is not None
    path = route.cells
    assert path[0] == start and path[-1] == route.target
    for a, b in zip(path, path[1:], strict=False):
        dx, dy = b[0] - a[0], b[1] - a[1]
        assert max(abs(dx), abs(dy)) == 1 and ok(b)
        if dx and dy:
            assert ok((a[0] + dx, a[1])) and ok((a[0], a[1] + dy))
    assert all(coarse.state(*c) == Cell.O for c in path[1:-1])  # nothing to explore before the end
    if route.cut:
        assert route.target != target and coarse.state(*route.target) in STOP
    else:
        assert route.target == target
    assert route.cost == pytest.approx(dist[route.target])


def corridor() -> CoarseMap:
    """Walls (H) around an L-shaped free corridor (0,0)..(4,0)..(4,3), X beyond the walls."""
    free = {(i, 0) for i in range(5)} | {(4, j) for j in range(4)}
    return coarse_from({(i, j): Cell.O if (i, j) in free else Cell.H for i in range(-1, 6) for j in range(-1, 5)})


def test_route_along_a_corridor_compresses_to_straight_segments():
    route = plan_route(corridor(), Pose2D(0.0, 0.0, math.pi / 2), (4, 3))
    assert route is not None and not route.cut
    assert route.cells == [(0, 0), (1, 0), (2, 0), (3, 0), (4, 0), (4, 1), (4, 2), (4, 3)]
    assert np.allclose(route.waypoints, [(0.0, 0.0), (1.2, 0.0), (1.2, 0.9)])
    moves = route.moves(Pose2D(0.0, 0.0, math.pi / 2))
    assert np.allclose(moves, [(-math.pi / 2, 1.2), (math.pi / 2, 0.9)])


def test_moves_lead_from_the_actual_pose_to_the_last_waypoint():
    route = plan_route(corridor(), Pose2D(0.05, -0.1, 2.0), (4, 2))
    pose = Pose2D(0.05, -0.1, 2.0)
    for turn, walk in route.moves(pose):
        pose = Pose2D(pose.x, pose.y, pose.theta + turn).ahead(walk)
    assert (pose.x, pose.y) == pytest.approx(route.waypoints[-1])


def test_unreachable_target_gives_none_and_walls_are_never_crossed():
    coarse = corridor()
    assert plan_route(coarse, Pose2D(), (9, 9)) is None  # X beyond the closed wall
    assert plan_route(coarse, Pose2D(), (2, 2)) is None  # inside the wall block
    assert plan_route(coarse, Pose2D(), (2, 2), passable=(Cell.O, Cell.H)) is not None


def test_suspected_obstacle_target_is_reached_and_start_is_trivial():
    cells = {(i, 0): Cell.O for i in range(4)} | {(4, 0): Cell.XH}
    route = plan_route(coarse_from(cells), Pose2D(), (4, 0))
    assert route is not None and route.cells[-1] == (4, 0) and not route.cut
    same = plan_route(coarse_from(cells), Pose2D(0.1, 0.1, 0.0), (0, 0))
    assert same.cells == [(0, 0)] and same.moves(Pose2D()) == []


def test_path_is_cut_at_the_first_unknown_cell():
    cells = {(i, 0): Cell.O for i in range(6)}
    cells[(3, 0)] = Cell.XO
    route = plan_route(coarse_from(cells), Pose2D(), (5, 0), passable=(Cell.O, Cell.XO))
    assert route.cut and route.target == (3, 0) and route.cells == [(0, 0), (1, 0), (2, 0), (3, 0)]


def test_compress_keeps_start_corners_and_end():
    assert compress([(0, 0)]) == [(0, 0)]
    assert compress([(0, 0), (1, 1), (2, 2), (2, 3), (2, 4), (3, 4)]) == [(0, 0), (2, 2), (2, 4), (3, 4)]


def test_a_route_avoids_a_step_that_did_not_move_while_another_way_exists() -> None:
    # a 3 x 3 free block: from (0, 0) to (2, 0) straight through (1, 0), or round it
    coarse = coarse_from({(i, j): Cell.O for i in range(3) for j in range(3)})
    start = Pose2D(0.0, 0.0, 0.0)
    assert plan_route(coarse, start, (2, 0)).cells == [(0, 0), (1, 0), (2, 0)]
    avoided = plan_route(coarse, start, (2, 0), avoid={((0, 0), (1, 0))})
    assert avoided is not None and avoided.cells[:2] != [(0, 0), (1, 0)]
    assert len(avoided.cells) == 3 and avoided.cells[-1] == (2, 0)  # by a diagonal, then back
    # a step elsewhere on the way is avoided too, not only the first
    round_two = plan_route(coarse, start, (2, 0), avoid={((1, 0), (2, 0))})
    assert round_two is not None and ((1, 0), (2, 0)) not in set(pairwise(round_two.cells))


def test_a_route_takes_an_avoided_step_when_there_is_no_other_way() -> None:
    # one cell wide between obstacle cells: (1, 0) is the only way
    corridor = coarse_from({(i, j): Cell.O if j == 0 else Cell.H for i in range(-1, 5) for j in (-1, 0, 1)}
                           | {(-1, 0): Cell.H, (4, 0): Cell.H})
    route = plan_route(corridor, Pose2D(0.0, 0.0, 0.0), (3, 0), avoid={((0, 0), (1, 0))})
    assert route is not None and route.cells == [(0, 0), (1, 0), (2, 0), (3, 0)]
