"""Exploration benchmark: policies x team sizes x rooms, in simulation, noise off, loopback bus.

Prints one row per run (simulated time to 90% and 98% coverage, path length, overlap, messages,
bytes, wall time) and the goal ratios of the issue, each computed against its baseline from the
same run of this script:

- coordinated, 2 robots, time to 98% <= 0.6 x coordinated with 1 robot
- coordinated, 2 robots, time to 98% <= 0.75 x seed with 2 robots, and <= 0.9 x frontier with 2 robots
- a whole 2-robot run of the default room < 30 s wall time

Usage: python bench/explore_bench.py [--rooms default,house0,house1451,dungeon] [--robots 1,2,3,4]
       [--policies coordinated,seed,frontier] [--max-sim-time S] [--markdown]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.tools.sim_run import SimOptions, run_sim  # noqa: E402

SHARED = Path(os.environ.get("BTNAO_SHARED", REPO.parent / "shared"))
ROOMS = {
    "default": None,
    "house0": str(SHARED / "rooms/house_expo/house_expo_room_0000.json"),
    "house1451": str(SHARED / "rooms/house_expo/house_expo_room_1451.json"),
    "dungeon": str(SHARED / "rooms/dungeon/img_10001.png"),
}


def time_to(curve: list[list[float]], level: float) -> float | None:
    """The first simulated time at which coverage reached ``level`` (None: never)."""
    for t, c in curve:
        if c >= level:
            return t
    return None


def overlap(run) -> float:
    """Sum of per-robot coverage minus one: how much the robots explored the same ground."""
    per_robot = getattr(run.control, "per_robot_coverage", None)
    if per_robot is None:
        return float("nan")
    return sum(per_robot.values()) - 1.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rooms", default="default,house0,house1451,dungeon")
    ap.add_argument("--robots", default="1,2,3,4")
    ap.add_argument("--policies", default="coordinated,seed,frontier")
    ap.add_argument("--max-sim-time", type=float, default=7200.0)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    rows = []
    header = f"{'room':<10} {'policy':<12} {'N':>2} {'fin':>4} {'cov':>6} {'t90 s':>8} {'t98 s':>8} " \
             f"{'path m':>8} {'msgs':>7} {'kB':>8} {'wall s':>7}"
    print(header)
    print("-" * len(header))
    with tempfile.TemporaryDirectory() as tmp:
        for room in args.rooms.split(","):
            for policy in args.policies.split(","):
                for n in (int(x) for x in args.robots.split(",")):
                    t0 = time.monotonic()
                    run = run_sim(SimOptions(room=ROOMS[room], robots=n, policy=policy, seed=args.seed,
                                             noise=False, bus="loopback", quiet=True,
                                             max_sim_time=args.max_sim_time, out=f"{tmp}/{room}-{policy}-{n}"))
                    s = run.stats
                    row = {
                        "room": room, "policy": policy, "n": n, "finished": s["finished"],
                        "coverage": s["coverage"], "t90": time_to(s["coverage_curve"], 0.90),
                        "t98": time_to(s["coverage_curve"], 0.98),
                        "path": sum(r["path_length_m"] for r in s["per_robot"]),
                        "msgs": s["messages"]["count"], "kb": s["messages"]["bytes"] / 1e3,
                        "wall": time.monotonic() - t0,
                    }
                    rows.append(row)

                    def f(v):
                        return "-" if v is None else f"{v:.0f}"

                    print(f"{room:<10} {policy:<12} {n:>2} {str(row['finished'])[0]:>4} {row['coverage']:>6.3f} "
                          f"{f(row['t90']):>8} {f(row['t98']):>8} {row['path']:>8.1f} {row['msgs']:>7} "
                          f"{row['kb']:>8.1f} {row['wall']:>7.1f}", flush=True)

    def pick(room, policy, n):
        return next((r for r in rows if r["room"] == room and r["policy"] == policy and r["n"] == n), None)

    print("\ngoal ratios (time to 98% coverage, same run of this script):")
    for room in args.rooms.split(","):
        c2, c1 = pick(room, "coordinated", 2), pick(room, "coordinated", 1)
        s2, f2 = pick(room, "seed", 2), pick(room, "frontier", 2)
        for label, a, b, goal in (("coordinated N=2 / coordinated N=1", c2, c1, 0.6),
                                  ("coordinated N=2 / seed N=2", c2, s2, 0.75),
                                  ("coordinated N=2 / frontier N=2", c2, f2, 0.9)):
            if a and b and a["t98"] and b["t98"]:
                ratio = a["t98"] / b["t98"]
                print(f"  {room:<10} {label:<36} {ratio:5.2f}  (goal <= {goal})  {'ok' if ratio <= goal else 'MISSED'}")
            elif a and b:
                print(f"  {room:<10} {label:<36}   n/a  (a run did not reach 98%)")
        if c2:
            print(f"  {room:<10} {'wall time of coordinated N=2':<36} {c2['wall']:5.1f} s (goal < 30 s for default)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
