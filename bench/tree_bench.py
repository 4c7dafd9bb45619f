"""Cost of the robot agents' ticks, side by side with baselines, in one process.

Run: ``.venv/bin/python bench/tree_bench.py [--sim-seconds S]``. Two robots explore the default
room (noise off, loopback bus) for S simulated seconds, once per variant:

- ``ours``: the shipped agent (leaves without py_trees' per-call debug formatting, status on
  change + 1 Hz with the running branch only, whole tree every tenth message);
- ``stock leaf tick``: the same with py_trees' own ``Behaviour.tick``/``stop`` on every leaf;
- ``full status``: the same with the whole tree in every status message.

It prints the agent time per tick (the world's own stepping is timed apart and left out) and
each variant's ratio to ``ours``.
"""

from __future__ import annotations

import argparse
import time

import py_trees

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.base import Leaf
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
        agents.append(RobotAgent(body, link, AgentConfig(name=body.name, team=names, start_pose=poses[body.name],
                                                         team_poses=poses)))
        if full_status:
            agents[-1]._status_count = 0
            original = agents[-1].snapshot
            agents[-1].snapshot = lambda full=True, original=original: original(full=True)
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


if __name__ == "__main__":
    main()
