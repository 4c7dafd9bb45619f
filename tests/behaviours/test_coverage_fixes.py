"""The mechanics that decide whether a whole exploration covers the house plans: given-up cells,
frontier targets, walks over confirmed-free ground, routes from an off-centre pose, a robot boxed
in by obstacle marks, adjacent steps that cannot move (real SimBody, noise off)."""

from __future__ import annotations

import math

import pytest
from bt_helpers import context, get_key, load, run, set_key, tree_file, world
from py_trees.common import Status

from bt_nao.behaviours.planning import PlanRoute
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, apply
from bt_nao.map.coarse import CoarseMap
from bt_nao.map.route import plan_route
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.policies import make_policy
from bt_nao.policies.areas import walked_ahead
from bt_nao.policies.reach import frontier_cells, region


def free_square(ctx, x: float, y: float, side: float) -> None:
    apply(ctx.map, MapUpdate(UpdateKind.FREE_POSITION, Pose2D(x, y, 0.0), width=side, length=side))


PEER = make_policy("coordinated").tuning.peer_clearance


def obstacle_block(ctx, x: float, y: float, side: float) -> None:
    """Confirmed obstacle on the ``side`` x ``side`` square centred on (x, y)."""
    apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(x - side / 2 - 0.01, y, 0.0), d_left=0.01, d_right=0.01,
                             width=side, length=0.02, reach=side))


# -- given-up cells -----------------------------------------------------------------------------
def test_a_given_up_cell_without_obstacle_marks_stays_passable_and_is_no_target() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.9)
    here = ctx.coarse_cell()
    east = (here[0] + 1, here[1])
    ctx.visits[east] = ctx.tuning.max_target_visits  # all O: reached twice, still "undetermined"
    assert ctx.planning_map().state(*east) == Cell.O
    ctx.visits[here] = ctx.tuning.max_target_visits
    assert ctx.planning_map().state(*here) == Cell.O  # the robot is not walled in where it stands
    reg = region(ctx, ctx.policy.passable, ctx.policy.stop_at)
    assert not reg.candidates[east[0] - reg.i0, east[1] - reg.j0]


def test_a_given_up_cell_with_an_obstacle_mark_plans_as_an_obstacle() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.9)
    here = ctx.coarse_cell()
    east = (here[0] + 2, here[1])  # X, with one H cell in it
    obstacle_block(ctx, 0.3 * east[0], 0.3 * east[1], 0.04)
    ctx.visits[east] = ctx.tuning.max_target_visits
    assert ctx.coarse_map().state(*east) == Cell.X
    assert ctx.planning_map().state(*east) == Cell.H


# -- frontier targets ---------------------------------------------------------------------------
def test_unknown_behind_an_obstacle_mark_is_no_frontier() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    # free strip x in [0.45, 1.05): the coarse cell at x = 1.2 holds a wall (H) at x in
    # [1.05, 1.20) and unknown beyond it; the cell at y = 0.3 below the strip is plainly unknown.
    apply(ctx.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.9, 0.9, 0.0), pose_from=Pose2D(0.6, 0.9, 0.0),
                             width=0.3, length=0.3))
    apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9, 0.9, 0.0), d_left=0.15, d_right=0.15,
                             width=0.3, length=0.3, reach=0.15))
    wall, below = (4, 3), (3, 2)
    assert ctx.coarse_map().state(*wall) == Cell.X and ctx.coarse_map().state(*below) == Cell.X
    reg = region(ctx, ctx.policy.passable, ctx.policy.stop_at)
    front = frontier_cells(ctx, reg)
    assert not front[wall[0] - reg.i0, wall[1] - reg.j0]  # its unknown part lies behind the H
    assert front[below[0] - reg.i0, below[1] - reg.j0]  # borders the free strip
    assert ctx.policy.pick_target(ctx).cell != wall


