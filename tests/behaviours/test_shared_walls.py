"""Teammates share the wall directions and lines their estimators learnt (``walls_t`` on
BTNAO_WALLS), with real SimBodies and agents on the loopback bus: a robot's walls reach the
other's estimator; a direction or line that is not a number is refused, counted and logged; one
in another map frame, or from a robot not of the team, is ignored; with exact sensors (noise
off) nothing is shared."""

from __future__ import annotations

import dataclasses
import logging
import math

from bt_helpers import Team, world
from test_agent import negotiated

from bt_nao.comms import channels
from bt_nao.msgs.bt_nao_msgs import walls_t


def walls_message(sender: str, frame: str, *directions: tuple[int, float, float],
                  lines: tuple[tuple[int, float, float, float, float, float], ...] = ()) -> bytes:
    msg = walls_t()
    msg.sender, msg.frame, msg.num_directions, msg.num_lines = sender, frame, len(directions), len(lines)
    msg.direction_keys, msg.directions, msg.direction_sigmas = (list(v) for v in zip(*directions, strict=True)) \
        if directions else ([], [], [])
    columns = (list(v) for v in zip(*lines, strict=True)) if lines else ([] for _ in range(6))
    msg.line_keys, msg.line_normals, msg.line_offsets, msg.line_sigmas, msg.line_starts, msg.line_ends = columns
    return msg.encode()


def explored_team(lines: bool = True) -> Team:
    """Two robots in the tiny room at the default noise, negotiated; their estimators share
    their wall directions (``wall_share``), and lines too unless ``lines`` is False
    (``wall_share_lines``; both on by default, docs/localisation.md)."""
    team = Team(world("tiny", n=2, noise=True, seed=3), seed=5)
    if not lines:
        for agent in team.agents:
            estimator = agent.ctx.localiser.estimator
            estimator.cfg = dataclasses.replace(estimator.cfg, wall_share_lines=False)
    team.order()
    assert team.run_until(lambda: negotiated(team), 90.0)
    return team


def test_a_robots_wall_directions_and_lines_reach_its_teammates_estimator():
    team = explored_team()
    heard: list[walls_t] = []
    team.control.subscribe(channels.WALLS, walls_t, lambda _c, msg: heard.append(msg))

    def taken() -> bool:
        team.control.handle(0.0)
        estimators = [a.ctx.localiser.estimator for a in team.agents]
        return any(e.shared_updates > 0 for e in estimators) and any(e.shared_line_updates > 0 for e in estimators)

    assert team.run_until(taken, 300.0)
    winner = team.agents[0].winner
    assert heard and all(m.frame == winner and m.num_directions + m.num_lines > 0 for m in heard)
    assert all(0 < s < math.radians(2.0) for m in heard for s in m.direction_sigmas)
    assert all(0 < s < 0.2 and a <= b for m in heard for s, a, b in zip(m.line_sigmas, m.line_starts, m.line_ends, strict=True))
    receiver = next(a for a in team.agents if a.ctx.localiser.estimator.shared_updates > 0)
    sent = next(m for m in heard if m.sender != receiver.name and m.num_directions)
    # the direction it took is one it knows now (refined by its own walls since)
    known = receiver.ctx.localiser.estimator.directions
    assert any(abs(math.remainder(d - k, math.pi / 2)) < math.radians(1.0) for d in sent.directions for k in known)


def test_a_direction_that_is_not_a_number_is_refused_counted_and_logged(caplog):
    team = explored_team()
    nao1 = next(a for a in team.agents if a.name == "nao1")
    intruder = team.net.endpoint("intruder")
    before = nao1.ctx.localiser.estimator.shared_updates
    with caplog.at_level(logging.WARNING, logger="bt_nao.agents.robot"):
        intruder.publish(channels.WALLS, walls_message("nao2", nao1.winner, (900, math.nan, 0.01), (901, 0.1, -1.0),
                                                       (902, 0.1, math.inf), lines=((903, 0.0, 1.0, 0.01, 2.0, 1.0),)))
        team.step()
    assert nao1.walls_refused == 4 and nao1.error is None
    assert nao1.ctx.localiser.estimator.shared_updates == before
    assert "nao1: nao2's wall direction refused: SharedDirection(key=900" in caplog.text
    assert "nao1: nao2's wall line refused: SharedLine(key=903" in caplog.text


def test_directions_in_another_frame_or_from_a_stranger_are_ignored():
    team = explored_team()
    nao1 = next(a for a in team.agents if a.name == "nao1")
    assert team.run_until(lambda: bool(nao1.ctx.localiser.estimator.directions), 300.0)
    before = nao1.ctx.localiser.estimator.shared_updates
    intruder = team.net.endpoint("intruder")
    known = nao1.ctx.localiser.estimator.directions[0] + 0.001  # a direction nao1 knows (only those are fused)
    intruder.publish(channels.WALLS, walls_message("nao2", "nobody", (900, known, 0.01)))
    intruder.publish(channels.WALLS, walls_message("stranger", nao1.winner, (901, known, 0.01)))
    team.step()
    assert nao1.ctx.localiser.estimator.shared_updates == before and nao1.walls_refused == 0
    # the same direction from the teammate in the one frame is taken
    lines_before = nao1.ctx.localiser.estimator.shared_line_updates
    intruder.publish(channels.WALLS, walls_message("nao2", nao1.winner, (902, known, 0.01),
                                                   lines=((903, 0.3, 40.0, 0.01, 0.0, 1.0),)))
    team.step()
    assert nao1.ctx.localiser.estimator.shared_updates == before + 1
    assert nao1.ctx.localiser.estimator.shared_line_updates == lines_before + 1


def test_with_lines_off_directions_are_shared_and_lines_are_not():
    team = explored_team(lines=False)
    heard: list[walls_t] = []
    team.control.subscribe(channels.WALLS, walls_t, lambda _c, msg: heard.append(msg))

    def taken() -> bool:
        team.control.handle(0.0)
        return any(a.ctx.localiser.estimator.shared_updates > 0 for a in team.agents)

    assert team.run_until(taken, 300.0)
    assert heard and all(m.num_directions > 0 and m.num_lines == 0 for m in heard)
    assert any(a.ctx.localiser.estimator.lines for a in team.agents)  # lines it has, not offered
    assert all(a.ctx.localiser.estimator.shared_line_updates == 0 for a in team.agents)


def test_with_exact_sensors_nothing_is_shared():
    """Noise off: a heading that cannot err has nothing to learn from a teammate's walls."""
    team = Team(world("tiny", n=2, noise=False, seed=3), seed=5)
    heard: list[walls_t] = []
    team.control.subscribe(channels.WALLS, walls_t, lambda _c, msg: heard.append(msg))
    team.order()
    team.run_until(lambda: False, 200.0)
    team.control.handle(0.0)
    assert any(a.ctx.localiser.estimator.directions for a in team.agents) and heard == []
