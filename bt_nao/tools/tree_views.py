"""Views of the behaviour trees: the Groot2 node models and the live status as an ASCII tree."""

from __future__ import annotations

import xml.etree.ElementTree as ET

from bt_nao.behaviours.base import Leaf
from bt_nao.behaviours.registry import LEAVES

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
