"""Views of the behaviour trees: the Groot2 node models, the live status as an ASCII tree and
a recorded run's tree history (``tree_history``: every robot's whole tree after each status
message of a log, deltas applied with the one decoder, ``bt_nao.comms.tree_status``)."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterable, Iterator

from bt_nao.behaviours.base import Leaf
from bt_nao.behaviours.registry import LEAVES
from bt_nao.comms import channels
from bt_nao.comms.logfile import LogEvent
from bt_nao.comms.tree_status import TreeStatusDecoder
from bt_nao.comms.types import decode_strict
from bt_nao.msgs.bt_nao_msgs import tree_status_t
from bt_nao.tools.replay import event_payload

_STATUS_MARK = {"SUCCESS": "+", "FAILURE": "x", "RUNNING": "*", "INVALID": "-"}


def _type_name(tp: object) -> str:
    return getattr(tp, "__name__", str(tp))


def models_xml(leaves: dict[str, type[Leaf]] | None = None) -> str:
    """The Groot2 ``TreeNodesModel`` of every registered leaf: one ``<Action>`` or
    ``<Condition>`` per type with its ``input_port``/``output_port`` elements (name, type,
    default, description), so Groot2 can edit trees/explore.xml."""
    leaves = LEAVES if leaves is None else leaves
    root = ET.Element("root", BTCPP_format="4")
    model = ET.SubElement(root, "TreeNodesModel")
    for tag, cls in leaves.items():
        node = ET.SubElement(model, cls.KIND, ID=tag)
        doc = (cls.__doc__ or "").strip().split("\n\n")[0]
        if doc:
            node.set("description", " ".join(doc.split()))
        for kind, ports in (("input_port", cls.input_ports()), ("output_port", cls.output_ports())):
            for name, info in ports.items():
                attrs = {"name": name, "type": _type_name(info.data_type)}
                if info.has_default:
                    attrs["default"] = str(info.default_value)
                port = ET.SubElement(node, kind, attrs)
                port.text = info.description
    ET.indent(root)
    return ET.tostring(root, encoding="unicode") + "\n"


def render_status(msg) -> str:
    """A tree_status_t as an indented ASCII tree: ``[*] name (Type) feedback``, where the mark
    is * running, + success, x failure, - not ticked."""
    children: dict[int, list] = {}
    roots = []
    for node in msg.nodes:
        (children.setdefault(node.parent_id, []) if node.parent_id >= 0 else roots).append(node)
    lines = [f"{msg.sender}  tick {msg.tick_count}"]

    def visit(node, depth: int) -> None:
        mark = _STATUS_MARK.get(node.status, "?")
        feedback = f"  {node.feedback}" if node.feedback else ""
        lines.append(f"{'  ' * depth}[{mark}] {node.name} ({node.type}){feedback}")
        for child in children.get(node.id, []):
            visit(child, depth + 1)

    for root in roots:
        visit(root, 1)
    return "\n".join(lines)


def tree_history(events: Iterable[LogEvent], robot: str | None = None,
                 key: bytes | None = None) -> Iterator[tuple[float, tree_status_t]]:
    """``(seconds since the log's first event, the robot's whole tree)`` after every tree status
    message of the log (of ``robot`` only, if given) that the decoder can place: deltas before
    the robot's first full snapshot are skipped, as are undecodable events."""
    decoder = TreeStatusDecoder()
    start: int | None = None
    for event in events:
        start = event.timestamp if start is None else start
        if not event.channel.startswith(channels.TREE_PREFIX):
            continue
        if robot is not None and channels.robot_of(event.channel) != robot:
            continue
        data = event_payload(event, key)
        if data is None:
            continue
        try:
            msg = decode_strict(tree_status_t, data)
        except Exception:  # another type or a damaged event: a history skips it
            continue
        tree = decoder.apply(msg)
        if tree is not None:
            yield (event.timestamp - start) / 1e6, tree
