"""Shared helpers for the whole-system tests."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest

from dart_sim.rooms import shared_dir

HERE = str(Path(__file__).parent)
if HERE not in sys.path:  # the helpers of this folder (processes.py), under --import-mode=importlib
    sys.path.insert(0, HERE)

REPO = Path(__file__).resolve().parents[2]
SHARED = shared_dir()


@pytest.fixture
def lcm_url() -> str:
    """A multicast URL on a port of its own, so parallel tests never hear each other."""
    port = random.SystemRandom().randint(20000, 40000)
    return f"udpm://239.255.76.67:{port}?ttl=0"
