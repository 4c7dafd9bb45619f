"""Odometry: the robot's own estimate of where it is, integrated from the motion it executed.

Errors are seeded and configurable: a systematic scale error on distance and on turns, a heading
drift proportional to the distance walked, and random noise growing with the square root of the
motion. With noise off the estimate is exactly the executed motion relative to the start.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bt_nao.geometry import Pose2D


@dataclass(frozen=True)
class OdometryErrors:
    scale: float = 0.0  # relative error on walked distance (0.02 = reports 2 % too far)
    turn_scale: float = 0.0  # relative error on turned angle
    heading_drift: float = 0.0  # rad of unnoticed heading error per metre walked
    noise: float = 0.0  # m per sqrt(m) walked
    turn_noise: float = 0.0  # rad per sqrt(rad) turned


class Odometry:
    """Integrates executed motion; ``pose`` is the estimate in the odometry frame (start = 0)."""

    def __init__(self, errors: OdometryErrors | None, rng: np.random.Generator):
        self.errors = errors
        self.rng = rng
        self.pose = Pose2D()

    def integrate(self, forward: float, turn: float) -> None:
        """Add one executed increment: ``forward`` metres along the heading then ``turn`` radians."""
        e = self.errors
        if e is None:
            self.pose = self.pose * Pose2D(forward, 0.0, turn)
            return
        f = forward * (1.0 + e.scale)
        t = turn * (1.0 + e.turn_scale) + e.heading_drift * abs(forward)
        if e.noise > 0.0 and forward != 0.0:
            f += float(self.rng.normal(0.0, e.noise * math.sqrt(abs(forward))))
        if e.turn_noise > 0.0 and turn != 0.0:
            t += float(self.rng.normal(0.0, e.turn_noise * math.sqrt(abs(turn))))
        self.pose = self.pose * Pose2D(f, 0.0, t)