def test_a_mark_far_off_does_not_make_the_frontier_search_read_the_map_between() -> None:
    # a teammate's corrupt update (a flipped bit that still decodes) once put a mark ~150 m off:
    # the region's window spans it, and reading all of it made every pick 400 MB
    def frontiers(far: bool) -> tuple[set[tuple[int, int]], int]:
        w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
        ctx = context(w, policy="coordinated")
        for theta in (0.0, math.pi / 2, math.pi, -math.pi / 2):  # walled in, a 3 m square
            c, s = math.cos(theta), math.sin(theta)
            apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9 + 1.49 * c, 0.9 + 1.49 * s, theta),
                                     d_left=0.01, d_right=0.01, width=3.6, length=0.02, reach=0.6))
        free_square(ctx, 0.9, 0.9, 0.6)  # and unknown between that and the walls
        if far:
            free_square(ctx, 100.0, -40.0, 0.3)
        reg = region(ctx, ctx.policy.passable, ctx.policy.stop_at)
        read, biggest = ctx.map.read, [0]

        def recording_read(i0: int, j0: int, i1: int, j1: int):
            biggest[0] = max(biggest[0], (i1 - i0) * (j1 - j0))
            return read(i0, j0, i1, j1)

        ctx.map.read = recording_read
        front = frontier_cells(ctx, reg)
        return {reg.cell(a, b) for a, b in zip(*front.nonzero(), strict=True)}, biggest[0]

    near, near_cells = frontiers(far=False)
    far, far_cells = frontiers(far=True)
    assert near and far == near  # the same frontiers inside
    assert far_cells <= near_cells < 400 * 400  # and no more of the map read for them (the 3 m room)


def test_coordinated_finishes_when_only_suspected_free_is_left() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    # a 3 m x 3 m square (x, y in [-0.6, 2.4]) all suspected free, confirmed walls all round
    apply(ctx.map, MapUpdate(UpdateKind.SUSPECTED_FREE, Pose2D(-0.61, 0.9, 0.0), width=3.0, length=0.02, reach=3.0))
    for theta in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        c, s = math.cos(theta), math.sin(theta)
        apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9 + 1.49 * c, 0.9 + 1.49 * s, theta), d_left=0.01,
                                 d_right=0.01, width=3.6, length=0.02, reach=0.6))
    free_square(ctx, 0.9, 0.9, 0.3)
    assert ctx.policy.pick_target(ctx) is None
    assert ctx.policy.choose_direction(ctx) is None  # XO is no adjacent area to explore
    assert make_seed_target(ctx) is not None  # the source's rule still wants to stand on XO


def make_seed_target(ctx):
    return make_policy("seed").pick_target(ctx)


# -- walks over confirmed-free ground -----------------------------------------------------------
def test_walked_ahead_needs_every_swept_cell_free_and_no_teammate_near() -> None:
    w = world("tiny", poses=[Pose2D(0.5, 1.0, 0.0)])
    ctx = context(w, policy="coordinated")
    apply(ctx.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.4, 1.0, 0.0), pose_from=Pose2D(0.5, 1.0, 0.0),
                             width=0.3, length=0.3))
    pose = ctx.pose()
    assert walked_ahead(ctx, pose, 0.9, PEER)
    assert not walked_ahead(ctx, pose, 0.95, PEER)  # the last 5 cm were never walked
    assert not walked_ahead(ctx, Pose2D(pose.x, pose.y, 0.3), 0.9, PEER)  # a slanted walk leaves the strip
    ctx2 = context(world("tiny", poses=[Pose2D(0.5, 1.0, 0.0)]), policy="coordinated")
    obstacle_block(ctx2, 1.2, 1.12, 0.02)
    apply(ctx2.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.4, 1.0, 0.0), pose_from=Pose2D(0.5, 1.0, 0.0),
                              width=0.3, length=0.3))
    assert walked_ahead(ctx2, pose, 0.9, PEER)  # O beats H: walked through means free
    ctx.peer_poses["nao2"] = Pose2D(1.3, 1.0, 0.0)
    assert not walked_ahead(ctx, pose, 0.9, PEER)  # a teammate may stand on that O now
    assert ctx.policy.walk_on_known_free(ctx, pose, 0.5) is False
    del ctx.peer_poses["nao2"]
    assert ctx.policy.walk_on_known_free(ctx, pose, 0.5) is True
    seed = make_seed_policy()
    assert seed.walk_on_known_free(ctx, pose, 0.5) is False  # the source: any near echo stops a walk


def make_seed_policy():
    return make_policy("seed")


def walk_to_the_wall(policy: str) -> tuple[float, bool]:
    """Walk a full step from x = 1.0 toward the tiny room's east wall (x = 2.0) under ``policy``:
    the gap left between the robot's centre and the wall, and whether it bumped."""
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])
    ctx = context(w, policy=policy)
    ctx.outbox = Silent()
    tree = load(ctx, "MoveDiscover")
    assert run(tree, w) is Status.SUCCESS and get_key(tree, "blocked") is True
    return 2.0 - w.true_pose(ctx.name).x, w.bodies[0].bumped()


