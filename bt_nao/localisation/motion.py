"""The motion side of the localiser: odometry increments, the gyro's heading, particle motion.

A walk engine's odometry is good at *how far* and poor at *which way* (a NAO's turn estimate is
off by several percent and its heading creeps while it walks), and a z gyro is the reverse: so,
as rUNSWift does, the heading change of every increment comes from the integrated gyro when the
body has one, and only the translation from odometry. The gyro's bias is learnt while the robot
stands (it cannot be turning then), which is also when the heading is known not to change at all.

The odometry's error is mostly systematic within one command (RoboCup motion models give each
translation and rotation its own error), so every particle draws its own scale errors when a
motion starts (``draw_command``) and keeps them for the whole command, plus a small random walk.
"""

from __future__ import annotations

import math

import numpy as np

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.localisation.config import LocalisationConfig


class GyroHeading:
    """Heading increments from the inertial unit's integrated yaw (``Body.yaw_angle``).

    ``increment`` returns the bias-corrected heading change since the last call, exactly 0 while
    the robot stands (and learns the bias from what the gyro reported then), or None when the
    body has no gyro."""

    #: a standing gyro that reports more than this (rad/s) is not measuring bias: the robot was
    #: moved (pushed, or a motion the body did not report); such an increment is kept as a turn
    max_bias = 0.01

    def __init__(self, tau: float) -> None:
        self.tau = tau
        self.bias = 0.0  # rad/s
        self.standing_time = 0.0  # s of standing the bias has been learnt from
        # False: standing no longer moves ``bias`` (an estimator that holds the bias in its own
        # filter learns it from ``standing_rate``, the last standing tick's yaw rate, rad/s).
        self.learning = True
        self.standing_rate: float | None = None
        self._last: float | None = None

    def restore(self, bias: float, standing_time: float) -> None:
        """Take a bias learnt before, from ``standing_time`` s of standing (a restarted process
        whose body's gyro ran on: ``agents.checkpoint``)."""
        self.bias, self.standing_time = bias, standing_time

    def calibrated(self, calibration_time: float) -> bool:
        """True once the bias was learnt from ``calibration_time`` s of standing."""
        return self.standing_time >= calibration_time

    def increment(self, yaw_angle: float | None, dt: float, moving: bool) -> float | None:
        if yaw_angle is None:
            return None
        last, self._last = self._last, yaw_angle
        if last is None or dt <= 0:
            return 0.0
        raw = wrap_angle(yaw_angle - last)
        self.standing_rate = None
        if not moving and abs(raw) <= self.max_bias * dt:
            # Standing: whatever the gyro integrated is bias. An average over all standing time
            # so far, forgetting with time constant ``tau`` (the bias walks).
            self.standing_time += dt
            self.standing_rate = raw / dt
            if self.learning:
                gain = dt / min(self.standing_time, self.tau)
                self.bias += gain * (self.standing_rate - self.bias)
            return 0.0
        return raw - self.bias * dt


class MotionModel:
    """Moves particles (rows ``x, y, theta``) by odometry increments, with noise (see the module
    docstring). ``scale``/``turn``/``drift`` are each particle's errors for the current command."""

    def __init__(self, n: int, cfg: LocalisationConfig, rng: np.random.Generator) -> None:
        self.cfg, self.rng = cfg, rng
        self.scale = np.zeros(n)
        self.turn = np.zeros(n)
        self.drift = np.zeros(n)
        # each particle's gyro bias beyond what standing learnt (rad/s)
        self.bias = rng.normal(0.0, cfg.bias_sigma, n) if cfg.bias_sigma else np.zeros(n)

    def draw_command(self) -> None:
        """A motion starts: every particle draws its scale errors for it."""
        n, cfg, rng = len(self.scale), self.cfg, self.rng
        self.scale = rng.normal(0.0, cfg.trans_per_command, n) if cfg.trans_per_command else np.zeros(n)
        self.turn = rng.normal(0.0, cfg.rot_per_command, n) if cfg.rot_per_command else np.zeros(n)
        self.drift = rng.normal(0.0, cfg.drift_per_command, n) if cfg.drift_per_command else np.zeros(n)

    def resampled(self, index: np.ndarray) -> None:
        """Particles were resampled: their command errors go with them."""
        self.scale, self.turn, self.drift = self.scale[index], self.turn[index], self.drift[index]
        self.bias = self.bias[index]

    def propagate(self, particles: np.ndarray, delta: Pose2D, heading: float | None, dt: float) -> None:
        """Move every particle by ``delta`` (in the robot's frame at the increment's start), in
        place. The heading change is the gyro's ``heading`` when given, else the odometry's."""
        cfg, rng, n = self.cfg, self.rng, len(particles)
        d = math.hypot(delta.x, delta.y)
        theta = particles[:, 2]
        if heading is None:
            rot = delta.theta * (1.0 + self.turn) + self.drift * d
            sigma_rot = cfg.rot_per_sqrt_rad * math.sqrt(abs(delta.theta))
        else:
            rot = heading - self.bias * dt
            sigma_rot = cfg.gyro_rot_per_sqrt_second * math.sqrt(dt)
            if cfg.bias_walk and dt > 0.0:
                self.bias = self.bias + rng.normal(0.0, cfg.bias_walk * math.sqrt(dt), n)
        if d > 0.0:
            walk = cfg.trans_per_sqrt_m * math.sqrt(d)
            along = delta.x * (1.0 + self.scale) + (rng.normal(0.0, walk, n) if walk else 0.0)
            lateral = delta.y * (1.0 + self.scale) + (rng.normal(0.0, walk, n) if walk else 0.0)
            c, s = np.cos(theta), np.sin(theta)  # the increment is in the frame it started in
            particles[:, 0] += c * along - s * lateral
            particles[:, 1] += s * along + c * lateral
        turn = rot + (rng.normal(0.0, sigma_rot, n) if sigma_rot > 0.0 else 0.0)
        particles[:, 2] = (theta + turn + math.pi) % (2.0 * math.pi) - math.pi
