"""SimWorld: a room, N simulated NAOs and the clock, advanced in lockstep.

Each ``step`` moves every robot that has a command (kinematically, at the configured walking
speed or turn rate, in ``substeps`` increments), stops a robot whose bumper would touch a wall,
a box or another robot (FCL decides; a clearance map at 2 cm, then the exact 2-D distance, skip
the check where nothing is within reach), then refreshes sonar readings at the sensor rate;
every robot's gyro advances, moving or not. Every random draw comes from generators seeded by
``(seed, robot index, stream)``: same seed, same run.

A body's odometry does not start at zero (``SimConfig.odometry_start``): as on a NAO that has
walked since its walk engine started, it starts at a pose drawn per robot from the seed, within
``ODOMETRY_START_REACH`` m of the odometry origin and with any heading; "zero" gives exactly
zero, and ``SimWorld(odometry_starts=...)`` sets each robot's start odometry.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from bt_nao.bodies.nao_spec import FOOTPRINT, TURN_RATE, WALK_SPEED, nao_spec
from bt_nao.geometry import Pose2D, wrap_angle
from dart_sim.body import TURN, WALK, SimBody
from dart_sim.body_rays import Bodies
from dart_sim.body_shapes import BodyShapes
from dart_sim.clock import SimClock
from dart_sim.gyro import GYRO_BIAS, GYRO_BIAS_WALK, GYRO_NOISE, GYRO_STREAM, Gyro, GyroErrors
from dart_sim.nao import NaoModel
from dart_sim.odometry import Odometry, OdometryErrors
from dart_sim.raster import clearance_field
from dart_sim.raycast import BoxRaycaster
from dart_sim.room_check import check_start_poses
from dart_sim.rooms import Room
from dart_sim.scene import LocalGroup, LocalIndex, StaticScene, make_detector
from dart_sim.sonar import PROFILES, Hits, NumpyRobots, NumpyStatic, Other, SonarArray, split_hits

STRIDE = 0.08  # walking distance per gait cycle (m)
TURN_STRIDE = 0.5  # turning angle per gait cycle (rad)
CLEARANCE_RES = 0.02
RAY_INDEX_REFRESH = 0.25  # m: a robot's index of the pieces its rays can reach follows it this closely
CONTACT_SLACK = 1e-6  # m: a bumper whose reach is this far clear of everything (exact 2-D distance) is not checked
ODOMETRY_START_REACH = 4.0  # m: farthest a seeded start odometry lies from the odometry origin
ODOMETRY_START_STREAM = 4  # its stream id in default_rng([seed, robot index, stream]): 1 sonar, 2 odometry, 3 gyro
ODOMETRY_STARTS = ("seeded", "zero")


@dataclass
class SimConfig:
    """Simulation settings (SI units). ``noise`` False turns off every random error at once.

    The error figures' defaults are the ``default`` noise level; ``with_noise_level(name)`` sets
    them all to another level of ``dart_sim.noise.NOISE_LEVELS``."""

    step: float = 0.1  # default step (s)
    substeps: int = 4  # contact checks per step while something is within reach
    walk_speed: float = WALK_SPEED  # m/s
    turn_rate: float = TURN_RATE  # rad/s
    sonar_rate: float = 10.0  # readings per second
    sonar_profile: str = "source"  # "source" | "v5" | "v6"
    sonar_rays: int = 24  # rays per transducer cone
    sonar_backend: str = "numpy"  # walls and boxes raycast by "numpy" (vectorised slab test) or "dart"
    sonar_robots: str | None = None  # other robots raycast by "numpy" (batched) or "dart"; None: as sonar_backend
    sonar_sigma: float = 0.01  # echo noise (m)
    sonar_max_incidence: float = math.radians(75.0)  # hits more oblique than this send no echo
    echo_gap: float = 0.05  # ray hits closer than this merge into one echo (m)
    odom_scale_error: float = 0.01  # odometry reports distances this fraction too long
    odom_turn_scale_error: float = 0.01  # and turns this fraction too large
    odom_heading_drift: float = 0.005  # rad of heading error per metre walked
    odom_noise: float = 0.003  # m per sqrt(m)
    odom_turn_noise: float = 0.003  # rad per sqrt(rad)
    odom_command_scale_sigma: float = 0.0  # 1 sigma of a distance error drawn per walk command
    odom_command_turn_sigma: float = 0.0  # 1 sigma of an angle error drawn per turn command
    sonar_spurious_rate: float = 0.0  # chance per transducer and reading of an echo from nowhere
    sonar_missing_rate: float = 0.0  # chance per echo that it is dropped
    gyro_bias: float = GYRO_BIAS  # 1 sigma of the initial z gyro bias (rad/s)
    gyro_bias_walk: float = GYRO_BIAS_WALK  # its random walk (rad/s per sqrt(s))
    gyro_noise: float = GYRO_NOISE  # white rate noise density (rad/s/sqrt(Hz))
    noise: bool = True
    bumper: str = "cylinder"  # "cylinder" | "box"
    bumper_size: float = 0.29  # diameter or side (m); must fit the 0.30 m footprint
    gait: bool = True  # animate legs and arms (cosmetic)
    odometry_start: str = "seeded"  # "seeded" (a pose drawn per robot from the seed) | "zero"

    def __post_init__(self) -> None:
        positive = ("step", "walk_speed", "turn_rate", "sonar_rate", "bumper_size")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SimConfig.{name}: must be a positive number, got {v!r}")
        for name in ("sonar_sigma", "echo_gap", "odom_noise", "odom_turn_noise", "odom_command_scale_sigma",
                     "odom_command_turn_sigma", "gyro_bias", "gyro_bias_walk", "gyro_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SimConfig.{name}: must be >= 0, got {v!r}")
        for name in ("sonar_spurious_rate", "sonar_missing_rate"):
            v = getattr(self, name)
            if not (0.0 <= v <= 1.0):
                raise ValueError(f"SimConfig.{name}: must be a probability in [0, 1], got {v!r}")
        if self.substeps < 1 or self.sonar_rays < 1:
            raise ValueError("SimConfig.substeps and sonar_rays: must be >= 1")
        if self.sonar_profile not in PROFILES:
            raise ValueError(f"SimConfig.sonar_profile: must be one of {sorted(PROFILES)}, got {self.sonar_profile!r}")
        if self.sonar_backend not in ("numpy", "dart"):
            raise ValueError(f"SimConfig.sonar_backend: must be 'numpy' or 'dart', got {self.sonar_backend!r}")
        if self.sonar_robots not in (None, "numpy", "dart"):
            raise ValueError(f"SimConfig.sonar_robots: must be None, 'numpy' or 'dart', got {self.sonar_robots!r}")
        if self.bumper not in ("cylinder", "box"):
            raise ValueError(f"SimConfig.bumper: must be 'cylinder' or 'box', got {self.bumper!r}")
        if self.bumper_size > FOOTPRINT:
            raise ValueError(f"SimConfig.bumper_size: must fit the {FOOTPRINT} m footprint, got {self.bumper_size}")
        if self.odometry_start not in ODOMETRY_STARTS:
            raise ValueError(f"SimConfig.odometry_start: must be one of {ODOMETRY_STARTS}, got {self.odometry_start!r}")

    def odometry_errors(self) -> OdometryErrors | None:
        """The configured odometry errors, or None (exact odometry) when noise is off."""
        if not self.noise:
            return None
        return OdometryErrors(self.odom_scale_error, self.odom_turn_scale_error, self.odom_heading_drift,
                              self.odom_noise, self.odom_turn_noise, self.odom_command_scale_sigma,
                              self.odom_command_turn_sigma)

    def gyro_errors(self) -> GyroErrors | None:
        """The configured gyro errors, or None (an exact gyro) when noise is off."""
        if not self.noise:
            return None
        return GyroErrors(self.gyro_bias, self.gyro_bias_walk, self.gyro_noise)

    def with_noise_level(self, name: str) -> SimConfig:
        """This config with every error figure set to noise level ``name`` (``NOISE_LEVELS``);
        ``noise`` and every other setting kept. ValueError listing the names for an unknown one."""
        from dart_sim.noise import noise_level

        return dataclasses.replace(self, **noise_level(name).config_fields())

    def robot_backend(self) -> str:
        """How other robots are raycast: ``sonar_robots``, or ``sonar_backend`` when that is None."""
        return self.sonar_robots or self.sonar_backend

    def bumper_reach(self) -> float:
        """The farthest point of the bumper from the base centre (m)."""
        half = self.bumper_size / 2.0
        return half if self.bumper == "cylinder" else half * math.sqrt(2.0)


def _joined(parts: list[Hits]) -> Hits:
    """The hits of consecutive spans of rays, as one."""
    return tuple(np.concatenate([p[k] for p in parts]) for k in range(3))


class _Robot:
    """Everything the world keeps per robot beside its SimBody."""

    def __init__(self, index: int, body: SimBody, model: NaoModel, sonar: SonarArray, ray_group: LocalGroup | LocalIndex,
                 bump_static: LocalGroup, bumper_group, body_group, rng: np.random.Generator):
        self.index = index
        self.body = body
        self.model = model
        self.sonar = sonar
        self.ray_group = ray_group
        self.bump_static = bump_static
        self.bumper_group = bumper_group
        self.body_group = body_group
        self.rng = rng
        self.walking = False
        self.model_dirty = False  # the skeleton lags the body until someone needs to see it
        self._q_key: tuple | None = None
        self._q = np.zeros(0)

    def positions(self) -> np.ndarray:
        """The skeleton's DART positions for the body's pose and gait posture now (kept while
        they do not change)."""
        key = (self.body._pose, self.body.gait_phase, self.walking)
        if key != self._q_key:
            self._q_key, self._q = key, self.model.positions(*key)
        return self._q


class SimWorld:
    """A room with ``n_robots`` NAOs named nao1..naoN, at ``start_poses`` or the room's start;
    ``odometry_starts`` (one pose per robot) overrides ``config.odometry_start``."""

    def __init__(self, room: Room, n_robots: int, seed: int = 0, config: SimConfig | None = None,
                 start_poses: list[Pose2D] | None = None, odometry_starts: list[Pose2D] | None = None):
        if not (isinstance(n_robots, int) and n_robots >= 1):
            raise ValueError(f"n_robots: must be a positive integer, got {n_robots!r}")
        self.room = room
        self.config = config or SimConfig()
        self.seed = seed
        self.clock = SimClock()
        if start_poses is None:  # the room's arrangement: every robot must fit (explicit poses are the caller's)
            poses = room.start_poses(n_robots)
            check_start_poses(room, poses)
        else:
            poses = list(start_poses)
        if len(poses) != n_robots:
            raise ValueError(f"start_poses: {len(poses)} poses for {n_robots} robots")
        if odometry_starts is not None and len(odometry_starts) != n_robots:
            raise ValueError(f"odometry_starts: {len(odometry_starts)} poses for {n_robots} robots")
        cfg = self.config
        profile = PROFILES[cfg.sonar_profile]
        self.spec = nao_spec(cfg.sonar_profile, cfg.walk_speed, cfg.turn_rate)
        specs = self.spec.sonars
        self.scene = StaticScene(room)
        self._ray_detector = make_detector("dart")
        self._raycaster = BoxRaycaster(self.scene.pieces)
        self._bump_detector = make_detector("fcl")
        self._grid, self._clearance = clearance_field(room, CLEARANCE_RES)
        self._reach = cfg.bumper_reach()
        self._robots: list[_Robot] = []
        for i, pose in enumerate(poses):
            name = f"nao{i + 1}"
            model = NaoModel(name, cfg.bumper, cfg.bumper_size)
            odo = Odometry(cfg.odometry_errors(), np.random.default_rng([seed, i, 2]))
            gyro = Gyro(cfg.gyro_errors(), np.random.default_rng([seed, i, GYRO_STREAM]))
            odo_start = Pose2D(*odometry_starts[i]) if odometry_starts is not None else self._odometry_start(seed, i)
            body = SimBody(name, self.spec, self.clock, Pose2D(*pose), odo, gyro, odo_start)
            bumper_group = self._bump_detector.createCollisionGroup()
            bumper_group.addShapeFrame(model.bumper)
            body_group = self._ray_detector.createCollisionGroup()
            for node in model.body_shapes:
                body_group.addShapeFrame(node)
            robot = _Robot(
                i, body, model,
                SonarArray(specs, cfg.sonar_rays, cfg.sonar_max_incidence, cfg.sonar_sigma, cfg.echo_gap,
                           cfg.sonar_spurious_rate, cfg.sonar_missing_rate),
                LocalGroup(self.scene, self._ray_detector, profile.max_range + 0.2)
                if cfg.sonar_backend == "dart" else LocalIndex(self.scene, profile.max_range + 0.2, RAY_INDEX_REFRESH),
                LocalGroup(self.scene, self._bump_detector, self._reach + 0.1),
                bumper_group, body_group, np.random.default_rng([seed, i, 1]),
            )
            model.set_state(body._pose, 0.0, False)
            self._robots.append(robot)
        self._by_name = {r.body.name: r for r in self._robots}
        self._body_shapes = BodyShapes(self._robots[0].model.skeleton, self._robots[0].model.body_shapes)  # all alike
        self._reflectors = -(np.arange(n_robots) + 1)  # one echo per robot
        self._allowed: tuple[tuple, np.ndarray] = ((), np.zeros((n_robots, 0), dtype=bool))  # see _numpy_robots
        self.bodies: list[SimBody] = [r.body for r in self._robots]
        self._sonar_period = 1.0 / cfg.sonar_rate
        self._sonar_ticks = 0  # readings taken; the next is due at ticks * period
        self.contact_checks = 0  # DART/FCL collide calls made (for the benchmark)
        self._union_parts: list[np.ndarray] = []
        self._union_value = np.arange(0)
        self._update_sonars()

    def _odometry_start(self, seed: int, index: int) -> Pose2D | None:
        """Robot ``index``'s odometry at its start: None (exactly zero) for "zero", else a pose
        from its own generator, uniform over the disc of ``ODOMETRY_START_REACH`` m, any heading."""
        if self.config.odometry_start == "zero":
            return None
        rng = np.random.default_rng([seed, index, ODOMETRY_START_STREAM])
        r, phi, theta = ODOMETRY_START_REACH * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi), rng.uniform(-math.pi, math.pi)
        return Pose2D(r * math.cos(phi), r * math.sin(phi), float(theta))

    # --- queries ------------------------------------------------------------------------------
    @property
    def time(self) -> float:
        return self.clock.time

    def body(self, name: str) -> SimBody:
        """The body called ``name`` (KeyError naming it otherwise)."""
        return self._robot(name).body

    def true_pose(self, name: str) -> Pose2D:
        """Where robot ``name`` really is, in room coordinates (for evaluators, not behaviours)."""
        return self._robot(name).body._pose

    def path_length(self, name: str) -> float:
        """The distance robot ``name`` has really walked (m)."""
        return self._robot(name).body._path_length

    def model(self, name: str) -> NaoModel:
        """The skeleton of robot ``name``, posed as the robot is now."""
        robot = self._robot(name)
        self._sync(robot)
        return robot.model

    def _robot(self, name: str) -> _Robot:
        try:
            return self._by_name[name]
        except KeyError:
            raise KeyError(f"no robot called {name!r} (have {sorted(self._by_name)})") from None

    # --- stepping -----------------------------------------------------------------------------
    def step(self, dt: float | None = None) -> None:
        """Advance the world by ``dt`` seconds (default ``config.step``)."""
        dt = self.config.step if dt is None else float(dt)
        if not (dt > 0 and math.isfinite(dt)):
            raise ValueError(f"dt: must be a positive finite number of seconds, got {dt}")
        for robot in self._robots:
            self._advance(robot, dt)
            robot.body._advance_gyro(dt)  # standing or moving: the bias integrates either way
        self.clock.advance(dt)
        if self.time >= self._sonar_ticks * self._sonar_period - 1e-9:
            self._update_sonars()

    def run(self, seconds: float) -> None:
        """Step for ``seconds`` of simulated time."""
        end = self.time + seconds
        while self.time < end - 1e-9:
            self.step()

    def _advance(self, robot: _Robot, dt: float) -> None:
        body, cfg = robot.body, self.config
        if body.mode not in (WALK, TURN):
            if robot.walking:
                robot.walking = False
                robot.model_dirty = True
            return
        walking = body.mode == WALK
        rate = cfg.walk_speed if walking else cfg.turn_rate
        amount = min(rate * dt, abs(body.remaining))
        sign = math.copysign(1.0, body.remaining)
        start = body._pose

        def after(done: float) -> Pose2D:
            if walking:
                return start.ahead(sign * done)
            return Pose2D(start.x, start.y, wrap_angle(start.theta + sign * done))

        # no contact check at all when nothing is within reach anywhere along the increment
        travel = amount if walking else 0.0
        clear = self._clear(robot, start, travel) or self._exactly_clear(robot, start, travel)
        n = 0 if clear else cfg.substeps
        done_amount = amount
        bumped = False
        # whether the previous substep's pose touches: known from the substep before, except at
        # the start (a robot pressed against a wall would otherwise check each pose twice)
        touching: bool | None = None
        for k in range(1, n + 1):
            prev, pose = after(amount * (k - 1) / n), after(amount * k / n)
            contact = self._collides(robot, pose)
            if contact and not self._escaping(robot, prev, pose, touching):
                done_amount, bumped = amount * (k - 1) / n, True
                break
            touching = contact
        if done_amount > 0.0:
            if walking:
                body._moved(after(done_amount), sign * done_amount, 0.0)
            else:
                body._moved(after(done_amount), 0.0, sign * done_amount)
            stride = STRIDE if walking else TURN_STRIDE
            body.gait_phase = (body.gait_phase + 2.0 * math.pi * done_amount / stride) % (2.0 * math.pi)
        if bumped:
            body._finish(bumped=True)
        elif abs(body.remaining) <= 1e-9:
            body._finish()
        robot.walking = body.mode in (WALK, TURN) and cfg.gait
        robot.model_dirty = True

    def _sync(self, robot: _Robot) -> None:
        """Bring the robot's skeleton (pose and gait posture) up to date with its body."""
        if robot.model_dirty:
            robot.model.set_positions(robot.positions())
            robot.model_dirty = False

    def _clear(self, robot: _Robot, pose: Pose2D, travel: float) -> bool:
        """True when no wall, box or robot can be within the bumper's reach of any pose up to
        ``travel`` metres from ``pose`` (a conservative 2-D test on the clearance map)."""
        need = self._reach + travel + 0.02
        ix, iy = self._grid.index(pose.x, pose.y)
        if not (0 <= ix < self._clearance.shape[0] and 0 <= iy < self._clearance.shape[1]):
            return False
        if self._clearance[ix, iy] < need:
            return False
        for other in self._robots:
            if other is not robot and other.body._pose.distance_to(pose) < need + self._reach:
                return False
        return True

    def _exactly_clear(self, robot: _Robot, pose: Pose2D, travel: float) -> bool:
        """True when no wall, box or robot can touch the bumper at any pose up to ``travel``
        metres from ``pose`` (or turning in place there): the exact 2-D distance to every static
        piece and to every other bumper leaves ``CONTACT_SLACK`` beyond the bumper's reach (the
        clearance map's 2 cm cells refuse most motions near a wall, whose four contact checks
        were most of the checks made; a bumper turning in place stays within its reach)."""
        need = self._reach + travel + CONTACT_SLACK
        for other in self._robots:
            if other is not robot and other.body._pose.distance_to(pose) < need + self._reach:
                return False
        return self.scene.clear_of(pose.x, pose.y, need)

    def _escaping(self, robot: _Robot, prev: Pose2D, pose: Pose2D, touching: bool | None = None) -> bool:
        """True when the robot was already in contact at ``prev`` (placed there by a caller) and
        ``pose`` takes it no deeper: a robot pressed against a wall can still walk away.
        ``touching``: whether ``prev`` is in contact, when already checked (None: check it)."""
        if not (self._collides(robot, prev) if touching is None else touching):
            return False
        if self.scene.signed_distance(pose.x, pose.y) < self.scene.signed_distance(prev.x, prev.y) - 1e-12:
            return False
        others = [o.body._pose for o in self._robots if o is not robot]
        return all(pose.distance_to(o) >= prev.distance_to(o) - 1e-12 for o in others)

    def _collides(self, robot: _Robot, pose: Pose2D) -> bool:
        """True when the robot's bumper at ``pose`` touches a static piece or another bumper."""
        robot.model.set_base(pose)  # the bumper keeps standing on the floor whatever the posture
        robot.model_dirty = True
        self.contact_checks += 1
        if robot.bump_static.at(pose.x, pose.y).collide(robot.bumper_group):
            return True
        for other in self._robots:
            if other is robot or other.body._pose.distance_to(pose) > 2 * self._reach + 0.02:
                continue
            self.contact_checks += 1
            self._sync(other)
            if robot.bumper_group.collide(other.bumper_group):
                return True
        return False

    def _update_sonars(self) -> None:
        """Fresh readings for every robot: the rays of all robots that moved (or saw another
        move) are raycast together (the numpy backends' cost is mostly per call, not per ray)."""
        max_range = PROFILES[self.config.sonar_profile].max_range
        pending = []
        for robot in self._robots:
            pose = robot.body._pose
            near = [o for o in self._robots if o is not robot and o.body._pose.distance_to(pose) < max_range + 0.5]
            key = robot.sonar.cache_key(pose, [o.body._pose for o in near])
            raw = robot.sonar.cached(key)
            if raw is not None:
                self._publish(robot, raw)
            else:
                pending.append((robot, key, near))
        if pending:
            self._sense(pending)
        while self._sonar_ticks * self._sonar_period <= self.time + 1e-9:
            self._sonar_ticks += 1

    def _sense(self, pending: list[tuple[_Robot, tuple, list[_Robot]]]) -> None:
        """Raycast the sonars of the ``pending`` robots (robot, cache key, robots near it) and
        publish their readings."""
        sonar = pending[0][0].sonar  # every robot's sonars are alike
        origins, dirs = sonar.fans([robot.body._pose for robot, _, _ in pending])
        per = len(dirs) // len(pending)
        spans = [(k * per, (k + 1) * per) for k in range(len(pending))]
        hits = self._static_hits(pending, origins, dirs, spans)
        if any(near for _, _, near in pending):  # somebody in view of somebody
            if self.config.robot_backend() == "numpy":
                hits = sonar.robot_hits(origins, dirs, hits, self._numpy_robots(pending, spans))
            else:
                hits = self._dart_robot_hits(pending, origins, dirs, spans, hits)
        raws = split_hits(hits, sonar.accept(hits[0], hits[1]), sonar.bounds(len(pending)))
        n = len(raws) // len(pending)  # transducers per robot
        for k, (robot, key, _) in enumerate(pending):
            robot.sonar.remember(key, raws[k * n:(k + 1) * n])
            self._publish(robot, raws[k * n:(k + 1) * n])

    def _static_hits(self, pending: list, origins: np.ndarray, dirs: np.ndarray, spans: list[tuple[int, int]]) -> Hits:
        """Every pending ray against the walls and boxes: with the numpy backend in one pass over
        the union of the robots' nearby pieces, else robot by robot with DART."""
        sonar = pending[0][0].sonar
        if isinstance(pending[0][0].ray_group, LocalIndex):
            subset = self._union([robot.ray_group.at(robot.body._pose.x, robot.body._pose.y) for robot, _, _ in pending])
            return sonar.static_hits(NumpyStatic(self._raycaster, subset), origins, dirs)
        return _joined([robot.sonar.static_hits(robot.ray_group.at(robot.body._pose.x, robot.body._pose.y),
                                                origins[a:b], dirs[a:b])
                        for (robot, _, _), (a, b) in zip(pending, spans, strict=True)])

    def _numpy_robots(self, pending: list, spans: list[tuple[int, int]]) -> NumpyRobots:
        """Every robot as the batched raycast sees it, each pending robot's rays allowed to see
        the robots near it (never itself)."""
        who = tuple((robot.index, tuple(o.index for o in near)) for robot, _, near in pending)
        if who != self._allowed[0]:  # the same robots pending with the same robots near: the same mask
            sees = np.zeros((len(self._robots), len(pending)), dtype=bool)
            for k, (_, near) in enumerate(who):
                sees[list(near), k] = True
            self._allowed = (who, sees.repeat(spans[0][1] - spans[0][0], axis=1))
        return NumpyRobots(tuple(r.body._pose for r in self._robots), self._reflectors, self._bodies, self._allowed[1])

    def _bodies(self) -> Bodies:
        """The posed shapes of every robot."""
        return self._body_shapes.pose(np.array([robot.positions() for robot in self._robots]))

    def _dart_robot_hits(self, pending: list, origins: np.ndarray, dirs: np.ndarray, spans: list[tuple[int, int]],
                         hits: Hits) -> Hits:
        """``hits`` with the other robots added by DART raycasts, robot by robot."""
        parts = []
        for (robot, _, near), (a, b) in zip(pending, spans, strict=True):
            for o in near:
                self._sync(o)  # its shapes are raycast where they really are
            others = [Other(o.body._pose, o.body_group, int(self._reflectors[o.index])) for o in near]
            parts.append(robot.sonar.robot_hits(origins[a:b], dirs[a:b], tuple(h[a:b] for h in hits), others))
        return _joined(parts)

    def _union(self, subsets: list[np.ndarray]) -> np.ndarray:
        """The union of the robots' nearby pieces, the same array while they do not change (so
        the raycaster's per-subset tables stay cached)."""
        same = len(subsets) == len(self._union_parts) and all(
            a is b for a, b in zip(subsets, self._union_parts, strict=True))  # holding them: no id reuse
        if not same:
            self._union_parts = subsets
            self._union_value = subsets[0] if len(subsets) == 1 else np.unique(np.concatenate(subsets))
        return self._union_value

    def _publish(self, robot: _Robot, raw: list) -> None:
        """Give the robot's body the reading of ``raw`` (noise from its generator when on)."""
        robot.body._set_reading(robot.sonar.reading(raw, self.time, robot.rng if self.config.noise else None))