class Silent:
    def map_update(self, update) -> None:
        pass

    def negotiation(self, *args, **kwargs) -> None:
        pass

    def claim(self, *args, **kwargs) -> None:
        pass


def test_a_coordinated_walk_stops_a_doorway_margin_nearer_the_wall_than_the_sources() -> None:
    seed_gap, seed_bumped = walk_to_the_wall("seed")
    gap, bumped = walk_to_the_wall("coordinated")
    assert not seed_bumped and not bumped
    # the footprint's front edge (15 cm ahead of the centre) ends about 10 cm from the wall, so
    # a robot on the 30 cm grid gets through a 0.7 m doorway; the source's stops 10 cm earlier
    front = 0.15
    assert 0.07 <= gap - front <= 0.11, gap
    assert seed_gap - gap == pytest.approx(0.10, abs=0.02)


# -- routes from an off-centre pose -------------------------------------------------------------
def test_route_from_an_off_centre_pose_goes_to_the_cell_centre_first() -> None:
    w = world("tiny", poses=[Pose2D(0.98, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.9)
    pose = ctx.pose()
    target = (2, 4)  # up and to the left: the direct first move would be a slant
    route = plan_route(ctx.planning_map(), pose, target, stop_at=ctx.policy.stop_at)
    assert route is not None and route.centre_first
    direct, via = route.moves(pose), route.moves(pose, via_centre=True)
    assert len(via) == len(direct) + 1
    turn, walk = via[0]
    assert walk == pytest.approx(0.08) and abs(abs(turn) - math.pi) < 1e-9  # back to (0.9, 0.9)
    leaf = PlanRoute.__new__(PlanRoute)
    leaf.ctx = ctx
    assert leaf._via_centre(route, pose)  # the 8 cm back are confirmed free
    ctx.policy = make_seed_policy()
    assert not leaf._via_centre(route, pose)  # the seed policy walks as the source: straight on


# -- boxed in by obstacle marks -----------------------------------------------------------------
def test_a_robot_boxed_in_by_obstacle_marks_still_finds_its_way_out() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    # looking out on each side: free up to 0.43 m from the centre, then a 2 cm obstacle: each
    # neighbour is 93 % O but reads H (O and H only), so no route leaves the robot's cell
    free_square(ctx, 0.9, 0.9, 0.3)
    for theta in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9, 0.9, theta), d_left=0.43, d_right=0.43,
                                 width=0.3, length=0.3, reach=0.02))
    coarse = ctx.coarse_map()
    here = ctx.coarse_cell()
    assert all(coarse.state(here[0] + a, here[1] + b) == Cell.H for a, b in ((1, 0), (-1, 0), (0, 1), (0, -1)))
    pick = ctx.policy.pick_target(ctx)
    assert pick is not None
    assert pick.opened  # the mostly free neighbours were opened for the route
    assert plan_route(ctx.planning_map(), ctx.pose(), pick.cell, stop_at=ctx.policy.stop_at) is None
    assert plan_route(ctx.planning_map(pick.opened), ctx.pose(), pick.cell, stop_at=ctx.policy.stop_at) is not None


def test_a_robot_walled_into_a_pocket_by_obstacle_marks_finds_its_way_out() -> None:
    # Two free cells, (3, 3) under the robot and (4, 3) beside it, and around them six cells
    # that are 93 % O but hold a 2 cm obstacle mark (a narrow corridor's spilled blocks): the
    # pocket is two cells, so the robot is not boxed into its own cell, and yet no route leaves it.
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    for x, headings in ((0.9, (math.pi, math.pi / 2, -math.pi / 2)), (1.2, (0.0, math.pi / 2, -math.pi / 2))):
        free_square(ctx, x, 0.9, 0.3)
        for theta in headings:
            apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(x, 0.9, theta), d_left=0.43, d_right=0.43,
                                     width=0.3, length=0.3, reach=0.02))
    coarse = ctx.coarse_map()
    ring = [(2, 3), (3, 4), (3, 2), (5, 3), (4, 4), (4, 2)]
    assert all(coarse.state(*cell) == Cell.H for cell in ring)
    pick = ctx.policy.pick_target(ctx)
    assert pick is not None
    assert pick.opened == set(ring)
    assert plan_route(ctx.planning_map(), ctx.pose(), pick.cell, stop_at=ctx.policy.stop_at) is None
    assert plan_route(ctx.planning_map(pick.opened), ctx.pose(), pick.cell, stop_at=ctx.policy.stop_at) is not None


