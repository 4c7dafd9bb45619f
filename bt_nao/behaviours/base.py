"""The base class of every leaf: ports, the robot context, crash capture and a cheap tick.

A leaf subclasses :class:`Leaf`, declares ``INPUT_PORTS`` / ``OUTPUT_PORTS`` (py_trees ports,
wired with ``{key}`` remapping in the XML) and implements ``act()`` (and, for actions that take
time, ``start()`` and ``halt()``). The context (body, map, outbox, tuning, policy) is injected by
the loader with ``functools.partial(Leaf, ctx=ctx)``.

Crash capture: an exception raised by ``start``, ``act`` or ``halt`` does not escape the tick.
The leaf returns FAILURE, its feedback message says ``crashed: <exception>``, the context counts
it and the error is logged, so the tree (and the agent) keep going.

Tick cost: py_trees' ``Behaviour.tick()`` and ``stop()`` format a debug string on every call;
with a tree of ~100 nodes ticked at 10 Hz for several simulated robots that is a large part of a
tick, so leaves use the same logic without the string formatting.
"""

from __future__ import annotations

import logging
import math
import typing
from typing import Any

import py_trees
from py_trees.common import Status
from py_trees.ports import NoDataAvailable, PortInformation, PortsMixin

from bt_nao.behaviours.context import RobotContext

log = logging.getLogger(__name__)


def port(data_type: Any, description: str, default: Any = None, required: bool = True) -> PortInformation:
    """A port declaration (short form)."""
    return PortInformation(data_type=data_type, required=required, description=description, default_value=default)


class Leaf(PortsMixin, py_trees.behaviour.Behaviour):
    """A leaf with ports and a robot context; subclasses implement ``act``."""

    # Abstract here: concrete leaves assign INPUT_PORTS and OUTPUT_PORTS (and are registered).
    KIND: typing.ClassVar[str] = "Action"  # Groot2 category: "Action" or "Condition"

    def __init__(self, name: str, ctx: RobotContext, behaviour_class_name: str | None = None) -> None:
        super().__init__(name=name, behaviour_class_name=behaviour_class_name)
        self.ctx = ctx
        self.crash: str | None = None

    # -- to implement ------------------------------------------------------------------------
    def start(self) -> None:
        """Called when the leaf starts a new run (not RUNNING before this tick)."""

    def act(self) -> Status:
        """One tick's work; return SUCCESS, FAILURE or RUNNING. Never blocks."""
        raise NotImplementedError

    def halt(self) -> None:
        """Called when a RUNNING leaf is interrupted (new status INVALID): stop what it started."""

    # -- helpers -----------------------------------------------------------------------------
    def inp(self, name: str, default: Any = None) -> Any:
        """The value on input port ``name`` (``default`` when nothing was written there)."""
        try:
            return self.get_input(name, default)
        except NoDataAvailable:
            if default is not None:
                return default
            raise

    def out(self, name: str, value: Any) -> None:
        """Write ``value`` on output port ``name`` (ints are widened for float ports)."""
        if isinstance(value, int) and not isinstance(value, bool) and self.OUTPUT_PORTS[name].data_type is float:
            value = float(value)
        self._set_output(name, value)

    def fail(self, message: str) -> Status:
        self.feedback_message = message
        return Status.FAILURE

    # -- py_trees lifecycle ------------------------------------------------------------------
    def initialise(self) -> None:
        self.crash = None
        self.feedback_message = ""
        try:
            self.start()
        except Exception as exc:  # a crashing leaf must not take the agent down
            self._crashed("start", exc)

    def update(self) -> Status:
        if self.crash is not None:
            return Status.FAILURE
        try:
            status = self.act()
        except Exception as exc:  # a crashing leaf must not take the agent down
            self._crashed("act", exc)
            return Status.FAILURE
        if status not in (Status.SUCCESS, Status.FAILURE, Status.RUNNING):
            self._crashed("act", TypeError(f"returned {status!r}, not a Status"))
            return Status.FAILURE
        return status

    def terminate(self, new_status: Status) -> None:
        if new_status is Status.INVALID and self.status is Status.RUNNING:
            try:
                self.halt()
            except Exception as exc:  # a crashing leaf must not take the agent down
                self._crashed("halt", exc)

    def _crashed(self, where: str, exc: Exception) -> None:
        self.crash = f"crashed in {where}: {type(exc).__name__}: {exc}"
        self.feedback_message = self.crash
        crashes = getattr(self.ctx, "crashes", None)
        if crashes is not None:
            crashes.append((self.name, self.crash))
        # An error with the traceback the first time; the same leaf crashing again only at debug
        # level, so a leaf crashing on every tick cannot flood the log.
        first = not getattr(self, "_crash_logged", False)
        self._crash_logged = True
        log.log(logging.ERROR if first else logging.DEBUG, "%s: leaf %s %s", getattr(self.ctx, "name", "?"),
                self.name, self.crash, exc_info=exc if first else None)

    # The same logic as py_trees' Behaviour.tick/stop, without formatting a debug string.
    def tick(self) -> typing.Iterator[py_trees.behaviour.Behaviour]:
        if self.status != Status.RUNNING:
            self.initialise()
        new_status = self.update()
        if new_status != Status.RUNNING:
            self.stop(new_status)
        self.status = new_status
        yield self

    def stop(self, new_status: Status) -> None:
        self.terminate(new_status)
        self.status = new_status


class Condition(Leaf):
    """A question: SUCCESS for yes, FAILURE for no, never RUNNING."""

    KIND = "Condition"


def finite(value: float) -> bool:
    return isinstance(value, float | int) and math.isfinite(value)
