"""A hostile publisher flooding every team channel of a real-LCM run (udpm, ttl=0) with about
50 garbage, truncated or bit-flipped packets per second per channel, from another process, as
an outsider would: the run still finishes and covers the room."""

from __future__ import annotations

import logging
import subprocess
import sys
from pathlib import Path

import pytest

from bt_nao.map.cells import RESOLUTION
from bt_nao.map.plausible import Plausibility
from bt_nao.tools.sim_run import SimOptions, run_sim

TINY = Path(__file__).parent.parent / "behaviours" / "rooms" / "tiny.json"
FLOODER = r"""
import sys, time
from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.tools.attacker import Attacker
attacker = Attacker(LcmBus(sys.argv[1]), mode="bitflip", rate=50.0, seed=1, clock=time.monotonic)
print("flooding", flush=True)
while True:
    attacker.tick()
    time.sleep(0.005)
"""


@pytest.mark.slow
def test_a_flood_of_garbage_does_not_stop_a_real_lcm_run(tmp_path, lcm_url, caplog):
    flooder = subprocess.Popen([sys.executable, "-c", FLOODER, lcm_url], stdout=subprocess.PIPE, text=True,
                               cwd=Path(__file__).resolve().parents[2])
    try:
        assert flooder.stdout.readline().strip() == "flooding"
        with caplog.at_level(logging.ERROR):
            run = run_sim(SimOptions(room=str(TINY), bus="lcm", lcm_url=lcm_url, noise=False, quiet=True,
                                     out=str(tmp_path / "out"), max_sim_time=1500.0))
        assert flooder.poll() is None  # it flooded for the whole run
    finally:
        flooder.kill()
        flooder.wait()
    assert run.stats["finished"]
    assert run.stats["coverage"] >= 0.95
    links = [a.link for a in run.agents] + [run.control.link]
    assert sum(link.totals()["undecodable"] for link in links) > 100  # the flood was heard ...
    assert not any(a.error for a in run.agents)  # ... and no bit-flipped copy passed for a twin
    # A flipped copy that decodes may move a mark, but never far off: every copy of the map stays
    # within one observation of the 2 m room (a mark 100 m off made the planners crawl).
    limits = Plausibility()
    reach = 2.0 + 2 * (limits.max_gap + limits.max_span + run.control.map.tile_cells * RESOLUTION)
    for grid in [run.control.map] + [a.map for a in run.agents]:
        i0, j0, i1, j1 = grid.bounds()
        assert max(i1 - i0, j1 - j0) * RESOLUTION <= reach