def test_a_robot_not_boxed_in_opens_nothing() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.9)
    pick = ctx.policy.pick_target(ctx)
    assert pick is not None
    assert pick.opened == frozenset()


# -- routes stopped short of their target -------------------------------------------------------
NOTE = ('<BehaviorTree ID="Note"><NoteTargetReached name="Note" route_target="{route_target}" '
        'blocked="{blocked}" walked_to="{walked_to}"/></BehaviorTree>')


def note_tree(tmp_path, ctx):
    return load(ctx, "Note", tree_file(tmp_path, NOTE, "Note"))


def stopped_route(tmp_path, policy: str, target_offset: int):
    """A robot at (0.9, 0.9) on free ground whose route to the cell ``target_offset`` cells east
    was stopped where it stands: (context, NoteTargetReached tree, its cell, the target)."""
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy=policy)
    free_square(ctx, 1.2, 0.9, 0.9)
    tree = note_tree(tmp_path, ctx)
    here = ctx.coarse_cell()
    target = (here[0] + target_offset, here[1])
    for key, value in (("route_target", target), ("blocked", True), ("walked_to", ctx.pose())):
        set_key(tree, key, value)
    return ctx, tree, here, target


def test_a_route_stopped_short_of_its_target_is_no_visit_and_its_step_is_avoided(tmp_path) -> None:
    ctx, tree, here, target = stopped_route(tmp_path, "coordinated", 2)
    pose, east = ctx.pose(), (here[0] + 1, here[1])
    assert plan_route(ctx.planning_map(), pose, target).cells[1] == east
    tree.tick_once()
    assert ctx.visits[target] == 0  # stopped two cells short: it did not get there
    assert ctx.blocked.steps == {(here, east)}
    route = plan_route(ctx.planning_map(), pose, target, avoid=ctx.blocked.steps)
    assert route.cells[1] != east and route.cells[-1] == target  # the next route goes round
    tree.tick_once()  # the same step again (no route avoided it): a visit, so targets are still given up
    assert ctx.visits[target] == 1


def test_a_route_stopped_next_to_its_target_or_not_stopped_is_a_visit(tmp_path) -> None:
    ctx, tree, here, east = stopped_route(tmp_path, "coordinated", 1)
    tree.tick_once()  # stopped next to the target: as near as the obstacle lets it, a visit
    assert ctx.visits[east] == 1 and ctx.blocked.steps == {(here, east)}
    set_key(tree, "blocked", False)  # arrived
    set_key(tree, "route_target", here)
    tree.tick_once()
    assert ctx.visits[here] == 1 and len(ctx.blocked.steps) == 1
    fresh = note_tree(tmp_path, ctx)  # a route with no walk at all: nothing wrote walked_to
    set_key(fresh, "route_target", here)
    set_key(fresh, "blocked", False)
    fresh.tick_once()
    assert fresh.status == Status.SUCCESS and ctx.visits[here] == 2 and not ctx.crashes


def test_the_seed_and_frontier_count_every_stopped_route_as_a_visit(tmp_path) -> None:
    # the baselines' rule, so their figures stay those measured before the coordinated fix
    for name in ("seed", "frontier"):
        ctx, tree, _, target = stopped_route(tmp_path, name, 3)
        tree.tick_once()
        assert ctx.visits[target] == 1 and not ctx.blocked.steps, name


# -- the free gap of an obstacle mark -----------------------------------------------------------
MARK = ('<BehaviorTree ID="Mark"><MarkObstacle name="Mark" walked_from="{walked_from}" walked_to="{walked_to}" '
        'd_left="{d_left}" d_right="{d_right}"/></BehaviorTree>')


