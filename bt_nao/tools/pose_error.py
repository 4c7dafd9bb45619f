"""Pose error against ground truth (simulation only): what localisation bought.

Sampled at every tick once a robot has its map frame: the estimate (``RobotContext.pose()``)
and the raw odometry through the same frame (``map_frame * odometry``), each against the true
pose expressed in the map frame. Reported as ``per_robot[].pose_error`` in ``stats.json``
(``design/interfaces.md`` section 4).

``WalkErrors`` says where the estimate's error comes from: what each motion command that
displaced the robot added to it, along the true displacement and across it
(``per_robot[].walk_error``, an extension). A walk engine's distance error shows along, a
heading error across; a correction made during the command counts against it.
"""

from __future__ import annotations

import math

from bt_nao.geometry import Pose2D, wrap_angle

KINDS = ("estimate", "odometry")


class PoseErrors:
    """Running sums of squared and maximum position (m) and heading (deg) errors per kind."""

    def __init__(self) -> None:
        self.n = 0
        self._sq = {k: [0.0, 0.0] for k in KINDS}
        self._max = {k: [0.0, 0.0] for k in KINDS}

    def add(self, truth: Pose2D, estimate: Pose2D, odometry: Pose2D) -> None:
        self.n += 1
        for kind, pose in zip(KINDS, (estimate, odometry), strict=True):
            dp = truth.distance_to(pose)
            dh = abs(math.degrees(wrap_angle(pose.theta - truth.theta)))
            sq, mx = self._sq[kind], self._max[kind]
            sq[0] += dp * dp
            sq[1] += dh * dh
            mx[0], mx[1] = max(mx[0], dp), max(mx[1], dh)

    def summary(self) -> dict[str, dict[str, float]]:
        """``{"estimate": {"rms_m", "max_m", "rms_deg", "max_deg"}, "odometry": {...}}``."""
        n = max(self.n, 1)
        return {kind: {"rms_m": round(math.sqrt(self._sq[kind][0] / n), 5),
                       "max_m": round(self._max[kind][0], 5),
                       "rms_deg": round(math.sqrt(self._sq[kind][1] / n), 4),
                       "max_deg": round(self._max[kind][1], 4)} for kind in KINDS}


class WalkErrors:
    """Per stretch of motion that moved the robot at least ``MIN_DISPLACEMENT`` m (one motion
    command, or several given without a standing tick between them): the estimate's
    displacement over it minus the true one, split along and across the true one (running sums
    of squares). ``add`` takes one sample a tick: the true pose, the estimate (both in the map
    frame) and whether a command runs."""

    MIN_DISPLACEMENT = 0.05  # m: a turn in place or a walk a contact stopped at once

    def __init__(self) -> None:
        self.walks = 0
        self.distance = 0.0
        self._sq = [0.0, 0.0]  # along, across (m^2)
        self._start: tuple[Pose2D, Pose2D] | None = None  # (truth, estimate) where the command began
        self._last: tuple[Pose2D, Pose2D] | None = None  # the previous sample
        self._moving = False

    def add(self, truth: Pose2D, estimate: Pose2D, moving: bool) -> None:
        if moving and not self._moving:
            # the command began after the last standing sample (it may have moved a tick since)
            self._start = self._last or (truth, estimate)
        elif not moving and self._moving and self._start is not None:
            self._close(truth, estimate)
        self._moving, self._last = moving, (truth, estimate)

    def _close(self, truth: Pose2D, estimate: Pose2D) -> None:
        t0, e0 = self._start  # type: ignore[misc]
        tx, ty = truth.x - t0.x, truth.y - t0.y
        length = math.hypot(tx, ty)
        if length < self.MIN_DISPLACEMENT:
            return
        ex, ey = estimate.x - e0.x - tx, estimate.y - e0.y - ty  # the error this command added
        ux, uy = tx / length, ty / length
        self.walks += 1
        self.distance += length
        self._sq[0] += (ex * ux + ey * uy) ** 2
        self._sq[1] += (ey * ux - ex * uy) ** 2

    def summary(self) -> dict[str, float | int]:
        """``{"walks", "distance_m", "along_rms_m", "across_rms_m"}``: RMS over the walks of the
        error each added along and across its true displacement."""
        n = max(self.walks, 1)
        return {"walks": self.walks, "distance_m": round(self.distance, 3),
                "along_rms_m": round(math.sqrt(self._sq[0] / n), 5),
                "across_rms_m": round(math.sqrt(self._sq[1] / n), 5)}
