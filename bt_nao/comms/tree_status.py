"""Tree status on the wire: full snapshots and deltas against the last full one (``tree_status_t``).

A robot's tree is a fixed list of nodes (pre-order, ids 0..n-1) whose status and feedback change
as it ticks. ``TreeStatusEncoder`` (the robot's side) sends a *full* snapshot (every node:
structure, status, feedback) now and then and, in between, *deltas*: only the nodes whose
(status, feedback) differ from that full snapshot. ``TreeStatusDecoder`` (a listener's side) turns
either back into the whole tree as a full ``tree_status_t``; one encoder, one decoder, used by every
viewer (control agent, ``bt-nao tree watch``, the dashboard).

A delta is always against the last *full* snapshot, never against an earlier delta, so a lost
delta is repaired by the next one; a listener that joins late (or lost the full one) asks that
robot for a full snapshot (``TreeStatusListener``: a ``control_t`` "snapshot" order, at most every
``REQUEST_INTERVAL`` s per robot) and otherwise gets the next periodic one
(``Tuning.status_full_period``). The schema is in docs/protocol.md.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass

from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.msgs.bt_nao_msgs import control_t, tree_node_t, tree_status_t

STATUS_CODES = {"INVALID": tree_status_t.INVALID, "SUCCESS": tree_status_t.SUCCESS,
                "FAILURE": tree_status_t.FAILURE, "RUNNING": tree_status_t.RUNNING}
STATUS_NAMES = {code: name for name, code in STATUS_CODES.items()}
FEEDBACK_LIMIT = 200  # characters of a node's feedback sent
SNAPSHOT_ORDER = "snapshot"  # control_t command: "send me your whole tree now"
REQUEST_INTERVAL = 2.0  # seconds between two requests to the same robot


@dataclass(frozen=True)
class NodeInfo:
    """The parts of a node that never change: id (pre-order), parent id (-1: root), name, type."""

    id: int
    parent_id: int
    name: str
    type: str


State = list[tuple[str, str]]  # per node id: (status name, feedback)


def _node(info: NodeInfo, status: str, feedback: str) -> tree_node_t:
    node = tree_node_t()
    node.id, node.parent_id, node.name, node.type = info.id, info.parent_id, info.name, info.type
    node.status, node.feedback = status, feedback
    return node


def full_message(infos: list[NodeInfo], state: State, snapshot: int, tick_count: int) -> tree_status_t:
    """A full snapshot: every node with its status and feedback."""
    msg = tree_status_t()
    msg.tick_count, msg.full, msg.snapshot, msg.tree_nodes = tick_count, True, snapshot, len(infos)
    msg.nodes = [_node(info, status, feedback) for info, (status, feedback) in zip(infos, state, strict=True)]
    msg.num_nodes = len(msg.nodes)
    return msg


def delta_message(base: State, state: State, snapshot: int, tick_count: int) -> tree_status_t:
    """A delta: the nodes of ``state`` that differ from ``base`` (the full snapshot ``snapshot``)."""
    msg = tree_status_t()
    msg.tick_count, msg.full, msg.snapshot, msg.tree_nodes = tick_count, False, snapshot, len(state)
    changed = [i for i, (old, new) in enumerate(zip(base, state, strict=True)) if old != new]
    msg.change_id = changed
    msg.change_status = [STATUS_CODES[state[i][0]] for i in changed]
    msg.change_feedback = [state[i][1] for i in changed]
    msg.num_changes = len(changed)
    return msg


class TreeStatusEncoder:
    """The robot's side: ``message(state, tick, full)`` -> the next tree_status_t to send."""

    def __init__(self, infos: list[NodeInfo]) -> None:
        self.infos = infos
        self.snapshot = 0
        self._base: State | None = None

    def message(self, state: State, tick_count: int, full: bool = False) -> tree_status_t:
        """A full snapshot when ``full`` (or none was sent yet), else a delta against the last."""
        if len(state) != len(self.infos):
            raise ValueError(f"tree state of {len(state)} nodes, the tree has {len(self.infos)}")
        state = [(status, feedback[:FEEDBACK_LIMIT]) for status, feedback in state]
        if full or self._base is None:
            self.snapshot += 1
            self._base = state
            return full_message(self.infos, state, self.snapshot, tick_count)
        return delta_message(self._base, state, self.snapshot, tick_count)


