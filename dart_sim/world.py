"""SimWorld: a room, N simulated NAOs and the clock, advanced in lockstep.

Each ``step`` moves every robot that has a command (kinematically, at the configured walking
speed or turn rate, in ``substeps`` increments), stops a robot whose bumper would touch a wall,
a box or another robot (FCL decides; a clearance map at 2 cm skips the check where nothing is
within reach), then refreshes sonar readings at the sensor rate. Every random draw comes from
generators seeded by ``(seed, robot index)``: same seed, same run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_nao.bodies.base import BodySpec
from bt_nao.geometry import Pose2D, wrap_angle
from dart_sim.body import TURN, WALK, SimBody
from dart_sim.clock import SimClock
from dart_sim.nao import NaoModel
from dart_sim.odometry import Odometry, OdometryErrors
from dart_sim.raster import clearance_field
from dart_sim.rooms import Room
from dart_sim.scene import LocalGroup, StaticScene, make_detector
from dart_sim.sonar import PROFILES, SonarArray, sonar_specs

FOOTPRINT = 0.30  # the body's footprint side used by map writers (m)
STRIDE = 0.08  # walking distance per gait cycle (m)
TURN_STRIDE = 0.5  # turning angle per gait cycle (rad)
CLEARANCE_RES = 0.02


@dataclass
class SimConfig:
    """Simulation settings (SI units). ``noise`` False turns off every random error at once."""

    step: float = 0.1  # default step (s)
    substeps: int = 4  # contact checks per step while something is within reach
    walk_speed: float = 0.1  # m/s
    turn_rate: float = 0.5  # rad/s
    sonar_rate: float = 10.0  # readings per second
    sonar_profile: str = "source"  # "source" | "v5" | "v6"
    sonar_rays: int = 24  # rays per transducer cone
    sonar_sigma: float = 0.01  # echo noise (m)
    sonar_max_incidence: float = math.radians(75.0)  # hits more oblique than this send no echo
    echo_gap: float = 0.05  # ray hits closer than this merge into one echo (m)
    odom_scale_error: float = 0.01  # odometry reports distances this fraction too long
    odom_turn_scale_error: float = 0.01  # and turns this fraction too large
    odom_heading_drift: float = 0.005  # rad of heading error per metre walked
    odom_noise: float = 0.003  # m per sqrt(m)
    odom_turn_noise: float = 0.003  # rad per sqrt(rad)
    noise: bool = True
    bumper: str = "cylinder"  # "cylinder" | "box"
    bumper_size: float = 0.29  # diameter or side (m); must fit the 0.30 m footprint
    gait: bool = True  # animate legs and arms (cosmetic)

    def __post_init__(self) -> None:
        positive = ("step", "walk_speed", "turn_rate", "sonar_rate", "bumper_size")
        for name in positive:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v) and v > 0):
                raise ValueError(f"SimConfig.{name}: must be a positive number, got {v!r}")
        for name in ("sonar_sigma", "echo_gap", "odom_noise", "odom_turn_noise"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"SimConfig.{name}: must be >= 0, got {v!r}")
        if self.substeps < 1 or self.sonar_rays < 1:
            raise ValueError("SimConfig.substeps and sonar_rays: must be >= 1")
        if self.sonar_profile not in PROFILES:
            raise ValueError(f"SimConfig.sonar_profile: must be one of {sorted(PROFILES)}, got {self.sonar_profile!r}")
        if self.bumper not in ("cylinder", "box"):
            raise ValueError(f"SimConfig.bumper: must be 'cylinder' or 'box', got {self.bumper!r}")
        if self.bumper_size > FOOTPRINT:
            raise ValueError(f"SimConfig.bumper_size: must fit the {FOOTPRINT} m footprint, got {self.bumper_size}")

    def odometry_errors(self) -> OdometryErrors | None:
        """The configured odometry errors, or None (exact odometry) when noise is off."""
        if not self.noise:
            return None
        return OdometryErrors(self.odom_scale_error, self.odom_turn_scale_error, self.odom_heading_drift,
                              self.odom_noise, self.odom_turn_noise)

    def bumper_reach(self) -> float:
        """The farthest point of the bumper from the base centre (m)."""
        half = self.bumper_size / 2.0
        return half if self.bumper == "cylinder" else half * math.sqrt(2.0)


class _Robot:
    """Everything the world keeps per robot beside its SimBody."""

    def __init__(self, index: int, body: SimBody, model: NaoModel, sonar: SonarArray, ray_group: LocalGroup,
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


class SimWorld:
    """A room with ``n_robots`` NAOs named nao1..naoN, at ``start_poses`` or the room's start."""

    def __init__(self, room: Room, n_robots: int, seed: int = 0, config: SimConfig | None = None,
                 start_poses: list[Pose2D] | None = None):
        if not (isinstance(n_robots, int) and n_robots >= 1):
            raise ValueError(f"n_robots: must be a positive integer, got {n_robots!r}")
        self.room = room
        self.config = config or SimConfig()
        self.seed = seed
        self.clock = SimClock()
        poses = list(start_poses) if start_poses is not None else room.start_poses(n_robots)
        if len(poses) != n_robots:
            raise ValueError(f"start_poses: {len(poses)} poses for {n_robots} robots")
        cfg = self.config
        profile = PROFILES[cfg.sonar_profile]
        specs = sonar_specs(profile)
        self.spec = BodySpec(kind="nao", width=FOOTPRINT, length=FOOTPRINT, sonars=specs,
                             max_speed=cfg.walk_speed, max_turn_rate=cfg.turn_rate)
        self.scene = StaticScene(room)
        self._ray_detector = make_detector("dart")
        self._bump_detector = make_detector("fcl")
        self._grid, self._clearance = clearance_field(room, CLEARANCE_RES)
        self._reach = cfg.bumper_reach()
        self._robots: list[_Robot] = []
        for i, pose in enumerate(poses):
            name = f"nao{i + 1}"
            model = NaoModel(name, cfg.bumper, cfg.bumper_size)
            odo = Odometry(cfg.odometry_errors(), np.random.default_rng([seed, i, 2]))
            body = SimBody(name, self.spec, self.clock, Pose2D(*pose), odo)
            bumper_group = self._bump_detector.createCollisionGroup()
            bumper_group.addShapeFrame(model.bumper)
            body_group = self._ray_detector.createCollisionGroup()
            for node in model.body_shapes:
                body_group.addShapeFrame(node)
            robot = _Robot(
                i, body, model,
                SonarArray(specs, cfg.sonar_rays, cfg.sonar_max_incidence, cfg.sonar_sigma, cfg.echo_gap),
                LocalGroup(self.scene, self._ray_detector, profile.max_range + 0.2),
                LocalGroup(self.scene, self._bump_detector, self._reach + 0.1),
                bumper_group, body_group, np.random.default_rng([seed, i, 1]),
            )
            model.set_state(body._pose, 0.0, False)
            self._robots.append(robot)
        owners = {node.getShape().getID(): -(r.index + 1) for r in self._robots for node in r.model.body_shapes}
        for r in self._robots:
            r.sonar.owners = owners  # all of a robot's shapes echo as one reflector
        self._by_name = {r.body.name: r for r in self._robots}
        self.bodies: list[SimBody] = [r.body for r in self._robots]
        self._sonar_period = 1.0 / cfg.sonar_rate
        self._sonar_ticks = 0  # readings taken; the next is due at ticks * period
        self.contact_checks = 0  # DART/FCL collide calls made (for the benchmark)
        self._update_sonars()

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
        return self._robot(name).model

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
                robot.model.set_state(body._pose, body.gait_phase, False)
            return
        walking = body.mode == WALK
        rate = cfg.walk_speed if walking else cfg.turn_rate
        amount = min(rate * dt, abs(body.remaining))
        sign = math.copysign(1.0, body.remaining)
        start = body._pose
        end = start.ahead(sign * amount) if walking else Pose2D(start.x, start.y, wrap_angle(start.theta + sign * amount))
        # one check at the end suffices when nothing is within reach anywhere along the increment
        n = 1 if self._clear(robot, start, amount if walking else 0.0) else cfg.substeps
        done_amount = 0.0
        bumped = False
        for k in range(1, n + 1):
            frac = amount * k / n
            pose = start.ahead(sign * frac) if walking else Pose2D(start.x, start.y, wrap_angle(start.theta + sign * frac))
            if n > 1 and self._collides(robot, pose):
                bumped = True
                break
            done_amount = frac
        if done_amount > 0.0:
            pose = start.ahead(sign * done_amount) if walking else Pose2D(start.x, start.y, wrap_angle(start.theta + sign * done_amount))
            if walking:
                body._moved(pose, sign * done_amount, 0.0)
            else:
                body._moved(pose, 0.0, sign * done_amount)
            stride = STRIDE if walking else TURN_STRIDE
            body.gait_phase = (body.gait_phase + 2.0 * math.pi * done_amount / stride) % (2.0 * math.pi)
        if bumped:
            body._finish(bumped=True)
        elif abs(body.remaining) <= 1e-9:
            body._finish()
        robot.walking = body.mode in (WALK, TURN) and cfg.gait
        robot.model.set_state(body._pose, body.gait_phase, robot.walking)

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

    def _collides(self, robot: _Robot, pose: Pose2D) -> bool:
        """True when the robot's bumper at ``pose`` touches a static piece or another bumper."""
        robot.model.set_base(pose)
        self.contact_checks += 1
        if robot.bump_static.at(pose.x, pose.y).collide(robot.bumper_group):
            return True
        for other in self._robots:
            if other is robot or other.body._pose.distance_to(pose) > 2 * self._reach + 0.02:
                continue
            self.contact_checks += 1
            if robot.bumper_group.collide(other.bumper_group):
                return True
        return False

    def _update_sonars(self) -> None:
        noise = self.config.noise
        max_range = PROFILES[self.config.sonar_profile].max_range
        for robot in self._robots:
            pose = robot.body._pose
            others = [
                (o.body._pose, o.body_group)
                for o in self._robots
                if o is not robot and o.body._pose.distance_to(pose) < max_range + 0.5
            ]
            group = robot.ray_group.at(pose.x, pose.y)
            raw = robot.sonar.raw(pose, group, others)
            robot.body._set_reading(robot.sonar.reading(raw, self.time, robot.rng if noise else None))
        while self._sonar_ticks * self._sonar_period <= self.time + 1e-9:
            self._sonar_ticks += 1

