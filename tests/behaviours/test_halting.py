"""Halting a running motion leaf (its parent interrupts it) stops the body at once, and a tick
never waits for a motion: it returns RUNNING while the body moves."""

from __future__ import annotations

import pytest
from bt_helpers import context, load, set_key, tree_file, world
from py_trees.common import Status

from bt_nao.geometry import Pose2D


@pytest.mark.parametrize(("tree_id", "port", "value"), [("TurnOnly", "angle", 3.0), ("WalkOnly", "distance", 1.5)])
def test_halting_a_running_motion_stops_the_body(tmp_path, tree_id, port, value) -> None:
    extra = """
      <BehaviorTree ID="TurnOnly"><TurnBy name="Turn" angle="{angle}"/></BehaviorTree>
      <BehaviorTree ID="WalkOnly">
        <WalkDiscover name="Walk" distance="{distance}" walked_from="{a}" walked_to="{b}"
                      blocked="{blocked}" d_left="{l}" d_right="{r}"/>
      </BehaviorTree>"""
    w = world("tiny", poses=[Pose2D(0.5, 1.0, 0.0)])
    ctx = context(w)
    tree = load(ctx, tree_id, tree_file(tmp_path, extra, tree_id))
    set_key(tree, port, value)
    for _ in range(10):  # one simulated second: each tick returns RUNNING while the body moves
        w.step()
        tree.tick_once()
        assert tree.status is Status.RUNNING
    assert not w.bodies[0].motion_done()

    tree.stop(Status.INVALID)  # what a parent does to a running child it abandons
    assert w.bodies[0].motion_done()
    before = w.true_pose(w.bodies[0].name)
    for _ in range(20):
        w.step()
    after = w.true_pose(w.bodies[0].name)
    assert before.distance_to(after) < 1e-6
    assert abs(before.theta - after.theta) < 1e-6
