"""The control agent: holds the global map, gives the start order, talks with the user.

It is a team member like the robots, minus a body: it hears every map update and sync tile on the
bus and merges them into its global map (the run's result), tracks each robot's pose, lifecycle
state, battery, stopped flag and tree status (``roster``), marks a robot lost when it falls silent
and answers the user's chat (``chat``: the command table). ``bt-nao sim`` gives the start order
through it once every robot is up; a user gives it in the chat (``start``).

Nothing here assumes the robots share its process: everything it knows comes from the bus, so
the same agent runs inside ``bt-nao sim`` and as ``bt-nao control`` beside ``bt-nao run`` robots.
``tick(now)`` takes the clock (simulated or wall seconds); ``command(text)`` is the user's chat
line typed into this agent (terminal, dashboard), a ``chat_t`` addressed to it the same from the bus.
"""

from __future__ import annotations

import logging
import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from bt_nao.agents.chat import CONTROL_COMMANDS, chat_reply, help_text, match_command, understands
from bt_nao.agents.roster import RobotView, Roster
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.sync import MapSync, subscribe_updates
from bt_nao.comms.tree_status import TreeStatusListener
from bt_nao.map import Cell, TiledMap, save_outputs
from bt_nao.map.cells import RESOLUTION
from bt_nao.msgs.bt_nao_msgs import chat_t, control_t, robot_pose_t, tree_status_t

log = logging.getLogger(__name__)

__all__ = ["ControlAgent", "ControlConfig", "Reply", "RobotView"]


@dataclass
class ControlConfig:
    name: str = "control"
    sync_period: float = 1.0  # seconds between digest broadcasts
    auto_start: bool = True  # give the start order once every robot of the team is up
    lost_timeout: float = 3.0  # seconds of silence after which a robot is marked lost
    start_resend: float = 1.0  # seconds before the start order goes again to a robot that has not acknowledged it


@dataclass(frozen=True)
class Reply:
    """The control agent's answer to one command; an order also names the robots whose
    acknowledgement (a chat answer with ``reply_to`` = ``order_seq``) is expected."""

    text: str
    order_seq: int = 0
    awaiting: frozenset[str] = frozenset()


