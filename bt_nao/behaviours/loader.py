"""Loading the lifecycle trees: validate the BT.CPP v4 XML, then build it with py_trees' parser.

py_trees' ``behaviour_tree_xml`` parser builds the tree but reports mistakes as tracebacks from
deep inside (KeyError, AssertionError, a TypeError at the first tick). So every file is checked
first, completely, and a mistake is an ``InputError`` naming the file, the tree, the node and the
port: unknown node types, attributes that are no port, missing required input ports, constants
a port's type cannot take, a blackboard key used with two different types, decorators without
exactly one child, missing or recursive SubTree references.

Nodes without a ``name`` are named after their tag (numbered among siblings when repeated), so a
status snapshot never shows the parser's uuid suffixes.

Each robot's tree lives in its own blackboard namespace (py_trees' blackboard is global to the
process, and the simulation runs every robot in one process).
"""

from __future__ import annotations

import inspect
import itertools
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import py_trees
from py_trees.parsers import behaviour_tree_xml as btx
from py_trees.ports_utils import convert_str_to_type

import trees
from bt_nao.behaviours.base import Leaf
from bt_nao.behaviours.registry import LEAVES, bound
from bt_nao.errors import InputError

COMPOSITES = {"sequence", "fallback", "selector", "parallel"}
COMPOSITE_ATTRS = {"sequence": {"memory"}, "fallback": {"memory"}, "selector": {"memory"}, "parallel": {"policy"}}
PARALLEL_POLICIES = {"success_on_all", "success_on_one", "success_on_selected"}
KEY = re.compile(r"^\{([A-Za-z_][A-Za-z0-9_]*)\}$")
SCALARS = (bool, int, float, str)
_namespaces = itertools.count(1)


def default_tree_path() -> Path:
    """The lifecycle trees shipped with the package (``trees/explore.xml``)."""
    return Path(trees.__file__).parent / "explore.xml"


@dataclass(frozen=True)
class _Where:
    path: str
    tree: str

    def error(self, elem: ET.Element | None, problem: str) -> InputError:
        node = f", node <{elem.tag} name='{elem.get('name', '')}'>" if elem is not None else ""
        return InputError(f"{self.path}: tree '{self.tree}'{node}: {problem}")


def _decorator_params(cls: type) -> dict[str, inspect.Parameter]:
    params = inspect.signature(cls.__init__).parameters
    return {k: p for k, p in params.items() if k not in ("self", "name", "child")}


def _type_name(tp: object) -> str:
    return getattr(tp, "__name__", str(tp))


