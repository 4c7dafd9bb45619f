"""``bt-nao tree show``: a tree file drawn as text (ASCII or Unicode) or as a graph (dot, SVG, PNG).

The file is validated first (``bt_nao.behaviours.loader.read_xml``: a mistake is one line naming
the file, tree and node). The drawing is the main tree as a robot runs it: every SubTree
reference expanded in place, its root marked with the lifecycle state it is (``[Survey]``), so it
has exactly the nodes of the built tree and of a ``tree watch`` snapshot. Leaves show their
ports (``port=value``). SVG and PNG are drawn by graphviz's ``dot`` (Debian ``graphviz``,
installed by ``scripts/system-packages.sh``).
"""

from __future__ import annotations

import shutil
import subprocess
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from bt_nao.behaviours.loader import COMPOSITES, read_xml
from bt_nao.behaviours.registry import LEAVES

FORMATS = ("ascii", "unicode", "dot", "svg", "png")
_BRANCHES = {"ascii": ("+-- ", "`-- ", "|   ", "    "), "unicode": ("├── ", "└── ", "│   ", "    ")}
# graphviz look per kind of node
_DOT_STYLE = {
    "control": 'shape=box, style="rounded,filled", fillcolor="#dde7f5"',
    "decorator": 'shape=box, style="rounded,dashed"',
    "action": 'shape=box, style=filled, fillcolor="#e6f4dd"',
    "condition": 'shape=ellipse, style=filled, fillcolor="#fbf0d0"',
}


@dataclass
class ShownNode:
    """One node of the drawing: its kind, label lines and children."""

    kind: str  # control, decorator, action or condition
    label: str
    detail: str = ""  # ports, e.g. "winner={winner}"
    children: list[ShownNode] = field(default_factory=list)

    def count(self) -> int:
        return 1 + sum(child.count() for child in self.children)


def _kind(tag: str) -> str:
    if tag in LEAVES:
        return LEAVES[tag].KIND.lower()
    return "control" if tag.lower() in COMPOSITES else "decorator"


def _shown(elem: ET.Element, trees: dict[str, ET.Element], state: str | None = None) -> ShownNode:
    if elem.tag == "SubTree":
        return _shown(trees[elem.get("ID")][0], trees, state=elem.get("name") or elem.get("ID"))
    name = elem.get("name") or elem.tag
    label = elem.tag if name == elem.tag else f"{elem.tag} '{name}'"
    if state:
        label = f"[{state}] {label}"
    ports = " ".join(f"{k}={v}" for k, v in elem.attrib.items() if k not in ("name", "ID"))
    return ShownNode(_kind(elem.tag), label, ports, [_shown(child, trees) for child in elem])


def load_definition(path: str | Path) -> ShownNode:
    """The main tree of the tree file ``path``, SubTrees expanded (InputError for a bad file)."""
    root = read_xml(path)
    trees = {bt.get("ID"): bt for bt in root.findall("BehaviorTree")}
    return _shown(trees[root.get("main_tree_to_execute")][0], trees)


def as_text(tree: ShownNode, style: str = "ascii") -> str:
    """The tree as indented text with ``+--``/``|`` (ascii) or box-drawing (unicode) branches."""
    tee, last, pipe, blank = _BRANCHES[style]
    lines: list[str] = []

    def visit(node: ShownNode, prefix: str, branch: str, is_last: bool) -> None:
        detail = f"  ({node.detail})" if node.detail else ""
        lines.append(f"{prefix}{branch}{node.label}{detail}")
        inner = prefix + ("" if not branch else (blank if is_last else pipe))
        for k, child in enumerate(node.children):
            final = k == len(node.children) - 1
            visit(child, inner, last if final else tee, final)

    visit(tree, "", "", True)
    return "\n".join(lines) + "\n"


def _quote(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n") + '"'


def as_dot(tree: ShownNode, title: str = "tree") -> str:
    """The tree as a graphviz digraph, top to bottom, one style per kind of node."""
    lines = [f"digraph {_quote(title)} {{", "  rankdir=TB;", '  node [fontname="Helvetica", fontsize=10];']
    counter = iter(range(1 << 30))

    def visit(node: ShownNode) -> str:
        me = f"n{next(counter)}"
        label = "\n".join([node.label, *node.detail.split()])  # one port a line
        lines.append(f"  {me} [label={_quote(label)}, {_DOT_STYLE[node.kind]}];")
        for child in node.children:
            lines.append(f"  {me} -> {visit(child)};")
        return me

    visit(tree)
    lines.append("}")
    return "\n".join(lines) + "\n"


def render(path: str | Path, fmt: str) -> bytes:
    """The drawing of the tree file ``path`` in ``fmt`` (one of FORMATS), as bytes to write.
    RuntimeError when graphviz is needed and missing or fails."""
    tree = load_definition(path)
    if fmt in ("ascii", "unicode"):
        return as_text(tree, fmt).encode()
    dot = as_dot(tree, Path(path).stem)
    if fmt == "dot":
        return dot.encode()
    exe = shutil.which("dot")
    if exe is None:
        raise RuntimeError("graphviz's dot is not installed (bash scripts/system-packages.sh installs it)")
    done = subprocess.run([exe, f"-T{fmt}"], input=dot.encode(), capture_output=True, timeout=60)
    if done.returncode != 0:
        raise RuntimeError(f"dot -T{fmt} failed: {done.stderr.decode(errors='replace').strip()[:200]}")
    return done.stdout
