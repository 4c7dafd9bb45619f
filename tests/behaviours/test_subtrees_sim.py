"""Each lifecycle subtree on its own, against the real DART SimBody in a small room (noise off,
so the robot's map pose is its true room pose and the map can be checked against the room)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bt_helpers import ONE_LOOK, ROOMS, context, get_key, load, run, set_key, tree_file, world
from py_trees.common import Status

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, apply
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.policies import make_policy
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room
from dart_sim.world import SimConfig, SimWorld


class Recorder:
    """An outbox that keeps what the leaves send."""

    def __init__(self) -> None:
        self.updates: list[MapUpdate] = []
        self.claims: list[tuple] = []

    def map_update(self, update: MapUpdate) -> None:
        self.updates.append(update)

    def negotiation(self, *args, **kwargs) -> None:
        pass

    def claim(self, *args, **kwargs) -> None:
        self.claims.append(args)


def cells_in(m, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
    i0, j0 = m.cell_index(x0, y0)
    i1, j1 = m.cell_index(x1, y1)
    return m.read(i0, j0, i1, j1)


def test_survey_marks_the_four_neighbours_and_turns_back() -> None:
    # 2 m x 2 m room; the robot at (0.45, 1.0) facing +x: the wall 0.45 m behind it.
    w = world("tiny", poses=[Pose2D(0.45, 1.0, 0.0)])
    ctx = context(w)
    ctx.outbox = Recorder()
    tree = load(ctx, "Survey")
    assert run(tree, w) is Status.SUCCESS
    kinds = [u.kind for u in ctx.outbox.updates]
    assert len(kinds) == 4
    # the source's 360 degrees in 90-degree steps, counter-clockwise first: left, behind,
    # right, then ahead again
    looked = [u.pose.theta for u in ctx.outbox.updates]
    assert [round(math.remainder(t, 2 * math.pi) / (math.pi / 2)) % 4 for t in looked] == [1, 2, 3, 0]
    # ahead, left and right are open (> 0.5 m), behind the wall is 0.45 m away: suspected obstacle
    assert kinds.count(UpdateKind.SUSPECTED_FREE) == 3
    assert kinds.count(UpdateKind.SUSPECTED_OBSTACLE) == 1
    behind = [u for u in ctx.outbox.updates if u.kind is UpdateKind.SUSPECTED_OBSTACLE][0]
    assert math.cos(behind.pose.theta) == pytest.approx(-1.0, abs=0.02)
    m = ctx.map
    assert (cells_in(m, 0.62, 0.87, 0.88, 1.13) == Cell.XO).all()  # ahead
    assert (cells_in(m, 0.32, 1.17, 0.58, 1.43) == Cell.XO).all()  # left
    assert (cells_in(m, 0.32, 0.57, 0.58, 0.83) == Cell.XO).all()  # right
    assert (cells_in(m, 0.02, 0.87, 0.28, 1.13) == Cell.XH).all()  # behind, toward the wall
    # four quarter turns the same way: it ends facing where it began
    assert abs(math.remainder(w.true_pose(ctx.name).theta, 2 * math.pi)) < 0.02
    assert ctx.turned == pytest.approx(2 * math.pi)
    # the next survey turns the other way round: the sum of turns is back to zero
    ctx.outbox = Recorder()
    again = load(ctx, "Survey")
    assert run(again, w) is Status.SUCCESS
    assert ctx.turned == pytest.approx(0.0, abs=1e-9)
    assert abs(math.remainder(w.true_pose(ctx.name).theta, 2 * math.pi)) < 0.02
    looked = [u.pose.theta for u in ctx.outbox.updates]
    assert [round(math.remainder(t, 2 * math.pi) / (math.pi / 2)) % 4 for t in looked] == [3, 2, 1, 0]


def test_after_a_seed_survey_straight_on_needs_no_turn() -> None:
    """The source's survey ends facing where it began, so when every neighbour left to explore
    is suspected free, the smallest turn is straight on (the robot came from behind, O)."""
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])
    ctx = context(w)
    apply(ctx.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.0, 1.0, 0.0), width=0.3, length=0.3,
                             pose_from=Pose2D(0.3, 1.0, 0.0)))  # the walk here
    assert run(load(ctx, "Survey"), w) is Status.SUCCESS
    assert abs(math.remainder(ctx.pose().theta, 2 * math.pi)) < 1e-9
    assert ctx.policy.choose_direction(ctx) == 0.0


def test_move_discover_stops_at_the_wall_and_marks_the_obstacle_there() -> None:
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])  # 1 m to the wall at x = 2: the step does not fit
    ctx = context(w)
    ctx.outbox = Recorder()
    tree = load(ctx, "MoveDiscover")
    assert run(tree, w) is Status.SUCCESS
    assert get_key(tree, "blocked") is True
    kinds = [u.kind for u in ctx.outbox.updates]
    assert kinds == [UpdateKind.FREE_SEGMENT, UpdateKind.OBSTACLE]
    stop = w.true_pose(ctx.name)
    # walked most of the way, stopped by the sonar before the body touched the wall
    assert 1.5 < stop.x < 2.0 - 0.15 - 0.02
    assert not w.bodies[0].bumped()
    obstacle = ctx.outbox.updates[-1]
    # the block starts at the sonar distance (shortened by the margin), so it lies at the wall
    start = stop.x + min(obstacle.d_left, obstacle.d_right)
    assert 1.85 < start <= 2.0
    m = ctx.map
    assert (cells_in(m, 2.02, 0.9, 2.2, 1.1) != Cell.O).all()  # nothing free beyond the wall
    assert (cells_in(m, 1.97, 0.9, 2.1, 1.1) == Cell.H).any()
    assert (cells_in(m, 1.0, 0.9, stop.x, 1.1) == Cell.O).all()  # the walk itself is free


def test_move_discover_walks_the_full_step_in_the_open() -> None:
    w = world("tiny", poses=[Pose2D(0.3, 1.0, 0.0)])
    ctx = context(w)
    ctx.outbox = Recorder()
    tree = load(ctx, "MoveDiscover")
    assert run(tree, w) is Status.SUCCESS
    assert get_key(tree, "blocked") is False
    assert [u.kind for u in ctx.outbox.updates] == [UpdateKind.FREE_SEGMENT]
    assert w.true_pose(ctx.name).x == pytest.approx(0.3 + ctx.tuning.step_distance, abs=0.01)


def test_route_follows_a_known_corridor(tmp_path) -> None:
    # An L-shaped corridor 0.6 m wide: along y = 0.3 to x = 2.7, then up to y = 2.7.
    w = world("corridor", poses=[Pose2D(0.3, 0.3, 0.0)])
    ctx = context(w)
    ctx.outbox = Recorder()
    # Known map: everything confirmed obstacle except the corridor, confirmed free (O beats H).
    apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(1.5, -0.5, math.pi / 2), d_left=0.5, d_right=0.5,
                             width=3.4, length=0.02, reach=3.5))
    for a, b in ((Pose2D(0.3, 0.3, 0.0), Pose2D(2.7, 0.3, 0.0)), (Pose2D(2.7, 0.3, math.pi / 2), Pose2D(2.7, 2.7, math.pi / 2))):
        apply(ctx.map, MapUpdate(UpdateKind.FREE_SEGMENT, b, pose_from=a, width=0.6, length=0.6))
    path = tree_file(tmp_path, """
      <BehaviorTree ID="GoThere">
        <Sequence name="GoThere">
          <SubTree ID="Route" name="Route" target="{target}" moves="{moves}" route_target="{route_target}"/>
          <SubTree ID="FollowRoute" name="FollowRoute" moves="{moves}" route_target="{route_target}"/>
        </Sequence>
      </BehaviorTree>""", "GoThere")
    tree = load(ctx, "GoThere", path)
    target = ctx.coarse.cell_of(2.7, 2.7)
    set_key(tree, "target", target)
    assert run(tree, w, max_time=200) is Status.SUCCESS
    assert get_key(tree, "route_target") == target  # not cut: the corridor is all known
    end = w.true_pose(ctx.name)
    assert end.distance_to(Pose2D(2.7, 2.7)) < 0.05
    assert ctx.visits[target] == 1
    assert not any(u.kind is UpdateKind.OBSTACLE for u in ctx.outbox.updates)  # nothing in the way
    assert abs(math.remainder(end.theta, math.pi / 2)) < 0.02  # lined up with the cells


def test_finish_triggers_only_when_nothing_is_reachable(tmp_path) -> None:
    w = world("tiny", poses=[Pose2D(1.0, 1.0, 0.0)])
    path = tree_file(tmp_path, """
      <BehaviorTree ID="NextOrFinish">
        <Fallback name="NextOrFinish">
          <Sequence name="FartherAway">
            <SubTree ID="SpiralSearch" name="SpiralSearch" target="{target}"/>
            <SubTree ID="Route" name="Route" target="{target}" moves="{moves}" route_target="{route_target}"/>
          </Sequence>
          <SubTree ID="Finish" name="Finish"/>
        </Fallback>
      </BehaviorTree>""", "NextOrFinish")
    open_ctx = context(w)
    # Known free square around the robot, unknown beyond: a target is reachable, no finish.
    apply(open_ctx.map, MapUpdate(UpdateKind.FREE_POSITION, Pose2D(1.0, 1.0, 0.0), width=0.9, length=0.9))
    tree = load(open_ctx, "NextOrFinish", path)
    tree.tick_once()
    assert tree.status is Status.SUCCESS and not open_ctx.finished
    assert get_key(tree, "target") is not None

    closed = context(w)
    # The same square walled in by confirmed obstacles on all four sides: nothing is reachable.
    apply(closed.map, MapUpdate(UpdateKind.FREE_POSITION, Pose2D(1.05, 1.05, 0.0), width=0.6, length=0.6))
    for k in range(4):
        apply(closed.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(1.05, 1.05, k * math.pi / 2), d_left=0.3, d_right=0.3,
                                    width=1.2, length=0.02, reach=0.3))
    tree = load(closed, "NextOrFinish", path)
    tree.tick_once()
    assert tree.status is Status.RUNNING  # Finish holds the robot
    assert closed.finished


def test_coordinated_look_marks_the_sonar_cones_beside_the_strip() -> None:
    # 2 m x 2 m room, the robot at (0.5, 1.0) facing +x: the coordinated survey confirms the
    # strip ahead free and marks the rest of each cone that its nearest echo proves empty
    # suspected free, beside the strip; nothing it marks lies in a wall.
    w = world("tiny", poses=[Pose2D(0.5, 1.0, 0.0)])
    ctx = context(w, policy="coordinated")
    ctx.outbox = Recorder()
    assert run(load(ctx, "Survey"), w) is Status.SUCCESS
    beside = [u for u in ctx.outbox.updates if u.kind is UpdateKind.SUSPECTED_FREE]
    assert beside, [u.text() for u in ctx.outbox.updates]
    assert all(u.width >= ctx.policy.tuning.min_free_reach for u in beside)
    m = ctx.map
    ahead_left = cells_in(m, 0.9, 1.2, 1.3, 1.5)  # ahead of the robot, beside its 30 cm strip
    assert (ahead_left == Cell.XO).mean() > 0.5
    assert (cells_in(m, 0.9, 0.5, 1.3, 0.8) == Cell.XO).mean() > 0.5  # ahead right
    truth = GroundTruth(w.room)
    assert truth.false_free_rate(m, Pose2D()) == 0.0
    # the seed policy marks only the source's four rectangles
    w2 = world("tiny", poses=[Pose2D(0.5, 1.0, 0.0)])
    seed = context(w2)
    seed.outbox = Recorder()
    assert run(load(seed, "Survey"), w2) is Status.SUCCESS
    assert len(seed.outbox.updates) == 4


def test_a_look_with_no_echo_proves_the_strip_free_only_up_to_the_sonars_range(tmp_path) -> None:
    # The NAO V6 sonar ranges 0.8 m; the coordinated survey confirms up to 1.5 m of strip. The
    # robot at (0.9, 1.0) faces the wall x = 2 m, 1.05 m from its transducers: no echo. Before
    # the fix "nothing in range" confirmed the 1.5 m strip free, through the wall and 55 cm
    # beyond it (the nao level's false-free was mostly this: 7.6 % with the true pose, 1.3 %
    # after, default room seed 0).
    w = SimWorld(load_room(ROOMS / "tiny.json"), 1, seed=0, start_poses=[Pose2D(0.9, 1.0, 0.0)],
                 config=SimConfig(noise=False, gait=False, sonar_profile="v6"))
    ctx = context(w, policy="coordinated")
    ctx.outbox = Recorder()
    tree = load(ctx, "OneLook", tree_file(tmp_path, ONE_LOOK, "OneLook"))
    assert run(tree, w) is Status.SUCCESS
    assert math.isinf(get_key(tree, "d_left")) and math.isinf(get_key(tree, "d_right"))
    assert GroundTruth(w.room).false_free_rate(ctx.map, Pose2D()) == 0.0
    strip = cells_in(ctx.map, 1.05, 0.9, 2.1, 1.1)  # ahead of the footprint's front edge
    proven = np.flatnonzero((strip == Cell.O).all(axis=1))  # x columns (1 cm) all confirmed free
    # free up to the range from the transducers (x = 0.95 + 0.8, less the margins), no farther
    assert proven.size and 1.05 + proven.max() / 100 == pytest.approx(1.73, abs=0.03)


@pytest.mark.parametrize("eps", [-1e-15, 0.0, 1e-15])
def test_ties_go_by_the_sum_of_turns_not_by_round_off(tmp_path, eps: float) -> None:
    """A heading half-way between two axes (after a diagonal route segment) and a half turn are
    ties: they go in the sense against the sum of turns so far (counter-clockwise when it is
    zero), the same whatever round-off (eps) the pose or the angle carries, so map poses that
    differ by 1e-15 (another start odometry) make the same choices."""
    w = world("tiny", poses=[Pose2D(1.0, 1.0, -math.pi / 4 + eps)])
    ctx = context(w)
    path = tree_file(tmp_path, """
      <BehaviorTree ID="Ties">
        <Sequence>
          <FaceGridAxis name="Face" turn="{turn}"/>
          <TurnBy name="HalfTurn" angle="{half}"/>
        </Sequence>
      </BehaviorTree>""", "Ties")
    for turned, face, half in ((0.0 + eps, math.pi / 4, math.pi), (2.0, -math.pi / 4, -math.pi)):
        ctx.turned = turned
        tree = load(ctx, "Ties", path)
        set_key(tree, "half", -math.pi + eps)
        tree.tick_once()  # FaceGridAxis answers; TurnBy starts its turn and records it
        assert get_key(tree, "turn") == pytest.approx(face, abs=1e-9)
        assert ctx.turned - turned == pytest.approx(half, abs=1e-9)
        tree.stop()


WALK_WHILE_MARKING = """
<BehaviorTree ID="WalkWhileMarking">
  <Parallel name="WalkWhileMarking" policy="success_on_one">
    <MarkWhileMoving name="MarkWhileMoving"/>
    <WalkDiscover name="Walk" distance="2.0" walked_from="{walked_from}" walked_to="{walked_to}"
                  blocked="{blocked}" d_left="{d_left}" d_right="{d_right}"/>
  </Parallel>
