"""The robot agent on the loopback bus with real SimBodies: start order, negotiation with
1, 2, 3 and 8 robots (ties forced and not), frame correction, status reports, crash handling."""

from __future__ import annotations

import math
import random
import re

import pytest
from bt_helpers import Team, localisation_for, world

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.registry import LEAVES
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.tree_status import TreeStatusDecoder
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.msgs.bt_nao_msgs import tree_status_t

UUID = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}")


class Draws(random.Random):
    """Negotiation draws from a script, then the ordinary generator."""

    def __init__(self, script: list[int], seed: int = 0) -> None:
        super().__init__(seed)
        self.script = list(script)

    def randrange(self, *args, **kwargs) -> int:  # noqa: D102
        return self.script.pop(0) if self.script else super().randrange(*args, **kwargs)


def negotiated(team: Team) -> bool:
    return all(a.state not in ("Initial", "Negotiate") and a.map_frame is not None for a in team.agents)


def line_poses(n: int) -> list[Pose2D]:
    # robots side by side 0.6 m apart in the default-size room; alternate headings
    return [Pose2D(1.2 + 0.6 * (k % 4), 1.5 + 1.2 * (k // 4), math.pi * (k % 2)) for k in range(n)]


def test_agents_wait_for_the_start_order() -> None:
    team = Team(world("tiny"))
    team.run_until(lambda: False, 3.0)
    assert team.agents[0].state == "Initial"
    assert team.world.path_length("nao1") == 0.0
    team.order("start", recipient="nao9")  # someone else's order
    team.run_until(lambda: False, 1.0)
    assert team.agents[0].state == "Initial"
    team.order("start")
    assert team.run_until(lambda: team.agents[0].state not in ("Initial", "Negotiate"), 10.0)


def test_single_robot_becomes_the_origin_and_skips_nothing() -> None:
    team = Team(world("tiny"))
    team.order()
    agent = team.agents[0]
    seen: set[str] = set()
    assert team.run_until(lambda: seen.add(agent.state) or agent.state == "Survey", 60.0)
    assert agent.winner == "nao1"
    # its start is the map origin whatever its odometry read there (seeded, not zero)
    assert agent.ctx.init_odom != Pose2D()
    assert agent.map_frame == pytest.approx(agent.ctx.init_odom.inverse(), abs=1e-12)
    # negotiation and frame correction ran (each within one tick: nobody to wait for)
    done = {node.name: node.status.name for node in agent.tree.iterate()}
    assert done["Explore.Negotiate.Negotiate"] == "SUCCESS"
    assert done["Explore.CorrectFrame.CorrectFrame"] == "SUCCESS"
    assert agent.ctx.negotiation.init.keys() == {"nao1"} and agent.ctx.negotiation.all_ready()
    assert agent.map.get(*agent.map.cell_index(0.0, 0.0)).name == "O"  # FREE position at the start
    assert {"MoveDiscover", "Survey"} <= seen


@pytest.mark.parametrize("n", [2, 3, 8])
def test_negotiation_agrees_on_one_winner_and_fixes_every_frame(n: int) -> None:
    room = "tiny" if n <= 3 else "big"
    w = world(room, n=n, poses=line_poses(n)) if n > 3 else world(room, n=n)
    team = Team(w, seed=n)
    team.order()
    assert team.run_until(lambda: negotiated(team), 30.0)
    winners = {a.winner for a in team.agents}
    assert len(winners) == 1
    winner = winners.pop()
    # every body's odometry starts at its own seeded pose: INIT_NEGO carried it, and the robot
    # closest to its own odometry origin won in the first round (no tie in these draws)
    starts = {name: w.body(name).odometry_start for name in team.poses}
    distances = sorted(math.hypot(p.x, p.y) for p in starts.values())
    assert distances[1] - distances[0] > team.agents[0].ctx.tuning.tie_tolerance
    assert winner == min(starts, key=lambda name: math.hypot(starts[name].x, starts[name].y))
    assert all(a.ctx.init_odom == starts[a.name] for a in team.agents)
    assert not any(a.ctx.negotiation.step2 for a in team.agents)
    p_w = team.poses[winner]
    for agent in team.agents:
        # T_map_odom = inverse(P_winner) * P_self * inverse(O_start); the map pose is then the
        # true pose in the winner's start frame (noise off), whatever the odometry read there
        expected = p_w.inverse() * team.poses[agent.name] * starts[agent.name].inverse()
        assert agent.map_frame == pytest.approx(expected, abs=1e-9)
        truth = p_w.inverse() * w.true_pose(agent.name)
        assert agent.ctx.pose()[:2] == pytest.approx(truth[:2], abs=1e-9)
        assert wrap_angle(agent.ctx.pose().theta - truth.theta) == pytest.approx(0.0, abs=1e-9)
        assert agent.ctx.negotiation.all_ready()


@pytest.mark.parametrize(("gap", "tie"), [(0.0, True), (0.004, True), (0.006, False)])
def test_equal_distances_go_to_step2(gap: float, tie: bool) -> None:
    """Start odometries at the same distance from their origins (within the 5 mm tolerance)
    tie, and STEP2 draws decide; just beyond it the first round decides."""
    starts = [Pose2D(1.2, 0.5, 0.3), Pose2D(0.0, -(1.3 + gap), -2.0)]  # 1.3 m and 1.3 m + gap
    team = Team(world("tiny", n=2, odometry_starts=starts))
    team.order()
    assert team.run_until(lambda: negotiated(team), 30.0)
    assert all((1 in a.ctx.negotiation.step2) == tie for a in team.agents)
    if not tie:
        assert [a.winner for a in team.agents] == ["nao1", "nao1"]


def test_forced_ties_repeat_the_draw_until_decided() -> None:
    # exactly zero start odometry (as every body had before it was seeded): a tie
    team = Team(world("tiny", n=2, odometry_starts=[Pose2D(), Pose2D()]))
    # both draw 5, then 5 again, then nao1 7 and nao2 9: nao2 wins in round 3
    team.agents[0].ctx.rng = Draws([5, 5, 7])
    team.agents[1].ctx.rng = Draws([5, 5, 9])
    team.order()
    assert team.run_until(lambda: negotiated(team), 30.0)
    assert [a.winner for a in team.agents] == ["nao2", "nao2"]
    assert sorted(team.agents[0].ctx.negotiation.step2) == [1, 2, 3]
    # the loser stands 0.30 m behind the winner, back to back
    frame = team.agents[0].map_frame
    assert (frame.x, frame.y) == pytest.approx((-0.30, 0.0), abs=1e-9)
    assert abs(abs(frame.theta) - math.pi) < 1e-9


def test_without_configured_poses_two_robots_assume_the_simulators_back_to_back_start() -> None:
    # the frame leaf's default arrangement and the simulator's start poses must be one and the
    # same (BACK_TO_BACK_GAP): the loser's map frame is then its true start seen from the winner's
    team = Team(world("tiny", n=2))  # the tiny room starts its robots back to back
    for agent in team.agents:
        agent.ctx.team_poses = {}
    team.order()
    assert team.run_until(lambda: negotiated(team), 30.0)
    winner = team.agents[0].winner
    for agent in team.agents:
        expected = team.poses[winner].inverse() * team.poses[agent.name]
        pose = agent.ctx.pose()  # still where it started: its map pose is its true start
        assert (pose.x, pose.y) == pytest.approx((expected.x, expected.y), abs=1e-9)
        assert abs(math.remainder(pose.theta - expected.theta, 2 * math.pi)) < 1e-9
    assert any(agent.ctx.pose() != pytest.approx(Pose2D(), abs=1e-6) for agent in team.agents)


def test_the_default_back_to_back_frame_uses_the_start_odometry() -> None:
    """Without the winner's configured pose, two robots stand back to back: the loser's map
    pose at the start is (-0.30, 0, 180 degrees) whatever its odometry read there."""
    starts = [Pose2D(2.0, 1.0, 0.7), Pose2D(-0.5, 3.0, -2.5)]
    w = world("tiny", n=2, odometry_starts=starts)
    net = LoopbackNetwork(seed=0, clock=lambda: w.time)
    names = [b.name for b in w.bodies]
    agents = [RobotAgent(b, Link(net.endpoint(b.name), b.name, clock=lambda: w.time),
                         AgentConfig(name=b.name, team=names, policy="seed",
                                     localisation=localisation_for(w))) for b in w.bodies]
    team = Team.__new__(Team)
    team.world, team.net, team.agents = w, net, agents
    team.control = Link(net.endpoint("control"), "control", clock=lambda: w.time)
    team.order()
    assert team.run_until(lambda: negotiated(team), 30.0)
    assert [a.winner for a in agents] == ["nao1", "nao1"]  # 2.24 m against 3.04 m
    assert agents[0].ctx.pose() == pytest.approx(Pose2D(), abs=1e-9)
    loser = agents[1].ctx.pose()
    assert (loser.x, loser.y) == pytest.approx((-0.30, 0.0), abs=1e-9)
    assert abs(abs(loser.theta) - math.pi) < 1e-9


def test_negotiation_survives_a_lossy_network() -> None:
    team = Team(world("tiny", n=2), loss=0.4, seed=3)
    team.order()
    team.order()  # the start order is not re-sent by anyone: send it twice against the loss
    team.order()
    assert team.run_until(lambda: negotiated(team), 120.0)
    assert len({a.winner for a in team.agents}) == 1


def test_status_snapshots_name_every_node_without_uuids() -> None:
    w = world("tiny")
    team = Team(w)
    heard: list[tree_status_t] = []
    spy = Link(team.net.endpoint("spy"), "spy", clock=lambda: w.time)
    spy.subscribe(channels.TREE_ALL, tree_status_t, lambda ch, msg: heard.append(msg))
    team.order()
    team.run_until(lambda: False, 20.0)
    spy.handle()
    assert heard, "no tree_status_t was published"
    full = max(heard, key=lambda m: m.num_nodes)
    assert full.num_nodes == len(list(team.agents[0].tree.iterate()))
    names = [node.name for node in full.nodes]
    assert not any(UUID.search(n) for n in names)
    assert {"Negotiate.Negotiate", "Survey.Survey", "Finish.Finish"} <= set(names)
    ids = {node.id for node in full.nodes}
    assert all(node.parent_id in ids or node.parent_id == -1 for node in full.nodes)
    # the first message is the whole tree; then at least every status_period, a full one at least
    # every status_full_period
    tuning = team.agents[0].config.tuning
    mine = [m for m in heard if m.sender == "nao1"]
    assert mine[0].full and mine[0].num_nodes == mine[0].tree_nodes
    times = [m.utime / 1e6 for m in mine]
    assert max(b - a for a, b in zip(times, times[1:], strict=False)) <= tuning.status_period + 0.11
    fulls = [m.utime / 1e6 for m in mine if m.full] + [w.time]
    assert max(b - a for a, b in zip(fulls, fulls[1:], strict=False)) <= tuning.status_full_period + 0.11


class Exploding:
    """A policy whose every decision raises."""

    name = "exploding"
    passable = ()

    def __getattr__(self, item):
        def boom(*args, **kwargs):
            raise RuntimeError(f"{item} exploded")

        return boom


def test_a_crashing_leaf_is_reported_and_the_agent_keeps_ticking() -> None:
    w = world("tiny")
    team = Team(w)
    heard: list[tree_status_t] = []
    spy = Link(team.net.endpoint("spy"), "spy", clock=lambda: w.time)
    spy.subscribe(channels.TREE_ALL, tree_status_t, lambda ch, msg: heard.append(msg))
    agent = team.agents[0]
    team.order()
    assert team.run_until(lambda: agent.state == "Survey", 60.0)
    agent.ctx.policy = Exploding()
    ticks = agent.ticks
    team.run_until(lambda: False, 60.0)
    assert agent.ticks == ticks + 600  # ticked on every step, nothing escaped
    assert agent.crashes and "exploded" in agent.crashes[0][1]
    spy.handle()
    decoder = TreeStatusDecoder()
    trees = [t for t in map(decoder.apply, heard) if t is not None]
    # (decorators mirror their child's feedback: look at the leaves themselves)
    crashed = [n for t in trees for n in t.nodes if n.feedback.startswith("crashed") and n.type in LEAVES]
    assert crashed, "no snapshot reported the crash"
    assert all(n.status == "FAILURE" for n in crashed)
    assert re.search(r"RuntimeError: \w+ exploded", crashed[0].feedback)


def test_bad_agent_config_is_an_input_error() -> None:
    with pytest.raises(InputError, match="policy 'greedy'"):
        AgentConfig(name="nao1", policy="greedy")
    with pytest.raises(InputError, match="does not include it"):
        AgentConfig(name="nao1", team=["nao2"])
    with pytest.raises(InputError, match="tick_hz"):
        AgentConfig(name="nao1", tick_hz=0.0)


def test_a_bad_tree_file_fails_before_the_agent_starts(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text('<root BTCPP_format="4" main_tree_to_execute="A"><BehaviorTree ID="A">'
                   '<WalkDiscover name="w" distance="far"/></BehaviorTree></root>')
    w = world("tiny")
    link = Link(LoopbackNetwork().endpoint("nao1"), "nao1", clock=lambda: w.time)
    with pytest.raises(InputError, match=r"bad.xml: tree 'A', node <WalkDiscover name='w'>: port 'distance'"):
        RobotAgent(w.bodies[0], link, AgentConfig(name="nao1", tree_file=bad))
