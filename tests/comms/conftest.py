"""Fixtures of the messaging tests: a unique multicast URL per test and a simulated clock."""

from __future__ import annotations

import random
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
PYTHON = sys.executable


class SimClock:
    """A clock the test advances by hand (the simulation's clock plays this role in a run)."""

    def __init__(self, t: float = 0.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t

    def advance(self, dt: float) -> float:
        self.t += dt
        return self.t


@pytest.fixture
def clock() -> SimClock:
    return SimClock()


@pytest.fixture
def lcm_url() -> str:
    """A multicast URL on a port of its own (ttl=0: never leaves the host), so parallel tests
    never hear each other."""
    port = random.SystemRandom().randint(20000, 40000)
    return f"udpm://239.255.76.67:{port}?ttl=0&recv_buf_size=2097152"


PUBLISHER = r"""
import sys, time
from bt_nao.comms.buses import LcmBus
from bt_nao.comms.link import Link
from bt_nao.comms.codec import update_to_msg
from bt_nao.geometry import Pose2D
from bt_nao.map.updates import MapUpdate, UpdateKind
url, count, rate = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
link = Link(LcmBus(url), "pub")
for i in range(count):
    link.send("BTNAO_MAP", update_to_msg(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.1 * i + 0.5, 0, 0), Pose2D(0.1 * i, 0, 0))))
    time.sleep(1.0 / rate)
print(count, flush=True)
"""


@pytest.fixture
def publisher():
    """Start a separate OS process that sends ``count`` map updates at ``rate`` Hz on ``url``
    as agent "pub"; the processes are killed at teardown if still running."""
    import subprocess

    procs: list[subprocess.Popen] = []

    def start(url: str, count: int, rate: float) -> subprocess.Popen:
        proc = subprocess.Popen([PYTHON, "-c", PUBLISHER, url, str(count), str(rate)], stdout=subprocess.PIPE, text=True, cwd=REPO)
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
