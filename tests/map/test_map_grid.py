"""TiledMap: the lattice laws, growth in every direction, atomic failures, bookkeeping."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.map.cells import Cell
from bt_nao.map.grid import TiledMap

FAST = settings(max_examples=40, deadline=None)


def merged(a: TiledMap, b: TiledMap) -> TiledMap:
    out = a.copy()
    out.merge(b)
    return out


@FAST
@given(st.data())
def test_merge_is_commutative_associative_idempotent(maps, data):
    a, b, c = data.draw(maps), data.draw(maps), data.draw(maps)
    assert merged(a, b) == merged(b, a)
    assert merged(merged(a, b), c) == merged(a, merged(b, c))
    assert merged(a, a) == a
    assert merged(merged(a, b), b) == merged(a, b)


@FAST
@given(st.data())
def test_merge_is_the_cellwise_maximum(maps, data):
    a, b = data.draw(maps), data.draw(maps)
    m = merged(a, b)
    box = (-200, -200, 200, 200)
    assert np.array_equal(m.read(*box), np.maximum(a.read(*box), b.read(*box)))


@FAST
@given(st.data())
def test_merge_reports_exactly_the_tiles_that_rose(maps, data):
    a, b = data.draw(maps), data.draw(maps)
    before = a.copy()
    changed = a.merge(b)
    differing = {k for k in a.tile_keys() if not np.array_equal(a.tile(k), before.tile(k))}
    assert changed == differing
    assert a.changed_since(before.version) == changed
    assert (a.version > before.version) == bool(changed)


def test_merge_of_different_tile_sizes_is_cellwise():
    a, b = TiledMap(tile_cells=60), TiledMap(tile_cells=120)
    a.raise_cells(np.array([-61, 5]), np.array([7, -200]), Cell.XO)
    b.raise_cells(np.array([5, 300]), np.array([-200, 1]), Cell.H)
    a.merge(b)
    assert a.get(5, -200) == Cell.H and a.get(-61, 7) == Cell.XO and a.get(300, 1) == Cell.H
    assert a == merged(b, a)


@FAST
@given(st.sampled_from([(1, 0), (-1, 0), (0, 1), (0, -1), (-1, -1)]), st.integers(101, 4000))
def test_growth_in_any_direction_keeps_every_cell(direction, far):
    grid = TiledMap()
    rng = np.random.default_rng(far)
    i, j = rng.integers(-100, 100, 50), rng.integers(-100, 100, 50)
    states = rng.integers(1, 5, 50)
    for k in range(50):
        grid.raise_cells(i[k:k + 1], j[k:k + 1], Cell(int(states[k])))
    before, i0, j0 = grid.to_array()
    grid.raise_cells(np.array([direction[0] * far]), np.array([direction[1] * far]), Cell.O)
    assert np.array_equal(grid.read(i0, j0, i0 + before.shape[0], j0 + before.shape[1]), before)
    assert grid.get(direction[0] * far, direction[1] * far) == Cell.O


def test_cells_only_rise():
    grid = TiledMap()
    grid.raise_cells(np.array([3]), np.array([4]), Cell.H)
    assert grid.raise_cells(np.array([3]), np.array([4]), Cell.XH) == set()
    assert grid.get(3, 4) == Cell.H
    assert grid.raise_cells(np.array([3]), np.array([4]), Cell.O) == {(0, 0)}
    assert grid.get(3, 4) == Cell.O


def test_tile_addressing_aligns_to_coarse_cells():
    grid = TiledMap()
    # Tile (0, 0) covers fine cells [-15, 105): coarse cells 0..3 (each 30 fine cells).
    assert grid.tile_key(-15, -15) == (0, 0) and grid.tile_key(104, 104) == (0, 0)
    assert grid.tile_key(-16, 0) == (-1, 0) and grid.tile_key(105, 0) == (1, 0)
    assert grid.tile_origin((-1, 2)) == (-135, 225)
    with pytest.raises(ValueError, match="multiple of 30"):
        TiledMap(tile_cells=100)


def test_cell_index_uses_half_open_centimetre_cells():
    assert TiledMap.cell_index(0.0, 0.0) == (0, 0)
    assert TiledMap.cell_index(0.03, -0.001) == (3, -1)
    assert TiledMap.cell_index(-0.01, 0.0999) == (-1, 9)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="finite"):
            TiledMap.cell_index(bad, 0.0)


def test_raise_mask_places_mask_origin_and_reports_tiles():
    grid = TiledMap()
    mask = np.zeros((4, 3), dtype=bool)
    mask[0, 0] = mask[3, 2] = True
    changed = grid.raise_mask(103, 50, mask, Cell.XH)
    assert grid.get(103, 50) == Cell.XH and grid.get(106, 52) == Cell.XH and grid.get(104, 50) == Cell.X
    assert changed == {(0, 0), (1, 0)}
    assert grid.bounds() == (103, 50, 107, 53)
    assert grid.counts() == {Cell.X: 10, Cell.XO: 0, Cell.XH: 2, Cell.H: 0, Cell.O: 0}


@FAST
@given(st.data())
def test_read_get_and_to_array_agree(maps, data):
    grid = data.draw(maps)
    arr, i0, j0 = grid.to_array()
    if grid.bounds() is None:
        assert arr.shape == (0, 0)
        return
    b = grid.bounds()
    assert arr.shape == (b[2] - b[0], b[3] - b[1])
    # The bounds are tight: every edge row and column holds a non-X cell.
    assert arr[0].any() and arr[-1].any() and arr[:, 0].any() and arr[:, -1].any()
    ii, jj = np.nonzero(arr)
    for a, c in zip(ii[:20], jj[:20], strict=True):
        assert grid.get(i0 + int(a), j0 + int(c)) == Cell(int(arr[a, c]))
    counts = grid.counts()
    assert sum(counts.values()) == arr.size
    assert all(counts[s] == int((arr == s).sum()) for s in Cell)


def test_failed_writes_leave_the_map_unchanged():
    grid = TiledMap(max_extent_m=5.0)
    grid.raise_cells(np.array([0, 10]), np.array([0, -5]), Cell.O)
    before = grid.copy()
    with pytest.raises(ValueError, match="max_extent_m"):
        grid.raise_cells(np.array([1, 600]), np.array([0, 0]), Cell.H)
    with pytest.raises(ValueError, match="max_extent_m"):
        grid.raise_mask(-600, 0, np.ones((3, 3), dtype=bool), Cell.XO)
    far = TiledMap()
    far.raise_cells(np.array([1, 900]), np.array([1, 1]), Cell.XO)
    with pytest.raises(ValueError, match="max_extent_m"):
        grid.merge(far)
    with pytest.raises(ValueError, match="cell values"):
        grid.merge_array(0, 0, np.array([[1, 7]]))
    with pytest.raises(ValueError, match="must be 120 x 120"):
        grid.merge_tile((0, 0), np.ones((3, 3), dtype=np.uint8))
    assert grid == before and grid.version == before.version
    assert grid.get(1, 0) == Cell.X


def test_equality_ignores_all_x_tiles_and_is_cellwise():
    a, b = TiledMap(), TiledMap()
    assert a == b
    assert not a.merge_tile((3, 3), np.zeros((120, 120), dtype=np.uint8))
    assert a == b and a.tile_keys() == []
    a.raise_cells(np.array([5]), np.array([5]), Cell.XO)
    assert a != b
    b.raise_cells(np.array([5]), np.array([5]), Cell.XO)
    assert a == b
    assert a != "not a map"


def test_digests_follow_changes_and_only_changed_tiles_rehash(monkeypatch):
    grid = TiledMap()
    grid.raise_cells(np.array([0, 500]), np.array([0, 0]), Cell.O)
    first = grid.digests()
    v = grid.version
    grid.raise_cells(np.array([1]), np.array([1]), Cell.H)
    assert grid.changed_since(v) == {(0, 0)}
    second = grid.digests()
    assert second[(0, 0)] != first[(0, 0)] and second[(4, 0)] == first[(4, 0)]
    twin = TiledMap()
    twin.merge(grid)
    assert twin.digests() == second
    calls = []
    import hashlib

    real = hashlib.blake2b
    monkeypatch.setattr(hashlib, "blake2b", lambda *a, **k: calls.append(1) or real(*a, **k))
    grid.raise_cells(np.array([501]), np.array([1]), Cell.XO)
    grid.digests()
    assert len(calls) == 1  # only the changed tile was hashed again


def test_copy_is_independent():
    a = TiledMap()
    a.raise_cells(np.array([0]), np.array([0]), Cell.XO)
    b = a.copy()
    b.raise_cells(np.array([0]), np.array([0]), Cell.O)
    assert a.get(0, 0) == Cell.XO and b.get(0, 0) == Cell.O


def test_memory_follows_explored_area_not_bounding_box():
    grid = TiledMap()
    one_tile = TiledMap()
    one_tile.raise_mask(0, 0, np.ones((50, 50), dtype=bool), Cell.O)
    grid.raise_mask(0, 0, np.ones((50, 50), dtype=bool), Cell.O)
    grid.raise_mask(15000, 15000, np.ones((50, 50), dtype=bool), Cell.O)  # 150 m away
    assert grid.memory_bytes() == 2 * one_tile.memory_bytes()
    b = grid.bounds()
    assert grid.memory_bytes() * 1000 < (b[2] - b[0]) * (b[3] - b[1])
