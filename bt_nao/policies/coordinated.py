"""The ``coordinated`` policy (ours, the default): the seed's lifecycle, targets by information
gain, claims shared with the team.

Targets are scored by expected information gain (unknown area a survey there would reveal)
minus ``distance_weight`` times the geodesic distance on the coarse map; the chosen target is
claimed on BTNAO_CLAIM with an expiry, and cells claimed by (or near) a teammate are avoided
while the claim lasts. A survey look confirms free the footprint-wide strip the sonar proves
empty (up to ``survey_free_reach``, right up to a wall) and marks suspected free the rest of each
sonar cone its nearest echo proves empty (``map.marks.wing_marks``), and, when
``moving_reach`` is set, all of each cone of the readings taken on the move
(``map.marks.cone_marks``, asked by ``MarkWhileMoving``); suspected obstacle only
when something is right in front; surveys look only where unknown cells are left. Suspected
free counts as explored: targets are cells with a frontier (unknown fine cells next to free or
suspected-free ones, see ``reach.frontier_cells``) or a suspected obstacle, a route is cut only
at X or XH, adjacent steps go only toward X or XH. Walks stop at ``stop_distance`` (0.20 m), a
stopped walk marks its far half free no farther than a grazing wall could allow
(``obstacle_gaps``), and an echo does not stop a walk over confirmed-free ground
(``areas.walked_ahead``); a robot walled into a pocket by obstacle-marked cells may route across
the mostly free ones around it (``pocket_openings``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np
from scipy import ndimage

from bt_nao.behaviours.context import RobotContext
from bt_nao.behaviours.echoes import side_sonars
from bt_nao.behaviours.policy import Pick
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell
from bt_nao.map.cells import COARSE_SIZE
from bt_nao.map.coarse import CoarseMap
from bt_nao.map.marks import adds_unknown, cone_marks, wing_marks
from bt_nao.map.updates import MapUpdate
from bt_nao.policies.areas import Area, adjacent_areas, walked_ahead
from bt_nao.policies.reach import FOUR, Region, frontier_cells, geodesic, region
from bt_nao.policies.seed import SeedPolicy
from bt_nao.policies.sweep import SweepTuning, sweep_update
from bt_nao.policies.tours import shortest_tour


@dataclass(frozen=True)
class CoordinatedTuning(SweepTuning):
    """The coordinated policy's numbers."""

    # 10 cm between the footprint's front edge and an echo straight ahead (the transducers sit
    # 10 cm behind it), so a robot on the 30 cm grid gets through a 0.7 m doorway, whose jambs a
    # 0.30 m stop distance sees from either cell centre.
    stop_distance: float = 0.20
    # Thinner than the source's block, so the block of a thin wall seen from one room does not
    # hide the next room's free cells behind it (a sonar sees a surface, not a depth).
    obstacle_reach: float = 0.20
    # rad: a wall met at less than this sends no echo back (the sonar's 75-degree incidence
    # limit); it bounds how far beyond the nearer echo a stopped walk marks free (``obstacle_gaps``).
    grazing_angle: float = math.radians(15.0)
    # A survey look confirms free (O) the strip the sonar proves empty, up to this far ahead of
    # the footprint.
    survey_free_reach: float = 1.5
    # The XO marked beside that strip (``wing_marks``) stays within this fraction of each sonar
    # cone's half angle.
    survey_fan_fraction: float = 0.8
    # Claims expire after this long unless renewed.
    claim_ttl: float = 60.0
    # Utility = information gain (unknown coarse cells around the target, suspected ones
    # counting ``suspected_gain``) minus this many per metre of geodesic route ...
    distance_weight: float = 0.5
    suspected_gain: float = 0.5
    # ... minus ``crowd_weight`` per teammate (its claim or its last pose) within
    # ``crowd_radius`` coarse cells (Chebyshev) of the target.
    crowd_weight: float = 2.0
    crowd_radius: int = 2
    # A robot with no candidate left may route across the obstacle-marked cells around it that
    # are at least this fraction confirmed free (``pocket_openings``).
    pocket_free_fraction: float = 0.5
    # A walk over confirmed-free ground ignores echoes unless a teammate was last seen within
    # this much of the walk's reach (``walked_ahead``).
    peer_clearance: float = 0.5
    # Marks on the move (``moving_marks``): each cone's XO reaches at most this far from its
    # transducer (0: no marks on the move, the default), stops this much short of the echo (the
    # sonar's own error; the pose's margin comes on top), stays within this fraction of the
    # cone's half angle, in bands this deep; a band with fewer unknown fine cells than this is
    # not sent (it would say nothing new). Off by default because, measured on 13 suite rooms
    # with noise off, 1.5 m made T90 shorter but T98 and the final coverage worse (the robots
    # skip the surveys whose strips confirm free ground right up to the walls): docs/benchmarks.md.
    moving_reach: float = 0.0
    moving_margin: float = 0.02
    moving_fan_fraction: float = 0.8
    moving_band_depth: float = 0.15
    moving_min_new_cells: int = 50