class Validator:
    """Checks a parsed XML document (see the module docstring); ``check()`` returns the root."""

    def __init__(self, root: ET.Element, path: str, leaves: dict[str, type[Leaf]] | None = None) -> None:
        self.root, self.path = root, path
        self.leaves = LEAVES if leaves is None else leaves
        self.trees: dict[str, ET.Element] = {}
        self._key_types: dict[str, dict[str, tuple[object, str]]] = {}
        self._visiting: list[str] = []

    def check(self) -> ET.Element:
        where = _Where(self.path, "<root>")
        if self.root.tag != "root":
            raise where.error(None, f"the document element must be <root>, not <{self.root.tag}>")
        fmt = self.root.get("BTCPP_format")
        if fmt != "4":
            raise where.error(None, f"BTCPP_format must be \"4\", got {fmt!r}")
        for bt in self.root.findall("BehaviorTree"):
            tree_id = bt.get("ID")
            if not tree_id:
                raise where.error(bt, "a <BehaviorTree> needs an ID")
            if tree_id in self.trees:
                raise where.error(bt, f"BehaviorTree ID '{tree_id}' is defined twice")
            self.trees[tree_id] = bt
        for child in self.root:
            if child.tag not in ("BehaviorTree", "TreeNodesModel"):
                raise where.error(child, "only <BehaviorTree> and <TreeNodesModel> may appear under <root>")
        main = self.root.get("main_tree_to_execute")
        if not main:
            raise where.error(None, "main_tree_to_execute is missing")
        if main not in self.trees:
            raise where.error(None, f"main_tree_to_execute '{main}' is not a BehaviorTree ID here")
        for tree_id in self.trees:
            self._tree_keys(tree_id)
        return self.root

    # -- one BehaviorTree: its structure and the type of every key it uses --------------------
    def _tree_keys(self, tree_id: str) -> dict[str, tuple[object, str]]:
        if tree_id in self._key_types:
            return self._key_types[tree_id]
        where = _Where(self.path, tree_id)
        if tree_id in self._visiting:
            cycle = " -> ".join([*self._visiting[self._visiting.index(tree_id):], tree_id])
            raise where.error(None, f"SubTree recursion: {cycle}")
        self._visiting.append(tree_id)
        bt = self.trees[tree_id]
        children = list(bt)
        if len(children) != 1:
            raise where.error(bt, f"a BehaviorTree must have exactly one root node, found {len(children)}")
        keys: dict[str, tuple[object, str]] = {}
        self._name_children(bt)
        self._node(children[0], where, keys)
        self._visiting.pop()
        self._key_types[tree_id] = keys
        return keys

    @staticmethod
    def _name_children(parent: ET.Element) -> None:
        """Give every unnamed child a name from its tag (or SubTree ID), unique among siblings."""
        counts: dict[str, int] = {}
        for child in parent:
            base = child.get("name") or (child.get("ID") if child.tag == "SubTree" else None) or child.tag
            counts[base] = counts.get(base, 0) + 1
        seen: dict[str, int] = {}
        for child in parent:
            if child.get("name"):
                continue
            base = (child.get("ID") if child.tag == "SubTree" else None) or child.tag
            seen[base] = seen.get(base, 0) + 1
            child.set("name", base if counts[base] == 1 else f"{base}_{seen[base]}")

    def _use_key(self, keys: dict, key: str, tp: object, where: _Where, elem: ET.Element, port: str) -> None:
        if tp is None:
            return
        old = keys.get(key)
        if old is not None and old[0] is not tp:
            raise where.error(elem, f"port '{port}' uses {{{key}}} as {_type_name(tp)}, but {old[1]} uses it as "
                              f"{_type_name(old[0])}")
        keys.setdefault(key, (tp, f"{elem.tag} '{elem.get('name')}' port"))

    def _node(self, elem: ET.Element, where: _Where, keys: dict) -> None:
        tag = elem.tag
        low = tag.lower()
        self._name_children(elem)
        if tag in self.leaves:
            self._leaf(elem, self.leaves[tag], where, keys)
        elif tag == "SubTree":
            self._subtree(elem, where, keys)
        elif low in COMPOSITES:
            if len(elem) == 0:
                raise where.error(elem, f"<{tag}> needs at least one child")
            for attr, value in elem.attrib.items():
                if attr == "name":
                    continue
                if attr not in COMPOSITE_ATTRS[low]:
                    raise where.error(elem, f"unknown attribute '{attr}' (allowed: {sorted(COMPOSITE_ATTRS[low])})")
                if attr == "memory" and value.lower() not in ("true", "false"):
                    raise where.error(elem, f"memory must be true or false, got {value!r}")
                if attr == "policy" and value not in PARALLEL_POLICIES:
                    raise where.error(elem, f"policy must be one of {sorted(PARALLEL_POLICIES)}, got {value!r}")
            for child in elem:
                self._node(child, where, keys)
        elif low in btx.DECORATOR_NODES:
            self._decorator(elem, btx.DECORATOR_NODES[low], where)
            self._node(elem[0], where, keys)
        else:
            raise where.error(elem, f"unknown node type '{tag}' (not a leaf, composite, decorator or SubTree)")

    def _leaf(self, elem: ET.Element, cls: type[Leaf], where: _Where, keys: dict) -> None:
        if len(elem):
            raise where.error(elem, "a leaf has no children")
        inputs, outputs = cls.input_ports(), cls.output_ports()
        for attr, value in elem.attrib.items():
            if attr == "name":
                continue
            if attr not in inputs and attr not in outputs:
                known = ", ".join(sorted([*inputs, *outputs])) or "none"
                raise where.error(elem, f"'{attr}' is not a port of {elem.tag} (ports: {known})")
            info = inputs.get(attr) or outputs[attr]
            match = KEY.match(value)
            if match:
                self._use_key(keys, match.group(1), info.data_type, where, elem, attr)
                continue
            if "{" in value or "}" in value:
                raise where.error(elem, f"port '{attr}': malformed key reference {value!r} (use {{name}})")
            if attr in outputs:
                raise where.error(elem, f"output port '{attr}' needs a {{key}}, not the constant {value!r}")
            if info.data_type not in SCALARS:
                raise where.error(elem, f"port '{attr}' ({_type_name(info.data_type)}) cannot take the constant "
                                  f"{value!r}; wire it to a {{key}}")
            try:
                ok, _ = convert_str_to_type(value, info.data_type)
            except (ValueError, TypeError):
                ok = False
            if not ok:
                raise where.error(elem, f"port '{attr}': {value!r} is not a {_type_name(info.data_type)}")
        for port_name, info in inputs.items():
            if info.required and not info.has_default and port_name not in elem.attrib:
                raise where.error(elem, f"required input port '{port_name}' ({_type_name(info.data_type)}) is missing")

    def _decorator(self, elem: ET.Element, cls: type, where: _Where) -> None:
        if len(elem) != 1:
            raise where.error(elem, f"decorator <{elem.tag}> must have exactly one child, found {len(elem)}")
        params = _decorator_params(cls)
        for attr, value in elem.attrib.items():
            if attr == "name":
                continue
            if attr not in params:
                raise where.error(elem, f"unknown attribute '{attr}' (allowed: {sorted(params) or 'none'})")
            tp = params[attr].annotation
            if tp in (int, float):
                try:
                    tp(value)
                except ValueError:
                    raise where.error(elem, f"'{attr}' must be {_type_name(tp)}, got {value!r}") from None
        for name, param in params.items():
            if param.default is inspect.Parameter.empty and name not in elem.attrib:
                raise where.error(elem, f"required attribute '{name}' is missing")

    def _subtree(self, elem: ET.Element, where: _Where, keys: dict) -> None:
        sub_id = elem.get("ID")
        if not sub_id:
            raise where.error(elem, "a SubTree needs an ID")
        if sub_id not in self.trees:
            raise where.error(elem, f"SubTree ID '{sub_id}' is not defined in this file")
        if len(elem):
            raise where.error(elem, "a SubTree has no children")
        inner = self._tree_keys(sub_id)
        for attr, value in elem.attrib.items():
            if attr in ("ID", "name"):
                continue
            match = KEY.match(value)
            if match is None:
                if "{" in value or "}" in value:
                    raise where.error(elem, f"port '{attr}': malformed key reference {value!r}")
                continue
            if attr not in inner:
                raise where.error(elem, f"SubTree '{sub_id}' has no port '{attr}' (it uses: "
                                  f"{', '.join(sorted(inner)) or 'none'})")
            self._use_key(keys, match.group(1), inner[attr][0], where, elem, attr)