@pytest.mark.parametrize("policy, frees_far_half", [("seed", True), ("coordinated", False)])
def test_an_obstacle_mark_frees_the_far_half_only_as_the_policy_says(tmp_path, policy: str, frees_far_half: bool) -> None:
    # stopped by an echo 0.24 m ahead on the left; the right sonar's nearest echo is 2.7 m away
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy=policy)
    tree = load(ctx, "Mark", tree_file(tmp_path, MARK, "Mark"))
    pose = ctx.pose()
    for key, value in (("walked_from", pose), ("walked_to", pose), ("d_left", 0.24), ("d_right", 2.7)):
        set_key(tree, key, value)
    tree.tick_once()
    right_half = ctx.map.read(int(round(100 * (pose.x + 1.2))), int(round(100 * (pose.y - 0.1))),
                              int(round(100 * (pose.x + 2.6))), int(round(100 * pose.y)))
    # the seed (the source's rule) marks the right half free to its own echo (2.7 m); the
    # coordinated policy no farther than where a wall seen 0.24 m away on the left, running on
    # at the grazing angle, could cross it (the nearer half's 0.29 m / tan 15 degrees = 1.08 m)
    if frees_far_half:
        assert (right_half == Cell.O).mean() >= 0.9
    else:
        assert not (right_half == Cell.O).any()


# -- adjacent steps -----------------------------------------------------------------------------
def test_an_adjacent_direction_is_not_chosen_twice_from_the_same_place() -> None:
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    free_square(ctx, 0.9, 0.9, 0.3)  # everything around is unknown
    policy = ctx.policy
    turns = [policy.choose_direction(ctx) for _ in range(5)]
    assert None not in turns[:4]
    # each direction once, smallest turn first: ahead, the two sides (opposite turns), behind ...
    assert [abs(t) for t in turns[:4]] == pytest.approx([0.0, math.pi / 2, math.pi / 2, math.pi], abs=1e-9)
    assert turns[1] == pytest.approx(-turns[2], abs=1e-9)
    assert turns[4] is None  # ... then none: nothing moved, so nothing is left to try here
    w.bodies[0].walk(0.1)
    w.run(2.0)
    assert policy.choose_direction(ctx) is not None  # moved: directions may be tried again


def test_coarse_cell_centre_convention() -> None:
    # the tests above place marks with coarse cell (I, J) centred at (0.3 I, 0.3 J)
    assert CoarseMap.centre(3, 3) == pytest.approx((0.9, 0.9))
    assert CoarseMap.cell_of(0.9, 0.9) == (3, 3)


def test_frontier_visits_each_cell_of_the_frontier_once_then_stops() -> None:
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])
    ctx = context(w, policy="frontier")
    # free 0.6 m square round the robot: its own coarse cell (3, 3) is all free, each of the
    # eight around it part free, part unknown (the frontier), everything farther unknown
    free_square(ctx, 1.0, 1.0, 0.6)
    here = ctx.coarse_cell()
    assert here == (3, 3)
    ring = {(here[0] + a, here[1] + b) for a in (-1, 0, 1) for b in (-1, 0, 1)} - {here}
    policy = make_policy("frontier")
    picked = []
    for _ in range(20):
        pick = policy.pick_target(ctx)
        if pick is None:
            break
        target = pick.cell
        picked.append(target)
        ctx.visits[target] = ctx.tuning.max_target_visits  # reached, unresolved: given up
    assert len(picked) == len(set(picked))  # a given-up cell (now read as free) is never chosen again
    assert set(picked) == ring  # every frontier cell was tried, and nothing else


# -- marks under pose uncertainty ---------------------------------------------------------------
class UncertainLocaliser:
    """A localiser whose position is uncertain by ``sigma`` (all that marks ask of it)."""

    def __init__(self, sigma: float) -> None:
        self.sigma = sigma

    def position_sigma(self) -> float:
        return self.sigma


def test_pose_uncertainty_shortens_sonar_proven_distances_not_the_footprint() -> None:
    from bt_nao.behaviours.mapping import along_distance

    ctx = context(world("tiny"), policy="coordinated")
    sure = along_distance(ctx, "left", 1.0)
    ctx.localiser = UncertainLocaliser(0.05)  # 2 sigmas = 10 cm, over the 2.5 cm limit
    assert ctx.pose_margin() == pytest.approx(ctx.mark_limit)
    assert along_distance(ctx, "left", 1.0) == pytest.approx(sure - ctx.mark_limit)
    mark = ctx.footprint_update(UpdateKind.FREE_POSITION, Pose2D(0.9, 0.9, 0.0))
    assert (mark.width, mark.length) == (ctx.body.spec.width, ctx.body.spec.length)
    ctx.localiser = UncertainLocaliser(0.005)
    assert ctx.pose_margin() == pytest.approx(0.01)