class CoordinatedPolicy(SeedPolicy):
    """Information gain minus geodesic distance, with claims (see the module docstring)."""

    name = "coordinated"
    TUNING: ClassVar[type[CoordinatedTuning]] = CoordinatedTuning
    tuning: CoordinatedTuning
    # Suspected free (XO) is what a survey proved empty: the coordinated policy does not go and
    # stand on it, so a route is not cut there and it is no target (see ``pick_target``).
    stop_at = (Cell.X, Cell.XH)
    # A stopped route's step is avoided by later routes, and a stop short of the target is no
    # visit (``NoteTargetReached``): a robot beside a wall gave up every target in seconds.
    avoids_stopped_steps = True

    def __init__(self, tuning: CoordinatedTuning | None = None) -> None:
        super().__init__(tuning)
        self._tried_at: tuple[float, float] | None = None  # where choose_direction last chose
        self._tried: set[int] = set()  # the headings (quarter turns) chosen from there

    def choose_direction(self, ctx: RobotContext) -> float | None:
        """The source's rule, but an area counts as undetermined by its unknown (X) and
        suspected-obstacle (XH) cells only (suspected free is taken as explored): a suspected
        obstacle first, else the smallest turn; None when no area is left.

        A direction already chosen from this very position is not chosen again until the robot
        has moved: the walk toward it did not get anywhere (something right in front), and
        choosing it again would loop without time passing."""
        pose = ctx.pose()
        here = (round(pose.x, 2), round(pose.y, 2))
        if self._tried_at != here:
            self._tried_at, self._tried = here, set()
        frac = self.tuning.undetermined_fraction
        quarter = math.pi / 2

        def heading(a: Area) -> int:
            return round(math.remainder(pose.theta + a.turn, 2 * math.pi) / quarter) % 4

        open_areas = [a for a in adjacent_areas(ctx, self.tuning.survey_reach) if a.total
                      and heading(a) not in self._tried and a.unknown + a.suspected_obstacle >= frac * a.total]
        if not open_areas:
            return None
        suspected = [a for a in open_areas if a.suspected_obstacle >= frac * a.total]
        best = min(suspected or open_areas, key=lambda a: abs(a.turn))
        self._tried.add(heading(best))
        return best.turn

    def skip_survey(self, ctx: RobotContext) -> bool:
        """Skip when no neighbouring area has any unknown (X) cell left to reveal."""
        return not self.survey_plan(ctx)

    def survey_plan(self, ctx: RobotContext) -> list[float]:
        """Look only toward the neighbours with unknown cells left, in the order that turns
        least (see ``shortest_tour``)."""
        wanted = [a.turn for a in adjacent_areas(ctx, self.tuning.survey_reach) if a.unknown > 0]
        return shortest_tour(wanted, ctx.turned)

    def walk_on_known_free(self, ctx: RobotContext, pose: Pose2D, distance: float) -> bool:
        """A walk entirely over confirmed-free ground (see ``walked_ahead``) cannot meet a
        static obstacle, so an echo then comes from beside the path (the sonar cones are 110
        degrees wide in all) and does not stop it: otherwise a robot standing off a cell centre
        near a wall or a door jamb can be unable to take any route out."""
        return walked_ahead(ctx, pose, distance, self.tuning.peer_clearance)

    def survey_update(self, ctx: RobotContext, pose: Pose2D, left: float, right: float) -> MapUpdate:
        """The strip the sonar proves empty ahead (up to ``survey_free_reach``) confirmed free:
        ``FREE from X to X'``, X' where the footprint would stand with its front edge at the
        nearer echo (the footprint fits there). Confirmed, not suspected, because a 30 cm
        obstacle block marked from the far side of a thin wall, or at a wall met at an angle,
        outranks XO and would hide free cells that the sonar has seen empty. XH as in the
        source when less than ``min_free_reach`` is proven (something is right in front)."""
        return sweep_update(ctx, pose, left, right, self.tuning, self.tuning.survey_free_reach, confirm=True)

    def obstacle_gaps(self, ctx: RobotContext, left: float, right: float) -> tuple[float, float]:
        """Each half up to its own distance, but no farther than the nearer distance over
        tan(``grazing_angle``): the farther half's echo says nothing of a wall that the nearer
        half sees and that runs on across the strip at a grazing angle, where it sends no echo
        back; such a wall, met at less than ``grazing_angle``, cannot reach the far half sooner.
        Measured: walks stopped on a diagonal next to a wall marked the far half free up to 2.7 m
        ahead, through that wall (gen:rect:2 false-free 0.57 %, 1178 cells from one mark). No
        echo (inf) stays inf: the writer then takes the other half's distance."""
        cap = min(left, right) / math.tan(self.tuning.grazing_angle)
        left, right = (min(d, cap) if math.isfinite(d) else d for d in (left, right))
        return left, right

    def side_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float) -> list[MapUpdate]:
        """The rest of what the look proves empty, beside the strip (``map.marks.wing_marks``)."""
        t, spec = self.tuning, ctx.body.spec
        looks = [(s, echo) for s, echo in zip(side_sonars(ctx.body), (echo_left, echo_right), strict=True) if s]
        return wing_marks(pose, looks, spec.length, spec.width, fan_fraction=t.survey_fan_fraction,
                          margin=ctx.tuning.obstacle_margin, pose_margin=ctx.pose_margin(),
                          free_reach=t.survey_free_reach, depth=t.survey_reach, min_width=t.min_free_reach)

    def moving_marks(self, ctx: RobotContext, pose: Pose2D, echo_left: float, echo_right: float, *,
                     lag: float) -> list[MapUpdate]:
        """All of each cone the reading's nearest echoes prove empty, as XO (``cone_marks``):
        shrunk by the pose's margin, the sonar's and how far the body may have walked since the
        reading (``lag``), narrowed by how far it may have turned; bands that would add fewer than
        ``moving_min_new_cells`` unknown cells are left out."""
        t, spec = self.tuning, ctx.body.spec
        looks = [(s, echo) for s, echo in zip(side_sonars(ctx.body), (echo_left, echo_right), strict=True) if s]
        marks = cone_marks(pose, looks, fan_fraction=t.moving_fan_fraction, reach=t.moving_reach,
                           margin=t.moving_margin + ctx.pose_margin() + spec.max_speed * lag,
                           depth=t.moving_band_depth, min_width=t.min_free_reach,
                           angle_slack=spec.max_turn_rate * lag)
        return [m for m in marks if adds_unknown(ctx.map, m, t.moving_min_new_cells)]

    def utilities(self, ctx: RobotContext, reg: Region) -> dict[tuple[int, int], float]:
        """Utility of every candidate: unknown coarse cells in its 3 x 3 neighbourhood (suspected
        ones count ``suspected_gain``) minus ``distance_weight`` per metre of route."""
        s, t = reg.states, self.tuning
        unknown = ndimage.convolve((s == Cell.X).astype(float), np.ones((3, 3)), mode="constant", cval=1.0)
        suspected = ndimage.convolve(((s == Cell.XO) | (s == Cell.XH)).astype(float), np.ones((3, 3)), mode="constant")
        gain = unknown + t.suspected_gain * suspected
        dist = geodesic(reg) * COARSE_SIZE
        out = {}
        for a, b in np.argwhere(reg.candidates & np.isfinite(dist)):
            out[reg.cell(a, b)] = float(gain[a, b] - t.distance_weight * dist[a, b])
        return out

    def pocket_openings(self, ctx: RobotContext, reg: Region) -> frozenset[tuple[int, int]]:
        """The obstacle-marked cells around the reachable region that are mostly confirmed free
        (O, at least ``pocket_free_fraction``), for when no candidate is reachable: the robot
        stands on free ground, and obstacle marks that spill into cells (blocks stamped at
        oblique echoes or from a wall beside the path, a given-up cell) can wall it into a
        pocket of a few cells, in a narrow corridor for instance, and it must not finish with
        work left. Routes may then cross them (``Pick.opened``); the walk is still guarded by
        the sonar."""
        ring = ndimage.binary_dilation(reg.reach, structure=FOUR) & ~reg.reach & (reg.states == Cell.H)
        out = set()
        for a, b in np.argwhere(ring):
            i, j = reg.cell(a, b)
            fine = ctx.map.read(*CoarseMap.fine_box(i, j))
            if (fine == Cell.O).mean() >= self.tuning.pocket_free_fraction:
                out.add((i, j))
        return frozenset(out)

    def region(self, ctx: RobotContext, opened: frozenset[tuple[int, int]] = frozenset()) -> Region:
        """The reachable region whose candidates are cells with a frontier (``frontier_cells``)
        or a suspected obstacle to check: a cell whose only unknown part lies behind an obstacle
        mark is not worth a trip, and neither is one that is only suspected free."""
        reg = region(ctx, self.passable, self.stop_at, opened)
        reg.candidates &= frontier_cells(ctx, reg) | (reg.states == Cell.XH)
        return reg

    def pick_target(self, ctx: RobotContext) -> Pick | None:
        """The best-scoring candidate not claimed by a teammate (any candidate when all are),
        with the pocket's openings when the robot had to open some to reach it."""
        opened: frozenset[tuple[int, int]] = frozenset()
        reg = self.region(ctx)
        utility = self.utilities(ctx, reg)
        if not utility:
            opened = self.pocket_openings(ctx, reg)
            if opened:
                reg = self.region(ctx, opened)
                utility = self.utilities(ctx, reg)
        if not utility:
            return None
        now, t = ctx.now(), self.tuning
        taken = ctx.claims.taken_by_others(now, utility)
        others = [c.target for c in ctx.claims.active(now).values() if c.sender != ctx.name]
        others += [ctx.coarse.cell_of(p.x, p.y) for p in ctx.peer_poses.values()]

        def score(cell: tuple[int, int]) -> float:
            crowd = sum(1 for o in others if max(abs(o[0] - cell[0]), abs(o[1] - cell[1])) <= t.crowd_radius)
            return utility[cell] - t.crowd_weight * crowd

        free = [c for c in utility if c not in taken]
        # Everything claimed: still go somewhere (the best) rather than finish while work is left.
        best = max(free or list(utility), key=lambda c: (score(c), -c[0], -c[1]))
        return Pick(best, utility[best], opened)

    def claim(self, ctx: RobotContext, target: tuple[int, int], utility: float) -> None:
        expiry = ctx.now() + self.tuning.claim_ttl
        ctx.claims.receive(ctx.name, target, expiry, utility)
        ctx.outbox.claim(target, expiry, utility)

    def release(self, ctx: RobotContext) -> None:
        mine = ctx.claims.mine(ctx.now())
        if mine is not None:
            ctx.claims.receive(ctx.name, mine.target, mine.expiry, mine.utility, release=True)
            ctx.outbox.claim(mine.target, mine.expiry, mine.utility, release=True)
