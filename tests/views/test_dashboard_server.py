"""The dashboard's hub and HTTP routes without a browser: only changed tiles are pushed, a page
that connects gets everything, bad requests get a clear one-line refusal."""

from __future__ import annotations

import json
import time
import urllib.error
import urllib.request

import numpy as np

from bt_nao.agents.control import ControlAgent, ControlConfig
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.sync import publish_update
from bt_nao.geometry import Pose2D
from bt_nao.map import TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.tools.web import serve_dashboard


def team():
    now = [0.0]
    net = LoopbackNetwork(seed=5, clock=lambda: now[0])
    agent = ControlAgent(Link(net.endpoint("control"), "control", clock=lambda: now[0]), ["nao1"],
                         ControlConfig(auto_start=False))
    return now, agent, Link(net.endpoint("nao1"), "nao1", clock=lambda: now[0])


def tiles_of(grid: TiledMap) -> dict:
    return {k: grid.tile(k) for k in grid.tile_keys()}


def test_only_the_tiles_that_changed_are_pushed(http_post):
    now, agent, robot = team()
    handle = serve_dashboard(agent)
    own = TiledMap()
    try:
        publish_update(robot, own, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(2.0, 0.0, 0.0), pose_from=Pose2D(0.0, 0.0, 0.0)))
        agent.tick(1.0)
        first = handle.hub.pull(handle.source, force=True)
        assert {tuple(t["k"]) for t in first["tiles"]} == set(agent.map.tile_keys())
        before = tiles_of(agent.map)
        # a small mark in one corner of the walked strip: one or two tiles change, not all
        publish_update(robot, own, MapUpdate(UpdateKind.SUSPECTED_OBSTACLE, Pose2D(2.0, 0.0, 0.0), reach=0.1))
        agent.tick(2.0)
        after = tiles_of(agent.map)
        changed = {k for k in after if k not in before or not np.array_equal(after[k], before[k])}
        delta = handle.hub.pull(handle.source, force=True)
        assert changed and len(changed) < len(after)
        assert {tuple(t["k"]) for t in delta["tiles"]} == changed
        time.sleep(2 * handle.hub.period)
        assert handle.hub.pull(handle.source) is None  # nothing new: nothing pushed
        # a page that connects now gets every tile at once
        state = json.loads(urllib.request.urlopen(handle.url + "state").read())
        assert {tuple(t["k"]) for t in state["tiles"]} == set(after)
        i0, j0, i1, j1 = agent.map.bounds()  # the box the page fits: the known cells, in metres
        assert state["bounds"] == [round(i0 * 0.01, 3), round(j0 * 0.01, 3), round(i1 * 0.01, 3), round(j1 * 0.01, 3)]
    finally:
        handle.close()
        agent.link.close()


def test_bad_requests_get_a_one_line_error(http_post):
    now, agent, robot = team()
    handle = serve_dashboard(agent)
    try:
        assert http_post(handle.url + "chat", {"text": ""}) == 400
        assert http_post(handle.url + "chat", {"text": "x" * 501}) == 400
        assert http_post(handle.url + "chat", {"words": "status"}) == 400
        assert http_post(handle.url + "playback", {"action": "pause"}) == 404  # live: no playback
        request = urllib.request.Request(handle.url + "chat", b"{not json", {"Content-Type": "application/json"})
        try:
            urllib.request.urlopen(request)
            raise AssertionError("a broken body was accepted")
        except urllib.error.HTTPError as exc:
            assert exc.code == 400
            message = json.loads(exc.read())["error"]
            assert message.startswith("/chat: ") and "\n" not in message
        try:
            urllib.request.urlopen(handle.url + "nothing-here")
            raise AssertionError("an unknown page was served")
        except urllib.error.HTTPError as exc:
            assert exc.code == 404
        assert http_post(handle.url + "chat", {"text": "help"}) == 202
        handle.update(force=True)  # the line goes on the bus from the agent's thread
        agent.tick(1.0)
        handle.update(force=True)
        assert ("web", "control", "help") in agent.chat_log
        assert any(s == "control" and r == "web" for s, r, _ in agent.chat_log)  # answered
    finally:
        handle.close()
        agent.link.close()
