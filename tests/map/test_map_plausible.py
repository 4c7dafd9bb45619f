"""A received change must be observation-sized and lie next to the receiver's map or its sender."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap, apply
from bt_nao.map.plausible import why_tile_implausible, why_update_implausible
from bt_nao.map.updates import MapUpdate, UpdateKind


def walked(x0: float, x1: float) -> TiledMap:
    """A map holding one walk along y = 0 from ``x0`` to ``x1``."""
    grid = TiledMap()
    apply(grid, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(x1, 0.0), Pose2D(x0, 0.0)))
    return grid


def echo(x: float, y: float, d: float = 1.0) -> MapUpdate:
    return MapUpdate(UpdateKind.OBSTACLE, Pose2D(x, y), d_left=d, d_right=d)


def test_a_mark_next_to_the_map_is_plausible_and_one_far_off_is_not():
    grid = walked(0.0, 2.0)
    assert why_update_implausible(grid, echo(2.5, 0.0)) is None
    assert why_update_implausible(grid, echo(2.0, 2.5)) is None  # 2.5 m off the walk, 1.45 m off its tile
    far = why_update_implausible(grid, echo(96.0, 0.0))
    assert far is not None and "more than 2 m from every mapped tile" in far and "96." in far


def test_a_far_mark_at_its_senders_position_is_plausible():
    grid = walked(0.0, 2.0)
    assert why_update_implausible(grid, echo(12.0, 5.0), anchors=[(12.1, 5.0)]) is None
    assert why_update_implausible(grid, echo(12.0, 5.0), anchors=[(1.0, 0.0)]) is not None


def test_an_echo_longer_than_any_sonar_is_implausible_even_from_a_known_place():
    grid = walked(0.0, 2.0)
    # A flipped exponent bit makes a 2 m echo 128 m: a free strip through everything.
    doubt = why_update_implausible(grid, echo(1.0, 0.0, d=128.0), anchors=[(1.0, 0.0)])
    assert doubt is not None and "more than one observation (15 m)" in doubt


def test_an_empty_map_with_no_sender_position_takes_what_is_observation_sized():
    assert why_update_implausible(TiledMap(), echo(40.0, -30.0)) is None
    assert why_update_implausible(TiledMap(), echo(40.0, -30.0, d=60.0)) is not None
    assert why_update_implausible(TiledMap(), echo(40.0, -30.0), anchors=[(0.0, 0.0)]) is not None


def test_an_invalid_update_is_still_an_error_naming_its_field():
    with pytest.raises(ValueError, match="d_left"):
        why_update_implausible(walked(0.0, 1.0), echo(0.0, 0.0, d=math.nan))


def test_a_tile_is_plausible_next_to_held_tiles_and_not_far_off():
    grid = walked(0.0, 2.0)
    held = grid.tile_keys()
    assert all(why_tile_implausible(grid, key) is None for key in held)
    right = max(held)
    assert why_tile_implausible(grid, (right[0] + 2, right[1])) is None  # 1.2 m beyond
    assert why_tile_implausible(grid, (right[0] + 3, right[1])) is not None  # 2.4 m beyond
    assert why_tile_implausible(grid, (right[0] + 80, right[1])) is not None


@pytest.mark.parametrize("tiles", [1, 40])
def test_has_tile_in_agrees_with_a_scan_of_every_cell(tiles):
    """Both ways of looking (over the box's keys, over the allocated tiles) give the answer a
    read of the whole box gives."""
    rng = np.random.default_rng(tiles)
    grid = TiledMap()
    for _ in range(tiles):
        i, j = (int(v) for v in rng.integers(-1500, 1500, 2))
        grid.raise_cells(np.array([i]), np.array([j]), Cell.O)
    for _ in range(200):
        i0, j0 = (int(v) for v in rng.integers(-1800, 1800, 2))
        i1, j1 = i0 + int(rng.integers(1, 900)), j0 + int(rng.integers(1, 900))
        side = grid.tile_cells
        scan = any(
            i0 < oi + side and oi < i1 and j0 < oj + side and oj < j1
            for oi, oj in (grid.tile_origin(k) for k in grid.tile_keys())
        )
        assert grid.has_tile_in(i0, j0, i1, j1) == scan
