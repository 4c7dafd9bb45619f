"""Simulator benchmark: real-time factor, sonar cost, contact-check cost per collision detector.

Run: ``.venv/bin/python bench/sim_bench.py [--quick]``. Prints tables; every line compares with a
baseline measured in the same run (the goal, or the alternative detector or ray backend) as a ratio.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import dartpy as dart
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bt_nao.geometry import Pose2D  # noqa: E402
from dart_sim.nao import NaoModel  # noqa: E402
from dart_sim.raycast import BoxRaycaster  # noqa: E402
from dart_sim.rooms import DEFAULT_ROOM_PATH, load_room, shared_dir  # noqa: E402
from dart_sim.scene import LocalGroup, StaticScene, make_detector  # noqa: E402
from dart_sim.sonar import NumpyRobots, NumpyStatic, Other  # noqa: E402
from dart_sim.world import SimConfig, SimWorld  # noqa: E402

SHARED = shared_dir()
GOAL = 200.0  # sim s per wall s, for 2 and for 4 robots


def scripted(world: SimWorld, sim_seconds: float) -> tuple[float, float]:
    """Walk every robot along a fixed zig-zag (walk 1 m, turn) for ``sim_seconds``; the wall time
    and the CPU time it took (they differ when other processes share the cores)."""
    turns = [1.3, -2.1, 0.8, 2.6]
    k = [0] * len(world.bodies)
    t0, c0 = time.perf_counter(), time.process_time()
    end = world.time + sim_seconds
    while world.time < end:
        for i, b in enumerate(world.bodies):
            if b.motion_done():
                if k[i] % 2 == 0 and not b.bumped():
                    b.walk(1.0)
                else:
                    b.turn(turns[(k[i] // 2 + i) % len(turns)])
                k[i] += 1
        world.step()
    return time.perf_counter() - t0, time.process_time() - c0


# the ray backends compared in the real-time table: (walls and boxes, other robots)
BACKENDS = {"batched": SimConfig(), "dart robots": SimConfig(sonar_robots="dart"), "dart": SimConfig(sonar_backend="dart")}


def realtime_table(rooms: list[tuple[str, Path]], sim_seconds: float, repeats: int) -> list[str]:
    """Sim seconds per wall second (best of ``repeats`` runs: the machine is shared) with walls
    and boxes by the numpy slab test and other robots by the batched numpy test (the default),
    against other robots raycast by DART ray by ray, and against every ray cast by DART."""
    lines = ["| room | robots | sim s per wall s (numpy rays, robots batched) | per CPU s | (robots by DART rays) "
             "per wall s | batched / DART robots | (all DART rays) per wall s | numpy / all DART | vs goal 200x |",
             "|---|---|---|---|---|---|---|---|---|"]
    for label, path in rooms:
        room = load_room(path, resolution=0.02)
        for n in (1, 2, 4):
            rate, cpu = {}, {}
            for name, config in BACKENDS.items():
                runs = [scripted(SimWorld(room, n, seed=0, config=config), sim_seconds) for _ in range(repeats)]
                rate[name] = sim_seconds / min(w for w, _ in runs)
                cpu[name] = sim_seconds / min(c for _, c in runs)
            lines.append(f"| {label} | {n} | {rate['batched']:.0f}x | {cpu['batched']:.0f}x | {rate['dart robots']:.0f}x | "
                         f"{rate['batched'] / rate['dart robots']:.2f} | {rate['dart']:.0f}x | "
                         f"{rate['batched'] / rate['dart']:.2f} | {rate['batched'] / GOAL:.2f} |")
    return lines


def sonar_table(repeats: int) -> list[str]:
    """One uncached sonar reading (both transducers, 48 rays) per ray backend."""
    room = load_room(DEFAULT_ROOM_PATH)
    lines = ["| walls and boxes raycast by | other robot in view | one reading (ms) | ratio to DART |",
             "|---|---|---|---|"]
    world = SimWorld(room, 2, config=SimConfig(noise=False))
    robot = world._robots[0]
    other = [Other(world.true_pose("nao2"), world._robots[1].body_group, -2)]
    batched = NumpyRobots(tuple(world.true_pose(n) for n in ("nao1", "nao2")), np.array([-1, -2]), world._bodies,
                          np.repeat([[False], [True]], 48, axis=1))
    statics = {
        "DART detector": LocalGroup(world.scene, make_detector("dart"), 3.5).at(3.0, 2.2),
        "Bullet detector": LocalGroup(world.scene, make_detector("bullet"), 3.5).at(3.0, 2.2),
        "numpy slab test": NumpyStatic(BoxRaycaster(world.scene.pieces), np.arange(len(world.scene.pieces))),
    }
    cases = [(name, static, []) for name, static in statics.items()]
    cases.append(("numpy slab test", statics["numpy slab test"], other))
    cases.append(("numpy slab test", statics["numpy slab test"], batched))
    rng = np.random.default_rng(0)
    base = None
    for name, static, others in cases:
        t0 = time.process_time()
        for k in range(repeats):
            pose = Pose2D(3.0 + 0.001 * k, 2.2, 0.01 * k)  # a new pose each time: no cache hit
            robot.sonar.reading(robot.sonar.raw(pose, static, others), 0.0, rng)
        cost = (time.process_time() - t0) / repeats
        base = base or cost
        seen = "no" if not others else "yes (batched numpy)" if isinstance(others, NumpyRobots) else "yes (DART)"
        lines.append(f"| {name} | {seen} | {cost * 1e3:.3f} | {cost / base:.2f} |")
    return lines


def bump_table(repeats: int) -> list[str]:
    """One contact check of a NAO bumper against a room's static pieces, per detector."""
    lines = ["| room | detector | pieces in group | one check (us) | ratio to FCL |", "|---|---|---|---|---|"]
    rooms = [("default", DEFAULT_ROOM_PATH), ("house_expo_1451", SHARED / "rooms/house_expo/house_expo_room_1451.json")]
    for label, path in rooms:
        if not path.exists():
            continue
        room = load_room(path)
        scene = StaticScene(room)
        start = room.start_poses(1)[0]
        times = {}
        for kind in ("fcl", "dart", "bullet"):
            detector = make_detector(kind)
            model = NaoModel(f"bench_{kind}")
            bumper = detector.createCollisionGroup()
            bumper.addShapeFrame(model.bumper)
            group = detector.createCollisionGroup()
            for node in scene.nodes:
                group.addShapeFrame(node)
            group.setAutomaticUpdate(False)
            group.update()
            n = repeats if kind != "bullet" else max(repeats // 50, 20)
            t0 = time.process_time()
            for k in range(n):
                model.set_base(Pose2D(start.x + 1e-4 * (k % 7), start.y, 0.0))
                group.collide(bumper)
            times[kind] = (time.process_time() - t0) / n
            lines.append(f"| {label} | {kind} | {group.getNumShapeFrames()} | {times[kind] * 1e6:.1f} | "
                         f"{times[kind] / times['fcl']:.1f} |")
    return lines


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="shorter runs (for a smoke test)")
    args = parser.parse_args()
    sim_seconds = 60.0 if args.quick else 120.0
    runs = 1 if args.quick else 3
    repeats = 100 if args.quick else 1000
    rooms = [("default", DEFAULT_ROOM_PATH)]
    for label, rel in (("house_expo_1451", "rooms/house_expo/house_expo_room_1451.json"),
                       ("dungeon_10001 (2 cm/px)", "rooms/dungeon/img_10001.png")):
        if (SHARED / rel).exists():
            rooms.append((label, SHARED / rel))
    print(f"dartpy {getattr(dart, '__version__', '?')}, {os.cpu_count()} cores, step 0.1 s, sonar 10 Hz\n")
    print("Real-time factor, scripted zig-zag walks (walk 1 m, turn), sonar at 10 Hz:")
    print(f"(best of {runs} runs of {sim_seconds:.0f} simulated s each)")
    print("\n".join(realtime_table(rooms, sim_seconds, runs)))
    print("\nOne sonar reading (2 transducers, 48 rays, uncached), default room, CPU time:")
    print("\n".join(sonar_table(repeats)))
    print("\nOne bumper contact check against all the room's static pieces (the world uses FCL), CPU time:")
    print("\n".join(bump_table(repeats)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
