"""What every leaf of one robot's tree shares: its body, its map, its outbox and its memory.

The tree's leaves are small and stateless between runs; the state that must outlive a leaf (the
map frame fixed by the negotiation, the negotiation record, the claims heard from the team,
the targets already tried) lives here, one ``RobotContext`` per robot. The agent fills the inbox
side (start order, negotiation and claim messages) from the bus; the leaves use the outbox side
(``publish``) so they never touch the bus or the message types themselves.

Every map change goes through :meth:`RobotContext.publish`: the same ``MapUpdate`` is applied to
the local map with ``writers.apply`` and handed to the outbox, which sends it as one
``map_update_t``, so every copy of the map is written by the one writer.
"""

from __future__ import annotations

import logging
import random
from collections import Counter
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from bt_nao.behaviours.claims import ClaimBook
from bt_nao.behaviours.echoes import EchoVote, sonar_names
from bt_nao.behaviours.negotiation_state import Negotiation
from bt_nao.behaviours.policy import Policy
from bt_nao.behaviours.tuning import Tuning
from bt_nao.bodies.base import Body
from bt_nao.geometry import Pose2D
from bt_nao.localisation import Localiser
from bt_nao.map import Cell, CoarseMap, TiledMap, apply
from bt_nao.map.updates import MapUpdate, UpdateKind

log = logging.getLogger(__name__)


class Outbox(Protocol):
    """What the leaves may send; the agent implements it over its Link."""

    def map_update(self, update: MapUpdate) -> None: ...

    def negotiation(self, step: str, odom: Pose2D | None = None, number: int = 0, round_: int = 0,
                    winner: str = "") -> None: ...

    def claim(self, target: tuple[int, int], expiry: float, utility: float, release: bool = False) -> None: ...


class NullOutbox:
    """An outbox that sends nothing (a robot alone without a bus, unit tests)."""

    def map_update(self, update: MapUpdate) -> None:
        pass

    def negotiation(self, step: str, odom: Pose2D | None = None, number: int = 0, round_: int = 0,
                    winner: str = "") -> None:
        pass

    def claim(self, target: tuple[int, int], expiry: float, utility: float, release: bool = False) -> None:
        pass


@dataclass
class BlockedSteps:
    """The steps this robot's routes could not take: standing in coarse cell A and walking toward
    its neighbour B, the sonar or a contact stopped the walk. Routes avoid them (``plan_route``'s
    ``avoid``) while another way exists.

    Why: trying the same step again changes nothing when B is confirmed free (an obstacle mark
    cannot land on O) and the echo comes from beside the path. Counted as a visit of the route's
    target instead, each attempt gave up another target, and a robot standing by a wall gave up
    every target in a few simulated seconds and finished with the room unexplored (measured:
    gen:U:7, coverage 0.93). A step, not a cell: B may be open from its other sides."""

    steps: set[tuple[tuple[int, int], tuple[int, int]]] = field(default_factory=set)

    def note(self, start: tuple[int, int], into: tuple[int, int]) -> bool:
        """Record that a walk from cell ``start`` toward cell ``into`` was stopped; False when
        that step was known already (the route had no other way)."""
        step = (start, into)
        known = step in self.steps
        self.steps.add(step)
        return not known


