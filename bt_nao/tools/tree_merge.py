"""One robot's whole tree rebuilt from its ``tree_status_t`` messages, for the views.

A robot sends the whole tree now and then and only its active branch in between (see
``bt_nao.agents.robot``). ``TreeMerge`` keeps the structure from the fullest message heard and
folds every message into it: a node listed gets its status and feedback; a node left out of a
branch-only message that was RUNNING is no longer running, and its outcome is not said, so it
becomes INVALID (not ticked) until the next whole tree tells. ``changes`` counts every change so a
view can send only what changed.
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
    """The merged tree of one robot (see the module docstring)."""

    nodes: dict[int, TreeNode] = field(default_factory=dict)
    tick_count: int = 0
    changes: int = 0  # bumped on every change of structure, status or feedback
    structure: int = 0  # bumped when a node appears or its place changes
    changed_ids: dict[int, int] = field(default_factory=dict)  # node id -> ``changes`` at its last change
    _largest: int = 0

    def fold(self, msg) -> bool:
        """Merge one tree_status_t; True if anything changed."""
        before = self.changes
        self.tick_count = int(msg.tick_count)
        whole = len(msg.nodes) >= self._largest
        self._largest = max(self._largest, len(msg.nodes))
        listed = set()
        for entry in msg.nodes:
            listed.add(entry.id)
            node = self.nodes.get(entry.id)
            if node is None or (node.parent, node.name, node.type) != (entry.parent_id, entry.name, entry.type):
                self.nodes[entry.id] = node = TreeNode(entry.id, entry.parent_id, entry.name, entry.type)
                self.structure += 1
                self._touch(entry.id)
            if (node.status, node.feedback) != (entry.status, entry.feedback):
                node.status, node.feedback = entry.status, entry.feedback
                self._touch(entry.id)
        for node in self.nodes.values():
            if node.id in listed:
                continue
            if node.status == "RUNNING" or (whole and node.status != "INVALID"):
                node.status, node.feedback = "INVALID", ""
                self._touch(node.id)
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
