"""The control agent on the loopback bus: global map, start order, chat."""

from __future__ import annotations

from bt_nao.agents.control import ControlAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.sync import publish_update
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs.bt_nao_msgs import chat_t, control_t, pose2d_t, robot_pose_t


class Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def setup(team=("nao1", "nao2")):
    clock = Clock()
    net = LoopbackNetwork(seed=1, clock=clock)
    control = ControlAgent(Link(net.endpoint("control"), "control", clock=clock), list(team))
    robots = {name: Link(net.endpoint(name), name, clock=clock) for name in team}
    return clock, control, robots


def announce(link: Link, state: str, x: float = 1.5) -> None:
    msg = robot_pose_t()
    msg.odom_pose = pose2d_t()
    msg.map_pose = pose2d_t()
    msg.map_pose.x = x
    msg.map_valid = True
    msg.state = state
    link.send(channels.pose_channel(link.agent), msg)


def test_start_order_waits_for_every_robot():
    clock, control, robots = setup()
    orders: list[str] = []
    robots["nao2"].subscribe(channels.CONTROL, control_t, lambda _c, m: orders.append(m.command))
    announce(robots["nao1"], "Initial")
    control.tick(0.1)
    assert not control.started
    announce(robots["nao2"], "Initial")
    control.tick(0.2)
    assert control.started
    robots["nao2"].handle(0.0)
    assert orders == ["start"]
    assert control.robots["nao1"].pose == (1.5, 0.0, 0.0)


def test_global_map_merges_every_robots_updates():
    clock, control, robots = setup()
    local = TiledMap()
    publish_update(robots["nao1"], local, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.0, 0.0), Pose2D(0.0, 0.0)))
    publish_update(robots["nao2"], local, MapUpdate(UpdateKind.SUSPECTED_OBSTACLE, Pose2D(0.0, 0.0, 3.14159)))
    control.tick(0.1)
    assert control.map == local
    assert control.map.get(50, 0) == Cell.O


def test_a_far_update_is_taken_where_its_robot_stands_and_refused_elsewhere():
    """nao2 starts 30 m from nao1: its marks are taken once its pose says it stands there; the
    same mark in nao1's name (a teammate near the origin: a corrupt copy) is refused."""
    clock, control, robots = setup()
    publish_update(robots["nao1"], TiledMap(), MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.0, 0.0), Pose2D(0.0, 0.0)))
    announce(robots["nao1"], "MoveDiscover")
    control.tick(0.1)
    far = MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(31.0, 0.0), Pose2D(30.0, 0.0))
    publish_update(robots["nao1"], TiledMap(), far)
    control.tick(0.2)
    assert control.map.get(3050, 0) == Cell.X and control.link.totals()["refused"] == 1
    announce(robots["nao2"], "MoveDiscover", x=30.0)
    publish_update(robots["nao2"], TiledMap(), far)
    control.tick(0.3)
    assert control.map.get(3050, 0) == Cell.O and control.link.totals()["refused"] == 1


def test_chat_is_answered_to_its_sender():
    clock, control, robots = setup()
    replies: list[tuple[str, str]] = []
    user = robots["nao1"]
    user.subscribe(channels.CHAT, chat_t, lambda _c, m: replies.append((m.recipient, m.text)))
    for text in ("status", "frobnicate", "start"):
        msg = chat_t()
        msg.recipient = "control"
        msg.text = text
        user.send(channels.CHAT, msg)
        control.tick(clock.t)
        user.handle(0.0)
    assert replies[0][0] == "nao1"
    assert replies[0][1].splitlines()[:2] == ["nao1: state unknown, map frame not fixed yet", "nao2: not heard yet"]
    assert replies[1][1].startswith("unknown command 'frobnicate'") and "help" in replies[1][1]
    assert replies[2] == ("nao1", "start order sent to all")
    assert control.started