class PlanningView:
    """A CoarseMap as routes and target searches see it: the ``given_up`` cells are never again
    a target or a place to cut a route (they were reached and could not be resolved).

    A given-up cell with an obstacle mark (H or XH) among its fine cells reads as H (e.g. a cell
    straddling a wall: not a way through); one without reads as O: nothing was ever seen there
    that stops a robot, so it stays passable (reading it as H could wall a robot in where it
    stands, and a finished robot with work left is worse than a route the sonar then guards).
    The ``opened`` cells read as O: a policy opens the obstacle-marked cells around a robot
    walled in by them (``Pick.opened``, see ``CoordinatedPolicy.pocket_openings``).
    Duck-types the part of CoarseMap that ``plan_route`` and the policies use."""

    def __init__(self, coarse: CoarseMap, given_up: set[tuple[int, int]],
                 opened: set[tuple[int, int]] | frozenset = frozenset()) -> None:
        self.coarse = coarse
        self.cell_of, self.centre = coarse.cell_of, coarse.centre
        # what each given-up or opened cell reads as, in place of its coarse state
        self.overrides = {cell: self._reads_as(cell) for cell in given_up}
        self.overrides.update((cell, Cell.O) for cell in opened)

    def _reads_as(self, cell: tuple[int, int]) -> Cell:
        i0, j0, i1, j1 = self.coarse.fine_box(*cell)
        fine = self.coarse.fine.read(i0, j0, i1, j1)
        return Cell.H if bool(((fine == Cell.H) | (fine == Cell.XH)).any()) else Cell.O

    def bounds(self) -> tuple[int, int, int, int] | None:
        return self.coarse.bounds()

    def state(self, i: int, j: int) -> Cell:
        return self.overrides.get((i, j)) or self.coarse.state(i, j)

    def read(self, i0: int, j0: int, i1: int, j1: int) -> np.ndarray:
        out = self.coarse.read(i0, j0, i1, j1)
        for (i, j), state in self.overrides.items():
            if i0 <= i < i1 and j0 <= j < j1:
                out[i - i0, j - j0] = state
        return out


