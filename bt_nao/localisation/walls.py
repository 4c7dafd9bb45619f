"""Heading from the walls: the gyro estimator, corrected by the direction of walls walked past.

A straight wall beside a straight walk is ranged by a side sonar at its nearest point in the
cone; as the robot walks the range changes linearly with the distance walked, at a slope that
depends only on the angle between the walk and the wall (``range_slope``), so a least-squares
line through one transducer's readings of one walk gives the wall's direction relative to the
robot to a fraction of a degree, whatever the robot's position. The map frame's wall
directions are learnt from the first walls seen; a later wall whose direction falls within
``wall_gate`` of a learnt one corrects the heading by a Kalman update (``WallAligned``), and
the same filter learns the gyro's bias from how the heading drifted between walls. Walls of
an indoor room mostly meet at right angles, so a learnt direction also stands for the three
at 90 degrees from it (``wall_period``); a box side at another angle falls outside the gate.

The same fits measure the odometry's distance scale (walls walked toward) and place the walls
as lines (offsets along their normals) that later walks, and a standing robot's echoes of the
wall ahead, correct the position against; with ``wall_stand_lines`` (a sonar of short range) a
stand before a wall no line describes places a line too.

The room's walls have one set of directions and one place in the shared map frame, so the
robots share what they learnt of them (``shared_directions``, ``hear_direction``,
``shared_lines``, ``hear_line``): a robot that met its first straight wall late, its heading
already off by the gyro's drift, would else learn the room's directions with that error in them
and keep it, and a robot whose position drifted draws its lines where its error put them.

Nothing here is measured against the map: the reference is the walls' own directions and
lines, which do not depend on where the robots' marks put them, so a map drawn with a drifting
pose cannot pull the estimate along with its own errors (what sank ``MonteCarlo`` against the
robots' own map copy). The map only vetoes a stand's echo that a mapped obstacle in front of
the wall may have sent.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from bt_nao.bodies.base import SonarSpec
from bt_nao.geometry import Pose2D, angle_between, wrap_angle
from bt_nao.localisation.config import LocalisationConfig
from bt_nao.localisation.estimator import GyroOdometry, Sensed, SharedDirection, SharedLine
from bt_nao.map import TiledMap
from bt_nao.map.raster import nearest_obstacle

Shared = SharedDirection | SharedLine
MAX_INCIDENCE = math.radians(75.0)  # a wall met more obliquely than this sends no echo back


def cone_incidence(normal: np.ndarray, sonar_yaw: float, half_cone: float) -> np.ndarray:
    """The angle between a wall's normal and the cone's edge nearest it: 0 when the normal lies
    in the cone (the nearest point is the normal's foot), else the incidence at the edge."""
    return np.maximum(angle_between(normal, sonar_yaw) - half_cone, 0.0)


def range_slope(normal: np.ndarray, sonar_yaw: float, half_cone: float) -> np.ndarray:
    """d(range)/d(distance walked) for a straight wall whose normal (from the robot toward the
    wall) points ``normal`` rad from the walking direction, ranged by a transducer pointing
    ``sonar_yaw`` with a cone of half angle ``half_cone``: the nearest point of the wall in
    the cone is the foot of the normal when the normal lies in the cone (range = distance),
    else the cone's edge nearest the normal (range = distance / cos of the angle between
    them). NaN where the wall would be met beyond ``MAX_INCIDENCE`` (no echo)."""
    incidence = cone_incidence(normal, sonar_yaw, half_cone)
    slope = -np.cos(normal) / np.cos(incidence)
    return np.where(incidence <= MAX_INCIDENCE, slope, np.nan)


@dataclass
class _Run:
    """One transducer's readings of one straight walk: (distance walked, range) pairs."""

    start: Pose2D  # odometry where the walk began
    yaw: float  # the gyro's yaw there
    heading: float  # the estimate's heading there (map frame)
    s: list[float] = field(default_factory=list)
    r: list[float] = field(default_factory=list)
    misses: int = 0  # consecutive readings off the line (a spurious or missing echo, or another reflector)
    points: list[tuple[float, float]] = field(default_factory=list)  # the transducer's estimated position, each reading
    started: float = 0.0  # the first reading's time (s)


@dataclass(frozen=True)
class _Piece:
    """A straight piece of a run, fitted: the range's slope per distance walked and its sigma,
    the fitted range at the piece's middle, the transducer's estimated position there, the
    range's sigma, the time of the run's first reading (when ``heading`` was the estimate's) and
    the distance walked over it."""

    sonar: SonarSpec
    heading: float  # the estimate's heading at the walk's start (map frame)
    slope: float
    sigma_slope: float
    range: float
    point: tuple[float, float]
    sigma_range: float
    started: float
    span: float = 0.0  # the distance walked over the piece (m)


@dataclass
class _Line:
    """A wall line through the point ``anchor`` m along it (the normal turned a right angle)
    where it was first seen, at ``rho`` (slot ``slot``) along its normal at ``normal`` rad (map
    frame), seen between ``extent`` (m along it). Its own direction strays from the room's
    learnt one by its bend (slot ``bend``; None when bends are off: a wall is square to the
    others only roughly, ``wall_line_direction_sigma``), so ``t`` m along it from the anchor it
    lies at ``rho - bend t`` along the normal."""

    slot: int
    normal: float
    extent: tuple[float, float]
    bend: int | None
    anchor: float


@dataclass(frozen=True)
class _LineFit:
    """What a piece measures of a wall line: the normal (map frame, rad), the offset ``z`` of the
    measurement ``z = rho + h . x`` of variance ``var``, and the known line it matches with the
    gap ``z - rho`` (None: a new line)."""

    normal: float
    z: float
    h: np.ndarray
    var: float
    match: tuple[_Line, float] | None


@dataclass
class _Sharing:
    """What the teammates' landmarks of one kind (wall directions, or lines) did to the filter:
    the slots that hold a teammate's information, each such slot's own estimate from just before
    (offered on instead of the fused one, so nothing is counted twice), the (teammate, key) pairs
    taken, and how many."""

    foreign: set[int] = field(default_factory=set)
    own_before: dict[int, Shared] = field(default_factory=dict)
    heard: set[tuple[str, int]] = field(default_factory=set)
    taken: int = 0

    def offer(self, slot: int, own: Callable[[], Shared | None]) -> Shared | None:
        """What to offer for ``slot``: its own estimate from before a fusion, nothing for one taken
        from a teammate, else ``own()`` (None: nothing)."""
        if slot in self.own_before:
            return self.own_before[slot]
        return None if slot in self.foreign else own()

    def first(self, sender: str, key: int) -> bool:
        """True (and noted) the first time ``sender``'s ``key`` is heard."""
        if (sender, key) in self.heard:
            return False
        self.heard.add((sender, key))
        return True

    def forget(self, sender: str, key: int) -> None:
        """``sender``'s ``key`` was not taken after all: it may come again."""
        self.heard.discard((sender, key))

    def took(self, slot: int, own: Shared | None = None) -> None:
        """A teammate's landmark went into ``slot``; ``own``: the slot's estimate just before,
        when it was this robot's alone (None: a new slot)."""
        if own is not None and slot not in self.foreign:
            self.own_before.setdefault(slot, own)
        self.foreign.add(slot)
        self.taken += 1


class WallAligned(GyroOdometry):
    """``GyroOdometry`` whose heading is corrected by the walls walked past (see the module
    docstring). A body without sonars or without a gyro is plain ``GyroOdometry``.

    One Kalman filter (error state: the errors are taken out of the estimate, the gyro's bias
    and the scale after each update) holds the heading's error ``e`` (estimate minus truth, 0
    at the start: the map frame is where the robots started), the error ``b`` of the gyro's
    bias (rad/s, once the calibration stand has learnt it), the position's error ``(ex, ey)``,
    the error ``s`` of the odometry's distance scale, the map-frame direction ``D_i`` of every
    wall direction seen (mod ``wall_period``), and the offset ``rho_j`` and the bend ``d_j`` of
    every wall line seen (how far its own direction strays from its ``D_i``: a state of prior
    ``wall_line_direction_sigma``). A wall of line ``j`` measured at ``z`` (the estimated heading
    plus the measured normal) says ``z = D_i + d_j + e``, or ``z = D_i + k_i + d_j + e`` for a
    wall at 90 degrees from the facing ``D_i`` was first seen on, ``k_i`` that direction's skew
    from square (a state with the prior ``wall_square_sigma``); a line's range says
    ``z = rho_j + n_j . (ex, ey)``. The first sightings fix the ``D_i``, ``k_i``, ``d_j`` and
    ``rho_j``; later ones correct the errors: a wall seen again measures the heading against its
    own direction, a wall seen once against the room's to ``wall_line_direction_sigma``. With
    that 0 (the default) lines have no bend, and every wall measures ``D_i + e`` to no better
    than ``wall_direction_floor``.

    While the robot moves ``e`` grows by ``-b`` per second (and by ``wall_heading_walk`` per
    square root of a second), so walls seen at different times measure ``b`` too, and through
    it how far ``e`` had drifted when each ``D_i`` was first seen; standing, the gyro's rate
    measures ``b`` directly. The position's error grows by ``e`` times the distance walked
    across it (a heading ``e`` off turns every step by ``e``) and by ``s`` times the distance
    walked along it, so a walk's error is correlated with the heading and the scale it was
    walked with: a wall direction that corrects the heading, or a wall ahead that corrects the
    scale, also moves the position by what that error had displaced it. A wall line corrects
    the position, the scale and the lines, never the heading (a Schmidt update,
    ``_kalman``): a box face or a notch taken for a wall would else turn the heading by its
    offset over the lever of a walk. A measured direction beyond ``wall_gate`` sigmas (and
    ``wall_gate_floor``) of every known one is a new direction (a box side, another wall),
    not a correction."""

    name = "walls"
    # The error state's slots; the wall directions and lines follow, in the order first seen.
    E, B, X, Y, S = 0, 1, 2, 3, 4
    FIRST_LANDMARK = 5

    def __init__(self, sonars: tuple[SonarSpec, ...], config: LocalisationConfig | None = None) -> None:
        super().__init__(config)
        self.sonars = sonars
        self._runs: dict[str, _Run] = {}
        # [e (rad), b (rad/s), ex, ey (m), s (the scale's error), then every D_i (rad) and rho_j
        # (m)]; the errors are 0 between updates, the landmarks hold their values.
        self._x = np.zeros(self.FIRST_LANDMARK)
        self._p = np.zeros((self.FIRST_LANDMARK, self.FIRST_LANDMARK))
        self._p[self.S, self.S] = self.cfg.wall_scale_sigma ** 2
        self._direction_slots: list[int] = []
        self._facings: dict[int, int] = {}  # direction slot -> the facing it was first seen on (``_facing``)
        self._skews: dict[int, int] = {}  # direction slot -> the slot of its skew from square
        self._shared_directions, self._shared_lines = _Sharing(), _Sharing()  # the teammates'
        self._owns_bias = False  # the filter, not the standing average, holds the gyro's bias
        self.corrections = 0  # heading updates made
        self.scale = 1.0  # true distance per odometry distance, learnt from walls walked toward
        self.scale_updates = 0
        self._raw: Pose2D | None = None  # the last raw odometry
        self._scaled = Pose2D()  # the odometry with its distances scaled by ``scale``
        self._scaling = False  # a scale other than 1 was used: ``_scaled`` is integrated
        # The current straight walk: the gyro's yaw at its start, its displacement before
        # scaling, and its own scale once a wall walked toward measured it (a walk engine's
        # distance error is mostly one draw per walk command).
        self._segment_yaw: float | None = None
        self._segment = np.zeros(2)
        self._segment_scale: float | None = None
        # The walls' lines, for position and, through their bends, for heading; a wall is a
        # segment, and a piece far beyond where a line was seen is another wall.
        self._lines: list[_Line] = []
        self._bends: list[int] = []  # every bend's slot (a line's, or one whose line was not made)
        self.line_updates = 0
        self.stand_updates = 0
        self.stand_lines = 0  # lines a stand made (``wall_stand_lines``)
        self._stands: dict[str, list[float]] = {}  # each transducer's echoes while the robot stands
        grid = np.linspace(-math.pi, math.pi, 7201)
        self._grid = grid
        self._slopes = {s.name: range_slope(grid, s.yaw, s.cone / 2.0) for s in sonars}

    @property
    def directions(self) -> list[float]:
        """The wall directions learnt so far (map frame, rad, mod ``wall_period``)."""
        return [float(self._x[i]) for i in self._direction_slots]

    @property
    def lines(self) -> list[tuple[float, float, float]]:
        """The wall lines learnt so far: (normal, offset, bend) per line (map frame; rad, m, rad):
        the points q with ``(cos normal, sin normal) . q = offset``, and how far the line's own
        direction strays from its wall direction's."""
        return [(line.normal, float(self._x[line.slot]), self._bend(line)) for line in self._lines]

    def shared_directions(self) -> list[SharedDirection]:
        """The wall directions learnt from this robot's own walls alone, for its teammates: a
        direction a teammate's information went into is offered as it was before (so the
        teammate, whose own it then is, gets this robot's part of it and nothing is counted
        twice), one taken from a teammate is not offered, and one of no uncertainty is not
        either. None with ``wall_share`` off (always with exact sensors) or with skews from square
        (``wall_square_sigma``: a direction then depends on the facing it was learnt on, which
        the teammates do not know)."""
        if not self.cfg.wall_share or self.cfg.wall_square_sigma > 0:
            return []
        offers = (self._shared_directions.offer(slot, lambda slot=slot: self._as_shared(slot))
                  for slot in self._direction_slots)
        return [offer for offer in offers if offer is not None]

    @property
    def shared_updates(self) -> int:
        """The teammates' directions taken."""
        return self._shared_directions.taken

    @property
    def shared_line_updates(self) -> int:
        """The teammates' lines taken."""
        return self._shared_lines.taken

    def _as_shared(self, slot: int) -> SharedDirection | None:
        var = float(self._p[slot, slot])
        return SharedDirection(slot, float(self._x[slot]), math.sqrt(var)) if var > 0.0 else None

    def hear_direction(self, sender: str, shared: SharedDirection) -> bool:
        """A teammate's wall direction (its ``shared_directions``), taken once per sender and
        key: it updates the nearest known direction within ``wall_gate`` sigmas (at least
        ``wall_gate_floor``), and through their covariance the heading (a direction learnt with
        the heading off pulls the heading with it to the teammate's). With none near it is not
        taken (False, and the key may come again): adopted whole, the direction would be the
        teammate's alone, and this robot's walls' part of it never offered back. The teammate's
        sigma counts as at least ``wall_share_floor``. False, and nothing changed, with sharing
        off (as ``shared_directions``), for a key heard before, or for a direction or sigma that
        is not a finite number (the sigma above 0)."""
        if not self.cfg.wall_share or self.cfg.wall_square_sigma > 0 or not shared.is_valid() \
                or not self._shared_directions.first(sender, shared.key):
            return False
        cfg = self.cfg
        var = max(shared.sigma, cfg.wall_share_floor) ** 2
        z = math.remainder(shared.direction, cfg.wall_period)
        h = np.zeros(len(self._x))
        best = self._nearest_landmark(h, self._direction_gaps(z), var, cfg.wall_gate, cfg.wall_gate_floor)
        if best is None:  # not adopted whole: it would be the teammate's, and this robot's walls' part never offered
            self._shared_directions.forget(sender, shared.key)
            return False
        slot, gap = best
        self._shared_directions.took(slot, self._as_shared(slot))
        h[slot] = 1.0
        self._kalman(h, gap, var)
        return True

    def shared_lines(self) -> list[SharedLine]:
        """The wall lines placed from this robot's own walls alone, for its teammates, as
        ``shared_directions`` offers directions (a fused line as it was before, none taken from
        a teammate): each at the middle of where it was seen, its own bend folded into the
        offset there and into its sigma. None unless ``wall_share`` and ``wall_share_lines`` are on
        (both on by default; ``wall_share`` always off with exact sensors)."""
        if not (self.cfg.wall_share and self.cfg.wall_share_lines):
            return []
        offers = (self._shared_lines.offer(line.slot, lambda line=line: self._line_as_shared(line)) for line in self._lines)
        return [offer for offer in offers if offer is not None]

    def _line_h(self, line: _Line, at: float) -> np.ndarray:
        """The measurement row of ``line``'s offset ``at`` m along it (its bend's lever counted)."""
        h = np.zeros(len(self._x))
        h[line.slot] = 1.0
        if line.bend is not None:
            h[line.bend] = -(at - line.anchor)
        return h

    def _line_as_shared(self, line: _Line) -> SharedLine | None:
        middle = (line.extent[0] + line.extent[1]) / 2.0
        h = self._line_h(line, middle)
        var = float(h @ self._p @ h)
        return SharedLine(line.slot, line.normal, float(h @ self._x), math.sqrt(var), line.extent[0], line.extent[1]) \
            if var > 0.0 else None

    def hear_line(self, sender: str, shared: SharedLine) -> bool:
        """A teammate's wall line (its ``shared_lines``), taken once per sender and key: a known
        line of the same normal (within ``wall_gate_floor``) seen within ``wall_line_reach`` of
        it and within ``wall_line_gate`` sigmas (at least ``wall_line_gate_floor``) of its offset
        is fused with it (the position moves with it through their covariance, by at most
        ``wall_line_lever`` times the gap, the heading and directions held as for a wall line,
        ``_orientation``) and extended; with none, it becomes a known line (of no bend: its
        direction is the teammate's) that this robot's walls and stands then range. Its sigma counts as at least ``wall_line_sigma``. False, and nothing
        changed, with sharing off, for a key heard before or for figures that are not finite
        numbers (the sigma above 0, start before end)."""
        if not (self.cfg.wall_share and self.cfg.wall_share_lines) or not shared.is_valid() \
                or not self._shared_lines.first(sender, shared.key):
            return False
        cfg = self.cfg
        var = max(shared.sigma, cfg.wall_line_sigma) ** 2
        middle = (shared.start + shared.end) / 2.0
        best = None
        for line in self._lines:
            if abs(math.remainder(line.normal - shared.normal, 2 * math.pi)) > cfg.wall_gate_floor \
                    or max(line.extent[0] - shared.end, shared.start - line.extent[1]) > cfg.wall_line_reach:
                continue
            h = self._line_h(line, middle)
            gap = shared.offset - float(h @ self._x)
            h[line.slot] = 0.0  # _nearest_landmark adds the line's own slot
            found = self._nearest_landmark(h, [(line.slot, gap)], var, cfg.wall_line_gate, cfg.wall_line_gate_floor)
            if found is not None and (best is None or abs(gap) < abs(best[1])):
                h[line.slot] = 1.0
                best = (line, gap, h)
        if best is None:
            slot = self._add_landmark(shared.offset, np.zeros(len(self._x)), var)
            self._lines.append(_Line(slot, shared.normal, (shared.start, shared.end), None, middle))
            self._shared_lines.took(slot)
        else:
            line, gap, h = best
            self._shared_lines.took(line.slot, self._line_as_shared(line))
            self._kalman(h, gap, self._levered(h, var), hold=self._orientation())
            line.extent = (min(line.extent[0], shared.start), max(line.extent[1], shared.end))
        return True

    def _bend(self, line: _Line) -> float:
        return 0.0 if line.bend is None else float(self._x[line.bend])

    @property
    def skews(self) -> dict[float, float]:
        """Per wall direction seen on a perpendicular wall too, how far that wall is from square
        (rad): learnt direction -> skew."""
        return {float(self._x[i]): float(self._x[k]) for i, k in self._skews.items()}

    def reset(self, pose: Pose2D, sensed: Sensed) -> None:
        self._raw, self._scaled = sensed.odometry, sensed.odometry
        super().reset(pose, sensed)
        self._runs = {}
        scale_var = float(self._p[self.S, self.S])  # the scale is the body's: it outlives a new frame
        self._x, self._p = np.zeros(self.FIRST_LANDMARK), np.zeros((self.FIRST_LANDMARK, self.FIRST_LANDMARK))
        self._p[self.S, self.S] = scale_var
        self._direction_slots, self._facings, self._skews = [], {}, {}
        self._shared_directions, self._shared_lines = _Sharing(), _Sharing()
        self._owns_bias = False
        self.heading.learning = True
        self._new_segment(None)
        self._lines, self._bends = [], []
        self._stands = {}

    def _new_segment(self, yaw: float | None) -> None:
        self._segment_yaw, self._segment, self._segment_scale = yaw, np.zeros(2), None

    def _used_scale(self) -> float:
        return self._segment_scale if self._segment_scale is not None else self.scale

    def _scaled_odometry(self, raw: Pose2D) -> Pose2D:
        """The odometry with every increment's translation times ``scale`` (the odometry itself
        until a scale was learnt, so with exact sensors the estimate is bit for bit ``gyro``'s)."""
        step = (self._raw or raw).inverse() * raw
        self._raw = raw
        k = self._used_scale()
        self._scaling = self._scaling or k != 1.0
        if not self._scaling:
            self._scaled = raw
            return raw
        self._scaled = self._scaled * Pose2D(step.x * k, step.y * k, step.theta)
        return self._scaled

    def step(self, sensed: Sensed, map: TiledMap) -> None:  # noqa: A002
        dt = max(0.0, sensed.stamp - self._stamp)
        if sensed.moving:
            self._close_stands(map)  # before this tick's motion: the stand's pose
        before, k = self.pose(), self._used_scale()
        super().step(replace(sensed, odometry=self._scaled_odometry(sensed.odometry)), map)
        after = self.pose()
        moved = np.array([after.x - before.x, after.y - before.y])
        self._segment += moved / k
        self._propagate(dt, sensed.moving, moved, moved / k, sensed.yaw_angle is not None)
        if sensed.yaw_angle is None:
            return
        straight = sensed.moving and self._segment_yaw is not None \
            and abs(wrap_angle(sensed.yaw_angle - self._segment_yaw)) < self.cfg.wall_max_turn
        if not straight:
            self._close_all()
            self._new_segment(sensed.yaw_angle if sensed.moving else None)
        if not sensed.moving and sensed.sonar is not None:
            for sonar in self.sonars:
                echo = sensed.sonar.nearest(sonar.name)
                if 0.0 < echo <= self.cfg.wall_max_range:
                    self._stands.setdefault(sonar.name, []).append(echo)
        if sensed.sonar is None or not sensed.moving:
            return
        for sonar in self.sonars:
            echo = sensed.sonar.nearest(sonar.name)
            run = self._runs.get(sonar.name)
            in_range = 0.0 < echo <= self.cfg.wall_max_range
            if run is not None and in_range and abs(echo - run.r[-1]) <= self.cfg.wall_jump:
                run.s.append(run.start.distance_to(sensed.odometry))
                run.r.append(echo)
                run.points.append(self._transducer(sonar))
                run.misses = 0
                continue
            if run is not None and run.misses < self.cfg.wall_max_misses:
                run.misses += 1  # one odd reading (a spurious or a missing echo) does not end a line
                continue
            self._close(sonar)  # another reflector (or none): a new line begins here
            if in_range:
                self._runs[sonar.name] = _Run(sensed.odometry, sensed.yaw_angle, self.pose().theta, [0.0], [echo],
                                              points=[self._transducer(sonar)], started=sensed.stamp)

    def _propagate(self, dt: float, moving: bool, moved: np.ndarray, odometry: np.ndarray, gyro: bool) -> None:
        """One tick of the error state's model (``P <- F P F^T + Q``). Moving, ``e`` grows by
        ``-b dt``; the position's error grows by ``e`` times the tick's displacement ``moved``
        turned a right angle (``F[X, E] = -dy``, ``F[Y, E] = dx``) and by ``s`` times the
        odometry's displacement (``F[X, S] = ox``, ``F[Y, S] = oy``). ``Q`` adds the
        odometry's ``step_noise`` (the walk's distance error along ``moved``, the random walk
        on both axes), ``wall_heading_walk`` to ``e`` and ``wall_bias_walk`` to ``b``.
        Standing, the gyro's rate measures ``b`` (``rate = bias - b`` plus white noise of
        ``gyro_rot_per_sqrt_second``). Until the calibration stand is over the standing average
        learns the bias alone (``b``'s row is 0)."""
        cfg, p = self.cfg, self._p
        E, B, X, Y, S = self.E, self.B, self.X, self.Y, self.S
        dx, dy = float(moved[0]), float(moved[1])
        ox, oy = float(odometry[0]), float(odometry[1])
        drift = dt if moving else 0.0
        if dx or dy or drift:  # rows, then columns, each from the slots not yet changed
            p[X, :] += ox * p[S, :] - dy * p[E, :]
            p[Y, :] += oy * p[S, :] + dx * p[E, :]
            p[E, :] -= drift * p[B, :]
            p[:, X] += ox * p[:, S] - dy * p[:, E]
            p[:, Y] += oy * p[:, S] + dx * p[:, E]
            p[:, E] -= drift * p[:, B]
        along, around = self.step_noise
        p[X, X] += around
        p[Y, Y] += around
        length = math.hypot(dx, dy)
        if along > 0.0 and length > 0.0:  # the walk's distance error lies along the walk
            ux, uy = dx / length, dy / length
            p[X, X] += along * ux * ux
            p[Y, Y] += along * uy * uy
            p[X, Y] += along * ux * uy
            p[Y, X] += along * ux * uy
        if not gyro:
            return
        if moving:
            p[E, E] += cfg.wall_heading_walk ** 2 * dt
        if not self._owns_bias:
            if not self.heading.calibrated(cfg.calibration_time):
                return
            self._owns_bias, self.heading.learning = True, False
            p[B, B] = cfg.wall_bias_sigma ** 2
        p[B, B] += cfg.wall_bias_walk ** 2 * dt
        rate = self.heading.standing_rate
        if rate is not None and dt > 0.0 and cfg.gyro_rot_per_sqrt_second > 0.0 and p[B, B] > 0.0:
            h = np.zeros(len(self._x))
            h[B] = -1.0
            self._kalman(h, rate - self.heading.bias, cfg.gyro_rot_per_sqrt_second ** 2 / dt)

    def _orientation(self) -> list[int]:
        """The slots a wall line's offset must not correct (``_kalman``'s ``hold``): the
        heading, the bias, the wall directions, skews and bends. A line's errors (a box face or
        a notch taken for the wall) would else turn the heading by their offset over the lever
        of a walk."""
        return [self.E, self.B, *self._direction_slots, *self._skews.values(), *self._bends]

    def _kalman(self, h: np.ndarray, innovation: float, var: float, hold: list[int] | None = None) -> None:
        """One Kalman update by a measurement ``h . x`` off by ``innovation`` (of variance
        ``var``): the landmarks move by their part; the heading's, the bias's, the position's
        and the scale's errors are taken out of the estimate, the gyro and the scale (back to
        0). The slots ``hold`` are left alone (a Schmidt update: their uncertainty counts in
        the innovation's, their estimates do not move)."""
        p = self._p
        ph = p @ h
        spread = float(h @ ph) + var
        gain = ph / spread
        if not hold:
            self._p = p - np.outer(gain, ph)
        else:
            gain[hold] = 0.0
            self._p = p - np.outer(gain, ph) - np.outer(ph, gain) + spread * np.outer(gain, gain)
        self._x = self._x + gain * innovation
        e, b, ex, ey, s = (float(v) for v in self._x[:self.FIRST_LANDMARK])
        if e != 0.0:
            self._rotate(-e)
        if ex != 0.0 or ey != 0.0:
            self._move(Pose2D(-ex, -ey, 0.0))
        if b != 0.0:
            self.heading.bias -= b
        self.scale -= s
        self._x[:self.FIRST_LANDMARK] = 0.0

    def covariance(self) -> np.ndarray:
        """x, y and heading variances from the filter once it runs (a body with sonars and a
        gyro), else ``GyroOdometry``'s."""
        if not self._has_gyro or not self.sonars:
            return super().covariance()
        slots = [self.X, self.Y, self.E]
        return self._p[np.ix_(slots, slots)].copy()

    def _transducer(self, sonar: SonarSpec) -> tuple[float, float]:
        return self.pose().transform_point(sonar.x, sonar.y)

    def _close_all(self) -> None:
        self._use([piece for sonar in self.sonars for piece in self._fit(sonar)])

    def _close(self, sonar: SonarSpec) -> None:
        self._use(self._fit(sonar))

    def _fit(self, sonar: SonarSpec) -> list[_Piece]:
        """End the transducer's run and fit it, or its straight pieces (a run can turn a corner:
        the nearest reflector passes smoothly from a side wall to the wall ahead)."""
        run = self._runs.pop(sonar.name, None)
        if run is None:
            return []
        all_s, all_r = np.asarray(run.s), np.asarray(run.r)
        fitted = []
        for a, b in self._pieces(all_s, all_r, depth=3):
            s, r = all_s[a:b], all_r[a:b]
            coef = np.polyfit(s, r, 1)
            rms = float(np.sqrt(np.mean((r - np.polyval(coef, s)) ** 2)))
            span = s[-1] - s[0]
            # The readings' own error, and the wall's: a step of ``wall_roughness`` in a piece's
            # middle turns its least-squares slope by 1.5 x the step / the span.
            sigma_slope = math.hypot(max(rms, self.cfg.wall_range_sigma) * math.sqrt(12.0 / len(s)),
                                     1.5 * self.cfg.wall_roughness) / span
            middle = (a + b) // 2
            fitted.append(_Piece(sonar, run.heading, float(coef[0]), sigma_slope, float(np.polyval(coef, all_s[middle])),
                                 run.points[middle], max(rms, self.cfg.wall_range_sigma) / math.sqrt(b - a),
                                 run.started, float(span)))
        return fitted

    def _use(self, pieces: list[_Piece]) -> None:
        """Use each piece long and straight enough: first every wall direction it measures (so a
        walk's first wall beside it gives the direction that the wall ahead is then matched
        with), then the scale from the walls walked toward, then every piece as a line. Each
        piece is used as the estimate, corrected by the pieces before it, would have recorded
        it (``_corrected``): else two pieces of one walk would both correct the same error."""
        fitted = self._correction
        normals = [self._normal(p.sonar, p.slope, p.sigma_slope) for p in pieces]
        new_bends: list[int | None] = [None] * len(pieces)  # a bend made for a line not yet made
        for k, (piece, measured) in enumerate(zip(pieces, normals, strict=True)):
            if measured is not None:
                corrected = self._corrected(piece, fitted)
                fit = self._line_fit(corrected) if self.cfg.wall_line_direction_sigma > 0.0 else None
                if fit is not None and fit.match is not None:
                    bend = fit.match[0].bend  # a known wall: its own direction
                else:
                    bend = new_bends[k] = self._new_bend()  # None with bends off
                self._update(corrected.heading + measured[0], measured[1], self._stamp - piece.started, bend)
        for piece, measured in zip(pieces, normals, strict=True):
            if measured is None:
                self._update_scale(piece.sonar, self._corrected(piece, fitted).heading, piece.slope, piece.sigma_slope)
        for piece, bend in zip(pieces, new_bends, strict=True):
            self._update_line(self._corrected(piece, fitted), bend)

    def _new_bend(self) -> int | None:
        if self.cfg.wall_line_direction_sigma <= 0.0:
            return None
        slot = self._add_landmark(0.0, np.zeros(len(self._x)), self.cfg.wall_line_direction_sigma ** 2)
        self._bends.append(slot)
        return slot

    def _corrected(self, piece: _Piece, fitted: Pose2D) -> _Piece:
        """``piece`` (fitted when the estimate's correction was ``fitted``) moved by every
        correction since."""
        since = self._correction * fitted.inverse()
        return replace(piece, heading=piece.heading + since.theta, point=since.transform_point(*piece.point))

    def _pieces(self, s: np.ndarray, r: np.ndarray, depth: int, first: int = 0) -> list[tuple[int, int]]:
        """The straight pieces of a run, as index ranges ``[a, b)``: the whole when a line fits
        it to ``wall_max_residual``, else the pieces either side of the reading farthest from the
        chord between its ends (Douglas-Peucker: that is where a corner bends it; at most
        ``depth`` splits deep); pieces shorter than ``wall_min_readings`` or ``wall_min_span``
        are dropped."""
        cfg = self.cfg
        if len(s) < cfg.wall_min_readings or s[-1] - s[0] < cfg.wall_min_span:
            return []
        coef = np.polyfit(s, r, 1)
        if float(np.sqrt(np.mean((r - np.polyval(coef, s)) ** 2))) <= cfg.wall_max_residual:
            return [(first, first + len(s))]
        if depth == 0:
            return []
        chord = r[0] + (r[-1] - r[0]) * (s - s[0]) / (s[-1] - s[0])
        k = int(np.argmax(np.abs(r - chord)))
        return (self._pieces(s[:k], r[:k], depth - 1, first)
                + self._pieces(s[k + 1:], r[k + 1:], depth - 1, first + k + 1))

    def _update_scale(self, sonar: SonarSpec, heading: float, slope: float, sigma_slope: float) -> None:
        """A wall walked toward (its normal inside the cone: the range falls by the true
        distance walked times the cosine between walk and normal) measures the odometry's
        distance scale: ``-slope / cos(normal)``, the normal from a known wall direction. Used
        when exactly one known direction puts the normal in the cone with a scale within
        ``wall_scale_gate`` (or three of the motion model's ``trans_per_command``) of the
        estimate. The constant scale's error is a state of the filter; the walk's own scale (the
        motion model's per-command error around it) moves the estimate by this walk's part."""
        cfg = self.cfg
        candidates = [(i, normal) for i, normal in self._known_normals(heading)
                      if abs(math.remainder(normal - sonar.yaw, 2 * math.pi)) <= sonar.cone / 2.0 and math.cos(normal) > 0.8]
        gate = max(cfg.wall_scale_gate, 3.0 * cfg.trans_per_command)  # a walk's own error may be that large
        fits = [(abs(-slope / math.cos(normal) - self.scale), i, normal) for i, normal in candidates]
        fits = sorted(f for f in fits if f[0] <= gate)
        if len(fits) != 1:
            return  # no known wall there, or two that fit: not sure which
        _, i, normal = fits[0]
        measured = -slope / math.cos(normal)
        var_dir = self._p[0, 0] + self._p[i, i] + 2 * self._p[0, i]
        var = (sigma_slope / math.cos(normal)) ** 2 + (measured * math.tan(normal)) ** 2 * var_dir \
            + cfg.wall_scale_floor ** 2
        per_walk = cfg.trans_per_command ** 2  # each walk's own error, around the constant scale
        old, used = self.scale, self._used_scale()
        # The constant scale (``measured = true scale - this walk's own error``): the filter's
        # update moves the position by what the scale's error had displaced it (``P[X, S]``).
        h = np.zeros(len(self._x))
        h[self.S] = -1.0
        self._kalman(h, measured - self.scale, var + per_walk)
        # This walk's own scale: the new constant one, moved toward the measurement as far as
        # the per-walk spread allows; it displaced the estimate by its own displacement.
        walk = self.scale + per_walk / (per_walk + var) * (measured - self.scale)
        shift = ((walk - used) - (self.scale - old)) * self._segment
        if shift.any():
            self._move(Pose2D(float(shift[0]), float(shift[1]), 0.0))
        self._segment_scale = walk if per_walk > 0.0 else None
        self.scale_updates += 1

    def _known_normals(self, heading: float) -> list[tuple[int, float]]:
        """(index, normal) of every way a learnt wall direction can face, the normal in rad from
        ``heading`` (each direction stands for the ``2 pi / wall_period`` facings)."""
        period, out = self.cfg.wall_period, []
        for i in self._direction_slots:
            for k in range(round(2 * math.pi / period)):
                normal = float(self._x[i]) + k * period
                if i in self._skews and self._facing(normal, float(self._x[i])) != self._facings[i]:
                    normal += float(self._x[self._skews[i]])
                out.append((i, math.remainder(normal - heading, 2 * math.pi)))
        return out

    def _normal(self, sonar: SonarSpec, slope: float, sigma_slope: float) -> tuple[float, float] | None:
        """The wall's normal (rad from the walking direction) and its variance, from a range
        slope: the one root of ``range_slope``; None when there is none, more than one (the
        wall's side is in doubt) or it is measured worse than ``wall_max_sigma``."""
        grid, table = self._grid, self._slopes[sonar.name]
        diff = table - slope
        roots = np.flatnonzero(np.isfinite(diff[:-1]) & np.isfinite(diff[1:]) & (np.sign(diff[:-1]) != np.sign(diff[1:])))
        if roots.size != 1:
            return None
        k = int(roots[0])
        gradient = (table[k + 1] - table[k]) / (grid[k + 1] - grid[k])
        var = (sigma_slope / abs(gradient)) ** 2 if abs(gradient) > 1e-9 else math.inf
        if var > self.cfg.wall_max_sigma ** 2:
            return None
        return float(grid[k] + (slope - table[k]) / gradient), var

    def _update(self, normal: float, var: float, elapsed: float, bend: int | None) -> None:
        """One wall's normal ``normal`` (map frame, rad) of variance ``var``, measured ``elapsed``
        s ago (the heading's error then was ``e + b elapsed``), on the wall line whose bend is in
        slot ``bend`` (None: no bend, ``wall_direction_floor`` added): a Kalman update of the
        errors, the bend and the matching ``D_i`` (the normal mod the period), or a new ``D``. A
        wall at 90 degrees from the facing ``D_i`` was learnt on measures ``D_i`` plus that
        direction's skew (a state, first measured here: ``wall_square_sigma``)."""
        cfg = self.cfg
        period = cfg.wall_period
        z = math.remainder(normal, period)
        h = np.zeros(len(self._x))
        h[self.E], h[self.B] = 1.0, elapsed
        if bend is None:
            var += cfg.wall_direction_floor ** 2
        else:
            h[bend] = 1.0
            z -= float(self._x[bend])  # the line's own direction, learnt so far, is no error of the heading
        best = self._nearest_landmark(h, self._direction_gaps(z), var, cfg.wall_gate, cfg.wall_gate_floor)
        if best is None:  # a new direction
            slot = self._add_landmark(z, h, var)
            self._direction_slots.append(slot)
            self._facings[slot] = self._facing(normal, z)
            return
        i, gap = best
        h[i] = 1.0
        if cfg.wall_square_sigma > 0 and self._facing(normal, float(self._x[i]) + gap) != self._facings[i]:
            if i not in self._skews:
                self._skews[i] = self._add_landmark(0.0, np.zeros(len(self._x)), cfg.wall_square_sigma ** 2)
                h = np.append(h, 0.0)
            h[self._skews[i]] = 1.0
            gap -= float(self._x[self._skews[i]])  # the skew learnt so far is no error of the heading
        self._kalman(h, gap, var)
        self.corrections += 1

    def _direction_gaps(self, z: float) -> list[tuple[int, float]]:
        """Each known direction's slot and how far ``z`` is from it, modulo the wall period."""
        return [(i, math.remainder(z - self._x[i], self.cfg.wall_period)) for i in self._direction_slots]

    def _facing(self, normal: float, direction: float) -> int:
        """Which way ``normal`` faces from ``direction`` (mod the period): 0 along it or opposite,
        1 at 90 degrees; always 0 unless the period is a right angle (walls of other rooms are
        not assumed to meet at right angles, so no facing is skewed)."""
        if not math.isclose(self.cfg.wall_period, math.pi / 2):
            return 0
        return round(math.remainder(normal - direction, 2 * math.pi) / (math.pi / 2)) % 2

    def _nearest_landmark(self, h: np.ndarray, candidates: list[tuple[int, float]], var: float, sigmas: float,
                          floor: float) -> tuple[int, float] | None:
        """Of ``candidates`` ((slot, gap) pairs: a measurement ``h . x`` plus the landmark in that slot,
        off by gap, of variance ``var``), the one with the smallest gap within ``sigmas`` of its
        innovation's sigma (and at least ``floor``); None when none is."""
        best = None
        for slot, gap in candidates:
            h[slot] = 1.0
            spread = math.sqrt(float(h @ self._p @ h) + var)
            h[slot] = 0.0
            if abs(gap) <= max(sigmas * spread, floor) and (best is None or abs(gap) < abs(best[1])):
                best = (slot, gap)
        return best

    def _add_landmark(self, value: float, h: np.ndarray, var: float) -> int:
        """A new landmark (a wall direction or line) first measured at ``value``, a measurement
        of the landmark plus ``h . x`` (``h`` over the error slots; the errors are 0 now) of
        variance ``var``: the landmark is ``value - h . x``, so it carries the errors it was
        measured with (their covariance); with ``h`` 0, a state of prior ``var`` uncorrelated with
        the rest (a direction's skew). Returns its slot."""
        p, m = self._p, len(self._x)
        ph = p @ h
        grown = np.zeros((m + 1, m + 1))
        grown[:m, :m] = p
        grown[m, :m] = grown[:m, m] = -ph
        grown[m, m] = float(h @ ph) + var
        self._p, self._x = grown, np.append(self._x, value)
        return m

    def _rotate(self, angle: float) -> None:
        """Turn the estimate by ``angle`` about the robot's position."""
        pose = self.pose()
        self._move(Pose2D(pose.x, pose.y, angle) * Pose2D(-pose.x, -pose.y, 0.0))

    def _move(self, transform: Pose2D) -> None:
        """Move the estimate by the map-frame ``transform`` (the correction ``C`` of ``pose = C *
        odometry`` absorbs it), and the positions and headings stored with the open runs with it."""
        self._correction = transform * self._correction
        for run in self._runs.values():
            run.points = [transform.transform_point(x, y) for x, y in run.points]
            run.heading += transform.theta

    def _close_stands(self, map: TiledMap) -> None:  # noqa: A002
        """The robot moves again: each transducer's echoes of the stand just ended, if enough
        and consistent, range a known wall line (``_range_line``)."""
        stands, self._stands = self._stands, {}
        if not self._lines and not (self.cfg.wall_stand_lines and self._direction_slots):
            return
        heading = self.pose().theta
        for sonar in self.sonars:
            echoes = np.asarray(stands.get(sonar.name, ()))
            if len(echoes) < self.cfg.wall_stand_readings:
                continue
            middle = float(np.median(echoes))
            spread = 1.4826 * float(np.median(np.abs(echoes - middle)))  # robust sigma: a spurious echo does not count
            if spread > self.cfg.wall_max_residual:
                continue  # two reflectors, or a moving one (a teammate)
            sigma = max(spread, self.cfg.wall_range_sigma) * math.sqrt(math.pi / 2.0 / len(echoes))
            self._range_line(sonar, heading, middle, sigma, map)

    def _range_line(self, sonar: SonarSpec, heading: float, echo: float, sigma: float, map: TiledMap) -> None:  # noqa: A002
        """A standing transducer's range ``echo`` (m, 1 sigma ``sigma``) to the known line whose
        normal lies inside its cone (the nearest point of that wall in the cone is the foot of
        the normal: range = distance) corrects the position along that normal. Used only when
        exactly that one line fits within the gate, every other known line, extended without
        end, would echo farther than it by more than the gate, and the map shows no obstacle in
        the cone more than ``wall_line_gate_floor`` in front of the wall (``nearest_obstacle``;
        the wall's own marks lie about its line): a nearer wall at the cone's edge (a
        corner), a wall parallel to a known one (a room's notch) or a box would else pass for
        it. The map only vetoes: it is never what the position is measured against."""
        cfg = self.cfg
        half = sonar.cone / 2.0
        aim = heading + sonar.yaw
        t = np.asarray(self._transducer(sonar))
        betas = np.asarray([line.normal for line in self._lines])
        normals = np.stack([np.cos(betas), np.sin(betas)], axis=1)
        # each line's lever from its anchor to the transducer's foot on it: its bend moves it by that much there
        levers = np.asarray([self._along(line.normal, t, 0.0)[0] - line.anchor for line in self._lines])
        bends = np.asarray([self._bend(line) for line in self._lines])
        # from the transducer to each line, along its normal
        distance = self._x[[line.slot for line in self._lines]] - levers * bends - normals @ t
        incidence = cone_incidence(betas, aim, half)
        with np.errstate(divide="ignore"):
            predicted = np.where((distance > 0) & (incidence <= MAX_INCIDENCE), distance / np.cos(incidence), np.inf)
        var = sigma ** 2 + cfg.wall_line_sigma ** 2
        inside = [j for j in np.flatnonzero((angle_between(betas, aim) <= half - cfg.wall_stand_margin) & np.isfinite(predicted))
                  if self._near_extent(self._lines[j], t, 0.0)]
        fits = []
        for j in inside:
            h = np.zeros(len(self._x))
            h[self.X], h[self.Y], h[self._lines[j].slot] = normals[j][0], normals[j][1], 1.0
            if self._lines[j].bend is not None:
                h[self._lines[j].bend] = -levers[j]
            sd = math.sqrt(float(h @ self._p @ h) + var)  # the innovation's
            gate = max(cfg.wall_line_gate * sd, cfg.wall_line_gate_floor)
            if abs(echo - predicted[j]) <= gate:
                fits.append((int(j), h, gate, sd))
        if not inside and cfg.wall_stand_lines:
            self._stand_line(heading, aim, half, t, echo, sigma, map)
        if len(fits) != 1:
            return
        j, h, gate, sd = fits[0]
        others = np.delete(predicted, j)
        if others.size and float(others.min()) <= predicted[j] + gate:
            return
        if not self._cone_clear(map, t, aim, half, float(predicted[j])):
            return
        innovation = echo - predicted[j]
        var = self._levered(h, var)
        self._kalman(h, innovation, var, hold=self._line_hold(h, innovation, var, cfg.wall_stand_scale_gate))
        self.stand_updates += 1

    def _levered(self, h: np.ndarray, var: float) -> float:
        """A wall line's measurement variance ``var``, raised so that its Kalman update by ``h``
        moves the position by at most ``wall_line_lever`` times the innovation (the move per
        metre of innovation is the position's part of ``P h`` over the innovation's variance)."""
        if self.cfg.wall_line_lever <= 0.0:
            return var
        ph = self._p @ h
        reach = math.hypot(float(ph[self.X]), float(ph[self.Y]))
        return max(var, reach / self.cfg.wall_line_lever - float(h @ ph))

    def _line_hold(self, h: np.ndarray, innovation: float, var: float, gate: float) -> list[int]:
        """The slots a stand's range of a line (``h`` off by ``innovation``, of variance ``var``)
        must not correct: the orientation's (``_orientation``), and the scale when the innovation
        is beyond ``gate`` sigmas of its own (0: always): so far off its prediction a range is
        likelier a wrong line than a wrong scale, and through the scale's tie to the whole run's
        displacement it would move the other axis (once 9 cm)."""
        spread = math.sqrt(float(h @ self._p @ h) + var)
        return self._orientation() + ([self.S] if abs(innovation) > gate * spread else [])

    def _cone_clear(self, map: TiledMap, t: np.ndarray, aim: float, half: float, distance: float) -> bool:  # noqa: A002
        """Whether the map shows no obstacle (H or XH) in the cone from ``t`` along ``aim``
        nearer than ``wall_line_gate_floor`` in front of ``distance`` (a wall's own marks lie
        about its line; a nearer one is a corner, a box or a notch that may have sent the echo)."""
        reach = distance - self.cfg.wall_line_gate_floor
        return nearest_obstacle(map, float(t[0]), float(t[1]), aim, half, reach) >= reach

    def _stand_line(self, heading: float, aim: float, half: float, t: np.ndarray, echo: float, sigma: float,
                    map: TiledMap) -> None:  # noqa: A002
        """A transducer at ``t`` aiming at ``aim`` (map frame; a cone of half-angle ``half``), ranging
        ``echo`` while the robot stands, before a wall no known line describes there whose normal
        is the one learnt direction's facing inside the cone (by ``wall_stand_margin``): a new line
        at the transducer's estimated position plus the range (the nearest point of that wall in
        the cone is the foot of the normal), carrying the position's error as a line from a walk
        does. Not when the map shows an obstacle before the echo (``_cone_clear``)."""
        cfg = self.cfg
        betas = heading + np.array([normal for _, normal in self._known_normals(heading)])
        facings = betas[angle_between(betas, aim) <= half - cfg.wall_stand_margin]
        if len(facings) != 1 or not self._cone_clear(map, t, aim, half, echo):
            return
        beta = math.remainder(float(facings[0]), 2 * math.pi)
        h = np.zeros(len(self._x))
        h[self.X], h[self.Y] = math.cos(beta), math.sin(beta)
        slot = self._add_landmark(float(h[self.X] * t[0] + h[self.Y] * t[1]) + echo, h, sigma ** 2 + cfg.wall_line_sigma ** 2)
        seen = self._along(beta, t, 0.0)
        self._lines.append(_Line(slot, beta, seen, self._new_bend(), seen[0]))
        self.stand_lines += 1

    def _line_fit(self, piece: _Piece) -> _LineFit | None:
        """One straight piece of a run as a wall line: its normal from a learnt direction (the
        one whose expected range slope fits the measured one), its offset from the transducer's
        estimated position and the perpendicular distance (the fitted range at the piece's
        middle, times the cosine between the cone's edge and the normal), and the known line of
        the same normal it matches: within ``wall_line_gate`` sigmas, and seen within
        ``wall_line_reach`` along it. None when no known direction fits, or several. The
        position was that of the piece's middle: since then the heading's error has moved the
        position's error by ``e`` times the displacement turned a right angle, so the
        measurement carries ``e`` by that lever."""
        cfg, sonar = self.cfg, piece.sonar
        tolerance = max(3.0 * piece.sigma_slope, cfg.wall_line_slope_tolerance)
        normals = np.array([normal for _, normal in self._known_normals(piece.heading)])
        expected = range_slope(normals, sonar.yaw, sonar.cone / 2.0) if normals.size else normals
        fits = normals[np.isfinite(expected) & (np.abs(expected - piece.slope) <= tolerance)]
        if len(fits) != 1:
            return None  # no known direction fits, or several: not sure which wall this is
        normal = float(fits[0])
        off = max(0.0, abs(math.remainder(normal - sonar.yaw, 2 * math.pi)) - sonar.cone / 2.0)
        beta = math.remainder(piece.heading + normal, 2 * math.pi)
        n = np.array([math.cos(beta), math.sin(beta)])
        z = float(n @ np.asarray(piece.point)) + piece.range * math.cos(off)
        var = piece.sigma_range ** 2 + cfg.wall_line_sigma ** 2
        moved = np.asarray(self._transducer(sonar)) - np.asarray(piece.point)
        h = np.zeros(len(self._x))
        h[self.X], h[self.Y], h[self.E] = n[0], n[1], n[0] * moved[1] - n[1] * moved[0]
        best = None
        for line in self._lines:
            if abs(math.remainder(line.normal - beta, 2 * math.pi)) > cfg.wall_gate_floor \
                    or not self._near_extent(line, piece.point, piece.span / 2.0):
                continue
            lever = self._along(line.normal, piece.point, 0.0)[0] - line.anchor
            if line.bend is not None:
                h[line.bend] = -lever  # the line's bend moves it by that much here
            gap = z - float(self._x[line.slot]) + lever * self._bend(line)
            found = self._nearest_landmark(h, [(line.slot, gap)], var, cfg.wall_line_gate, cfg.wall_line_gate_floor)
            if line.bend is not None:
                h[line.bend] = 0.0
            if found is not None and (best is None or abs(gap) < abs(best[1])):
                best = (line, gap)
        return _LineFit(beta, z, h, var, best)

    def _update_line(self, piece: _Piece, bend: int | None) -> None:
        """``piece`` as a wall line (``_line_fit``): a known line it matches corrects the
        position along that normal (Kalman; by at most ``wall_line_lever`` times the gap,
        ``_levered``) and extends; else it is a new line, of bend ``bend``
        (None: a new bend, or none with bends off)."""
        fit = self._line_fit(piece)
        if fit is None:
            return
        seen = self._along(fit.normal, piece.point, piece.span / 2.0)
        if fit.match is None:
            slot = self._add_landmark(fit.z, fit.h, fit.var)
            self._lines.append(_Line(slot, fit.normal, seen, self._new_bend() if bend is None else bend,
                                     (seen[0] + seen[1]) / 2.0))
            return
        line, gap = fit.match
        fit.h[line.slot] = 1.0
        if line.bend is not None:
            fit.h[line.bend] = line.anchor - (seen[0] + seen[1]) / 2.0
        self._kalman(fit.h, gap, self._levered(fit.h, fit.var), hold=self._orientation())
        line.extent = (min(line.extent[0], seen[0]), max(line.extent[1], seen[1]))
        self.line_updates += 1

    @staticmethod
    def _along(normal: float, point: tuple[float, float] | np.ndarray, half: float) -> tuple[float, float]:
        """Where on a line of normal ``normal`` (m along its direction, the normal turned a right
        angle) a reading from ``point`` that covered ``half`` m either side of it lies."""
        along = -math.sin(normal) * float(point[0]) + math.cos(normal) * float(point[1])
        return along - half, along + half

    def _near_extent(self, line: _Line, point: tuple[float, float] | np.ndarray, half: float) -> bool:
        """Whether a reading from ``point`` that covered ``half`` m either side of it comes within
        ``wall_line_reach`` of where ``line`` was seen before."""
        (lo, hi), (seen_lo, seen_hi) = line.extent, self._along(line.normal, point, half)
        return max(lo - seen_hi, seen_lo - hi) <= self.cfg.wall_line_reach
