"""What changed between two whole trees of one robot, for the views that push only changes.

The control agent rebuilds each robot's whole tree from its full snapshots and deltas
(``bt_nao.comms.tree_status``); ``TreeMerge.fold`` takes each such whole tree and records which
nodes changed (structure, status or feedback), so the dashboard sends a page only those nodes
and the Foxglove bridge publishes only when something changed. ``changes`` counts every change.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass
class TreeNode:
    id: int
    parent: int
    name: str
    type: str
    status: str = "INVALID"
    feedback: str = ""

    def as_dict(self) -> dict:
        return {"id": self.id, "parent": self.parent, "name": self.name, "type": self.type,
                "status": self.status, "feedback": self.feedback}


@dataclass
class TreeMerge:
    """The last whole tree of one robot and the history of its changes."""

    nodes: dict[int, TreeNode] = field(default_factory=dict)
    tick_count: int = 0
    changes: int = 0  # bumped on every change of structure, status or feedback
    changed_ids: dict[int, int] = field(default_factory=dict)  # node id -> ``changes`` at its last change

    def fold(self, msg) -> bool:
        """Take one whole tree (a full ``tree_status_t``); True if anything changed. Nodes that
        are gone from it (the robot restarted with another tree) are dropped."""
        before = self.changes
        self.tick_count = int(msg.tick_count)
        listed = set()
        for entry in msg.nodes:
            listed.add(entry.id)
            node = self.nodes.get(entry.id)
            if node is None or (node.parent, node.name, node.type) != (entry.parent_id, entry.name, entry.type):
                self.nodes[entry.id] = node = TreeNode(entry.id, entry.parent_id, entry.name, entry.type)
                self._touch(entry.id)
            if (node.status, node.feedback) != (entry.status, entry.feedback):
                node.status, node.feedback = entry.status, entry.feedback
                self._touch(entry.id)
        for gone in set(self.nodes) - listed:
            del self.nodes[gone]
            self.changed_ids.pop(gone, None)
            self.changes += 1
        return self.changes != before

    def _touch(self, node_id: int) -> None:
        self.changes += 1
        self.changed_ids[node_id] = self.changes

    def changed_since(self, changes: int) -> list[dict]:
        """The nodes changed after ``changes`` (a value ``changes`` once had), as dicts."""
        return [self.nodes[i].as_dict() for i, c in self.changed_ids.items() if c > changes and i in self.nodes]

    def running(self) -> list[str]:
        """The names of the RUNNING nodes, root first."""
        return [n.name for n in sorted(self.nodes.values(), key=lambda n: n.id) if n.status == "RUNNING"]

    def as_list(self) -> list[dict]:
        return [n.as_dict() for n in sorted(self.nodes.values(), key=lambda n: n.id)]
