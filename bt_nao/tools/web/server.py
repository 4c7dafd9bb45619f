"""The dashboard's HTTP server: one page, its script, and the server-sent event stream.

Routes (all on the address given, loopback by default):

- ``GET /``, ``/app.js``, ``/app.css``: the page (``static/``).
- ``GET /events``: server-sent events; first ``full`` (the whole state), then ``delta`` events
  as the hub makes them, ``full`` again if the page fell behind or a replay seeked. A page that
  reconnects (the browser's ``EventSource`` does so by itself) starts again with ``full``.
- ``GET /state``: the whole state as JSON; ``GET /stats``: bytes pushed, events, pages.
- ``POST /chat`` ``{"text": ...}``: a user's chat line for the control agent.
- ``POST /playback`` ``{"action": "pause"|"play"|"seek", "t": seconds}``: replay controls (404
  when the source is live).

A POST whose ``Origin`` is another site is refused (403). The server threads read only the hub; the user's lines and playback commands are queued and
carried out by ``DashboardHandle.update()`` on the thread that ticks the agent.
"""

from __future__ import annotations

import json
import logging
import queue
import threading
import time
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from importlib import resources
from typing import Protocol
from urllib.parse import urlsplit

from bt_nao.agents.control import ControlAgent
from bt_nao.errors import InputError
from bt_nao.tools.web.hub import DashboardHub, dumps
from bt_nao.tools.web.source import ControlSource

log = logging.getLogger(__name__)

MAX_CHAT = 500  # characters of one chat line
MAX_BODY = 4096  # bytes of a POST body
KEEPALIVE = 10.0  # seconds between SSE comments on an idle stream
STATIC = {"/": ("index.html", "text/html; charset=utf-8"), "/index.html": ("index.html", "text/html; charset=utf-8"),
          "/app.js": ("app.js", "text/javascript; charset=utf-8"), "/app.css": ("app.css", "text/css; charset=utf-8")}

class Playback(Protocol):
    """A replay's controls (``bt_nao.tools.log_feed.LogFeed``)."""

    def command(self, action: str, t: float | None) -> None: ...
    def state(self) -> dict: ...


class _Server(ThreadingHTTPServer):
    daemon_threads = True
    allow_reuse_address = True

    def __init__(self, address: tuple[str, int], handle: DashboardHandle) -> None:
        self.handle = handle
        self.pages = 0  # open event streams
        self.pages_lock = threading.Lock()
        super().__init__(address, _Handler)

    def count_page(self, step: int) -> None:
        with self.pages_lock:
            self.pages += step


class _Handler(BaseHTTPRequestHandler):
    server: _Server
    protocol_version = "HTTP/1.1"

    def log_message(self, format: str, *args) -> None:  # noqa: A002
        log.debug("%s " + format, self.address_string(), *args)

    def _send(self, status: int, body: bytes, content_type: str = "application/json") -> None:
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        self.wfile.write(body)

    def _error(self, status: int, message: str) -> None:
        self._send(status, dumps({"error": message}).encode())

    def do_GET(self) -> None:  # noqa: N802
        hub = self.server.handle.hub
        path = self.path.split("?", 1)[0]
        if path in STATIC:
            name, content_type = STATIC[path]
            self._send(HTTPStatus.OK, resources.files(__package__).joinpath("static", name).read_bytes(), content_type)
        elif path == "/events":
            self._stream(hub)
        elif path == "/state":
            self._send(HTTPStatus.OK, dumps(hub.full()).encode())
        elif path == "/stats":
            self._send(HTTPStatus.OK, dumps({"bytes_pushed": hub.bytes_pushed, "seq": hub.seq,
                                             "pages": self.server.pages}).encode())
        else:
            self._error(HTTPStatus.NOT_FOUND, f"no such page {path}")

    def do_POST(self) -> None:  # noqa: N802
        handle = self.server.handle
        origin = self.headers.get("Origin")
        if origin is not None and urlsplit(origin).netloc != self.headers.get("Host"):
            # another site's page in the user's browser must not type into the team's chat
            self._error(HTTPStatus.FORBIDDEN, f"{self.path}: requests from {origin} are not accepted")
            return
        try:
            length = int(self.headers.get("Content-Length", "0"))
            if not 0 < length <= MAX_BODY:
                raise ValueError(f"body must be 1 to {MAX_BODY} bytes, got {length}")
            body = json.loads(self.rfile.read(length))
            if not isinstance(body, dict):
                raise ValueError("body must be a JSON object")
        except (ValueError, UnicodeError) as exc:
            self._error(HTTPStatus.BAD_REQUEST, f"{self.path}: {exc}")
            return
        if self.path == "/chat" and handle.playback is None:
            text = body.get("text")
            if not isinstance(text, str) or not text.strip() or len(text) > MAX_CHAT:
                self._error(HTTPStatus.BAD_REQUEST, f"/chat: field text must be 1 to {MAX_CHAT} characters")
                return
            handle.commands.put(("chat", text.strip(), None))
        elif self.path == "/playback" and handle.playback is not None:
            action, t = body.get("action"), body.get("t")
            if action not in ("pause", "play", "seek") or (action == "seek" and not isinstance(t, int | float)):
                self._error(HTTPStatus.BAD_REQUEST, "/playback: action must be pause, play or seek (with a number t)")
                return
            handle.commands.put(("playback", action, float(t) if t is not None else None))
        elif self.path == "/chat":
            self._error(HTTPStatus.CONFLICT, "/chat: a replay only shows what was said")
            return
        else:
            self._error(HTTPStatus.NOT_FOUND, f"no such action {self.path}")
            return
        self._send(HTTPStatus.ACCEPTED, b"{}")

    def _stream(self, hub: DashboardHub) -> None:
        self.send_response(HTTPStatus.OK)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Accel-Buffering", "no")
        self.end_headers()
        self.close_connection = True
        self.server.count_page(1)
        try:
            state = hub.full()
            seq, epoch = state["seq"], state["epoch"]
            self._event("full", state, hub)
            while True:
                kind, payload = hub.wait(seq, epoch, KEEPALIVE)
                if kind == "closed":
                    return
                if kind == "idle":
                    self.wfile.write(b": keepalive\n\n")
                    self.wfile.flush()
                elif kind == "full":
                    state = hub.full()
                    seq, epoch = state["seq"], state["epoch"]
                    self._event("full", state, hub)
                else:
                    for event in payload:
                        self._event("delta", event, hub)
                    seq = payload[-1]["seq"]
        except (BrokenPipeError, ConnectionResetError, TimeoutError):
            return
        finally:
            self.server.count_page(-1)

    def _event(self, kind: str, data: dict, hub: DashboardHub) -> None:
        frame = f"event: {kind}\ndata: {dumps(data)}\n\n".encode()
        self.wfile.write(frame)
        self.wfile.flush()
        hub.count(len(frame))


