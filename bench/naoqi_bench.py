"""NAOqi body benchmark: what one tick's sensor poll costs through libqi on loopback, against
reading the same simulated NAO directly (the baseline, in the same run).

Run: ``.venv/bin/python bench/naoqi_bench.py [--quick]``. One "poll" is what ``NaoqiBody.refresh``
waits for across ticks: an ``ALMemory.getListData`` of every key the body reads and an
``ALMotion.getRobotPosition(True)``, both sent asynchronously, until both came back; the
baseline reads odometry, sonar, gyro and bumpers from the ``SimBody`` itself. The polls per
second bound the agent's tick rate, hence the ``--speed`` a rehearsal can ask for (10 ticks per
agent second).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bt_nao.bodies.naoqi import NaoqiBody  # noqa: E402
from bt_nao.bodies.naoqi_session import NaoqiSession  # noqa: E402
from bt_nao.tools.naoqi_sim import NaoqiSim, NaoqiSimOptions  # noqa: E402

ROOM = str(Path(__file__).resolve().parents[1] / "tests" / "behaviours" / "rooms" / "tiny.json")
TICK_HZ = 10.0


def direct(sim: NaoqiSim, n: int) -> float:
    """Seconds per direct read of the simulated body (under the world's lock, as the fake does)."""
    body = sim.world.bodies[0]
    t0 = time.perf_counter()
    for _ in range(n):
        with sim.lock:
            body.odometry(), body.sonar(), body.yaw_rate(), body.yaw_angle(), body.bumped()
    return (time.perf_counter() - t0) / n


def through_libqi(body: NaoqiBody, n: int) -> float:
    """Seconds per complete poll through libqi (refresh until a new read was applied)."""
    t0 = time.perf_counter()
    for _ in range(n):
        target = body._issued + 1
        while body._applied < target:
            body.refresh()
    return (time.perf_counter() - t0) / n


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    n, repeats = (300, 3) if args.quick else (2000, 5)
    sim = NaoqiSim(NaoqiSimOptions(room=ROOM, robots=1, port=0, speed=1.0, noise=False))
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, args=(stop,), daemon=True)
    thread.start()
    body = NaoqiBody("nao1", NaoqiSession(sim.endpoints["nao1"]))
    body.start()
    try:
        base = min(direct(sim, n) for _ in range(repeats))
        polls = [through_libqi(body, n) for _ in range(repeats)]
    finally:
        body.close()
        stop.set()
        thread.join(5)
        sim.close()
    best, median = min(polls), statistics.median(polls)
    print("| read | µs per poll (best) | median | polls per wall s | vs direct | --speed bound by the poll alone (10 Hz) |")
    print("|---|---|---|---|---|---|")
    print(f"| SimBody directly (baseline) | {base * 1e6:.1f} | | {1 / base:,.0f} | 1.0 | |")
    print(f"| NaoqiBody through libqi, loopback | {best * 1e6:.1f} | {median * 1e6:.1f} | {1 / best:,.0f} "
          f"| {best / base:.0f} | {1 / best / TICK_HZ:.0f} |")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
    from bt_nao.bodies.naoqi_session import exit_process

    exit_process(0)
