"""Pose estimators: where the robot is in the map frame, and how sure of it.

One small interface, ``PoseEstimator``: ``reset`` places the estimate (with an initial spread),
``step`` feeds one tick's sensor data (``Sensed``) together with the robot's own map copy, and
``pose``/``covariance`` read the result. ``step`` is a pure function of (state, odometry, gyro,
sonar, map): no bus, no tree, no clock of its own, so it is tested without a simulation. What an
estimator learns of the room that its teammates can use (``shared_directions``,
``shared_lines``: the walls' directions and lines in the map frame) goes out through the robot
agent, and what they learnt comes in through ``hear_direction`` and ``hear_line``; an estimator
that learns nothing of the kind offers nothing (``NothingShared``).

- ``walls`` (the default): ``gyro``, its heading corrected by the walls walked past and its
  distances by the odometry's scale learnt from walls walked toward (``walls.WallAligned``).
- ``gyro``: heading from the gyro, calibrated while standing; distance from the odometry
  (``GyroOdometry``).
- ``mcl``: Monte Carlo localisation against the map copy (``MonteCarlo``; experimental).
- ``odometry``: dead reckoning, the odometry as it comes (what the robots did before).

A new estimator is one new class here (or a module beside this one) added to ``ESTIMATORS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from bt_nao.bodies.base import SonarReading, SonarSpec
from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.localisation.config import LocalisationConfig
from bt_nao.localisation.field import LikelihoodField
from bt_nao.localisation.motion import GyroHeading, MotionModel
from bt_nao.localisation.sonar_model import EchoReader, log_likelihood
from bt_nao.map import TiledMap


@dataclass(frozen=True)
class Sensed:
    """What a body reported at one tick (``sonar`` only when the reading is new)."""

    stamp: float
    odometry: Pose2D
    moving: bool  # a motion command ran at some time since the previous tick
    yaw_angle: float | None = None  # the inertial unit's integrated yaw (rad), None: no gyro
    sonar: SonarReading | None = None


@dataclass(frozen=True)
class SharedDirection:
    """A wall direction one robot learnt, for its teammates: in the map frame (rad, modulo the
    estimator's wall period), with its 1 sigma (rad), under the sender's key for it (the same
    direction keeps its key while the map frame holds)."""

    key: int
    direction: float
    sigma: float

    def is_valid(self) -> bool:
        """True when the direction and sigma are finite numbers and the sigma is above 0."""
        return math.isfinite(self.direction) and math.isfinite(self.sigma) and self.sigma > 0.0


@dataclass(frozen=True)
class SharedLine:
    """A wall line one robot learnt, for its teammates, in the map frame: the points ``q`` with
    ``(cos normal, sin normal) . q = offset`` (rad, m; ``offset`` 1 sigma ``sigma`` m), seen
    from ``start`` to ``end`` m along it (the normal turned a right angle), under the sender's
    key for it."""

    key: int
    normal: float
    offset: float
    sigma: float
    start: float
    end: float

    def is_valid(self) -> bool:
        """True when every figure is a finite number, the sigma above 0 and ``start <= end``."""
        return all(map(math.isfinite, (self.normal, self.offset, self.sigma, self.start, self.end))) \
            and self.sigma > 0.0 and self.start <= self.end


class PoseEstimator(Protocol):
    """What every estimator offers (see the module docstring)."""

    name: str

    def reset(self, pose: Pose2D, sensed: Sensed) -> None:
        """Put the estimate at ``pose`` now (the odometry and gyro in ``sensed`` are its origin)."""

    def step(self, sensed: Sensed, map: TiledMap) -> None:  # noqa: A002
        """Advance by one tick's sensor data, correcting against ``map`` where it can."""

    def ready(self) -> bool:
        """True once the estimate may be moved on (e.g. the gyro's bias is known)."""

    def pose(self) -> Pose2D:
        """The best estimate."""

    def covariance(self) -> np.ndarray:
        """3 x 3 covariance of (x, y, theta)."""

    def shared_directions(self) -> list[SharedDirection]:
        """What this estimator learnt of the room's wall directions from its own sensors, for
        the teammates."""

    def hear_direction(self, sender: str, shared: SharedDirection) -> bool:
        """A teammate's ``shared_directions`` entry; True when it changed the estimate."""

    def shared_lines(self) -> list[SharedLine]:
        """The wall lines this estimator placed from its own sensors, for the teammates."""

    def hear_line(self, sender: str, shared: SharedLine) -> bool:
        """A teammate's ``shared_lines`` entry; True when it changed the estimate."""


class NothingShared:
    """For an estimator that learns no walls: it offers none and hears none."""

    def shared_directions(self) -> list[SharedDirection]:
        return []

    def hear_direction(self, sender: str, shared: SharedDirection) -> bool:
        return False

    def shared_lines(self) -> list[SharedLine]:
        return []

    def hear_line(self, sender: str, shared: SharedLine) -> bool:
        return False


class DeadReckoning(NothingShared):
    """The odometry as it comes: ``pose = T * odometry`` with ``T`` fixed at ``reset``. No
    uncertainty is claimed (zero covariance), as before localisation existed."""

    name = "odometry"

    def __init__(self) -> None:
        self._frame = Pose2D()
        self._odom = Pose2D()

    def reset(self, pose: Pose2D, sensed: Sensed) -> None:
        self._frame = pose * sensed.odometry.inverse()
        self._odom = sensed.odometry

    def step(self, sensed: Sensed, map: TiledMap) -> None:  # noqa: A002
        self._odom = sensed.odometry

    def ready(self) -> bool:
        return True

    def pose(self) -> Pose2D:
        return self._frame * self._odom

    def covariance(self) -> np.ndarray:
        return np.zeros((3, 3))


class GyroOdometry(NothingShared):
    """Odometry for how far, the gyro for which way: heading increments from the inertial unit
    (bias learnt while standing, ``GyroHeading``), translation from the walk engine. Without a
    gyro it is dead reckoning. Deterministic and cheap; its covariance grows with the motion
    (the motion model's figures of ``LocalisationConfig``), so marks shrink as it grows.

    The state is a correction ``C`` with ``pose = C * odometry``: while the gyro agrees with the
    odometry's turn (to ``AGREE`` rad) ``C`` does not change, so with exact sensors the estimate
    is the odometry through the map frame bit for bit (and the run is the dead-reckoning run).

    The default estimator: measured on the README's main job it keeps the map truest (see
    ``docs/localisation.md``; ``MonteCarlo`` against the robots' own map pulled the estimate
    off even with exact sensors)."""

    name = "gyro"
    AGREE = 1e-12

    def __init__(self, config: LocalisationConfig | None = None) -> None:
        self.cfg = config or LocalisationConfig()
        self.heading = GyroHeading(self.cfg.gyro_bias_tau)
        self._correction = Pose2D()
        self._odom = Pose2D()
        self._stamp = 0.0
        self._var = np.zeros(3)  # variances of x, y (m^2) and theta (rad^2)
        self._walk = 0.0  # the distance of the current walk so far (m)
        # The position variance (m^2) the last step's translation added along its direction (the
        # walk's distance error) and on every axis (the random walk).
        self.step_noise = (0.0, 0.0)
        self._has_gyro = False

    def reset(self, pose: Pose2D, sensed: Sensed) -> None:
        self._correction = pose * sensed.odometry.inverse()
        self._odom, self._stamp = sensed.odometry, sensed.stamp
        self._var, self._walk = np.zeros(3), 0.0
        self.heading.increment(sensed.yaw_angle, 0.0, False)
        self._has_gyro = sensed.yaw_angle is not None

    def step(self, sensed: Sensed, map: TiledMap) -> None:  # noqa: A002
        cfg = self.cfg
        dt = max(0.0, sensed.stamp - self._stamp)
        delta = self._odom.inverse() * sensed.odometry
        heading = self.heading.increment(sensed.yaw_angle, dt, sensed.moving)
        self._has_gyro = sensed.yaw_angle is not None
        d = math.hypot(delta.x, delta.y)
        if heading is None or abs(wrap_angle(heading - delta.theta)) <= self.AGREE:
            rot = delta.theta
            var_rot = 0.0 if heading is not None else ((cfg.rot_per_command * rot) ** 2 + (cfg.drift_per_command * d) ** 2
                                                     + cfg.rot_per_sqrt_rad ** 2 * abs(rot))
        else:  # the gyro's turn replaces the odometry's: walk the increment with it
            rot = heading
            before = self._correction * self._odom
            after = before * Pose2D(delta.x, delta.y, rot)
            self._correction = after * sensed.odometry.inverse()
        if heading is not None:
            var_rot = cfg.gyro_rot_per_sqrt_second ** 2 * (dt if sensed.moving else 0.0)
        self._odom, self._stamp = sensed.odometry, sensed.stamp
        # A walk engine's distance error is one draw per walk: it grows with the walk's length,
        # not with the square root of its ticks (a stand or a turn starts a new walk).
        walked = self._walk + d if sensed.moving and d > 0.0 else 0.0
        along = cfg.trans_per_command ** 2 * (walked ** 2 - self._walk ** 2 if walked else d * d)
        around = cfg.trans_per_sqrt_m ** 2 * d
        self.step_noise = (along, around)
        var_pos = along + around + self._var[2] * d * d
        self._walk = walked
        self._var = self._var + np.array([var_pos, var_pos, var_rot])

    def ready(self) -> bool:
        return not self._has_gyro or self.heading.calibrated(self.cfg.calibration_time)

    def pose(self) -> Pose2D:
        return self._correction * self._odom

    def covariance(self) -> np.ndarray:
        return np.diag(self._var)


class MonteCarlo(NothingShared):
    """Monte Carlo localisation (a particle filter) with a cone-aware sonar likelihood field.

    Motion: each odometry increment moves every particle with noise (``motion.propagate``);
    the heading change comes from the gyro when the body has one (``GyroHeading``), else from
    the odometry, with a looser model. Correction: a new sonar reading, once the robot moved
    ``min_travel``/``min_rotation`` since the last one used (or just stopped), weighs every
    particle by ``sonar_model.log_likelihood`` against the H cells of the robot's own map copy
    (which holds the team's updates, so every robot stays in the one shared frame); the set is
    resampled (low variance) when its effective size falls below ``resample_fraction``.

    With exact odometry and a gyro the particles never spread, so the estimate is the odometry:
    the filter cannot invent corrections where nothing is uncertain.
    """

    name = "mcl"

    def __init__(self, sonars: tuple[SonarSpec, ...], config: LocalisationConfig | None = None,
                 seed: int | str = 0) -> None:
        self.cfg = config or LocalisationConfig()
        self.sonars = sonars
        self.echoes = EchoReader(sonars, self.cfg)
        self.rng = np.random.default_rng(_seed_ints(seed))
        self.particles = np.zeros((self.cfg.particles, 3))
        self.log_w = np.zeros(self.cfg.particles)
        self.heading = GyroHeading(self.cfg.gyro_bias_tau)
        self.motion = MotionModel(self.cfg.particles, self.cfg, self.rng)
        self._field: LikelihoodField | None = None
        self._field_map: TiledMap | None = None
        self._odom = Pose2D()
        self._stamp = 0.0
        self._since = [0.0, 0.0]  # travel and rotation since the last correction
        self._was_moving = False
        self._mean = Pose2D()
        self.corrections = 0  # readings used (for the benchmark)
        self._has_gyro = False

    def reset(self, pose: Pose2D, sensed: Sensed, spread: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> None:
        n = self.cfg.particles
        self.particles[:, 0] = pose.x + (self.rng.normal(0.0, spread[0], n) if spread[0] else 0.0)
        self.particles[:, 1] = pose.y + (self.rng.normal(0.0, spread[1], n) if spread[1] else 0.0)
        self.particles[:, 2] = pose.theta + (self.rng.normal(0.0, spread[2], n) if spread[2] else 0.0)
        self.log_w[:] = 0.0
        self._odom, self._stamp = sensed.odometry, sensed.stamp
        self.heading.increment(sensed.yaw_angle, 0.0, False)  # the gyro's origin
        self._has_gyro = sensed.yaw_angle is not None
        self._mean = pose

    def step(self, sensed: Sensed, map: TiledMap) -> None:  # noqa: A002
        dt = max(0.0, sensed.stamp - self._stamp)
        delta = self._odom.inverse() * sensed.odometry
        heading = self.heading.increment(sensed.yaw_angle, dt, sensed.moving)
        self._odom, self._stamp = sensed.odometry, sensed.stamp
        if sensed.moving and not self._was_moving:
            self.motion.draw_command()
        moved = delta.x != 0.0 or delta.y != 0.0 or delta.theta != 0.0 or (heading or 0.0) != 0.0
        if moved or sensed.moving:
            self.motion.propagate(self.particles, delta, heading, dt if sensed.moving else 0.0)
            self._since[0] += math.hypot(delta.x, delta.y)
            self._since[1] += abs(heading if heading is not None else delta.theta)
        just_stopped = self._was_moving and not sensed.moving
        self._was_moving = sensed.moving
        due = self._since[0] >= self.cfg.min_travel or self._since[1] >= self.cfg.min_rotation or just_stopped
        corrected = sensed.sonar is not None and due and self._correct(sensed.sonar, map)
        if corrected:
            self._since = [0.0, 0.0]
        self._has_gyro = sensed.yaw_angle is not None
        if moved or sensed.moving or corrected:  # standing and uncorrected: the mean is as it was
            self._mean = self._weighted_mean()

    def ready(self) -> bool:
        return not self._has_gyro or self.heading.calibrated(self.cfg.calibration_time)

    # -- correction ------------------------------------------------------------------------------
    def _correct(self, reading: SonarReading, map: TiledMap) -> bool:  # noqa: A002
        if self._field_map is not map:
            self._field = LikelihoodField(map, self.cfg.field_resolution, self.cfg.field_cap)
            self._field_map = map
        echoes = self.echoes.used(reading)
        assert self._field is not None
        ll = log_likelihood(self.particles, echoes, self._field, self.cfg)
        if ll is None:
            return False
        self.corrections += 1
        self.log_w += ll
        self.log_w -= self.log_w.max()
        w = np.exp(self.log_w)
        w /= w.sum()
        if 1.0 / float(np.sum(w * w)) < self.cfg.resample_fraction * len(w):
            self._resample(w)
        return True

    def _resample(self, w: np.ndarray) -> None:
        """Low-variance (systematic) resampling: one random offset, evenly spaced pointers."""
        n = len(w)
        pointers = (self.rng.random() + np.arange(n)) / n
        index = np.minimum(np.searchsorted(np.cumsum(w), pointers), n - 1)
        self.particles = self.particles[index]
        self.motion.resampled(index)
        self.log_w = np.zeros(n)

    # -- reading -------------------------------------------------------------------------------
    def _weights(self) -> np.ndarray:
        w = np.exp(self.log_w - self.log_w.max())
        return w / w.sum()

    def _weighted_mean(self) -> Pose2D:
        w = self._weights()
        th = self.particles[:, 2]
        theta = math.atan2(float(w @ np.sin(th)), float(w @ np.cos(th)))
        return Pose2D(float(w @ self.particles[:, 0]), float(w @ self.particles[:, 1]), wrap_angle(theta))

    def pose(self) -> Pose2D:
        return self._mean

    def covariance(self) -> np.ndarray:
        w = self._weights()
        d = self.particles - np.array(self._mean)
        d[:, 2] = (d[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        return (d * w[:, None]).T @ d


ESTIMATORS = ("walls", "gyro", "mcl", "odometry")
DEFAULT_ESTIMATOR = "walls"


def make_estimator(name: str, sonars: tuple[SonarSpec, ...], config: LocalisationConfig | None = None,
                   seed: int | str = 0) -> PoseEstimator:
    """The estimator called ``name`` (one of ``ESTIMATORS``); ValueError otherwise."""
    if name == "gyro":
        return GyroOdometry(config)
    if name == "walls":
        from bt_nao.localisation.walls import WallAligned  # a module above this one

        return WallAligned(sonars, config)
    if name == "mcl":
        return MonteCarlo(sonars, config, seed)
    if name == "odometry":
        return DeadReckoning()
    raise ValueError(f"unknown estimator {name!r} (have {', '.join(ESTIMATORS)})")


def _seed_ints(seed: int | str) -> list[int]:
    """A numpy seed from an int or a string (e.g. "0:nao1"), stable across runs."""
    if isinstance(seed, int):
        return [seed]
    return [b for b in str(seed).encode()]
