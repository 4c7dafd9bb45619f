"""The policies' decisions on hand-made maps (real SimBody, noise off)."""

from __future__ import annotations

import math

import pytest
from bt_helpers import context, world
from hypothesis import given
from hypothesis import strategies as st

from bt_nao.geometry import ANGLE_TIE, Pose2D
from bt_nao.map import Cell, apply
from bt_nao.map.search import spiral_order
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.policies import make_policy
from bt_nao.policies.tours import full_tour, shortest_tour

QUARTERS = [0.0, math.pi / 2, math.pi, -math.pi / 2]


def same_heading(a: float, b: float) -> bool:
    return abs(math.remainder(a - b, 2 * math.pi)) < 1e-9


@given(st.sets(st.sampled_from(range(4))), st.floats(-20, 20))
def test_shortest_tour_faces_each_wanted_heading_once_with_least_turning(wanted: set[int], turned: float) -> None:
    headings = [QUARTERS[k] for k in sorted(wanted)]
    turns = shortest_tour(headings, turned)
    assert len(turns) == len(headings)
    assert all(abs(t) <= math.pi + 1e-9 for t in turns)
    faced, at = [], 0.0
    for t in turns:
        at += t
        faced.append(at)
    for h in headings:
        assert sum(same_heading(f, h) for f in faced) == 1
    # never more turning than the source's full survey
    assert sum(abs(t) for t in turns) <= 2 * math.pi + 1e-9


@given(st.floats(-20, 20))
def test_full_tour_looks_ahead_at_a_side_the_other_side_and_behind(turned: float) -> None:
    ctx = context(world("tiny"))
    ctx.turned = turned
    faced, at = [], 0.0
    for t in full_tour(ctx.turned):
        at += t
        faced.append(at)
    ahead, side, other, behind = faced
    assert same_heading(ahead, 0.0) and same_heading(behind, math.pi)  # ends facing backwards
    assert {round(math.remainder(side, 2 * math.pi), 9), round(math.remainder(other, 2 * math.pi), 9)} == {
        round(math.pi / 2, 9), round(-math.pi / 2, 9)}
    # a half turn in all, against the sum of turns so far (so repeated surveys never wind it up)
    assert abs(at) == pytest.approx(math.pi)
    assert at * turned <= 0 or abs(turned) <= ANGLE_TIE  # a zero sum (up to the tie) turns counter-clockwise
    if abs(turned) <= ANGLE_TIE:
        assert at > 0


def test_repeated_full_tours_keep_the_sum_of_turns_within_half_a_turn() -> None:
    ctx = context(world("tiny"))
    ctx.turned = 0.0
    sums = []
    for _ in range(9):
        ctx.turned += sum(full_tour(ctx.turned))
        sums.append(ctx.turned)
    assert max(abs(t) for t in sums) == pytest.approx(math.pi)
    assert sums[-1] == pytest.approx(math.pi) and sums[-2] == pytest.approx(0.0)  # back and forth


def test_seed_surveys_turn_full_circles_alternating_and_the_others_keep_their_plans() -> None:
    """Seed: four quarter turns in one sense, the sense alternating per survey (the sum of the
    surveys' turns stays 0 or one full turn); frontier keeps ``full_tour``; coordinated looks
    only where unknown cells are left (``shortest_tour``)."""
    ctx = context(world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)]))
    seed = make_policy("seed")
    q = math.pi / 2
    plans = [seed.survey_plan(ctx) for _ in range(4)]
    assert plans == [[q] * 4, [-q] * 4, [q] * 4, [-q] * 4]
    assert [sum(p) for p in plans] == [2 * math.pi, -2 * math.pi] * 2
    ctx.turned = 3.0  # what the frontier policy's tour turns against
    assert make_policy("frontier").survey_plan(ctx) == full_tour(ctx.turned) == [0.0, q, -math.pi, -q]
    assert make_policy("coordinated").survey_plan(ctx) == shortest_tour(QUARTERS, 3.0)


def free_square(ctx, x: float, y: float, side: float) -> None:
    apply(ctx.map, MapUpdate(UpdateKind.FREE_POSITION, Pose2D(x, y, 0.0), width=side, length=side))


