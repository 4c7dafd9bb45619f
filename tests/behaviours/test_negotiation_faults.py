"""Negotiation under faults, with real SimBodies and agents on the loopback bus: lost INIT_NEGO
and READY are re-sent until answered and a silent teammate is reported by name; exact ties
with lost STEP2 draws; a restarted robot is welcomed instead of negotiating again; two robots
with one name stop with a clear error and corrupt no map."""

from __future__ import annotations

import dataclasses
import logging
import math

from bt_helpers import Team, localisation_for, world
from test_agent import Draws, negotiated

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.types import decode_strict
from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.msgs.bt_nao_msgs import negotiation_t


def drop_step(team: Team, sender: str, *steps: int, until: float) -> list[int]:
    """Lose every negotiation message of ``sender`` of one of ``steps`` until simulated
    ``until``; return the list the dropped copies are counted in."""
    dropped: list[int] = []

    def drop(source: str, dest: str, channel: str, data: bytes) -> bool:
        if source != sender or channel != channels.NEGO or team.world.time >= until:
            return False
        if decode_strict(negotiation_t, data).step in steps:
            dropped.append(1)
            return True
        return False

    team.net.drop = drop
    return dropped


def test_a_lost_init_nego_is_resent_and_the_silent_robot_named(caplog):
    team = Team(world("tiny", n=2), seed=1)
    for agent in team.agents:
        agent.ctx.tuning = dataclasses.replace(agent.ctx.tuning, nego_timeout=5.0)
    dropped = drop_step(team, "nao2", negotiation_t.INIT_NEGO, until=8.0)
    team.order()
    with caplog.at_level(logging.WARNING, logger="bt_nao.behaviours.negotiation"):
        assert team.run_until(lambda: negotiated(team), 30.0)
    assert len(dropped) >= 5  # nao2 kept re-sending while it was lost
    assert "nao1: AwaitInitNegos: no answer from nao2 for 5 s; still re-sending" in caplog.text
    assert len({a.winner for a in team.agents}) == 1


def test_a_lost_ready_is_resent_until_answered(caplog):
    team = Team(world("tiny", n=2), seed=2)
    for agent in team.agents:
        agent.ctx.tuning = dataclasses.replace(agent.ctx.tuning, nego_timeout=4.0)
    # its WELCOME (the answer to a teammate still waiting) carries the result too: lose both
    dropped = drop_step(team, "nao1", negotiation_t.READY, negotiation_t.WELCOME, until=10.0)
    team.order()
    with caplog.at_level(logging.WARNING, logger="bt_nao.behaviours.negotiation"):
        assert team.run_until(lambda: negotiated(team), 30.0)
    assert dropped
    assert "nao2: AwaitReady: no answer from nao1" in caplog.text
    assert team.world.time > 10.0  # nao2 waited for the READY that finally got through


def test_exact_ties_with_lost_draws_still_agree():
    team = Team(world("tiny", n=2, odometry_starts=[Pose2D(), Pose2D()]), loss=0.3, seed=4)
    team.agents[0].ctx.rng = Draws([5, 5, 7])
    team.agents[1].ctx.rng = Draws([5, 5, 9])
    for _ in range(3):
        team.order()
    assert team.run_until(lambda: negotiated(team), 120.0)
    assert [a.winner for a in team.agents] == ["nao2", "nao2"]
    assert all(sorted(a.ctx.negotiation.step2) == [1, 2, 3] for a in team.agents)


def restarted_nao2(team: Team, explore: float = 20.0) -> tuple[RobotAgent, RobotAgent]:
    """Negotiate, let both robots walk away from their starts for ``explore`` s, then restart
    nao2's process (its body and odometry stay): (its old agent, its new one, not yet ordered)."""
    team.order()
    assert team.run_until(lambda: negotiated(team), 90.0)  # with noise on, after the gyro's calibration stand
    team.run_until(lambda: False, explore)
    old = team.agents[1]
    old.link.close()
    w = team.world
    new = RobotAgent(old.body, Link(team.net.endpoint("nao2"), "nao2", clock=lambda: w.time), old.config)
    team.agents[1] = new
    return old, new


def test_a_restarted_robot_is_welcomed_into_the_same_frame():
    team = Team(world("tiny", n=2), seed=5)
    old, new = restarted_nao2(team)
    team.order(recipient="nao2")
    assert team.run_until(lambda: new.map_frame is not None, 10.0)
    assert new.ctx.negotiation.adopted == old.winner
    assert new.map_frame == old.map_frame  # not renegotiated from where it stands now
    assert new.ctx.init_odom == old.ctx.init_odom


