"""Fixtures shared by the simulator tests."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dart_sim.rooms import DEFAULT_ROOM_PATH, Box, Room, StartSpec, load_room


@pytest.fixture(scope="session")
def shared_dir() -> Path:
    """The read-only shared folder (``BTNAO_SHARED`` or the checkout's sibling ``shared``)."""
    return Path(os.environ.get("BTNAO_SHARED", Path(__file__).resolve().parents[2].parent / "shared"))


@pytest.fixture(scope="session")
def default_room() -> Room:
    return load_room(DEFAULT_ROOM_PATH)


@pytest.fixture
def make_room():
    """A factory for rectangular rooms ``w`` x ``h`` with the given boxes."""
    import numpy as np

    def make(w: float = 6.0, h: float = 5.0, boxes: list[Box] | None = None, start: StartSpec | None = None) -> Room:
        outline = np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]])
        return Room("test", outline, boxes or [], start or StartSpec(), "<test>")

    return make
