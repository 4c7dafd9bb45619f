"""Cost of the robot agents' ticks, side by side with baselines, in one process.

Run: ``.venv/bin/python bench/tree_bench.py [--sim-seconds S]``. Two robots explore the default
room (noise off, loopback bus) for S simulated seconds, once per variant:

- ``ours``: the shipped agent (leaves without py_trees' per-call debug formatting, status as
  deltas against the last full snapshot on change and every 5 s, the whole tree every 30 s);
- ``stock leaf tick``: the same with py_trees' own ``Behaviour.tick``/``stop`` on every leaf;
- ``full status``: the same with the whole tree in every status message.

It prints the agent time per tick (the world's own stepping is timed apart and left out) and
each variant's ratio to ``ours``.

Then one tick of the tree alone, world frozen mid-exploration (every 20 simulated s a robot's
tree is ticked 2,000 times in place), against a bare py_trees tree of the same shape: the same
composites and decorators, each of our leaves replaced by a stock ``py_trees`` behaviour that
returns the status ours last returned (so the same branch runs), ticked the same way.
"""

from __future__ import annotations

import argparse
import copy
import statistics
import time

import py_trees

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.base import Leaf
from bt_nao.behaviours.tuning import Tuning
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.msgs.bt_nao_msgs import control_t
from dart_sim.rooms import DEFAULT_ROOM_PATH, load_room
from dart_sim.world import SimConfig, SimWorld


def run(sim_seconds: float, full_status: bool = False) -> tuple[float, int]:
    """(agent seconds, agent ticks) of one exploration run."""
    room = load_room(DEFAULT_ROOM_PATH)
    world = SimWorld(room, 2, seed=0, config=SimConfig(noise=False, gait=False))
    net = LoopbackNetwork(seed=0, clock=lambda: world.time)
    names = [b.name for b in world.bodies]
    poses = dict(zip(names, room.start_poses(2), strict=True))
    agents = []
    for body in world.bodies:
        link = Link(net.endpoint(body.name), body.name, clock=lambda: world.time)
        tuning = Tuning(status_full_period=0.0) if full_status else Tuning()  # 0: every message full
        agents.append(RobotAgent(body, link, AgentConfig(name=body.name, team=names, start_pose=poses[body.name],
                                                         team_poses=poses, tuning=tuning)))
    control = Link(net.endpoint("control"), "control", clock=lambda: world.time)
    msg = control_t()
    msg.command, msg.recipient = "start", "all"
    control.send(channels.CONTROL, msg)
    spent, ticks = 0.0, 0
    while world.time < sim_seconds:
        world.step()
        t0 = time.perf_counter()
        for agent in agents:
            agent.tick()
        spent += time.perf_counter() - t0
        ticks += len(agents)
    return spent, ticks


class Fixed(py_trees.behaviour.Behaviour):
    """A stock py_trees leaf returning a fixed status."""

    def __init__(self, name: str, status: py_trees.common.Status) -> None:
        super().__init__(name)
        self.fixed = status

    def update(self) -> py_trees.common.Status:
        return self.fixed


def bare_copy(node: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """The same tree shape with stock leaves (see the module docstring)."""
    if isinstance(node, Leaf):
        status = node.status if node.status != py_trees.common.Status.INVALID else py_trees.common.Status.SUCCESS
        return Fixed(node.name, status)
    if isinstance(node, py_trees.decorators.Decorator):
        twin = copy.copy(node)
        child = bare_copy(node.decorated)
        twin.decorated, twin.children, child.parent, twin.parent = child, [child], twin, None
        return twin
    children = [bare_copy(c) for c in node.children]
    if isinstance(node, py_trees.composites.Parallel):
        return type(node)(node.name, policy=node.policy, children=children)
    return type(node)(node.name, memory=node.memory, children=children)


def one_tick(sim_seconds: float, repeats: int = 2000) -> list[tuple[float, float]]:
    """(ours, bare) seconds per tick at snapshots every 20 simulated s."""
    room = load_room(DEFAULT_ROOM_PATH)
    world = SimWorld(room, 2, seed=0, config=SimConfig(noise=False, gait=False))
    net = LoopbackNetwork(seed=0, clock=lambda: world.time)
    names = [b.name for b in world.bodies]
    poses = dict(zip(names, room.start_poses(2), strict=True))
    agents = [RobotAgent(b, Link(net.endpoint(b.name), b.name, clock=lambda: world.time),
                         AgentConfig(name=b.name, team=names, start_pose=poses[b.name], team_poses=poses))
              for b in world.bodies]
    control = Link(net.endpoint("control"), "control", clock=lambda: world.time)
    msg = control_t()
    msg.command, msg.recipient = "start", "all"
    control.send(channels.CONTROL, msg)
    samples, next_sample = [], 20.0
    while world.time < sim_seconds:
        world.step()
        for agent in agents:
            agent.tick()
        if world.time >= next_sample:
            next_sample += 20.0
            tree = agents[0].tree  # the root behaviour
            bare = bare_copy(tree)
            bare.tick_once()  # settle onto the running branch
            t0 = time.perf_counter()
            for _ in range(repeats):
                tree.tick_once()
            ours = (time.perf_counter() - t0) / repeats
            t0 = time.perf_counter()
            for _ in range(repeats):
                bare.tick_once()
            samples.append((ours, (time.perf_counter() - t0) / repeats))
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sim-seconds", type=float, default=600.0)
    args = parser.parse_args()
    rows = []
    ours = run(args.sim_seconds)
    rows.append(("ours", ours))
    fast_tick, fast_stop = Leaf.tick, Leaf.stop
    Leaf.tick, Leaf.stop = py_trees.behaviour.Behaviour.tick, py_trees.behaviour.Behaviour.stop
    try:
        rows.append(("stock leaf tick", run(args.sim_seconds)))
    finally:
        Leaf.tick, Leaf.stop = fast_tick, fast_stop
    rows.append(("full status", run(args.sim_seconds, full_status=True)))
    base = ours[0] / ours[1]
    print(f"{args.sim_seconds:.0f} simulated s, 2 robots, default room, noise off")
    print(f"{'variant':<18} {'ticks':>7} {'agent s':>8} {'us/tick':>8} {'ratio':>6}")
    for name, (spent, ticks) in rows:
        per = spent / ticks
        print(f"{name:<18} {ticks:>7} {spent:>8.2f} {per * 1e6:>8.1f} {per / base:>6.2f}")
    samples = one_tick(min(args.sim_seconds, 400.0))
    ours_us = statistics.median(o for o, _ in samples) * 1e6
    bare_us = statistics.median(b for _, b in samples) * 1e6
    print(f"\none tick of the tree alone, world frozen ({len(samples)} snapshots, median)")
    print(f"{'tree':<34} {'us/tick':>8} {'ratio':>6}")
    print(f"{'bare py_trees tree, same shape':<34} {bare_us:>8.1f} {1.0:>6.2f}")
    print(f"{'ours (trees/explore.xml)':<34} {ours_us:>8.1f} {ours_us / bare_us:>6.2f}")


if __name__ == "__main__":
    main()
