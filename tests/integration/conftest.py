"""Shared helpers for the whole-system tests."""

from __future__ import annotations

import os
import random
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
SHARED = Path(os.environ.get("BTNAO_SHARED", REPO.parent / "shared"))


@pytest.fixture
def lcm_url() -> str:
    """A multicast URL on a port of its own, so parallel tests never hear each other."""
    port = random.SystemRandom().randint(20000, 40000)
    return f"udpm://239.255.76.67:{port}?ttl=0"
