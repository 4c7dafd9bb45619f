"""Cell states: the priority order, the colours and the PGM values of the interfaces."""

from __future__ import annotations

import bt_nao.map as public
from bt_nao.map.cells import COARSE_CELLS, COLOURS, PGM_INVERSE, PGM_VALUES, RESOLUTION, Cell


def test_priority_order_is_total_and_free_by_transit_wins():
    assert sorted(Cell) == [Cell.X, Cell.XO, Cell.XH, Cell.H, Cell.O]
    assert max(Cell.H, Cell.O) == Cell.O and max(Cell.XH, Cell.XO) == Cell.XH


def test_colours_are_the_source_greys():
    assert COLOURS[Cell.O] == (255, 255, 255) and COLOURS[Cell.H] == (0, 0, 0)
    greys = [COLOURS[c] for c in (Cell.XH, Cell.X, Cell.XO)]
    assert all(r == g == b for r, g, b in greys)
    assert greys[0][0] < greys[1][0] < greys[2][0]  # dark grey < mid grey < light grey


def test_pgm_values_and_their_inverse():
    assert PGM_VALUES == {Cell.O: 254, Cell.XO: 230, Cell.X: 205, Cell.XH: 77, Cell.H: 0}
    assert all(PGM_INVERSE[v] == c for c, v in PGM_VALUES.items())
    assert sum(1 for v in range(256) if PGM_INVERSE[v] != 255) == 5


def test_scale_and_public_names():
    assert RESOLUTION == 0.01 and COARSE_CELLS == 30
    for name in ("Cell", "TiledMap", "CoarseMap", "apply", "spiral_search", "plan_route", "Route",
                 "save_png", "save_map_yaml", "load_map_yaml"):
        assert hasattr(public, name)