def test_a_restarted_robot_whose_welcomes_are_lost_still_rejoins_the_same_frame():
    """Traced (``bench/reliability_bench.py``, crash seed 4, 10 % loss): the WELCOME answering
    the restarted robot's INIT_NEGO was lost, but the teammate also re-sent its own INIT_NEGO
    (as to a peer still negotiating), so the restarted robot negotiated a frame of its own, its
    READY disagreed with the teammate's, and it started over with a new nonce for good: the run
    never finished. A robot done negotiating answers an INIT_NEGO with a WELCOME only."""
    team = Team(world("tiny", n=2), seed=5)
    old, new = restarted_nao2(team)
    dropped = drop_step(team, "nao1", negotiation_t.WELCOME, until=team.world.time + 3.0)
    team.order(recipient="nao2")
    assert team.run_until(lambda: new.map_frame is not None, 15.0)
    assert dropped  # the first WELCOMEs were lost
    assert new.ctx.negotiation.adopted == old.winner
    assert new.map_frame == old.map_frame


def test_a_restarted_robot_resumes_the_pose_its_predecessor_kept(tmp_path):
    """Traced (``bench/reliability_bench.py``, crash seed 10, default noise): the restarted robot
    started again from the raw odometry through the frame, 4.4 degrees and 6-18 cm off where its
    predecessor had been within 0.3 degree and 2 cm, and the run ended at coverage 0.927 against
    the clean run's 0.958. The pose each life keeps in its checkpoint file is resumed instead."""
    team = Team(world("tiny", n=2, noise=True, seed=3), seed=5, checkpoints=tmp_path)
    old, new = restarted_nao2(team, explore=120.0)
    kept = old.checkpoint.load()
    assert kept is not None and kept.same_frame(old.winner, old.ctx.init_odom) and kept.gyro is not None
    new.tick()
    # the gyro's bias is the body's: taken back at once, no second 60 s calibration stand
    assert new.ctx.localiser.ready() and new.ctx.localiser.gyro_calibration()[0] == kept.gyro[0]
    team.order(recipient="nao2")
    assert team.run_until(lambda: new.map_frame is not None, 10.0)
    assert new.map_frame == old.map_frame
    odometry = new.body.odometry()
    resumed, raw = new.ctx.pose(), new.map_frame * odometry
    assert resumed.distance_to(kept.resumed(odometry)) < 1e-9
    truth = team.poses["nao1"].inverse() * team.world.true_pose("nao2")  # nao1's start is the map origin
    assert new.winner == "nao1"
    assert resumed.distance_to(truth) < 0.03 and abs(wrap_angle(resumed.theta - truth.theta)) < math.radians(0.5)
    assert abs(wrap_angle(raw.theta - truth.theta)) > 2 * abs(wrap_angle(resumed.theta - truth.theta))


def test_a_pose_kept_by_another_run_is_not_resumed(tmp_path, caplog):
    team = Team(world("tiny", n=2, noise=True, seed=3), seed=5, checkpoints=tmp_path)
    old, new = restarted_nao2(team, explore=120.0)
    kept = old.checkpoint.load()
    old.checkpoint.save(dataclasses.replace(kept, stamp=kept.stamp + 1000.0))  # the clock's future: another run's
    team.order(recipient="nao2")
    assert team.run_until(lambda: new.map_frame is not None, 90.0)
    assert new.ctx.pose().distance_to(new.map_frame * new.body.odometry()) < 1e-9  # from the odometry
    assert "not resumed" in caplog.text


def test_two_robots_with_one_name_stop_with_a_clear_error(caplog):
    w = world("tiny", n=3, poses=[Pose2D(0.5, 0.5, 0.0), Pose2D(1.5, 1.5, 3.0), Pose2D(0.5, 1.5, 0.0)])
    team = Team.__new__(Team)
    team.world = w
    team.net = LoopbackNetwork(seed=0, clock=lambda: w.time)
    team.control = Link(team.net.endpoint("control"), "control", clock=lambda: w.time)
    names = ["nao1", "nao1", "nao3"]  # the second body was started with the first one's name
    team.agents = [RobotAgent(body, Link(team.net.endpoint(name), name, clock=lambda: w.time),
                              AgentConfig(name=name, team=["nao1", "nao3"], policy="seed",
                                          localisation=localisation_for(w)))
                   for body, name in zip(w.bodies, names, strict=True)]
    team.order()
    with caplog.at_level(logging.ERROR):
        team.run_until(lambda: False, 30.0)
    twins, other = team.agents[:2], team.agents[2]
    for twin in twins:
        assert twin.error is not None and "another robot is also named 'nao1'" in twin.error
        assert twin.link.stats.get(channels.MAP) is None  # not one map update went out
        assert not twin.map.tile_keys() or twin.map_frame is None
    assert caplog.text.count("another robot is also named 'nao1'") == 2  # once on each twin
    assert other.map_frame is None  # the team never finished negotiating ...
    assert other.link.stats.get(channels.MAP) is None or other.link.stats[channels.MAP].messages == 0