@dataclass
class RobotContext:
    """One robot's shared state (see the module docstring)."""

    name: str
    body: Body
    map: TiledMap
    tuning: Tuning = field(default_factory=Tuning)
    team: list[str] = field(default_factory=list)
    start_pose: Pose2D = Pose2D()
    # deployment-frame start pose of each teammate (the arrangement is configuration)
    team_poses: dict[str, Pose2D] = field(default_factory=dict)
    outbox: Outbox = field(default_factory=NullOutbox)
    rng: random.Random = field(default_factory=random.Random)
    policy: Policy | None = None  # the decisions the leaves ask for (bt_nao.policies implements them)
    # the pose estimator fed by the agent every tick; None: raw odometry through map_frame
    localiser: Localiser | None = None
    # sonar-proven free distances shrink by this many position standard deviations, at most mark_limit (m)
    mark_sigmas: float = 2.0
    mark_limit: float = 0.025
    # set by the agent from the bus
    start_ordered: bool = False
    # set by the lifecycle
    init_odom: Pose2D = Pose2D()  # the odometry sent in INIT_NEGO: the start odometry (not zero on a NAO)
    nego_nonce: int = 0  # this life's INIT_NEGO nonce (a WELCOME answering it is for us)
    map_frame: Pose2D | None = None  # T_map_odom = inverse(P_winner) * P_self * inverse(init_odom)
    winner: str | None = None
    finished: bool = False
    visits: Counter = field(default_factory=Counter)  # coarse target -> times reached
    blocked: BlockedSteps = field(default_factory=BlockedSteps)  # steps where routes were stopped
    turned: float = 0.0  # sum of every commanded turn (rad): what a turn-scale error grows with
    peer_poses: dict[str, Pose2D] = field(default_factory=dict)  # map frame, from the bus
    crashes: list[tuple[str, str]] = field(default_factory=list)  # (leaf, message), for the report
    coarse: CoarseMap = field(init=False)
    negotiation: Negotiation = field(init=False)
    claims: ClaimBook = field(init=False)
    echo_vote: EchoVote = field(init=False)
    _coarse_version: int = field(default=-1, init=False)

    def __post_init__(self) -> None:
        if not self.team:
            self.team = [self.name]
        if self.name not in self.team:
            raise ValueError(f"robot {self.name!r} is not in its team {self.team}")
        self.coarse = CoarseMap(self.map)
        self.negotiation = Negotiation(self.name, list(self.team), self.tuning.tie_tolerance)
        self.claims = ClaimBook(self.name)
        self.echo_vote = EchoVote(sonar_names(self.body), self.tuning.sonar_votes)

    # -- sensing -----------------------------------------------------------------------------
    def echoes(self) -> tuple[float, float]:
        """The nearest left and right echoes (m; 0.0 presence, inf nothing in range) by the
        vote of the latest readings (``Tuning.sonar_votes``, ``echoes.EchoVote``); the body's
        latest reading is fed to the vote first (the agent feeds it every tick, so the vote
        holds the latest readings, not those of the last leaf that asked)."""
        self.echo_vote.feed(self.body.sonar())
        return self.echo_vote.distances()

    # -- poses -------------------------------------------------------------------------------
    def pose(self) -> Pose2D:
        """The robot's pose in the map frame (the odometry frame until CorrectFrame ran): the
        localiser's estimate, or the odometry through ``map_frame`` without a localiser."""
        if self.localiser is not None:
            return self.localiser.pose(self.map_frame)
        odom = self.body.odometry()
        return self.map_frame * odom if self.map_frame is not None else odom

    def pose_margin(self) -> float:
        """How much a sonar-proven free distance gives up for the pose's uncertainty (m), where
        free space meets an echo: ``mark_sigmas`` position standard deviations, at most
        ``mark_limit`` (0 without a localiser)."""
        if self.localiser is None:
            return 0.0
        return min(self.mark_limit, self.mark_sigmas * self.localiser.position_sigma())

    def now(self) -> float:
        return self.body.now()

    # -- the map -----------------------------------------------------------------------------
    def publish(self, update: MapUpdate) -> None:
        """Apply ``update`` to the local map with the one writer, then send the same object.

        A write the map refuses (ValueError: beyond its extent, non-finite) is logged and not
        sent, so no peer receives what this robot could not write.
        """
        try:
            apply(self.map, update)
        except ValueError as exc:
            log.warning("%s: map refused %s: %s", self.name, update.text(), exc)
            return
        self.outbox.map_update(update)

    def footprint_update(self, kind: UpdateKind, pose: Pose2D, **kwargs: float | Pose2D | None) -> MapUpdate:
        """A MapUpdate with this body's footprint (width x length). Not shrunk for the pose's
        uncertainty: where the footprint meets an echo, the sonar-proven distances already give
        ``pose_margin()`` up (``along_distance``, the cones' marks), and the rest of it is ground
        the body stood on or walked over. Shrinking every side, as before, left twice the margin
        unknown between strips walked side by side on the 30 cm grid, slivers that called the
        robots back: the README's main job took 3566 simulated s, 2083 s without."""
        spec = self.body.spec
        return MapUpdate(kind=kind, pose=pose, width=spec.width, length=spec.length, **kwargs)  # type: ignore[arg-type]

    def coarse_map(self) -> CoarseMap:
        """The 30 cm map, recomputed only for tiles changed since the last call."""
        if self._coarse_version != self.map.version:
            self.coarse.update()
            self._coarse_version = self.map.version
        return self.coarse

    def given_up(self) -> set[tuple[int, int]]:
        """Targets reached ``Tuning.max_target_visits`` times without being resolved."""
        limit = self.tuning.max_target_visits
        return {cell for cell, n in self.visits.items() if n >= limit}

    def planning_map(self, opened: set[tuple[int, int]] | frozenset = frozenset()) -> PlanningView:
        """The coarse map as routes and target searches see it, ``opened`` cells read as free
        (see ``PlanningView``)."""
        return PlanningView(self.coarse_map(), self.given_up(), opened)

    def coarse_cell(self, pose: Pose2D | None = None) -> tuple[int, int]:
        p = pose if pose is not None else self.pose()
        return self.coarse.cell_of(p.x, p.y)

    # -- the body ----------------------------------------------------------------------------
    def front_offset(self) -> float:
        """Distance from the base centre to the footprint's front edge (m)."""
        return self.body.spec.length / 2.0

    def motion_timeout(self, distance: float = 0.0, angle: float = 0.0) -> float:
        """How long a walk/turn may take before it counts as stuck (s)."""
        spec = self.body.spec
        duration = abs(distance) / max(spec.max_speed, 1e-6) + abs(angle) / max(spec.max_turn_rate, 1e-6)
        return duration * self.tuning.motion_timeout_factor + self.tuning.motion_timeout_slack

