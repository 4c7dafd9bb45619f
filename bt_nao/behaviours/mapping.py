"""Mapping leaves: each turns one discovery into one MapUpdate, written locally and sent.

Safety first (the run is judged on cells marked free that lie inside obstacles): free (O) is
only what the footprint really swept; suspected free (XO) only a rectangle the sonar proves
empty, with ``SeedTuning.sonar_margin`` to spare; obstacle distances are shortened by
``Tuning.obstacle_margin`` so a free gap never reaches into the obstacle.
"""

from __future__ import annotations

import math

from py_trees.common import Status

from bt_nao.behaviours.base import Leaf, port
from bt_nao.behaviours.echoes import side_sonars, within_range
from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.map.updates import UpdateKind

STILL = 0.005  # m: a walk that ended nearer its start than this did not move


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
        if a.distance_to(b) < STILL:
            update = self.ctx.footprint_update(UpdateKind.FREE_POSITION, b)
        else:
            update = self.ctx.footprint_update(UpdateKind.FREE_SEGMENT, b, pose_from=a)
        self.ctx.publish(update)
        return Status.SUCCESS


def along_distance(ctx, side: str, echo: float) -> float:
    """How far ahead of the base centre (along the heading) the ``side`` half of the footprint's
    width is proven empty by an echo at ``echo`` m from that side's transducer, shortened by
    ``Tuning.obstacle_margin`` and the pose's uncertainty (``pose_margin``): ``x + sqrt(echo^2 - dv^2)``, the transducer ``x`` ahead of the
    base and ``dv`` the half-strip's farthest lateral offset from it (times
    ``Tuning.echo_lateral_factor``): a flat obstacle met at the worst angle is no nearer than
    that. inf stays inf (nothing seen); presence (0) gives the front edge. Never less than the
    footprint's front edge."""
    front = ctx.front_offset()
    if not math.isfinite(echo):
        return math.inf
    spec = side_sonars(ctx.body)[0 if side == "left" else 1]
    x, dv = (spec.x, max(0.0, ctx.body.spec.width / 2 - abs(spec.y))) if spec else (0.0, 0.0)
    dv *= ctx.tuning.echo_lateral_factor
    if echo <= dv:
        return front
    return max(front, x + math.sqrt(echo * echo - dv * dv) - ctx.tuning.obstacle_margin - ctx.pose_margin())


class MarkObstacle(Leaf):
    """Send ``OBS from X1 to X2 dist D1 to D2``: the walk, the free gap ahead and an obstacle
    block at the sonar distances (as far ahead as the policy's ``obstacle_gaps`` lets each half
    go), as deep as the policy says (the source: about the robot's size). A walk stopped by a
    contact with no echo marks the block right at the footprint's front edge. Always SUCCESS."""

    INPUT_PORTS = {
        "walked_from": port(Pose2D, "start of the walk (map frame)"),
        "walked_to": port(Pose2D, "where the robot stopped (map frame)"),
        "d_left": port(float, "left sonar distance (m)"),
        "d_right": port(float, "right sonar distance (m)"),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        front = self.ctx.front_offset()
        left = along_distance(self.ctx, "left", self.inp("d_left"))
        right = along_distance(self.ctx, "right", self.inp("d_right"))
        if not (math.isfinite(left) or math.isfinite(right)):
            left = right = front  # bumped into something the sonar did not see
        left, right = self.ctx.policy.obstacle_gaps(self.ctx, left, right)
        a, b = self.inp("walked_from"), self.inp("walked_to")
        update = self.ctx.footprint_update(
            UpdateKind.OBSTACLE, b, pose_from=a if a.distance_to(b) >= STILL else None,
            d_left=left, d_right=right, reach=self.ctx.policy.obstacle_reach(self.ctx),
        )
        self.ctx.publish(update)
        self.feedback_message = update.text()
        return Status.SUCCESS


class MarkSurvey(Leaf):
    """Mark the neighbouring area straight ahead from one sonar look, as the policy says (the
    source's rule: ``XH POS`` when an echo is within the area, front edge + ``survey_reach`` +
    ``sonar_margin``, else ``XO POS``). SUCCESS; the update's text is the feedback message."""

    INPUT_PORTS = {
        "d_left": port(float, "left sonar distance (m)"),
        "d_right": port(float, "right sonar distance (m)"),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        # Nothing in range proves the strip empty up to the sonar's range, not to the policy's
        # reach (the V6 sonar's 0.8 m is shorter than the coordinated survey's 1.5 m).
        left, right = within_range(self.ctx.body, self.inp("d_left"), self.inp("d_right"))
        ahead = along_distance(self.ctx, "left", left), along_distance(self.ctx, "right", right)
        pose = self.ctx.pose()
        update = self.ctx.policy.survey_update(self.ctx, pose, *ahead)
        self.ctx.publish(update)
        sides = self.ctx.policy.side_marks(self.ctx, pose, self.inp("d_left"), self.inp("d_right"))
        for side in sides:
            self.ctx.publish(side)
        self.feedback_message = update.text() + (f" + {len(sides)} beside" if sides else "")
        return Status.SUCCESS


class MarkWhileMoving(Leaf):
    """Send what the sonar proves while the robot walks or turns, as the policy says
    (``moving_marks``; the source's policies learn only when they stop to look, and mark
    nothing here). A fresh reading is used once the body has walked ``Tuning.moving_mark_travel``
    or turned ``Tuning.moving_mark_turn`` since the last reading used, so standing still marks
    nothing (the survey's looks do). Always RUNNING: it runs beside the exploration in a
    ``Parallel``."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def start(self) -> None:
        self.used_at: Pose2D | None = None  # the pose of the last reading used
        self.stamp = -math.inf  # ... and its stamp
        self.sent = 0

    def act(self) -> Status:
        reading, pose, t = self.ctx.body.sonar(), self.ctx.pose(), self.ctx.tuning
        if reading.stamp <= self.stamp:
            return Status.RUNNING
        last = self.used_at
        if last is not None and pose.distance_to(last) < t.moving_mark_travel \
                and abs(wrap_angle(pose.theta - last.theta)) < t.moving_mark_turn:
            return Status.RUNNING
        self.used_at, self.stamp = pose, reading.stamp
        if last is None:
            return Status.RUNNING  # where the exploration starts: the first look marks it
        marks = self.ctx.policy.moving_marks(self.ctx, pose, *self.ctx.echoes(),
                                             lag=max(0.0, self.ctx.now() - reading.stamp))
        for update in marks:
            self.ctx.publish(update)
        self.sent += len(marks)
        self.feedback_message = f"{self.sent} marks on the move"
        return Status.RUNNING