@dataclass
class ControlAgent:
    """The control agent (see the module docstring)."""

    link: Link
    team: list[str]
    config: ControlConfig = field(default_factory=ControlConfig)
    on_chat: Callable[[str, str], None] | None = None  # (sender, text): a line heard or announced

    def __post_init__(self) -> None:
        self.map = TiledMap()
        self.roster = Roster(list(self.team), self.config.lost_timeout)
        self.started = False
        self.chat_log: list[tuple[str, str, str]] = []  # (sender, recipient, text)
        self.acks: dict[int, dict[str, str]] = {}  # order seq -> robot -> its answer
        self.sync = MapSync(self.link, self.map, period=self.config.sync_period, anchors=self.robot_position)
        self._now = 0.0
        self._start_orders: set[int] = set()  # seqs of the start orders sent
        self._start_pending: dict[str, float] = {}  # robot -> when the start order last went to it, until it answers
        subscribe_updates(self.link, self.map, anchors=self.robot_position)
        self.link.subscribe(channels.POSE_PATTERN, robot_pose_t, self._on_pose)
        self.trees = TreeStatusListener(self.link, self._on_tree, on_message=self._on_tree_message)
        self.link.subscribe(re.escape(channels.CHAT), chat_t, self._on_chat)
        self._handlers: dict[str, Callable[[list[str]], Reply]] = {
            "start": lambda args: self._order("start", args),
            "stop": lambda args: self._order("stop", args),
            "resume": lambda args: self._order("resume", args),
            "status": lambda args: Reply(self.status_text()),
            "robots": lambda args: Reply(self.robots_text()),
            "map save": self._map_save,
            "help": lambda args: Reply(help_text()),
        }
        missing = {c.name for c in CONTROL_COMMANDS} ^ set(self._handlers)
        if missing:  # the table is the one list of commands: every entry needs its handler, and no more
            raise RuntimeError(f"control agent: commands without a handler or not in the table: {sorted(missing)}")

    @property
    def name(self) -> str:
        return self.config.name

    @property
    def robots(self) -> dict[str, RobotView]:
        return self.roster.robots

    def robot_position(self, name: str) -> list[tuple[float, float]]:
        """Where robot ``name`` last said it stands (map frame), if it did."""
        view = self.roster.robots.get(name)
        return [] if view is None or view.pose is None else [view.pose[:2]]

    # -- bus handlers -------------------------------------------------------------------------
    def _on_pose(self, _channel: str, msg: robot_pose_t) -> None:
        view = self.roster.view(msg.sender)
        before = view.state if view.heard else None
        self.roster.on_pose(msg, self._now)
        # a robot that joined after the start order, or is back in Initial (its process restarted)
        if self.started and msg.state == "Initial" and before != "Initial":
            self._start_pending.setdefault(msg.sender, -math.inf)

    def _on_tree_message(self, msg: tree_status_t) -> None:
        self.roster.heard(msg.sender, self._now)

    def _on_tree(self, tree: tree_status_t) -> None:
        view = self.roster.view(tree.sender)
        view.tree, view.tree_ticks = tree, tree.tick_count

    def _on_chat(self, _channel: str, msg: chat_t) -> None:
        if msg.sender in self.robots:
            self.roster.heard(msg.sender, self._now)
        self.chat_log.append((msg.sender, msg.recipient, msg.text))
        if msg.reply_to and msg.recipient == self.name:
            self.acks.setdefault(msg.reply_to, {})[msg.sender] = msg.text
            if msg.reply_to in self._start_orders:
                self._start_pending.pop(msg.sender, None)
        if self.on_chat:
            self.on_chat(msg.sender, msg.text)
        reply = chat_reply(msg, self.name, lambda text: self._execute(text).text, understands)
        if reply is not None:
            self.link.send(channels.CHAT, reply)
            self.chat_log.append((self.name, reply.recipient, reply.text))

    # -- the user's commands --------------------------------------------------------------------
    def command(self, text: str, sender: str = "user") -> Reply:
        """Carry out one chat line typed into this agent by ``sender`` (terminal, dashboard):
        the line and its answer go into ``chat_log`` like a line heard on the bus."""
        self.chat_log.append((sender, self.name, text))
        reply = self._execute(text)
        if reply.text:
            self.chat_log.append((self.name, sender, reply.text))
        return reply

    def _execute(self, text: str) -> Reply:
        """Carry out one chat line (``bt_nao.agents.chat.CONTROL_COMMANDS``) and answer it; an
        unknown or malformed line gets an answer saying what to type."""
        command, args, why = match_command(text)
        if command is None:
            return Reply(why)
        try:
            return self._handlers[command.name](args)
        except Exception as exc:  # a command must never take the agent down: answer instead
            log.exception("command %r failed", text)
            return Reply(f"{command.name} failed: {type(exc).__name__}: {exc}")

    def answer(self, text: str) -> str:
        """The answer text to a chat line ('' for a blank one), nothing logged."""
        return self._execute(text).text

    def _order(self, order: str, args: list[str]) -> Reply:
        recipient = args[0] if args else "all"
        if recipient != "all" and recipient not in self.robots:
            return Reply(f"no robot {recipient!r}; robots: {', '.join(sorted(self.robots)) or 'none heard yet'}")
        seq = self.send_order(order, recipient)
        targets = self.roster.reachable(None if recipient == "all" else [recipient])
        return Reply(f"{order} order sent to {recipient}", order_seq=seq, awaiting=frozenset(targets))

    def _map_save(self, args: list[str]) -> Reply:
        try:
            paths = save_outputs(self.map, args[0])
        except OSError as exc:
            return Reply(f"map save {args[0]}: cannot write: {exc.strerror or exc}")
        return Reply("wrote " + ", ".join(str(p) for p in paths))

    def status_text(self) -> str:
        """One line per robot (state, pose, battery, lost); the map's size and the start order."""
        if not self.robots:
            return "no robot heard yet"
        lines = [view.describe(self._now) for _, view in sorted(self.robots.items())]
        counts = self.map.counts()
        lines.append(f"map: {(counts[Cell.O] + counts[Cell.XO]) * RESOLUTION ** 2:.1f} m2 explored")
        waiting = [name for name, view in sorted(self.robots.items()) if view.state == "Initial"]
        if waiting:
            lines.append(f"waiting for the start order: {', '.join(waiting)}")
        return "\n".join(lines)

    def robots_text(self) -> str:
        names = sorted(self.robots)
        if not names:
            return "no robot heard yet"
        lost = [n for n in names if self.robots[n].lost]
        silent = [n for n in names if not self.robots[n].heard]
        extra = (f"; lost: {', '.join(lost)}" if lost else "") + (f"; not heard yet: {', '.join(silent)}" if silent else "")
        return f"{len(names)} robots: {', '.join(names)}{extra}"

    # -- actions ------------------------------------------------------------------------------
    def say(self, text: str, recipient: str = "all", reply_to: int = 0) -> None:
        msg = chat_t()
        msg.recipient, msg.text, msg.reply_to = recipient, text, reply_to
        self.link.send(channels.CHAT, msg)
        self.chat_log.append((self.name, recipient, text))

    def send_order(self, command: str, recipient: str = "all", argument: str = "") -> int:
        """Send a ``control_t`` order; returns its seq (the robots' answers carry it)."""
        msg = control_t()
        msg.command, msg.recipient, msg.argument = command, recipient, argument
        self.link.send(channels.CONTROL, msg)
        if command == "start":
            self.started = True
            self._start_orders.add(msg.seq)
            for name in self.robots if recipient == "all" else [recipient]:
                self._start_pending[name] = self._now
        log.info("%s order sent to %s", command, recipient)
        return msg.seq

    def give_start(self) -> None:
        """Send the start order to every robot (idempotent for the robots: they start once)."""
        self.send_order("start")

    def robots_up(self) -> bool:
        """True once every robot of the team has been heard."""
        return all(v.state for v in self.robots.values())

    def tick(self, now: float) -> None:
        """Handle the bus, exchange map digests, mark robots lost or back, and give the start
        order when everyone is up (with ``auto_start``)."""
        self._now = now
        self.link.handle(0.0)
        self.sync.poll(now)
        lost, back = self.roster.check(now)
        for name in lost:
            self._announce(f"{name} lost: nothing heard for {self.config.lost_timeout:g} s")
        for name in back:
            self._announce(f"{name} is back")
        if self.config.auto_start and not self.started and self.robots_up():
            self.give_start()
        self._resend_start(now)

    def _resend_start(self, now: float) -> None:
        """The start order again, to each robot that has not acknowledged it after
        ``start_resend`` s (it may have been lost) or that joined after it, while it waits in
        its initial state and is not stopped."""
        for name, sent in list(self._start_pending.items()):
            view = self.robots.get(name)
            if view is None or (view.heard and view.state != "Initial") or view.stopped:
                self._start_pending.pop(name, None)
            elif view.heard and not view.lost and now - sent >= self.config.start_resend:
                self.send_order("start", name)

    def _announce(self, text: str) -> None:
        log.info(text)
        self.say(text)
        if self.on_chat:
            self.on_chat(self.name, text)

