"""The sonar vote: no single reading's dropped echo proves a cone free when the body's sonar
drops echoes (a NAO's; the simulation's ``nao`` level), an echo is never outvoted, and one vote
is the latest reading as it is."""

from __future__ import annotations

import math

import pytest
from bt_helpers import ONE_LOOK, ROOMS, context, get_key, load, run, tree_file
from py_trees.common import Status

from bt_nao.behaviours.echoes import EchoVote, sonar_names
from bt_nao.behaviours.tuning import Tuning
from bt_nao.bodies.base import SonarReading
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room
from dart_sim.world import SimConfig, SimWorld

NAMES = ("left", "right")


def reading(stamp: float, left: float | None, right: float | None) -> SonarReading:
    """A reading with ``left``/``right`` nearest echoes (None: nothing in range, 0: presence)."""
    echoes = {name: (d,) for name, d in zip(NAMES, (left, right), strict=True) if d}
    return SonarReading(stamp, echoes, {name: d == 0 for name, d in zip(NAMES, (left, right), strict=True)})


def test_a_dropped_echo_is_outvoted_and_an_echo_never_is() -> None:
    vote = EchoVote(NAMES, votes=3)
    for k, (left, right) in enumerate([(0.50, 0.62), (0.51, 0.61), (None, 0.12)]):  # left dropped, right spurious
        vote.feed(reading(0.1 * k, left, right))
    # the dropped echo takes the vote's median; the echo, even a spurious one, proves less: kept
    assert vote.distances() == (0.51, 0.12)
    vote.feed(reading(0.3, None, None))  # the oldest leaves: left has two of three saying nothing
    assert vote.distances() == (math.inf, 0.61)
    assert vote.since() == pytest.approx(0.1)


def test_one_vote_is_the_latest_reading_and_an_old_reading_is_not_fed_twice() -> None:
    vote = EchoVote(NAMES, votes=1)
    assert vote.distances() == (math.inf, math.inf) and vote.since() == -math.inf
    vote.feed(reading(1.0, 0.4, None))
    assert vote.distances() == (0.4, math.inf) and vote.since() == 1.0
    vote.feed(reading(1.0, 0.9, 0.9))  # the same stamp again: already fed
    assert vote.distances() == (0.4, math.inf)
    vote.feed(reading(1.1, 0.0, 0.3))  # presence is the nearest there is
    assert vote.distances() == (0.0, 0.3)


def test_until_the_vote_is_full_the_readings_held_vote() -> None:
    vote = EchoVote(NAMES, votes=3)
    vote.feed(reading(0.0, 0.7, None))
    assert vote.distances() == (0.7, math.inf) and vote.since() == -math.inf
    vote.feed(reading(0.1, None, None))
    assert vote.distances() == (0.7, math.inf)  # the nearer of two: an echo either saw counts


def test_the_votes_must_be_odd() -> None:
    with pytest.raises(InputError, match="sonar_votes: must be odd"):
        Tuning(sonar_votes=2)
    with pytest.raises(InputError, match="sonar_votes"):
        Tuning(sonar_votes=0)


def look_at_the_wall(tmp_path, votes: int, seed: int) -> tuple[float, float, float, float, list[SonarReading]]:
    """One coordinated look from 0.45 m before the tiny room's wall x = 2 m, with a V6 sonar that
    drops a quarter of its echoes: (left, right, seconds the look took, the map's false-free
    rate, every reading the body gave during the look)."""
    w = SimWorld(load_room(ROOMS / "tiny.json"), 1, seed=seed, start_poses=[Pose2D(1.5, 1.0, 0.0)],
                 config=SimConfig(noise=True, gait=False, sonar_profile="v6", sonar_missing_rate=0.25))
    ctx = context(w, policy="coordinated")
    ctx.tuning = Tuning(sonar_votes=votes)
    ctx.echo_vote = EchoVote(sonar_names(ctx.body), votes)
    w.step()  # a first reading before the look starts
    tree = load(ctx, "OneLook", tree_file(tmp_path, ONE_LOOK, "OneLook"))
    start, seen = w.time, []
    body_sonar = ctx.body.sonar

    def sonar() -> SonarReading:
        seen.append(body_sonar())
        return seen[-1]
    ctx.body.sonar = sonar
    assert run(tree, w) is Status.SUCCESS
    return (get_key(tree, "d_left"), get_key(tree, "d_right"), w.time - start,
            GroundTruth(w.room).false_free_rate(ctx.map, Pose2D()), seen)


def test_a_look_waits_for_three_readings_after_it_began_and_reports_their_vote(tmp_path) -> None:
    for seed in range(4):
        left, right, took, _, seen = look_at_the_wall(tmp_path, 3, seed)
        last = sorted({r.stamp: r for r in seen}.values(), key=lambda r: r.stamp)[-3:]
        assert took == pytest.approx(0.4)  # the settle, then three sonar periods
        for name, got in zip(NAMES, (left, right), strict=True):
            latest = last[-1].nearest(name)  # the latest echo, or the median when it heard nothing
            assert got == (latest if math.isfinite(latest) else sorted(r.nearest(name) for r in last)[1])


def test_three_votes_let_fewer_dropped_echoes_prove_the_wall_away(tmp_path) -> None:
    one = [look_at_the_wall(tmp_path, 1, seed) for seed in range(40)]
    three = [look_at_the_wall(tmp_path, 3, seed) for seed in range(40)]

    def blind(looks) -> int:  # sides that saw no wall 0.45 m ahead
        return sum(math.isinf(d) for left, right, *_ in looks for d in (left, right))

    def through(looks) -> int:  # looks whose strip was proven free through the wall
        return sum(ff > 0.0 for _, _, _, ff, _ in looks)
    assert blind(three) < blind(one) and through(three) < through(one)
    assert through(one) > 0  # the failure the vote is for
