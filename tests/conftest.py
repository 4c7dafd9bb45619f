"""Suite-wide collection order: the long explorations (``@pytest.mark.slow``) first.

``pytest -n 2`` hands tests to its workers in collection order; with the minute-long runs
collected last, one worker ends up running them alone at the end while the other is idle.
Longest first keeps both workers busy to the end (the classic longest-processing-time rule).
"""

from __future__ import annotations

import pytest


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)  # stable: order kept otherwise
