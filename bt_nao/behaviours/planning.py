"""Planning leaves: where to go next. The choices themselves belong to the policy object
(``ctx.policy``, the hooks of :class:`bt_nao.behaviours.policy.Policy`), so the same tree runs
every policy; what one choice hands to a later leaf travels on ports (``target``, ``utility``,
``opened``)."""

from __future__ import annotations

import math

from py_trees.common import Status

from bt_nao.behaviours.base import Leaf, port
from bt_nao.geometry import ANGLE_TIE, Pose2D, sense_against, wrap_angle
from bt_nao.map import plan_route
from bt_nao.map.cells import COARSE_SIZE


class ChooseDirection(Leaf):
    """Pick the adjacent area to explore next (the policy's rule; the source's: a suspected
    obstacle first, else the suspected-free area needing the smallest turn). SUCCESS with the
    ``turn`` to face it; FAILURE when no adjacent area is left undetermined."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"turn": port(float, "turn to face the chosen area (rad)")}

    def act(self) -> Status:
        turn = self.ctx.policy.choose_direction(self.ctx)
        if turn is None:
            return self.fail("every adjacent area is known")
        self.out("turn", float(turn))
        self.feedback_message = f"turn {math.degrees(turn):.0f} deg"
        return Status.SUCCESS


class PickTarget(Leaf):
    """Pick a coarse cell still to explore that a route can reach (the policy's rule; the
    source's: the first in spiral order). SUCCESS with ``target`` (I, J), its ``utility`` (what
    a claim announces) and the cells a route to it may cross as if free (``opened``); FAILURE
    when there is none: the room is explored as far as this robot can tell."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {
        "target": port(tuple, "coarse cell (I, J)"),
        "utility": port(float, "the target's utility (0 for a policy without claims)"),
        "opened": port(frozenset, "obstacle-marked coarse cells a route may cross as if free"),
    }

    def act(self) -> Status:
        pick = self.ctx.policy.pick_target(self.ctx)
        if pick is None:
            return self.fail("no reachable cell is left to explore")
        target = (int(pick.cell[0]), int(pick.cell[1]))
        self.out("target", target)
        self.out("utility", float(pick.utility))
        self.out("opened", frozenset(pick.opened))
        self.feedback_message = f"target {pick.cell}"
        return Status.SUCCESS


class ClaimTarget(Leaf):
    """Announce the target and its utility to the team if the policy coordinates (others then
    pick elsewhere until the claim expires). SUCCESS."""

    INPUT_PORTS = {"target": port(tuple, "coarse cell (I, J)"), "utility": port(float, "the target's utility")}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        self.ctx.policy.claim(self.ctx, tuple(self.inp("target")), float(self.inp("utility")))
        return Status.SUCCESS


class PlanRoute(Leaf):
    """Plan a route on the 30 cm map to ``target``, cut at the first unknown or undetermined
    cell on the way (which becomes the target), crossing the ``opened`` cells as if free and
    avoiding the steps where earlier routes were stopped (``RobotContext.blocked``) while it can.
    SUCCESS with ``moves`` ((turn, walk) pairs) and ``route_target``; FAILURE when the target
    cannot be reached."""

    INPUT_PORTS = {
        "target": port(tuple, "coarse cell (I, J)"),
        "opened": port(frozenset, "coarse cells to cross as if free (PickTarget's); unwired: none",
                       default=frozenset(), required=False),
    }
    OUTPUT_PORTS = {
        "moves": port(list, "(turn rad, walk m) per straight segment"),
        "route_target": port(tuple, "the cell the route ends at (the cut target)"),
    }

    def act(self) -> Status:
        target = tuple(self.inp("target"))
        pose = self.ctx.pose()
        policy = self.ctx.policy
        opened = self.inp("opened", frozenset())
        route = plan_route(self.ctx.planning_map(opened), pose, target, passable=policy.passable,
                           stop_at=policy.stop_at, avoid=self.ctx.blocked.steps)
        if route is None:
            return self.fail(f"no route to {target}")
        self.out("moves", route.moves(pose, via_centre=self._via_centre(route, pose)))
        self.out("route_target", tuple(route.target))
        self.feedback_message = f"{len(route.cells)} cells to {route.target}" + (" (cut)" if route.cut else "")
        return Status.SUCCESS

    def _via_centre(self, route, pose) -> bool:
        """Go to the start cell's centre first when the start cell is passable and the policy
        lets that short walk through (``walk_on_known_free``: it is over confirmed-free ground)."""
        if not (route.centre_first and route.waypoints):
            return False
        cx, cy = route.waypoints[0]
        toward = Pose2D(pose.x, pose.y, math.atan2(cy - pose.y, cx - pose.x))
        return bool(self.ctx.policy.walk_on_known_free(self.ctx, toward, math.hypot(cx - pose.x, cy - pose.y)))