</BehaviorTree>
"""


@pytest.mark.parametrize("policy", ["coordinated", "seed", "coordinated-default"])
def test_a_walk_past_a_wall_marks_the_ground_up_to_it_from_the_readings_taken_while_walking(tmp_path, policy) -> None:
    # The big room (6 m x 5 m); the robot walks 2 m along +x, 0.8 m from the wall y = 0, with an
    # empty map: only readings taken on the move can mark anything (nothing marks the walk itself).
    w = world("big", poses=[Pose2D(1.0, 0.8, 0.0)])
    ctx = context(w, policy=policy.removesuffix("-default"))
    if policy == "coordinated":  # its marks on the move are off unless given a reach
        ctx.policy = make_policy("coordinated", {"moving_reach": 1.5})
    ctx.outbox = Recorder()
    tree = load(ctx, "WalkWhileMarking", tree_file(tmp_path, WALK_WHILE_MARKING, "WalkWhileMarking"))
    assert run(tree, w) is Status.SUCCESS
    assert w.true_pose(ctx.name).x == pytest.approx(3.0, abs=0.02)
    sent = ctx.outbox.updates
    if policy != "coordinated":  # the source learns only when it stops to look
        assert sent == [] and ctx.map.counts().get(Cell.XO, 0) == 0
        return
    assert len(sent) >= 10 and {u.kind for u in sent} == {UpdateKind.SUSPECTED_FREE}
    # marks were made all along the walk, not at its ends only
    xs = sorted(u.pose.x for u in sent)
    assert xs[0] < 1.3 and xs[-1] > 2.5
    m = ctx.map
    truth = GroundTruth(w.room)
    assert truth.false_free_rate(m, Pose2D()) == 0.0  # nothing marked beyond a wall
    # between the path and the wall, across the middle of the walk: the right transducer's cone
    # proved the strip beside the footprint free, to within about 25 cm of the wall (its echo is
    # the wall at the cone's rim, about 1 m away; the marks keep to 80 % of the half angle)
    strip = cells_in(m, 1.8, 0.0, 2.4, 0.8)
    rows = np.flatnonzero((strip == Cell.XO).mean(axis=0) > 0.9)  # y rows (1 cm) mostly XO
    assert rows.size and rows.min() <= 25 and rows.max() >= 60, (rows.min(), rows.max())
    assert (cells_in(m, 1.8, 0.25, 2.4, 0.6) == Cell.XO).all()
    # and ahead of the walk's end the cones proved ground free the walk never reached
    assert (cells_in(m, 3.3, 0.6, 3.8, 1.0) == Cell.XO).mean() > 0.5