def test_seed_picks_the_first_reachable_cell_in_spiral_order() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w)
    free_square(ctx, 0.9, 0.9, 0.9)  # the robot's coarse cell and its 8 neighbours are free
    here = ctx.coarse_cell()
    target = make_policy("seed").pick_target(ctx).cell
    order = spiral_order(3)
    first = next((here[0] + dx, here[1] + dy) for dx, dy in order
                 if ctx.coarse_map().state(here[0] + dx, here[1] + dy) != Cell.O)
    assert target == first
    assert max(abs(target[0] - here[0]), abs(target[1] - here[1])) == 2


def test_seed_skips_unknown_cells_no_route_reaches() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w)
    free_square(ctx, 0.9, 0.9, 0.9)
    # wall in the robot's square on three sides with confirmed obstacles, open toward -y only
    for theta in (0.0, math.pi / 2, math.pi):
        apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9, 0.9, theta), d_left=0.45, d_right=0.45,
                                 width=1.5, length=0.02, reach=0.3))
    here = ctx.coarse_cell()
    target = make_policy("seed").pick_target(ctx).cell
    assert target is not None
    assert target[1] < here[1] - 1  # beyond the open side, not behind a wall


def test_given_up_cells_are_no_longer_targets() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w)
    free_square(ctx, 0.9, 0.9, 0.9)
    policy = make_policy("seed")
    first = policy.pick_target(ctx).cell
    ctx.visits[first] = ctx.tuning.max_target_visits
    second = policy.pick_target(ctx).cell
    assert second != first
    # no obstacle mark in it: planned as free (passable, never a target or a cut point)
    assert ctx.planning_map().state(*first) == Cell.O
    assert ctx.coarse_map().state(*first) == Cell.X  # the map itself is untouched



def test_coordinated_avoids_a_teammates_claim_until_it_lapses() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.9)
    policy = ctx.policy
    best = policy.pick_target(ctx).cell
    ctx.claims.receive("nao2", best, expiry=w.time + 10.0, utility=1e9)
    other = policy.pick_target(ctx).cell
    assert other != best
    w.run(11.0)
    assert policy.pick_target(ctx).cell == best  # the silent teammate's claim has lapsed


def test_coordinated_claims_and_releases_on_the_outbox() -> None:
    sent = []

    class Outbox:
        def map_update(self, update):
            pass

        def negotiation(self, *a, **k):
            pass

        def claim(self, target, expiry, utility, release=False):
            sent.append((target, release))

    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    ctx.outbox = Outbox()
    free_square(ctx, 0.9, 0.9, 0.9)
    pick = ctx.policy.pick_target(ctx)
    target = pick.cell
    ctx.policy.claim(ctx, target, pick.utility)
    assert ctx.claims.mine(w.time).target == target
    assert ctx.claims.mine(w.time).utility == pick.utility
    ctx.policy.release(ctx)
    assert ctx.claims.mine(w.time) is None
    assert sent == [(target, False), (target, True)]


def test_frontier_picks_a_cell_on_a_frontier_and_never_chooses_a_direction() -> None:
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])
    ctx = context(w, policy="frontier")
    free_square(ctx, 1.0, 1.0, 0.6)
    apply(ctx.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.8, 1.0, 0.0), pose_from=Pose2D(1.0, 1.0, 0.0),
                             width=0.9, length=0.3))
    policy = ctx.policy
    assert policy.choose_direction(ctx) is None
    target = policy.pick_target(ctx)
    assert target is not None
    coarse = ctx.coarse_map()
    i, j = target.cell
    around = [coarse.state(i + di, j + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)]
    assert Cell.X in around and any(c in (Cell.O, Cell.XO) for c in around)  # between known and unknown
    assert not policy.skip_survey(ctx)


def test_shortest_tour_ties_ignore_round_off_of_the_sum() -> None:
    """Orders of equal turning tie-break toward the sum of turns reaching zero; a sum that is
    zero up to round-off (1e-15 either way) gives the same tour."""
    for headings in ([math.pi], [math.pi / 2, -math.pi / 2], QUARTERS):
        tours = {tuple(shortest_tour(headings, eps)) for eps in (-1e-15, 0.0, 1e-15)}
        assert len(tours) == 1, (headings, tours)
    assert shortest_tour([math.pi], 0.0) == [math.pi]  # counter-clockwise from a zero sum
    assert shortest_tour([math.pi], 1.0) == [-math.pi]  # against a positive sum
