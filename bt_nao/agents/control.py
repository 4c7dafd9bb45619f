"""The control agent: holds the global map, gives the start order, talks with the user.

It is a team member like the robots, minus a body: it hears every map update and sync tile on the
bus and merges them into its global map (the run's result), tracks each robot's pose, lifecycle
state and tree status, and answers the user's chat. ``bt-nao sim`` gives the start order through it
once every robot is up; a user can give it in the chat (``start``). Once the run is started, a
robot still heard in its Initial state (the order was lost, or the robot restarted) is sent the
order again, to it alone, at most every ``ControlConfig.start_repeat`` seconds.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable
from dataclasses import dataclass, field

from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.sync import MapSync, subscribe_updates
from bt_nao.map import TiledMap
from bt_nao.msgs.bt_nao_msgs import chat_t, control_t, robot_pose_t, tree_status_t

log = logging.getLogger(__name__)


@dataclass
class RobotView:
    """What the control agent knows of one robot, from what it heard."""

    name: str
    last_heard: float = 0.0
    state: str = ""
    pose: tuple[float, float, float] | None = None
    tree_ticks: int = 0
    tree: tree_status_t | None = None


@dataclass
class ControlConfig:
    name: str = "control"
    sync_period: float = 1.0  # simulated seconds between digest broadcasts
    auto_start: bool = True  # give the start order once every robot of the team is up
    start_repeat: float = 1.0  # seconds between repeats of the order to a robot still in Initial


@dataclass
class ControlAgent:
    """The control agent. ``tick(now)`` handles the bus, syncs the map and starts the run."""

    link: Link
    team: list[str]
    config: ControlConfig = field(default_factory=ControlConfig)
    on_chat: Callable[[str, str], None] | None = None  # (sender, text) for a dashboard or terminal

    def __post_init__(self) -> None:
        self.map = TiledMap()
        self.robots: dict[str, RobotView] = {name: RobotView(name) for name in self.team}
        self.started = False
        self.chat_log: list[tuple[str, str, str]] = []  # (sender, recipient, text)
        self.sync = MapSync(self.link, self.map, period=self.config.sync_period)
        subscribe_updates(self.link, self.map)
        self.link.subscribe(channels.POSE_PATTERN, robot_pose_t, self._on_pose)
        self.link.subscribe(channels.TREE_PATTERN, tree_status_t, self._on_tree)
        self.link.subscribe(re.escape(channels.CHAT), chat_t, self._on_chat)
        self._now = 0.0
        self._repeated: dict[str, float] = {}  # robot -> when the start order was last repeated to it

    # -- bus handlers -------------------------------------------------------------------------
    def _view(self, name: str) -> RobotView:
        if name not in self.robots:  # a robot we were not told of joined: welcome it
            self.robots[name] = RobotView(name)
        return self.robots[name]

    def _on_pose(self, _channel: str, msg: robot_pose_t) -> None:
        view = self._view(msg.sender)
        view.last_heard = self._now
        view.state = msg.state
        if msg.map_valid:
            view.pose = (msg.map_pose.x, msg.map_pose.y, msg.map_pose.theta)

    def _on_tree(self, _channel: str, msg: tree_status_t) -> None:
        view = self._view(msg.sender)
        view.tree = msg
        view.tree_ticks = msg.tick_count

    def _on_chat(self, _channel: str, msg: chat_t) -> None:
        if msg.sender == self.config.name:
            return
        self.chat_log.append((msg.sender, msg.recipient, msg.text))
        if self.on_chat:
            self.on_chat(msg.sender, msg.text)
        if msg.recipient in ("all", self.config.name):
            reply = self.answer(msg.text)
            if reply:
                self.say(reply, recipient=msg.sender)

    # -- actions ------------------------------------------------------------------------------
    def say(self, text: str, recipient: str = "all") -> None:
        msg = chat_t()
        msg.recipient = recipient
        msg.text = text
        self.link.send(channels.CHAT, msg)
        self.chat_log.append((self.config.name, recipient, text))

    def _repeat_start(self) -> None:
        """The start order again to each robot still in Initial (see the module docstring)."""
        for view in self.robots.values():
            if view.state == "Initial" and self._now - self._repeated.get(view.name, -1e9) >= self.config.start_repeat:
                self._repeated[view.name] = self._now
                msg = control_t()
                msg.command, msg.recipient = "start", view.name
                self.link.send(channels.CONTROL, msg)

    def give_start(self) -> None:
        """Send the start order to every robot (idempotent for the robots: they start once)."""
        msg = control_t()
        msg.command = "start"
        msg.recipient = "all"
        self.link.send(channels.CONTROL, msg)
        self.started = True
        log.info("start order given to %s", ", ".join(sorted(self.robots)))

    def answer(self, text: str) -> str:
        """The control agent's reply to a user's chat line ('' when it says nothing)."""
        words = text.strip().lower().split()
        if not words:
            return ""
        if words[0] == "start":
            self.give_start()
            return "start order given"
        if words[0] in ("status", "state"):
            return "; ".join(f"{v.name}: {v.state or 'silent'}" for v in self.robots.values())
        if words[0] == "help":
            return "commands: start, status, help"
        return f"unknown command {words[0]!r}; try help"

    def robots_up(self) -> bool:
        """True once every robot of the team has been heard."""
        return all(v.state for v in self.robots.values())

    def tick(self, now: float) -> None:
        """Handle the bus, exchange map digests, and give the start order when everyone is up."""
        self._now = now
        self.link.handle(0.0)
        self.sync.poll(now)
        if self.config.auto_start and not self.started and self.robots_up():
            self.give_start()
        elif self.started:
            self._repeat_start()
