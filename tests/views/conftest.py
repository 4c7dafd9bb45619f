"""Helpers for the view tests: a free loopback port, the artifacts folder, a headless Chromium."""

from __future__ import annotations

import os
import socket
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

from bt_nao.map import TiledMap
from bt_nao.map.cells import COLOURS, Cell

CHROMIUM = "/usr/bin/chromium"  # Debian's chromium (scripts/system-packages.sh); never `playwright install`
CHROMIUM_ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture
def free_port() -> int:
    """A TCP port free on loopback right now."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def artifacts() -> Path:
    """Where tests leave files for people to look at (screenshots): $BT_NAO_ARTIFACTS or
    runs/test-artifacts."""
    path = Path(os.environ.get("BT_NAO_ARTIFACTS", "runs/test-artifacts"))
    path.mkdir(parents=True, exist_ok=True)
    return path


@pytest.fixture
def browser() -> Iterator[object]:
    """A headless Debian Chromium driven by Playwright, with a fresh profile."""
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory(prefix="bt-nao-chromium-") as profile, sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            profile, executable_path=CHROMIUM, headless=True, args=CHROMIUM_ARGS,
            viewport={"width": 1400, "height": 1000})
        try:
            yield context
        finally:
            context.close()


def reference_grid_cells(grid: TiledMap) -> bytes:
    """What ``/map``'s Grid data must hold, written from its schema by hand: rows from the
    lowest y, each cell red, green, blue, alpha, state."""
    cells, _, _ = grid.to_array()
    out = bytearray()
    for j in range(cells.shape[1]):
        for i in range(cells.shape[0]):
            state = Cell(int(cells[i, j]))
            out += bytes(COLOURS[state]) + bytes([255, int(state)])
    return bytes(out)


@pytest.fixture
def grid_reference():
    return reference_grid_cells


@pytest.fixture(scope="module")
def recorded_run(tmp_path_factory) -> Path:
    """A short two-robot run's log, with one chat line from the control agent added."""
    from bt_nao.comms import channels
    from bt_nao.comms.link import Link
    from bt_nao.comms.logfile import LogWriter, read_log
    from bt_nao.msgs.bt_nao_msgs import chat_t
    from bt_nao.tools.sim_run import SimOptions, run_sim

    out = tmp_path_factory.mktemp("recorded")
    run_sim(SimOptions(robots=2, bus="loopback", noise=False, max_sim_time=40.0, out=str(out / "run"), quiet=True))
    events = list(read_log(out / "run" / "run.lcmlog"))
    middle = events[len(events) // 2].timestamp

    class _Capture:
        data = b""

        def publish(self, channel, data):
            self.data = data

    capture = _Capture()
    chat = chat_t()
    chat.recipient, chat.text = "all", "hello from the recorded run"
    Link(capture, "control", clock=lambda: middle / 1e6).send(channels.CHAT, chat)
    path = out / "with_chat.lcmlog"
    with LogWriter(path) as writer:
        for event in events:
            writer.write(event.channel, event.data, event.timestamp)
            if event.timestamp == middle and capture.data:
                writer.write(channels.CHAT, capture.data, middle)
                capture.data = b""
    return path


class SseClient:
    """A plain server-sent-events reader over http.client (no browser), for the server tests."""

    def __init__(self, url: str, timeout: float = 10.0) -> None:
        import http.client
        from urllib.parse import urlparse

        parts = urlparse(url)
        self.conn = http.client.HTTPConnection(parts.hostname, parts.port, timeout=timeout)
        self.conn.request("GET", "/events")
        self.response = self.conn.getresponse()
        assert self.response.status == 200
        assert self.response.getheader("Content-Type") == "text/event-stream"

    def next(self, kind: str | None = None) -> tuple[str, dict]:
        """The next event (of ``kind`` if given) as (kind, data)."""
        import json

        while True:
            name, data = "", ""
            while True:
                line = self.response.readline().decode()
                if not line:
                    raise EOFError("the stream ended")
                line = line.rstrip("\n")
                if not line:
                    break
                if line.startswith("event: "):
                    name = line[7:]
                elif line.startswith("data: "):
                    data += line[6:]
            if name and (kind is None or name == kind):
                return name, json.loads(data)

    def close(self) -> None:
        self.conn.close()


@pytest.fixture
def sse():
    clients: list[SseClient] = []

    def connect(url: str) -> SseClient:
        clients.append(SseClient(url))
        return clients[-1]

    yield connect
    for client in clients:
        client.close()


def post(url: str, body: dict, origin: str | None = None) -> int:
    """POST JSON (from the page of ``origin`` if given); the HTTP status."""
    import json
    import urllib.error
    import urllib.request

    headers = {"Content-Type": "application/json"} | ({"Origin": origin} if origin else {})
    request = urllib.request.Request(url, json.dumps(body).encode(), headers)
    try:
        return urllib.request.urlopen(request, timeout=5).status
    except urllib.error.HTTPError as exc:
        return exc.code


@pytest.fixture
def http_post():
    return post
