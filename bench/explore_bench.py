"""Exploration benchmark: policies x team sizes x rooms, in simulation, noise off, loopback bus.

Prints one row per run (simulated time to 90% and 98% coverage, path length, overlap, messages,
bytes, wall time) and the goal ratios of the issue, each computed against its baseline from the
same run of this script:

- coordinated, 2 robots, time to 98% <= 0.6 x coordinated with 1 robot
- coordinated, 2 robots, time to 98% <= 0.75 x seed with 2 robots, and <= 0.9 x frontier with 2 robots
- a whole 2-robot run of the default room < 30 s wall time

Rooms are named: the plans of ``ROOMS`` or ``gen:KIND:SEED`` (``dart_sim.generator``, see
``room_file``). ``--suite`` runs the room suite instead (``bench/room_suite.py``, same flags as it).

Usage: python bench/explore_bench.py [--rooms default,house0,house1451,dungeon] [--robots 1,2,3,4]
       [--policies coordinated,seed,frontier] [--max-sim-time S] [--jobs J] [--markdown]
       python bench/explore_bench.py --suite [room_suite flags]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import NamedTuple

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.tools.commands.sim import parse_assignments  # noqa: E402
from bt_nao.tools.sim_run import SimOptions, run_sim  # noqa: E402
from dart_sim.generator import KINDS, generate_room, save_room  # noqa: E402
from dart_sim.rooms import shared_dir  # noqa: E402

SHARED = shared_dir()
# The named rooms: the default room and every public plan of dart_sim/datasets/rooms (DungeonMaps
# images at the loader's default 2 cm per pixel).
ROOMS = {
    "default": None,
    "house0": str(SHARED / "rooms/house_expo/house_expo_room_0000.json"),
    "house1451": str(SHARED / "rooms/house_expo/house_expo_room_1451.json"),
    "dungeon": str(SHARED / "rooms/dungeon/img_10001.png"),
    "dungeon10003": str(SHARED / "rooms/dungeon/img_10003.png"),
    "dungeon10005": str(SHARED / "rooms/dungeon/img_10005.png"),
}


def generated(n: int) -> list[str]:
    """``n`` generated room names: the generator's shapes in turn, seeds 0, 1, ... per shape."""
    return [f"gen:{KINDS[k % len(KINDS)]}:{k // len(KINDS)}" for k in range(n)]


def generated_room(name: str) -> tuple[str, int] | None:
    """(kind, seed) of a ``gen:KIND:SEED`` name, None for a plan of ``ROOMS``; ValueError naming
    the accepted forms on any other name."""
    if name in ROOMS:
        return None
    parts = name.split(":")
    if len(parts) != 3 or parts[0] != "gen" or parts[1] not in KINDS or not parts[2].isdigit():
        raise ValueError(f"room {name!r}: expected one of {', '.join(ROOMS)} or gen:KIND:SEED "
                         f"(KIND one of {', '.join(KINDS)})")
    return parts[1], int(parts[2])


def room_file(name: str, tmp: str) -> str | None:
    """The room file of a room name: a plan of ``ROOMS`` (None: the default room), or for
    ``gen:KIND:SEED`` the generated room written into ``tmp``; ValueError on any other name."""
    gen = generated_room(name)
    if gen is None:
        return ROOMS[name]
    path = Path(tmp) / f"{gen[0]}-{gen[1]}.json"
    save_room(generate_room(gen[1], gen[0]), path)
    return str(path)


def time_to(curve: list[list[float]], level: float) -> float | None:
    """The first simulated time at which coverage reached ``level`` (None: never)."""
    for t, c in curve:
        if c >= level:
            return t
    return None


class Job(NamedTuple):
    """One run: a room name, a policy, a team size, a seed, the simulated time limit and the
    noise (``off`` or a name of ``dart_sim.noise.NOISE_LEVELS``)."""

    room: str
    policy: str
    n: int
    seed: int
    max_sim_time: float
    noise: str = "off"
    tuning: str = ""  # policy tuning overrides, "field=value,field=value" (empty: the defaults)


def run_digest(stats: dict, out_dir: Path) -> str:
    """A digest of everything a run decided: its stats without the wall time and the global
    map's image, so two runs with the same digest made the same map the same way."""
    # (an empty policy_tuning and each robot's walk_error are left out: stats.json had no such
    # fields when the baselines were made, and walk_error only measures the poses already in it)
    decided = {k: v for k, v in stats.items() if k != "wall_time_s" and not (k == "policy_tuning" and not v)}
    if "per_robot" in decided:
        decided["per_robot"] = [{k: v for k, v in r.items() if k != "walk_error"} for r in decided["per_robot"]]
    h = hashlib.sha256(json.dumps(decided, sort_keys=True).encode())
    h.update((out_dir / "map.png").read_bytes())
    return h.hexdigest()[:16]


