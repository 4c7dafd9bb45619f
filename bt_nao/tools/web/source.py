"""What the views read: a small read-only window on a control agent, and its chat port.

The dashboard and the Foxglove bridge never touch a ``ControlAgent``'s internals; they read a
``ControlSource`` from the thread that ticks the agent (so no lock is needed around the agent),
and hand the user's chat lines to ``send_chat``, which publishes them on the bus as a ``chat_t``
from the agent ``web`` to the control agent: the control agent hears and answers them exactly
as it answers a person on another host.
"""

from __future__ import annotations

import logging
import re
import time
from collections.abc import Callable
from dataclasses import dataclass

from bt_nao.agents.control import ControlAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.map.grid import TiledMap
from bt_nao.msgs.bt_nao_msgs import chat_t

log = logging.getLogger(__name__)

WEB_AGENT = "web"  # the sender name of chat lines typed in a view


@dataclass(frozen=True)
class RobotInfo:
    """One robot as the views show it."""

    name: str
    state: str
    pose: tuple[float, float, float] | None
    last_heard: float
    lost: bool
    battery: float | None  # 0 to 1, None where unknown
    stopped: bool
    tree: object | None  # the whole tree as the control agent last rebuilt it (a full tree_status_t)


class ControlSource:
    """Read-only view of ``agent`` for the dashboard and the bridge (see the module docstring).

    ``curve`` is an optional list of ``[time, coverage]`` pairs kept by the caller (``bt-nao
    sim`` scores coverage against ground truth); without it the views plot the explored area.
    """

    def __init__(self, agent: ControlAgent, curve: list[list[float]] | None = None) -> None:
        self.agent = agent
        self.curve = curve
        self._web = Link(agent.link.bus, WEB_AGENT, clock=agent.link.clock)
        self._map_arrivals: list[Callable[[], None]] = []
        self._raw = agent.link.bus.subscribe(f"{re.escape(channels.MAP)}|{re.escape(channels.SYNC_TILES)}",
                                             self._on_map_packet)

    @property
    def map(self) -> TiledMap:
        return self.agent.map

    @property
    def name(self) -> str:
        return self.agent.name

    def now(self) -> float:
        """The agent's clock (simulated seconds in ``bt-nao sim``)."""
        return float(self.agent.link.clock())

    def robots(self) -> list[RobotInfo]:
        return [RobotInfo(v.name, v.state, v.pose, v.last_heard, v.lost, v.battery, v.stopped, v.tree)
                for v in self.agent.robots.values()]

    def chat_log(self) -> list[tuple[str, str, str]]:
        """Every chat line the agent heard or said: (sender, recipient, text)."""
        return self.agent.chat_log

    def send_chat(self, text: str) -> None:
        """Publish a user's line to the control agent (call from the agent's thread)."""
        msg = chat_t()
        msg.recipient = self.agent.name
        msg.text = text
        self._web.send(channels.CHAT, msg)

    def on_map_arrival(self, callback: Callable[[], None]) -> None:
        """Call ``callback()`` whenever a map-carrying packet reaches the agent's bus."""
        self._map_arrivals.append(callback)

    def close(self) -> None:
        """Stop listening on the agent's bus (the agent itself goes on)."""
        try:
            self.agent.link.bus.unsubscribe(self._raw)
        except Exception:  # noqa: BLE001  the agent closed its bus first: nothing left to stop
            log.debug("subscription already gone", exc_info=True)

    def _on_map_packet(self, _channel: str, _data: bytes) -> None:
        for callback in self._map_arrivals:
            callback()


def wall_clock() -> float:
    """Wall time in seconds, the clock shared with the browser (``Date.now()``) on this host."""
    return time.time()
