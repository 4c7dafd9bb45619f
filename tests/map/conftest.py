"""Hypothesis strategies shared by the map tests, handed out as session fixtures (test modules
are imported by path, so they cannot import each other); draw from them with ``st.data()``."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from bt_nao.map.cells import Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind

coord = st.floats(-2.5, 2.5, allow_nan=False)
angle = st.floats(-math.pi, math.pi, allow_nan=False)
poses = st.builds(Pose2D, coord, coord, angle)
sizes = st.floats(0.05, 0.4, allow_nan=False)
distances = st.one_of(st.just(math.inf), st.floats(0.0, 1.0, allow_nan=False))


@st.composite
def _updates(draw: st.DrawFn) -> MapUpdate:
    kind = draw(st.sampled_from(list(UpdateKind)))
    needs_from = kind is UpdateKind.FREE_SEGMENT or (kind is UpdateKind.OBSTACLE and draw(st.booleans()))
    return MapUpdate(
        kind,
        draw(poses),
        draw(poses) if needs_from else None,
        d_left=draw(distances),
        d_right=draw(distances),
        width=draw(sizes),
        length=draw(sizes),
        reach=draw(sizes),
    )


@st.composite
def _maps(draw: st.DrawFn) -> TiledMap:
    """Small maps straddling tile borders on both sides of the origin (tiles of 60 cells)."""
    grid = TiledMap(tile_cells=60)
    n = draw(st.integers(0, 60))
    ij = draw(st.lists(st.tuples(st.integers(-130, 130), st.integers(-130, 130)), min_size=n, max_size=n))
    states = draw(st.lists(st.sampled_from(list(Cell)), min_size=n, max_size=n))
    for (i, j), s in zip(ij, states, strict=True):
        grid.raise_cells(np.array([i]), np.array([j]), s)
    return grid


@pytest.fixture(scope="session")
def updates() -> st.SearchStrategy[MapUpdate]:
    """Random valid map updates within a few metres of the origin."""
    return _updates()


@pytest.fixture(scope="session")
def maps() -> st.SearchStrategy[TiledMap]:
    """Random small fine maps."""
    return _maps()