class TreeStatusDecoder:
    """A listener's side, for every sender: ``apply(msg)`` -> the sender's whole tree as a full
    tree_status_t (sender, seq, utime and tick of ``msg``), or None while it has no full snapshot
    to apply a delta to (or the delta does not fit it)."""

    def __init__(self) -> None:
        self._full: dict[str, tree_status_t] = {}

    def apply(self, msg: tree_status_t) -> tree_status_t | None:
        if msg.full:
            if msg.num_nodes != msg.tree_nodes or any(n.id != i for i, n in enumerate(msg.nodes)):
                return None  # not a well-formed full snapshot: ignore it
            self._full[msg.sender] = msg
            return msg
        base = self._full.get(msg.sender)
        if base is None or base.snapshot != msg.snapshot or base.tree_nodes != msg.tree_nodes:
            return None
        out = tree_status_t()
        out.utime, out.sender, out.seq, out.tick_count = msg.utime, msg.sender, msg.seq, msg.tick_count
        out.full, out.snapshot, out.tree_nodes = True, msg.snapshot, msg.tree_nodes
        nodes = [_copy(n) for n in base.nodes]
        for node_id, code, feedback in zip(msg.change_id, msg.change_status, msg.change_feedback, strict=True):
            if not 0 <= node_id < len(nodes) or code not in STATUS_NAMES:
                return None
            nodes[node_id].status, nodes[node_id].feedback = STATUS_NAMES[code], feedback
        out.nodes, out.num_nodes = nodes, len(nodes)
        return out

    def forget(self, sender: str) -> None:
        """Drop ``sender``'s base (e.g. it restarted); its next full snapshot resynchronises."""
        self._full.pop(sender, None)


class TreeStatusListener:
    """Every robot's whole tree as heard on ``link``: subscribes to the tree channels (``pattern``,
    default all robots), decodes with a ``TreeStatusDecoder``, calls ``on_tree(tree)`` for every
    tree it can place and, for a delta it cannot (it joined late or lost the full snapshot), asks
    that robot for a full snapshot, at most every ``REQUEST_INTERVAL`` s of ``link.clock``."""

    def __init__(self, link: Link, on_tree: Callable[[tree_status_t], None], pattern: str = channels.TREE_ALL,
                 on_message: Callable[[tree_status_t], None] | None = None) -> None:
        self.link, self.on_tree, self.on_message = link, on_tree, on_message
        self.decoder = TreeStatusDecoder()
        self._asked: dict[str, float] = {}
        link.subscribe(pattern, tree_status_t, self._on_status)

    def _on_status(self, _channel: str, msg: tree_status_t) -> None:
        if self.on_message is not None:
            self.on_message(msg)
        tree = self.decoder.apply(msg)
        if tree is not None:
            self.on_tree(tree)
            return
        now = self.link.clock()
        if now - self._asked.get(msg.sender, -math.inf) >= REQUEST_INTERVAL:
            self._asked[msg.sender] = now
            order = control_t()
            order.command, order.recipient = SNAPSHOT_ORDER, msg.sender
            self.link.send(channels.CONTROL, order)


def tree_pattern(robot: str | None) -> str:
    """The subscription regex of one robot's tree channel, or of every robot's."""
    return re.escape(channels.tree_channel(robot)) if robot else channels.TREE_ALL


def _copy(node: tree_node_t) -> tree_node_t:
    out = tree_node_t()
    out.id, out.parent_id, out.name, out.type = node.id, node.parent_id, node.name, node.type
    out.status, out.feedback = node.status, node.feedback
    return out
