"""What a leaf may ask of the exploration policy: the one declared interface, every hook once.

The tree (``trees/explore.xml``) is the same for every policy; a few of its leaves ask the
robot's policy (``RobotContext.policy``) what to decide. This protocol is the single place that
names those questions; the policies themselves live in ``bt_nao.policies`` (a layer above the
leaves, which never import it), one module each. Which leaf asks what:

- ``skip_survey`` (``IsSurroundingKnown``): whether to survey at all;
- ``survey_plan`` (``PlanSurvey``): the turn before each look;
- ``survey_update`` (``MarkSurvey``): the mark of the strip ahead from one look;
- ``side_marks`` (``MarkSurvey``): marks beside that strip from the same look;
- ``moving_marks`` (``MarkWhileMoving``): marks from a reading taken on the move;
- ``choose_direction`` (``ChooseDirection``): the adjacent area to walk into;
- ``pick_target`` (``PickTarget``): a farther cell to go to (a ``Pick``);
- ``claim`` (``ClaimTarget``): telling the team about it;
- ``release`` (``NoteTargetReached``, ``DeclareFinished``): withdrawing that claim;
- ``passable``, ``stop_at`` (``PlanRoute``): the coarse states a route crosses / is cut at;
- ``avoids_stopped_steps`` (``NoteTargetReached``): whether a stopped route's step is noted (and
  then avoided by later routes) and is no visit when the stop was short of the target;
- ``stop_distance`` (``WalkDiscover``): how near an echo stops a walk;
- ``walk_on_known_free`` (``WalkDiscover``, ``PlanRoute``): a walk the sonar may not stop;
- ``obstacle_gaps`` (``MarkObstacle``): how far ahead each half of the footprint is marked free;
- ``obstacle_reach`` (``MarkObstacle``): the depth of an obstacle block.

Data that flows from one decision to a later leaf travels on blackboard ports, never on the
context: ``PickTarget`` writes the ``Pick``'s cell, utility and opened cells on ``target``,
``utility`` and ``opened``, which ``ClaimTarget`` and ``PlanRoute`` read.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell
from bt_nao.map.updates import MapUpdate

if TYPE_CHECKING:  # the context holds the policy: a type, not an import cycle
    from bt_nao.behaviours.context import RobotContext


@dataclass(frozen=True)
class Pick:
    """A target the policy picked: the coarse ``cell`` (I, J), its ``utility`` (what a claim
    announces; 0 for a policy without claims) and the obstacle-marked coarse cells a route to it
    may cross as if free (``opened``: a robot walled in by its own marks, see
    ``CoordinatedPolicy.pocket_openings``)."""

    cell: tuple[int, int]
    utility: float = 0.0
    opened: frozenset[tuple[int, int]] = frozenset()


class Policy(Protocol):
    """The swappable decisions of the one lifecycle tree (see the module docstring)."""

    name: str
    passable: Iterable[Cell]  # the coarse states a route may cross
    stop_at: Iterable[Cell]  # the coarse states a route is cut at (the first one met after the start)
    avoids_stopped_steps: bool  # see the module docstring and ``RobotContext.blocked``

    def skip_survey(self, ctx: RobotContext) -> bool:
        """True: nothing around is left to learn, do not survey."""

    def survey_plan(self, ctx: RobotContext) -> list[float]:
        """The turn (rad) before each look of the survey."""

    def survey_update(self, ctx: RobotContext, pose: Pose2D, left: float, right: float) -> MapUpdate:
        """The mark one look makes ahead, given how far ahead (m, from the base centre along the
        heading) the left and right halves of the footprint's width are proven empty."""

    def side_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float) -> list[MapUpdate]:
        """Marks beside the strip ahead from the same look (raw nearest echoes, m from each
        transducer)."""

    def moving_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float, *,
                     lag: float) -> list[MapUpdate]:
        """Marks from a reading taken while walking or turning (raw nearest echoes, m from each
        transducer), the body at ``pose`` now and the reading ``lag`` s old."""

    def choose_direction(self, ctx: RobotContext) -> float | None:
        """The turn toward the adjacent area to explore next, or None when there is none."""

    def pick_target(self, ctx: RobotContext) -> Pick | None:
        """A coarse cell to go to, or None: nothing reachable is left (the robot finishes)."""

    def claim(self, ctx: RobotContext, target: tuple[int, int], utility: float) -> None:
        """Tell the team this robot is heading for ``target`` (a policy without claims: nothing)."""

    def release(self, ctx: RobotContext) -> None:
        """Withdraw this robot's claim, if any."""

    def stop_distance(self, ctx: RobotContext) -> float:
        """A walk stops when an echo is nearer than this (m, from the transducer)."""

    def obstacle_gaps(self, ctx: RobotContext, left: float, right: float) -> tuple[float, float]:
        """How far ahead (m, from the base centre along the heading) the left and right halves
        of the footprint's width are marked free, and their obstacle blocks begin, after a walk
        stopped, given how far each half is proven empty (``along_distance``; inf: no echo)."""

    def obstacle_reach(self, ctx: RobotContext) -> float:
        """The depth (m) of the obstacle block marked at the sonar distance."""

    def walk_on_known_free(self, ctx: RobotContext, pose: Pose2D, distance: float) -> bool:
        """Whether a walk of ``distance`` from ``pose`` may ignore the sonar's stop rule (a bump
        still stops it)."""
