"""Motion leaves: turning in place, walking with the sonar on guard, stepping through a route.

Actions start a body command in ``start()``, return RUNNING while the body moves and poll
``motion_done()`` each tick; when interrupted (halt) they stop the body. A motion that outlasts
its timeout (see ``Tuning.motion_timeout_factor``) is stopped and reported as FAILURE.
"""

from __future__ import annotations

import math

from py_trees.common import Status

from bt_nao.behaviours.base import Leaf, port
from bt_nao.geometry import ANGLE_TIE, Pose2D, sense_against


class TurnBy(Leaf):
    """Turn in place by ``angle`` (rad, counter-clockwise; a half turn, either sign, goes in the
    sense against the sum of turns so far, ``sense_against``). RUNNING while turning; SUCCESS
    when the turn ends (also when a contact cut it short: the pose is read from odometry
    anyway); FAILURE if it does not end within its timeout."""

    INPUT_PORTS = {"angle": port(float, "turn angle, radians, counter-clockwise positive")}
    OUTPUT_PORTS = {}

    def start(self) -> None:
        self.angle = float(self.inp("angle"))
        if abs(abs(self.angle) - math.pi) < ANGLE_TIE:
            self.angle = sense_against(self.ctx.turned) * math.pi
        self.deadline = self.ctx.now() + self.ctx.motion_timeout(angle=self.angle)
        self.moving = abs(self.angle) > 1e-4
        if self.moving:
            self.ctx.body.turn(self.angle)
            self.ctx.turned += self.angle

    def act(self) -> Status:
        if not self.moving:
            return Status.SUCCESS
        if self.ctx.body.motion_done():
            self.feedback_message = "bumped while turning" if self.ctx.body.bumped() else ""
            return Status.SUCCESS
        if self.ctx.now() > self.deadline:
            self.ctx.body.stop()
            return self.fail("turn timed out")
        return Status.RUNNING

    def halt(self) -> None:
        self.ctx.body.stop()


class PlanSurvey(Leaf):
    """The turns of the survey, one before each look, from the policy (the seed policy: ahead,
    one side, the other side, behind, 360 degrees of turning in all). SUCCESS with ``looks``."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"looks": port(list, "turn (rad) before each sonar look")}

    def act(self) -> Status:
        looks = [float(a) for a in self.ctx.policy.survey_plan(self.ctx)]
        self.out("looks", looks)
        self.feedback_message = f"{len(looks)} looks"
        return Status.SUCCESS


class NextLook(Leaf):
    """Take the next turn off ``looks``. SUCCESS with ``turn`` and the rest in ``remaining``;
    FAILURE when no look is left (the survey is done)."""

    INPUT_PORTS = {"looks": port(list, "turns (rad) still to do, one per look")}
    OUTPUT_PORTS = {
        "turn": port(float, "turn before this look (rad)"),
        "remaining": port(list, "the looks after this one"),
    }

    def act(self) -> Status:
        looks = list(self.inp("looks"))
        if not looks:
            return self.fail("survey done")
        self.out("turn", float(looks[0]))
        self.out("remaining", looks[1:])
        return Status.SUCCESS


class WalkDiscover(Leaf):
    """Walk straight ``distance`` m (default ``Tuning.step_distance``), stopping early when the
    nearest sonar echo is closer than the policy's ``stop_distance`` (and the rest of the walk would
    come closer to it than ``Tuning.walk_clearance``) or a contact stops the body.

    RUNNING while walking; SUCCESS when the walk ended, with ``walked_from``/``walked_to`` (map
    frame), ``blocked`` (true when stopped by the sonar or a bump) and the sonar distances seen at
    the end (``d_left``/``d_right``, inf = no echo); FAILURE when the body does not finish within
    its timeout. A walk that starts already blocked does not move (walked_from == walked_to).
    """

    INPUT_PORTS = {"distance": port(float, "how far to walk (m); unwired: Tuning.step_distance", required=False)}
    OUTPUT_PORTS = {
        "walked_from": port(Pose2D, "pose where the walk started (map frame)"),
        "walked_to": port(Pose2D, "pose where the walk ended (map frame)"),
        "blocked": port(bool, "true when the sonar or a contact stopped the walk"),
        "d_left": port(float, "left sonar distance at the end (m, inf = nothing)"),
        "d_right": port(float, "right sonar distance at the end (m, inf = nothing)"),
    }

    def start(self) -> None:
        self.origin = self.ctx.pose()
        self.distance = float(self.inp("distance", self.ctx.tuning.step_distance))
        self.deadline = self.ctx.now() + self.ctx.motion_timeout(distance=self.distance)
        self.known_free = bool(self.ctx.policy.walk_on_known_free(self.ctx, self.origin, self.distance))
        self.blocked = self._sonar_blocked()
        self.commanded = not self.blocked and self.distance > 0
        if self.commanded:
            self.ctx.body.walk(self.distance)

    def _sonar_blocked(self) -> bool:
        """An echo nearer than ``stop_distance`` blocks the walk, unless the rest of the walk
        ends at least ``walk_clearance`` short of it (so a route can end 30 cm from a wall), or
        the policy found the whole walk on confirmed-free ground (``walk_on_known_free``)."""
        if self.known_free:
            return False
        nearest = min(self.ctx.echoes())
        t = self.ctx.tuning
        if nearest >= self.ctx.policy.stop_distance(self.ctx):
            return False
        remaining = self.distance - self.origin.distance_to(self.ctx.pose())
        return remaining > nearest - t.walk_clearance

    def act(self) -> Status:
        body = self.ctx.body
        if self.commanded and not body.motion_done():
            if not self.blocked and self._sonar_blocked():
                self.blocked = True
                body.stop()
            if self.ctx.now() > self.deadline:
                body.stop()
                return self.fail("walk timed out")
            if not body.motion_done():
                return Status.RUNNING
        if self.commanded and body.bumped():
            self.blocked = True
        left, right = self.ctx.echoes()
        self.out("walked_from", self.origin)
        self.out("walked_to", self.ctx.pose())
        self.out("blocked", self.blocked)
        self.out("d_left", left)
        self.out("d_right", right)
        self.feedback_message = "blocked" if self.blocked else "walked"
        return Status.SUCCESS

    def halt(self) -> None:
        self.ctx.body.stop()


class NextMove(Leaf):
    """Take the next (turn, walk) pair off ``moves``. SUCCESS with ``turn``/``distance`` and the
    rest in ``remaining``; FAILURE when no move is left (the route is done)."""

    INPUT_PORTS = {"moves": port(list, "list of (turn angle rad, walk distance m) still to do")}
    OUTPUT_PORTS = {
        "turn": port(float, "turn before this segment (rad)"),
        "distance": port(float, "length of this segment (m)"),
        "remaining": port(list, "the moves after this one"),
    }

    def act(self) -> Status:
        moves = list(self.inp("moves"))
        if not moves:
            return self.fail("route done")
        turn, distance = moves[0]
        if not (math.isfinite(turn) and math.isfinite(distance)):
            raise ValueError(f"bad move {moves[0]!r}")
        self.out("turn", float(turn))
        self.out("distance", float(distance))
        self.out("remaining", moves[1:])
        return Status.SUCCESS
