"""Every leaf type a tree may use, by its XML tag (the class name): the one leaf registry, from
which the loader's node registries are derived (``bound``)."""

from __future__ import annotations

import functools

from bt_nao.behaviours import frame, lifecycle, mapping, motion, negotiation, planning, sensing
from bt_nao.behaviours.base import Leaf

_MODULES = (lifecycle, negotiation, frame, motion, sensing, mapping, planning)


def leaf_types() -> dict[str, type[Leaf]]:
    """``{tag: class}`` of every concrete leaf, in module order then definition order."""
    out: dict[str, type[Leaf]] = {}
    for module in _MODULES:
        for value in vars(module).values():
            if (isinstance(value, type) and issubclass(value, Leaf) and value.__module__ == module.__name__
                    and "INPUT_PORTS" in _class_attrs(value) and not value.__name__.startswith("_")):
                out[value.__name__] = value
    return out


def _class_attrs(cls: type) -> set[str]:
    names: set[str] = set()
    for klass in cls.__mro__:
        if klass is Leaf:
            break
        names.update(vars(klass))
    return names


LEAVES: dict[str, type[Leaf]] = leaf_types()


def bound(ctx) -> dict[str, functools.partial]:
    """The node registry py_trees' parser builds a tree with: every leaf of ``LEAVES`` bound to
    the robot context ``ctx`` (None: a tree built only to be checked)."""
    return {tag: functools.partial(cls, ctx=ctx) for tag, cls in LEAVES.items()}
