"""Spiral search: the order itself (table), the closed-form rank, and the search against a
literal walk of the spiral."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap
from bt_nao.map.grid import TiledMap
from bt_nao.map.search import spiral_order, spiral_rank, spiral_search

RING_1 = [(0, 0), (1, 0), (1, 1), (0, 1), (-1, 1), (-1, 0), (-1, -1), (0, -1), (1, -1)]
RING_2 = [(2, -1), (2, 0), (2, 1), (2, 2), (1, 2), (0, 2), (-1, 2), (-2, 2),
          (-2, 1), (-2, 0), (-2, -1), (-2, -2), (-1, -2), (0, -2), (1, -2), (2, -2)]


def test_spiral_order_table():
    assert spiral_order(0) == [(0, 0)]
    assert spiral_order(1) == RING_1
    assert spiral_order(2) == RING_1 + RING_2


@pytest.mark.parametrize("radius", [3, 7, 12])
def test_spiral_covers_each_ring_before_the_next(radius):
    order = spiral_order(radius)
    assert len(order) == len(set(order)) == (2 * radius + 1) ** 2
    rings = [max(abs(x), abs(y)) for x, y in order]
    assert rings == sorted(rings)
    steps = {(b[0] - a[0], b[1] - a[1]) for a, b in zip(order, order[1:], strict=False)}
    assert steps <= {(1, 0), (-1, 0), (0, 1), (0, -1)}  # a walk: one orthogonal step at a time


def test_spiral_rank_is_the_position_in_the_order():
    order = np.array(spiral_order(9))
    assert np.array_equal(spiral_rank(order[:, 0], order[:, 1]), np.arange(len(order)))


def coarse_from(cells: dict[tuple[int, int], Cell]) -> CoarseMap:
    """A coarse map whose listed coarse cells are filled entirely with the given state."""
    fine = TiledMap()
    for (i, j), state in cells.items():
        fine.raise_mask(30 * i - 15, 30 * j - 15, np.ones((30, 30), dtype=bool), state)
    return CoarseMap(fine)


def walk_search(coarse, start, targets, max_radius):
    """The reference: walk the spiral literally and stop at the first target."""
    for dx, dy in spiral_order(max_radius):
        cell = (start[0] + dx, start[1] + dy)
        if coarse.state(*cell) in targets:
            return cell
    return None


KNOWN = st.sampled_from([Cell.O, Cell.O, Cell.O, Cell.H, Cell.XO, Cell.XH])
TARGETS = st.sampled_from([(Cell.X, Cell.XO, Cell.XH), (Cell.XO, Cell.XH), (Cell.XH,), (Cell.X,)])


@settings(max_examples=40, deadline=None)
@given(st.dictionaries(st.tuples(st.integers(-5, 5), st.integers(-5, 5)), KNOWN, max_size=110),
       st.tuples(st.integers(-7, 7), st.integers(-7, 7)), TARGETS, st.integers(0, 9))
def test_search_finds_the_first_target_of_the_literal_spiral(cells, start, targets, max_radius):
    coarse = coarse_from(cells)
    assert spiral_search(coarse, start, max_radius, targets) == walk_search(coarse, start, targets, max_radius)


def test_search_looks_outside_the_map_for_unknown_cells():
    # A 5 x 5 block of known free cells: from its centre the nearest X is just outside it.
    coarse = coarse_from({(i, j): Cell.O for i in range(-2, 3) for j in range(-2, 3)})
    assert spiral_search(coarse, (0, 0)) == (3, -2)
    assert spiral_search(coarse, (0, 0), targets=(Cell.XO, Cell.XH)) is None
    assert spiral_search(coarse, (0, 0), max_radius=2) is None
    assert spiral_search(coarse, (40, 0)) == (40, 0)  # a start out in the unknown is itself X


def test_min_radius_skips_the_inner_rings():
    coarse = coarse_from({(1, 0): Cell.XO, (3, 3): Cell.XO})
    assert spiral_search(coarse, (0, 0), targets=(Cell.XO,)) == (1, 0)
    assert spiral_search(coarse, (0, 0), targets=(Cell.XO,), min_radius=2) == (3, 3)
    assert spiral_search(coarse, (0, 0), targets=(Cell.XO,), min_radius=4) is None


def test_empty_map():
    coarse = CoarseMap(TiledMap())
    assert spiral_search(coarse, (2, 5)) == (2, 5)
    assert spiral_search(coarse, (2, 5), targets=(Cell.XH,)) is None