class BeginRoute(Leaf):
    """Reset the ``blocked`` flag before the first segment of a route. SUCCESS."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"blocked": port(bool, "false: nothing has stopped the route yet")}

    def act(self) -> Status:
        self.out("blocked", False)
        return Status.SUCCESS


class FaceGridAxis(Leaf):
    """The turn that points the robot along the nearest map axis, so that its footprint and the
    survey's four neighbours line up with the 30 cm cells (half-way between two, after a
    diagonal segment, in the sense against the sum of turns, ``sense_against``). SUCCESS with
    ``turn``."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {"turn": port(float, "turn to the nearest axis heading (rad)")}

    def act(self) -> Status:
        theta = self.ctx.pose().theta
        quarter = math.pi / 2.0
        k = theta / quarter
        if abs(abs(k - math.floor(k)) - 0.5) < ANGLE_TIE:  # half-way between two axes: a tie
            axis = math.floor(k) + (1 if sense_against(self.ctx.turned) > 0 else 0)
        else:
            axis = round(k)
        self.out("turn", float(wrap_angle(axis * quarter - theta)))
        return Status.SUCCESS


class NoteTargetReached(Leaf):
    """Count a visit to the route's target (a target visited ``Tuning.max_target_visits``
    times and still undetermined is given up) and release its claim. SUCCESS.

    With a policy that ``avoids_stopped_steps``, a stopped route (``blocked``) notes the step it
    could not take, from the robot's coarse cell into the cell one coarse cell ahead
    (``RobotContext.blocked``); later routes avoid it while another way exists (``PlanRoute``).
    A stop more than one cell short of the target, at a step not noted before, is no visit: the
    robot did not get there, and a route that avoids the step may (a stop next to the target is
    a visit: it got as near as the obstacle lets it). A step already noted (no route avoided it)
    counts as a visit, as before, so a robot that cannot get anywhere still gives its targets up
    in the end."""

    INPUT_PORTS = {
        "route_target": port(tuple, "the cell the route ended at"),
        "blocked": port(bool, "true when the sonar or a contact stopped the route; unwired: false",
                        default=False, required=False),
        "walked_to": port(Pose2D, "where the route's last walk ended (map frame)", required=False),
    }
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        target = tuple(self.inp("route_target"))
        if not self._stopped_short(target):
            self.ctx.visits[target] += 1
        self.ctx.policy.release(self.ctx)
        return Status.SUCCESS

    def _stopped_short(self, target: tuple[int, int]) -> bool:
        """Note the step a stopped route could not take; True when that step is new and the
        robot stands more than one cell from ``target``."""
        if not (self.ctx.policy.avoids_stopped_steps and self.inp("blocked", False)):
            return False  # (not blocked: no walk may have written walked_to)
        end = self.inp("walked_to")
        here, ahead = self.ctx.coarse_cell(end), self.ctx.coarse_cell(end.ahead(COARSE_SIZE))
        if ahead == here or not self.ctx.blocked.note(here, ahead):
            return False
        self.feedback_message = f"stopped at {here} -> {ahead}, short of {target}"
        return max(abs(here[0] - target[0]), abs(here[1] - target[1])) > 1
