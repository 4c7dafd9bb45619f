"""The coarse map: the source's five rules (table), geometry, incremental update."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.map.cells import Cell
from bt_nao.map.coarse import CoarseMap, classify_block
from bt_nao.map.grid import TiledMap
from bt_nao.map.writers import apply

X, XO, XH, H, O = Cell.X, Cell.XO, Cell.XH, Cell.H, Cell.O  # noqa: E741

# Every combination of states without X, with the state the source's rules give it, tried in the
# source's order: free if all O; obstacle if all O or H; suspected free if all O or XO; suspected
# obstacle if all H or XH; unknown otherwise.
RULES = [
    ({O}, O),
    ({H}, H),  # rule 2 (all O or H) comes before rule 4 (all H or XH)
    ({O, H}, H),
    ({XO}, XO),
    ({O, XO}, XO),
    ({XH}, XH),
    ({H, XH}, XH),
    ({O, XH}, X),
    ({XO, XH}, X),
    ({XO, H}, X),
    ({O, XO, H}, X),
    ({O, XO, XH}, X),
    ({O, H, XH}, X),
    ({XO, H, XH}, X),
    ({O, XO, H, XH}, X),
]
WITH_X = [set(c) | {X} for n in range(5) for c in itertools.combinations([XO, XH, H, O], n)]


def block_with(states: set[Cell], seed: int) -> np.ndarray:
    """A 30 x 30 block holding exactly ``states``, scattered."""
    rng = np.random.default_rng(seed)
    order = sorted(states)
    block = rng.choice(np.array(order, dtype=np.uint8), size=(30, 30))
    for k, s in enumerate(order):  # make sure every state is present at least once
        block[rng.integers(30), k] = s
    return block


@pytest.mark.parametrize(("states", "expected"), RULES + [(s, X) for s in WITH_X],
                         ids=lambda v: "+".join(c.name for c in sorted(v)) if isinstance(v, set) else v.name)
def test_coarse_rule(states, expected):
    assert classify_block(block_with(states, 1)) == expected
    fine = TiledMap()
    # Coarse cell (-2, 3) covers fine cells [-75, -45) x [75, 105).
    fine.merge_array(-75, 75, block_with(states, 2))
    coarse = CoarseMap(fine)
    assert coarse.state(-2, 3) == expected
    assert coarse.read(-3, 2, 0, 5)[1, 1] == expected
    assert coarse.state(-1, 3) == X and coarse.state(-2, 4) == X


def test_one_missing_fine_cell_keeps_a_coarse_cell_unknown():
    fine = TiledMap()
    mask = np.ones((30, 30), dtype=bool)
    mask[29, 29] = False
    fine.raise_mask(-15, -15, mask, O)
    coarse = CoarseMap(fine)
    assert coarse.state(0, 0) == X
    fine.raise_cells(np.array([14]), np.array([14]), O)
    assert coarse.state(0, 0) == O


def test_coarse_geometry():
    assert CoarseMap.cell_of(0.0, 0.0) == (0, 0)
    assert CoarseMap.cell_of(0.149, -0.15) == (0, 0)
    assert CoarseMap.cell_of(0.15, -0.151) == (1, -1)
    assert CoarseMap.centre(2, -3) == pytest.approx((0.6, -0.9))
    assert CoarseMap.fine_box(1, -1) == (15, -45, 45, -15)
    fine = TiledMap()
    coarse = CoarseMap(fine)
    assert coarse.bounds() is None
    fine.raise_cells(np.array([-16, 44]), np.array([0, 0]), O)
    assert coarse.bounds() == (-1, 0, 2, 1)


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_incremental_update_matches_full_recompute(updates, data):
    fine = TiledMap()
    coarse = CoarseMap(fine)
    box = (-12, -12, 12, 12)
    previous = coarse.read(*box)
    for update in data.draw(st.lists(updates, min_size=1, max_size=5)):
        apply(fine, update)
        changed = coarse.update()
        now = coarse.read(*box)
        assert changed == {(box[0] + int(a), box[1] + int(b)) for a, b in np.argwhere(now != previous)}
        previous = now
    assert np.array_equal(coarse.read(*box), CoarseMap(fine.copy()).read(*box))


def test_update_recomputes_only_changed_tiles():
    fine = TiledMap()
    fine.raise_mask(-15, -15, np.ones((30, 30), dtype=bool), O)
    fine.raise_mask(1005, 1005, np.ones((30, 30), dtype=bool), H)
    coarse = CoarseMap(fine)
    assert coarse.update() == {(0, 0), (34, 34)}
    tile = coarse._tiles[(0, 0)]
    fine.raise_cells(np.array([1010]), np.array([1010]), O)
    assert coarse.update() == set()  # H + O is still H
    assert coarse._tiles[(0, 0)] is tile  # the untouched tile was not recomputed
    assert coarse.update() == set()
