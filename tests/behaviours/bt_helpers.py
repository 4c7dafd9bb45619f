"""Shared set-up for the behaviour tests: small rooms, a robot context on a real SimBody, a
tree runner and a loopback team of agents."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import py_trees
from py_trees.common import Status

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.context import RobotContext
from bt_nao.behaviours.loader import default_tree_path, load_tree
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.geometry import Pose2D
from bt_nao.localisation import LocalisationConfig
from bt_nao.map import TiledMap
from bt_nao.msgs.bt_nao_msgs import control_t
from bt_nao.policies import make_policy
from dart_sim.rooms import load_room
from dart_sim.world import SimConfig, SimWorld

ROOMS = Path(__file__).parent / "rooms"


def world(room: str = "tiny", n: int = 1, poses: list[Pose2D] | None = None, noise: bool = False,
          odometry_starts: list[Pose2D] | None = None, seed: int = 0) -> SimWorld:
    """A world of ``n`` bodies in a test room; their start odometry is seeded unless given."""
    return SimWorld(load_room(ROOMS / f"{room}.json"), n, seed=seed, config=SimConfig(noise=noise, gait=False),
                    start_poses=poses, odometry_starts=odometry_starts)


def context(w: SimWorld, index: int = 0, policy: str = "seed") -> RobotContext:
    """A context for body ``index`` whose map frame is the room frame (so, with noise off,
    ``ctx.pose()`` is the body's true pose in the room, up to float round-off)."""
    body = w.bodies[index]
    ctx = RobotContext(name=body.name, body=body, map=TiledMap(), policy=make_policy(policy))
    ctx.init_odom = body.odometry()
    # T_map_odom = the start pose after the start odometry: map frame = room frame
    ctx.map_frame = w.true_pose(body.name) * ctx.init_odom.inverse()
    return ctx


def run(tree: py_trees.behaviour.Behaviour, w: SimWorld, max_time: float = 300.0) -> Status:
    """Tick ``tree`` after each world step until it is no longer RUNNING (or ``max_time``)."""
    end = w.time + max_time
    while w.time < end:
        w.step()
        tree.tick_once()
        if tree.status is not Status.RUNNING:
            return tree.status
    return tree.status


# One survey look (read the sonar, mark what it proves), for ``tree_file``.
ONE_LOOK = """
<BehaviorTree ID="OneLook">
  <Sequence>
    <ReadSonar name="ReadSonar" d_left="{d_left}" d_right="{d_right}"/>
    <MarkSurvey name="MarkSurvey" d_left="{d_left}" d_right="{d_right}"/>
  </Sequence>
</BehaviorTree>
"""


def tree_file(tmp_path: Path, extra: str, main: str) -> Path:
    """The shipped trees plus ``extra`` BehaviorTree elements, with ``main`` as the main tree."""
    root = ET.parse(default_tree_path()).getroot()
    for elem in ET.fromstring(f"<x>{extra}</x>"):
        root.append(elem)
    root.set("main_tree_to_execute", main)
    path = tmp_path / "trees.xml"
    ET.ElementTree(root).write(path)
    return path


def load(ctx: RobotContext, tree_id: str, path: Path | None = None) -> py_trees.behaviour.Behaviour:
    return load_tree(ctx, path, main_tree=tree_id)


def set_key(tree: py_trees.behaviour.Behaviour, key: str, value: object) -> None:
    py_trees.blackboard.Blackboard.set(f"{tree.bb_namespace}/{key}", value)


def get_key(tree: py_trees.behaviour.Behaviour, key: str) -> object:
    return py_trees.blackboard.Blackboard.get(f"{tree.bb_namespace}/{key}")


def localisation_for(w: SimWorld) -> LocalisationConfig:
    """The estimator's model of ``w``'s bodies: exact sensors when its noise is off (as
    ``bt-nao sim`` does)."""
    return LocalisationConfig.for_sensors(exact=not w.config.noise)


class Team:
    """``n`` agents on bodies of ``w`` and a loopback network on the simulated clock."""

    def __init__(self, w: SimWorld, policy: str = "seed", loss: float = 0.0, seed: int = 0,
                 tree_file: Path | None = None, checkpoints: Path | None = None) -> None:
        self.world = w
        self.net = LoopbackNetwork(seed=seed, loss=loss, clock=lambda: w.time)
        names = [b.name for b in w.bodies]
        poses = [w.true_pose(n) for n in names]
        self.poses = dict(zip(names, poses, strict=True))
        self.agents = [
            RobotAgent(body, Link(self.net.endpoint(body.name), body.name, clock=lambda: w.time),
                       AgentConfig(name=body.name, team=names, start_pose=pose, policy=policy, seed=seed,
                                   team_poses=dict(self.poses), tree_file=tree_file,
                                   localisation=localisation_for(w),
                                   checkpoint=checkpoints / f"{body.name}.pose.json" if checkpoints else None))
            for body, pose in zip(w.bodies, poses, strict=True)
        ]
        self.control = Link(self.net.endpoint("control"), "control", clock=lambda: w.time)

    def order(self, command: str = "start", recipient: str = "all") -> None:
        msg = control_t()
        msg.command, msg.recipient = command, recipient
        self.control.send(channels.CONTROL, msg)

    def step(self) -> None:
        self.world.step()
        for agent in self.agents:
            agent.tick()

    def run_until(self, done, max_time: float) -> bool:
        end = self.world.time + max_time
        while self.world.time < end:
            self.step()
            if done():
                return True
        return False
