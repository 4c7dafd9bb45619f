"""The dashboard of a control agent that hears a robot in another process over real LCM (udpm,
``ttl=0``): what ``bt-nao control --web`` serves. The map and the robot appear on the page's
state, and a chat line from the page is answered by the control agent over the bus."""

from __future__ import annotations

import json
import random
import subprocess
import sys
import time
import urllib.request

from bt_nao.agents.control import ControlAgent, ControlConfig
from bt_nao.comms.buses import LcmBus
from bt_nao.comms.link import Link
from bt_nao.tools.web import serve_dashboard

ROBOT = r"""
import sys, time
from bt_nao.comms import channels
from bt_nao.comms.buses import LcmBus
from bt_nao.comms.link import Link
from bt_nao.comms.sync import publish_update
from bt_nao.geometry import Pose2D
from bt_nao.map import TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs.bt_nao_msgs import pose2d_t, robot_pose_t

link = Link(LcmBus(sys.argv[1]), "nao1")
own = TiledMap()
for k in range(150):  # 30 s at most; the test stops us sooner
    x = 0.1 * k
    publish_update(link, own, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(x + 0.1, 0.0, 0.0), pose_from=Pose2D(x, 0.0, 0.0)))
    msg = robot_pose_t()
    msg.odom_pose, msg.map_pose, msg.map_valid, msg.state = pose2d_t(), pose2d_t(), True, "MoveDiscover"
    msg.map_pose.x = x + 0.1
    msg.battery = 0.8
    link.send(channels.pose_channel("nao1"), msg)
    link.handle(0.0)
    time.sleep(0.2)
"""


def test_control_dashboard_over_udpm(tmp_path):
    url = f"udpm://239.255.76.67:{random.SystemRandom().randint(20000, 40000)}?ttl=0"
    agent = ControlAgent(Link(LcmBus(url), "control"), ["nao1"], ControlConfig(auto_start=False))
    handle = serve_dashboard(agent, "127.0.0.1", 0)
    robot = subprocess.Popen([sys.executable, "-c", ROBOT, url], stderr=subprocess.PIPE, text=True)

    def pump_until(done, timeout: float = 20.0) -> dict:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            agent.tick(time.time())
            handle.update()
            state = json.loads(urllib.request.urlopen(handle.url + "state", timeout=2).read())
            if done(state):
                return state
            time.sleep(0.05)
        raise AssertionError(f"not seen within {timeout} s; robot stderr: {robot.stderr.read() if robot.poll() else ''}")

    try:
        state = pump_until(lambda s: s["tiles"] and (s["robots"].get("nao1") or {}).get("pose"))
        assert state["robots"]["nao1"]["state"] == "MoveDiscover"
        assert abs(state["robots"]["nao1"]["battery"] - 0.8) < 1e-6 and state["robots"]["nao1"]["stopped"] is False
        first = state["robots"]["nao1"]["pose"][0]
        pump_until(lambda s: s["robots"]["nao1"]["pose"][0] > first + 0.3 and len(s["paths"]["nao1"]) > 3)
        request = urllib.request.Request(handle.url + "chat", json.dumps({"text": "status"}).encode(),
                                         {"Content-Type": "application/json"})
        assert urllib.request.urlopen(request, timeout=2).status == 202
        state = pump_until(lambda s: any(c["from"] == "control" and c["to"] == "web" for c in s["chat"]))
        answer = next(c["text"] for c in state["chat"] if c["from"] == "control")
        assert "nao1: MoveDiscover" in answer
        assert {"from": "web", "to": "control", "text": "status"} in state["chat"]
    finally:
        robot.kill()
        robot.wait(timeout=10)
        handle.close()
        agent.link.close()