def read_xml(path: str | Path) -> ET.Element:
    """The validated, auto-named document element of the tree file ``path``."""
    p = Path(path)
    try:
        text = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{p}: cannot read: {exc.strerror or exc}") from exc
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        line, col = exc.position
        raise InputError(f"{p}: line {line}, column {col}: malformed XML: {exc}") from None
    except (LookupError, ValueError) as exc:  # e.g. an XML declaration naming an unknown encoding
        raise InputError(f"{p}: line 1: cannot read the XML: {exc}") from None
    return Validator(root, str(p)).check()


def build_tree(root: ET.Element, registry: dict, namespace: str, path: str = "<tree>",
               main_tree: str | None = None) -> py_trees.behaviour.Behaviour:
    """Build the main tree (or ``main_tree``) of a validated document with py_trees' parser,
    its blackboard keys under ``namespace`` (kept on the root as ``bb_namespace``); InputError
    (naming ``path``) for anything the parser still refuses."""
    main_id = main_tree or root.get("main_tree_to_execute")
    if main_id not in {bt.get("ID") for bt in root.findall("BehaviorTree")}:
        raise InputError(f"{path}: no BehaviorTree with ID '{main_id}'")
    try:
        bt_index = btx.build_bt_index(root)
        main = bt_index[main_id]
        remapping = btx.build_subtree_remapping(main, bt_index, {}, namespace)
        tree = btx.build_tree_from_xml(main, remapping_table=remapping, node_registry=registry,
                                       bt_index=bt_index, subtree_namespace=namespace, parent_names_str="")
    except InputError:
        raise
    except Exception as exc:  # the validator should have caught it; still never a traceback
        raise InputError(f"{path}: cannot build the tree: {type(exc).__name__}: {exc}") from exc
    names = [node.name for node in tree.iterate()]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise InputError(f"{path}: duplicate node names {duplicates}: give the parents distinct names")
    tree.bb_namespace = namespace
    return tree


def load_tree(ctx, path: str | Path | None = None, main_tree: str | None = None) -> py_trees.behaviour.Behaviour:
    """The lifecycle tree of the robot ``ctx`` (a RobotContext) from ``path`` (default: the
    shipped trees; ``main_tree``: one of its BehaviorTrees instead of the main one), every leaf
    bound to ``ctx``, in a blackboard namespace of its own (``tree.bb_namespace``)."""
    p = Path(path) if path is not None else default_tree_path()
    root = read_xml(p)
    registry = bound(ctx)
    safe = re.sub(r"[^A-Za-z0-9_]", "_", ctx.name)
    namespace = f"/{safe}_{next(_namespaces)}"
    return build_tree(root, registry, namespace, str(p), main_tree)


INITIAL_STATE = "Initial"  # the state of a robot before its tree enters any lifecycle subtree


def lifecycle_states(path: str | Path | None = None) -> tuple[str, ...]:
    """The lifecycle states of a tree file (default: the shipped one): ``INITIAL_STATE``, then the
    ID of every BehaviorTree but the main one, in file order (one BehaviorTree per state)."""
    root = read_xml(path if path is not None else default_tree_path())
    main = root.get("main_tree_to_execute")
    return (INITIAL_STATE, *(bt.get("ID") for bt in root.findall("BehaviorTree") if bt.get("ID") != main))


def check_file(path: str | Path) -> list[str]:
    """Validate ``path`` and return its BehaviorTree IDs (main tree first)."""
    root = read_xml(path)
    build_tree(root, bound(None), f"/check_{next(_namespaces)}", str(path))
    main = root.get("main_tree_to_execute")
    ids = [bt.get("ID") for bt in root.findall("BehaviorTree")]
    return [main] + [i for i in ids if i != main]
