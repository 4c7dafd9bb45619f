"""The Foxglove bridge with a plain websocket client speaking the SDK's subprotocol.

A control agent on a loopback bus hears a robot's map updates, pose and tree; the bridge serves
it. The client checks ``serverInfo``, an ``advertise`` with the ``/map`` ``foxglove.Grid``
channel, receives the map through a subscription (its cells byte for byte, coloured by an
independent reference), and publishes ``status``, which the control agent answers on ``/chat``.
"""

from __future__ import annotations

import asyncio
import json
import struct

import pytest
import websockets

from bt_nao.agents.control import ControlAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.sync import publish_update
from bt_nao.comms.tree_status import NodeInfo, full_message
from bt_nao.geometry import Pose2D
from bt_nao.map import TiledMap
from bt_nao.map.cells import COLOURS, Cell
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs.bt_nao_msgs import pose2d_t, robot_pose_t
from bt_nao.tools.foxglove_bridge import SUBPROTOCOL, command_text, serve_foxglove


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def team():
    clock = Clock()
    net = LoopbackNetwork(seed=3, clock=clock)
    control = ControlAgent(Link(net.endpoint("control"), "control", clock=clock), ["nao1"])
    robot = Link(net.endpoint("nao1"), "nao1", clock=clock)
    return clock, control, robot


def robot_speaks(robot: Link, status: str = "RUNNING") -> None:
    publish_update(robot, TiledMap(), MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.0, 0.0, 0.0), pose_from=Pose2D(0.0, 0.0, 0.0)))
    pose = robot_pose_t()
    pose.odom_pose, pose.map_pose, pose.map_valid, pose.state = pose2d_t(), pose2d_t(), True, "MoveDiscover"
    pose.battery = -1.0  # unknown
    pose.map_pose.x = 1.0
    robot.send(channels.pose_channel("nao1"), pose)
    tree = full_message([NodeInfo(0, -1, "Explore", "Sequence")], [(status, "")], snapshot=1, tick_count=7)
    robot.send(channels.tree_channel("nao1"), tree)


def reference_cells(control: ControlAgent) -> bytes:
    """The /map payload's cells as the schema says: rows from the lowest y, RGBA + state."""
    cells, _, _ = control.map.to_array()
    out = bytearray()
    for j in range(cells.shape[1]):
        for i in range(cells.shape[0]):
            state = Cell(int(cells[i, j]))
            out += bytes(COLOURS[state]) + bytes([255, int(state)])
    return bytes(out)


async def next_json(ws, op: str, timeout: float = 5.0) -> dict:
    while True:
        frame = await asyncio.wait_for(ws.recv(), timeout)
        if isinstance(frame, str) and json.loads(frame).get("op") == op:
            return json.loads(frame)