def explore_once(job: Job | tuple) -> dict:
    """One run of the matrix, as a row of the table."""
    job = Job(*job)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        noisy = job.noise != "off"
        run = run_sim(SimOptions(room=room_file(job.room, tmp), robots=job.n, policy=job.policy, seed=job.seed,
                                 noise=noisy, noise_level=job.noise if noisy else "default", bus="loopback",
                                 quiet=True, max_sim_time=job.max_sim_time, out=str(Path(tmp) / "run"),
                                 policy_tuning=parse_assignments([kv for kv in job.tuning.split(",") if kv],
                                                                 "--policy-tuning")))
        s = run.stats
        return {
            "room": job.room, "policy": job.policy, "n": job.n, "seed": job.seed, "noise": job.noise,
            **({"tuning": job.tuning} if job.tuning else {}), "finished": s["finished"], "coverage": s["coverage"],
            "t90": time_to(s["coverage_curve"], 0.90), "t98": time_to(s["coverage_curve"], 0.98),
            "path": sum(r["path_length_m"] for r in s["per_robot"]), "overlap": s["overlap"],
            "msgs": s["messages"]["count"], "kb": s["messages"]["bytes"] / 1e3,
            "false_free": s["false_free_rate"], "sim": s["sim_time_s"], "wall": time.monotonic() - t0,
            "digest": run_digest(s, run.out_dir),
        }


COLUMNS = [("room", "{}"), ("policy", "{}"), ("N", "{}"), ("finished", "{}"), ("coverage", "{:.3f}"),
           ("t90 s", "{}"), ("t98 s", "{}"), ("path m", "{:.1f}"), ("overlap", "{:.2f}"), ("msgs", "{}"),
           ("kB", "{:.0f}"), ("false-free", "{:.4f}"), ("wall s", "{:.1f}")]


def cells(row: dict) -> list[str]:
    def f(v):
        return "-" if v is None else f"{v:.0f}"

    values = [row["room"], row["policy"], row["n"], row["finished"], row["coverage"], f(row["t90"]),
              f(row["t98"]), row["path"], row["overlap"], row["msgs"], row["kb"], row["false_free"], row["wall"]]
    return [fmt.format(v) if not isinstance(v, str) else v for (_, fmt), v in zip(COLUMNS, values, strict=True)]


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--suite" in argv:
        from room_suite import main as suite_main

        return suite_main([a for a in argv if a != "--suite"])
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rooms", default="default,house0,house1451,dungeon")
    ap.add_argument("--robots", default="1,2,3,4")
    ap.add_argument("--policies", default="coordinated,seed,frontier")
    ap.add_argument("--max-sim-time", type=float, default=7200.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=1, help="runs in parallel (wall times are then shared-CPU times)")
    ap.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    args = ap.parse_args(argv)

    jobs = [Job(room, policy, int(n), args.seed, args.max_sim_time)
            for room in args.rooms.split(",") for policy in args.policies.split(",") for n in args.robots.split(",")]
    widths = [10, 12, 2, 5, 6, 6, 6, 7, 7, 6, 6, 10, 6]
    if args.markdown:
        print("| " + " | ".join(name for name, _ in COLUMNS) + " |")
        print("|" + "---|" * len(COLUMNS))
    else:
        print(" ".join(f"{name:>{w}}" for (name, _), w in zip(COLUMNS, widths, strict=True)))
    rows = []
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:
        for row in pool.map(explore_once, jobs):
            rows.append(row)
            out = cells(row)
            if args.markdown:
                print("| " + " | ".join(out) + " |", flush=True)
            else:
                print(" ".join(f"{c:>{w}}" for c, w in zip(out, widths, strict=True)), flush=True)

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
            elif a and b and a["t98"] and a["t90"] and b["t90"]:
                # the baseline never reached 98%: compare the times to 90% instead, and say so
                ratio = a["t90"] / b["t90"]
                print(f"  {room:<10} {label:<36} {ratio:5.2f}  at 90% (baseline never reached 98%; goal <= {goal})"
                      f"  {'ok' if ratio <= goal else 'MISSED'}")
            elif a and b:
                print(f"  {room:<10} {label:<36}   n/a  (a run did not reach 98%)")
        if c2:
            print(f"  {room:<10} {'wall time of coordinated N=2':<36} {c2['wall']:5.1f} s (goal < 30 s for default)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
