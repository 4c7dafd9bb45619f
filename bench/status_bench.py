"""Bus bytes per robot per channel of a whole ``bt-nao sim`` run, tree status before and after deltas.

One default run (2 robots, coordinated policy, noise off, loopback bus, seed 0) is recorded; its
``run.lcmlog`` gives every channel's bytes as sent today (tree status as full snapshots every
``Tuning.status_full_period`` plus deltas against the last full one). The baseline is computed in
the same run: every robot also feeds an emulation of the previous publisher (the running branch
with every node's name, type and status string on change at most every 0.5 s and at least every
1 s, the whole tree every tenth message), whose messages are encoded and counted but not sent.
The other channels are the same in both columns except ``robot_pose_t``, which grew by 5 bytes
(battery, stopped): the baseline column subtracts them.

Goal: all channels together under 1 KB/s per robot (the tree status alone was 1.44 KB/s).

Usage: .venv/bin/python bench/status_bench.py [--max-sim-time S] [--markdown]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
from collections import Counter
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.agents import robot as robot_module  # noqa: E402
from bt_nao.comms.logfile import read_log  # noqa: E402
from bt_nao.msgs.bt_nao_msgs import tree_node_t, tree_status_t  # noqa: E402
from bt_nao.tools import sim_run  # noqa: E402

OLD_EVERY, OLD_PERIOD, OLD_MIN = 10, 1.0, 0.5  # the previous publisher's rule
# fields the delta format added to every tree_status_t (full, snapshot, tree_nodes, num_changes)
NEW_FIELDS_BYTES = 1 + 4 + 4 + 4
POSE_NEW_BYTES = 5  # robot_pose_t.battery (float) + stopped (boolean)


class LegacyStatus:
    """The previous tree-status publisher of one robot, counting the bytes it would have sent."""

    def __init__(self, agent: robot_module.RobotAgent) -> None:
        self.agent = agent
        self.count = self.bytes = 0
        self.full_bytes = 0
        self._last = self._next = -math.inf
        self._signature: tuple | None = None

    def after_tick(self) -> None:
        agent, now = self.agent, self.agent.body.now()
        tip = agent.tree.tip()
        signature = (id(tip), tip.status if tip is not None else None)
        if not ((signature != self._signature and now - self._last >= OLD_MIN) or now >= self._next):
            return
        self.count += 1
        full = self.count % OLD_EVERY == 1
        msg = tree_status_t()
        msg.sender, msg.tick_count = agent.name, agent.ticks
        nodes = []
        for info, (status, feedback) in zip(agent._status.infos, agent.tree_state(), strict=True):
            if not full and status != "RUNNING" and not feedback.startswith("crashed"):
                continue
            node = tree_node_t()
            node.id, node.parent_id, node.name, node.type = info.id, info.parent_id, info.name, info.type
            node.status, node.feedback = status, feedback[:200]
            nodes.append(node)
        msg.nodes, msg.num_nodes = nodes, len(nodes)
        size = len(msg.encode()) - NEW_FIELDS_BYTES
        self.bytes += size
        self.full_bytes += size if full else 0
        self._signature, self._last, self._next = signature, now, now + OLD_PERIOD


LEGACY: list[LegacyStatus] = []


class MeasuredAgent(robot_module.RobotAgent):
    """A robot agent that also runs the legacy publisher's emulation after every tick."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        LEGACY.append(LegacyStatus(self))

    def tick(self) -> None:
        super().tick()
        LEGACY[[x.agent for x in LEGACY].index(self)].after_tick()


def family(channel: str) -> str:
    for prefix in ("BTNAO_TREE_", "BTNAO_POSE_", "BTNAO_SYNC_"):
        if channel.startswith(prefix):
            return prefix + "*"
    return channel


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--max-sim-time", type=float, default=7200.0)
    parser.add_argument("--markdown", action="store_true")
    args = parser.parse_args()
    sim_run.RobotAgent = MeasuredAgent  # type: ignore[misc]
    with tempfile.TemporaryDirectory() as tmp:
        run = sim_run.run_sim(sim_run.SimOptions(bus="loopback", noise=False, quiet=True,
                                                 max_sim_time=args.max_sim_time, out=tmp))
        events = list(read_log(Path(tmp) / "run.lcmlog"))
    robots = len(run.agents)
    span = max((events[-1].timestamp - events[0].timestamp) / 1e6, 1e-9)
    count, size = Counter(), Counter()
    full_bytes = 0
    for e in events:
        count[family(e.channel)] += 1
        size[family(e.channel)] += len(e.data)
        if e.channel.startswith("BTNAO_TREE_") and tree_status_t.decode(e.data).full:
            full_bytes += len(e.data)
    before = dict(size)
    before["BTNAO_TREE_*"] = sum(x.bytes for x in LEGACY)
    before["BTNAO_POSE_*"] = size["BTNAO_POSE_*"] - POSE_NEW_BYTES * count["BTNAO_POSE_*"]
    before_count = dict(count, **{"BTNAO_TREE_*": sum(x.count for x in LEGACY)})

    def rate(b: float) -> float:
        return b / span / robots

    rows = [[ch, before_count.get(ch, 0), count[ch], f"{rate(before.get(ch, 0)):.0f}", f"{rate(size[ch]):.0f}",
             f"{size[ch] / before[ch]:.2f}" if before.get(ch) else "-"] for ch, _ in size.most_common()]
    total_before, total_after = sum(before.values()), sum(size.values())
    rows.append(["all channels", sum(before_count.values()), sum(count.values()), f"{rate(total_before):.0f}",
                 f"{rate(total_after):.0f}", f"{total_after / total_before:.2f}"])
    head = ["channels", "messages before", "messages after", "B/s per robot before", "B/s per robot after", "ratio"]
    title = (f"Bus traffic of one default run ({robots} robots, {span:.0f} s simulated, finished "
             f"{run.stats['finished']}, coverage {run.stats['coverage']:.3f}), tree status before and after deltas")
    print(f"\n{'### ' if args.markdown else ''}{title}\n")
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in rows:
            print("| " + " | ".join(str(c) for c in row) + " |")
    else:
        widths = [max(len(str(x)) for x in [h, *(r[i] for r in rows)]) for i, h in enumerate(head)]
        for row in [head, *rows]:
            print("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))
    tree = size["BTNAO_TREE_*"]
    print(f"\ntree status after: full snapshots {rate(full_bytes):.0f} B/s per robot, deltas "
          f"{rate(tree - full_bytes):.0f} B/s per robot (full every {robot_module.Tuning().status_full_period:g} s)")
    ok = rate(total_after) < 1024
    print(f"goal: all channels < 1024 B/s per robot: {rate(total_after):.0f} B/s, {'met' if ok else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