async def next_data(ws, subscription: int, pump, timeout: float = 5.0) -> bytes:
    """The payload of the next message on ``subscription`` (opcode 1: u32 id, u64 time, data),
    calling ``pump()`` while waiting."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout
    while loop.time() < deadline:
        pump()
        try:
            frame = await asyncio.wait_for(ws.recv(), 0.1)
        except TimeoutError:
            continue
        if isinstance(frame, bytes) and frame[0] == 1 and struct.unpack_from("<I", frame, 1)[0] == subscription:
            return frame[13:]
    raise AssertionError(f"no message on subscription {subscription}")


def test_bridge_serves_map_tree_chat_and_takes_commands():
    clock, control, robot = team()
    bridge = serve_foxglove(control, "127.0.0.1", 0)

    def pump() -> None:
        clock.t += 0.1
        control.tick(clock.t)
        bridge.update(force=True)

    async def client() -> None:
        robot_speaks(robot)
        pump()
        async with websockets.connect(bridge.url, subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info = await next_json(ws, "serverInfo")
            assert "clientPublish" in info["capabilities"]
            advertised: dict[str, dict] = {}
            while not {"/map", "/chat", "/tf", "/robots/nao1/tree"} <= advertised.keys():
                for ch in (await next_json(ws, "advertise"))["channels"]:
                    advertised[ch["topic"]] = ch
            assert advertised["/map"]["schemaName"] == "foxglove.Grid"
            assert advertised["/chat"]["schemaName"] == "foxglove.Log"
            assert advertised["/tf"]["schemaName"] == "foxglove.FrameTransforms"
            assert advertised["/robots/nao1/tree"]["encoding"] == "json"
            subs = {"/map": 1, "/chat": 2, "/robots/nao1/tree": 3}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [
                {"id": sid, "channelId": advertised[topic]["id"]} for topic, sid in subs.items()]}))
            # the map grows: the next /map message holds the new cells
            publish_update(robot, TiledMap(), MapUpdate(UpdateKind.FREE_POSITION, Pose2D(-1.0, 0.5, 0.0)))
            grid = await next_data(ws, 1, pump)
            assert reference_cells(control) in grid
            robot_speaks(robot, "SUCCESS")  # the tree changed: the JSON channel says so
            for _ in range(5):  # (a subscriber first gets the tree as it was: the latest is resent)
                tree = json.loads(await next_data(ws, 3, pump))
                if tree["nodes"][0]["status"] == "SUCCESS":
                    break
            assert tree["robot"] == "nao1" and tree["state"] == "MoveDiscover" and tree["tick"] == 7
            assert tree["running"] == [] and tree["nodes"][0]["status"] == "SUCCESS"
            # a chat command from the client reaches the control agent, whose answer is logged
            await ws.send(json.dumps({"op": "advertise", "channels": [
                {"id": 5, "topic": "/command", "encoding": "json", "schemaName": "bt_nao.Command"}]}))
            await asyncio.sleep(0.2)
            await ws.send(b"\x01" + struct.pack("<I", 5) + json.dumps({"text": "status"}).encode())
            for _ in range(20):
                log = await next_data(ws, 2, pump)
                if b"nao1: MoveDiscover" in log:
                    break
            else:
                raise AssertionError("the control agent's answer never reached /chat")
        assert ("web", "control", "status") in control.chat_log

    try:
        asyncio.run(client())
    finally:
        bridge.close()
        control.link.close()
        robot.close()


@pytest.mark.parametrize("data", [b"not json", b"[1, 2]", b'{"text": ""}', b'{"other": "x"}'])
def test_a_bad_client_message_is_ignored(data):
    assert command_text(data) is None


def test_command_text_reads_both_forms():
    assert command_text(b'{"text": " status "}') == "status"
    assert command_text(b'{"data": "help"}') == "help"


def test_the_shipped_layout_names_only_topics_the_bridge_serves():
    import re
    from pathlib import Path

    layout = json.loads((Path(__file__).resolve().parents[2] / "docs" / "foxglove-layout.json").read_text())
    served = re.compile(r"/map|/tf|/chat|/command|/robots/[A-Za-z0-9_.\-]+/(path|tree)")
    named = []
    for panel, config in layout["configById"].items():
        named += list(config.get("topics", {}))
        named += [config[k].split(".")[0] for k in ("topicToRender", "topicPath", "topicName") if k in config]
        assert panel.split("!")[0] in {"3D", "Log", "Publish", "RawMessages"}
    assert named and all(served.fullmatch(t) for t in named), named
    panels = json.dumps(layout["layout"])
    assert all(panel in panels for panel in layout["configById"])  # every configured panel is placed


def test_a_late_subscriber_gets_the_map_without_waiting_for_a_change():
    clock, control, robot = team()
    robot_speaks(robot)
    clock.t = 1.0
    control.tick(clock.t)
    bridge = serve_foxglove(control, "127.0.0.1", 0)

    async def client() -> None:
        async with websockets.connect(bridge.url, subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
            await next_json(ws, "serverInfo")
            advertised = {}
            while "/map" not in advertised:
                advertised |= {ch["topic"]: ch for ch in (await next_json(ws, "advertise"))["channels"]}
            await ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 9, "channelId": advertised["/map"]["id"]}]}))
            # nothing changes any more (a finished run): the map still comes
            grid = await next_data(ws, 9, lambda: bridge.update())
            assert reference_cells(control) in grid

    try:
        asyncio.run(client())
    finally:
        bridge.close()
        control.link.close()
        robot.close()
