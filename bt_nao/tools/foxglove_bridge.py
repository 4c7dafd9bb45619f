"""``--foxglove HOST:PORT``: a control agent served over Foxglove's WebSocket protocol.

The ``foxglove-sdk`` package (0.30: subprotocol ``foxglove.sdk.v1``) runs the server; the topics
are ``foxglove_channels``'. Foxglove and Lichtblick connect to ``ws://HOST:PORT``
(docs/dashboard.md). Clients may publish chat commands (capability ``clientPublish``): a JSON
message ``{"text": "status"}`` (or ``{"data": "status"}``, a ``std_msgs/String``) on any channel
they advertise becomes a user's chat line to the control agent, sent on the bus by
``ControlSource.send_chat`` from the agent's thread in ``update()``.
"""

from __future__ import annotations

import json
import logging
import queue
import time

import foxglove
from foxglove.websocket import Capability, ServerListener

from bt_nao.agents.control import ControlAgent
from bt_nao.errors import InputError
from bt_nao.tools.foxglove_channels import FoxglovePublisher
from bt_nao.tools.web.source import ControlSource

log = logging.getLogger(__name__)

SUBPROTOCOL = "foxglove.sdk.v1"
MAX_COMMAND = 500  # characters of one chat command


def command_text(data: bytes) -> str | None:
    """The chat line carried by a client's message, or None (logged) when there is none."""
    try:
        body = json.loads(data)
    except (ValueError, UnicodeError):
        log.warning("foxglove client message is not JSON: %r", data[:80])
        return None
    text = body.get("text", body.get("data")) if isinstance(body, dict) else None
    if not isinstance(text, str) or not text.strip() or len(text) > MAX_COMMAND:
        log.warning("foxglove client message without a text field of 1 to %d characters: %r", MAX_COMMAND, data[:80])
        return None
    return text.strip()


class _Listener(ServerListener):
    """The server's callbacks (its own threads): queue what the agent's thread must do."""

    def __init__(self, commands: queue.Queue[str]) -> None:
        self.commands = commands
        self.resend = False  # a client subscribed: send the latest map and trees at once

    def on_subscribe(self, client, channel) -> None:
        self.resend = True

    def on_message_data(self, client, client_channel_id: int, data: bytes) -> None:
        text = command_text(data)
        if text is not None:
            self.commands.put(text)


class FoxgloveHandle:
    """A running bridge: ``update()`` from the agent's thread, ``close()`` at the end."""

    def __init__(self, source: ControlSource, host: str, port: int, period: float = 0.05,
                 map_period: float = 1.0) -> None:
        self.source = source
        self.context = foxglove.Context()
        self.publisher = FoxglovePublisher(self.context, map_period=map_period)
        self.commands: queue.Queue[str] = queue.Queue()
        self.listener = _Listener(self.commands)
        self.period = period
        self.finished = False
        self._last = -float("inf")
        try:
            self.server = foxglove.start_server(
                name="bt_nao", host=host, port=port, context=self.context, server_listener=self.listener,
                capabilities=[Capability.ClientPublish], supported_encodings=["json"])
        except Exception as exc:  # the SDK raises its own error type for a bad or busy address
            raise InputError(f"--foxglove {host}:{port}: cannot listen there: {exc}") from None
        self.host, self.port = host, self.server.port
        self.url = f"ws://{host}:{self.port}"
        self.update(force=True)

    def update(self, force: bool = False) -> None:
        """Send the queued chat commands, then log what changed (at most every ``period`` s)."""
        while not self.finished:
            try:
                self.source.send_chat(self.commands.get_nowait())
            except queue.Empty:
                break
        if self.listener.resend:
            self.listener.resend = False
            self.publisher.resend_latest()
            force = True
        wall = time.monotonic()
        if not force and wall - self._last < self.period:
            return
        self._last = wall
        self.publisher.publish(self.source, now=wall, force=force)

    def rebind(self, agent: ControlAgent) -> None:
        """Serve another agent from now on (a replay seeked backwards)."""
        self.source.close()
        self.source = ControlSource(agent)
        self.publisher.restart()
        self.update(force=True)

    def finish(self) -> None:
        self.update(force=True)
        self.finished = True

    def close(self) -> None:
        self.source.close()
        self.server.stop()


def serve_foxglove(agent: ControlAgent, host: str = "127.0.0.1", port: int = 0,
                   playback: object | None = None) -> FoxgloveHandle:
    """Serve ``agent`` to Foxglove clients on ``host:port`` (0: any free port); call
    ``handle.update()`` after each agent tick and ``handle.close()`` at the end. (Playback
    commands from Foxglove are not taken: a replay is paused and seeked on the dashboard.)"""
    del playback
    return FoxgloveHandle(ControlSource(agent), host, port)
