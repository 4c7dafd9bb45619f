"""Mapping leaves: each turns one discovery into one MapUpdate, written locally and sent.

Safety first (the run is judged on cells marked free that lie inside obstacles): free (O) is
only what the footprint really swept; suspected free (XO) only a rectangle the sonar proves
empty, with ``Tuning.sonar_margin`` to spare; obstacle distances are shortened by
``Tuning.obstacle_margin`` so a free gap never reaches into the obstacle.
"""

from __future__ import annotations

import math

from py_trees.common import Status

from bt_nao.behaviours.base import Leaf, port
from bt_nao.geometry import Pose2D
from bt_nao.map.updates import UpdateKind


class MarkStandingFree(Leaf):
    """Send ``FREE position X`` for the footprint the robot stands on. Always SUCCESS."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        self.ctx.publish(self.ctx.footprint_update(UpdateKind.FREE_POSITION, self.ctx.pose()))
        return Status.SUCCESS


class MarkWalkedFree(Leaf):
    """Send ``FREE from X1 to X2`` for the straight walk just made (``FREE position`` when the
    robot did not move). Always SUCCESS."""

    INPUT_PORTS = {
        "walked_from": port(Pose2D, "start of the walk (map frame)"),
        "walked_to": port(Pose2D, "end of the walk (map frame)"),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        a, b = self.inp("walked_from"), self.inp("walked_to")
        if a.distance_to(b) < 0.005:
            update = self.ctx.footprint_update(UpdateKind.FREE_POSITION, b)
        else:
            update = self.ctx.footprint_update(UpdateKind.FREE_SEGMENT, b, pose_from=a)
        self.ctx.publish(update)
        return Status.SUCCESS


def obstacle_distance(sonar: float, front: float, margin: float) -> float:
    """The distance (from the base centre) at which to mark an obstacle the sonar saw at
    ``sonar`` m: shortened by ``margin``, never inside the footprint (``front`` = its front
    edge); inf stays inf (that side saw nothing)."""
    if not math.isfinite(sonar):
        return math.inf
    return max(front, sonar - margin)


class MarkObstacle(Leaf):
    """Send ``OBS from X1 to X2 dist D1 to D2``: the walk, the free gap ahead and an obstacle
    block about the robot's size at the sonar distances. A walk stopped by a contact with no
    echo marks the block right at the footprint's front edge. Always SUCCESS."""

    INPUT_PORTS = {
        "walked_from": port(Pose2D, "start of the walk (map frame)"),
        "walked_to": port(Pose2D, "where the robot stopped (map frame)"),
        "d_left": port(float, "left sonar distance (m)"),
        "d_right": port(float, "right sonar distance (m)"),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        tuning, front = self.ctx.tuning, self.ctx.front_offset()
        left = obstacle_distance(self.inp("d_left"), front, tuning.obstacle_margin)
        right = obstacle_distance(self.inp("d_right"), front, tuning.obstacle_margin)
        if not (math.isfinite(left) or math.isfinite(right)):
            left = right = front  # bumped into something the sonar did not see
        a, b = self.inp("walked_from"), self.inp("walked_to")
        update = self.ctx.footprint_update(
            UpdateKind.OBSTACLE, b, pose_from=a if a.distance_to(b) >= 0.005 else None,
            d_left=left, d_right=right, reach=tuning.obstacle_reach,
        )
        self.ctx.publish(update)
        self.feedback_message = update.text()
        return Status.SUCCESS


class MarkSurvey(Leaf):
    """Mark the neighbouring area straight ahead from one sonar look: ``XH POS`` when an echo
    is within the area (front edge + ``Tuning.survey_reach`` + margin), else ``XO POS`` over
    the depth the sonar proves empty (the policy's ``free_reach``). SUCCESS; the written
    state is the feedback message."""

    INPUT_PORTS = {
        "d_left": port(float, "left sonar distance (m)"),
        "d_right": port(float, "right sonar distance (m)"),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        tuning, front = self.ctx.tuning, self.ctx.front_offset()
        nearest = min(self.inp("d_left"), self.inp("d_right"))
        pose = self.ctx.pose()
        if nearest <= front + tuning.survey_reach + tuning.sonar_margin:
            update = self.ctx.footprint_update(UpdateKind.SUSPECTED_OBSTACLE, pose, reach=tuning.survey_reach)
        else:
            reach = self.ctx.policy.free_reach(self.ctx, nearest)
            update = self.ctx.footprint_update(UpdateKind.SUSPECTED_FREE, pose, reach=reach)
        self.ctx.publish(update)
        self.feedback_message = update.text()
        return Status.SUCCESS