class DashboardHandle:
    """A running dashboard: call ``update()`` from the thread that ticks the agent, ``close()``
    at the end. ``url`` is the page's address."""

    def __init__(self, source: ControlSource, host: str, port: int, playback: Playback | None = None,
                 period: float = 0.03) -> None:
        self.source = source
        self.hub = DashboardHub(period)
        self.playback = playback
        self.commands: queue.Queue[tuple[str, str, float | None]] = queue.Queue()
        self.finished = False
        self.cost_s = 0.0  # time spent in update() on the agent's thread (the benchmark reads it)
        source.on_map_arrival(self.hub.map_arrived)
        try:
            self._server = _Server((host, port), self)
        except OSError as exc:
            raise InputError(f"--web {host}:{port}: cannot listen there: {exc.strerror or exc}") from None
        self.host, self.port = self._server.server_address[:2]
        self.url = f"http://{self.host}:{self.port}/"
        self._thread = threading.Thread(target=self._server.serve_forever, name="dashboard", daemon=True)
        self._thread.start()
        self.update(force=True)

    def update(self, force: bool = False) -> None:
        """Carry out the queued chat lines and playback commands, then push what changed."""
        start = time.perf_counter()
        self._update(force)
        self.cost_s += time.perf_counter() - start

    def _update(self, force: bool) -> None:
        while not self.finished:
            try:
                kind, arg, t = self.commands.get_nowait()
            except queue.Empty:
                break
            if kind == "chat":
                self.source.send_chat(arg)
            elif self.playback is not None:
                self.playback.command(arg, t)
        if self.playback is not None and self.playback.state() != self.hub.extra.get("playback"):
            # the time where it paused (or seeked) first, then the new state: a page that sees
            # the state already shows the right time
            self.hub.pull(self.source, force=True)
            self.hub.set_extra(playback=self.playback.state())
        self.hub.pull(self.source, force=force)

    def rebind(self, agent: ControlAgent) -> None:
        """Show another agent from now on (a replay seeked backwards): every page resynchronises."""
        self.source.close()
        self.source = ControlSource(agent, self.source.curve)
        self.source.on_map_arrival(self.hub.map_arrived)
        self.hub.reset(self.source)

    def finish(self) -> None:
        """The run is over: push the final state; the chat is closed (the bus is gone)."""
        self.update(force=True)
        self.finished = True
        self.hub.set_extra(ended=True)

    def close(self) -> None:
        self.source.close()
        self.hub.close()
        self._server.shutdown()
        self._server.server_close()


def serve_dashboard(agent: ControlAgent, host: str = "127.0.0.1", port: int = 0,
                    curve: list[list[float]] | None = None, playback: Playback | None = None) -> DashboardHandle:
    """Serve the dashboard of ``agent`` on ``host:port`` (0: any free port) in a background
    thread; the caller calls ``handle.update()`` after each agent tick and ``handle.close()``."""
    return DashboardHandle(ControlSource(agent, curve), host, port, playback)
