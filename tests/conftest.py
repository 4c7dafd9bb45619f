"""Suite-wide set-up: the folders' shared helpers importable, the long explorations first.

pytest runs with ``--import-mode=importlib``, so a helper module beside the tests (e.g.
``behaviours/bt_helpers.py``, ``localisation/synthetic.py``) is importable only once its folder
is on ``sys.path``: every test folder is put there.

``pytest -n 2`` hands tests to its workers in collection order; with the minute-long runs
collected last, one worker ends up running them alone at the end while the other is idle.
Longest first keeps both workers busy to the end (the classic longest-processing-time rule),
but only with ``--maxschedchunk 1`` (``scripts/dev.sh test``): xdist's first hand-out is a
quarter of each worker's share in one consecutive chunk, so without it the first worker got
all the long runs (17.5 min of wall time for 20 min of CPU, measured).
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

for _folder in sorted(p for p in Path(__file__).parent.iterdir() if p.is_dir() and not p.name.startswith(("_", "."))):
    if str(_folder) not in sys.path:
        sys.path.insert(0, str(_folder))


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # stable: order kept otherwise
