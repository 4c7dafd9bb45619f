"""The localiser of one robot: its body's sensors fed to a pose estimator, in the map frame.

``RobotAgent`` calls ``update`` once a tick (after the bus delivered the team's map updates);
behaviours read the pose only through ``RobotContext.pose()``, which asks ``pose``. Until the
negotiation fixed the map frame the estimate lives in the odometry frame; when the frame
(``T_map_odom``) is set or changes, the estimate is re-anchored at ``T_map_odom * odometry``.
"""

from __future__ import annotations

import math

from bt_nao.bodies.base import Body
from bt_nao.geometry import Pose2D
from bt_nao.localisation.estimator import PoseEstimator, Sensed, SharedDirection, SharedLine
from bt_nao.localisation.motion import GyroHeading
from bt_nao.map import TiledMap


class Localiser:
    """See the module docstring."""

    def __init__(self, body: Body, estimator: PoseEstimator) -> None:
        self.body = body
        self.estimator = estimator
        self._frame: Pose2D | None = None
        self._anchored = False
        self._sonar_stamp = -math.inf
        self._was_moving = False
        self._last_odom: Pose2D | None = None
        self._resume: tuple[Pose2D, Pose2D] | None = None  # (pose, odometry then): the next anchor's

    def _sensed(self, with_sonar: bool) -> Sensed:
        # Moving: a command runs now or ran at the last tick, or the odometry changed (a short
        # command can start and end between two ticks).
        odom = self.body.odometry()
        moving_now = not self.body.motion_done()
        moving = moving_now or self._was_moving or odom != self._last_odom
        self._was_moving, self._last_odom = moving_now, odom
        sonar = None
        if with_sonar:
            reading = self.body.sonar()
            if reading.stamp > self._sonar_stamp:
                self._sonar_stamp = reading.stamp
                sonar = reading
        return Sensed(self.body.now(), odom, moving, self.body.yaw_angle(), sonar)

    def _anchor(self, frame: Pose2D | None) -> None:
        if self._anchored and frame == self._frame:
            return
        sensed = self._sensed(with_sonar=False)
        odom = sensed.odometry
        if frame is not None and self._resume is not None:
            pose, then = self._resume
            self.estimator.reset(pose * (then.inverse() * odom), sensed)
            self._resume = None
        else:
            self.estimator.reset(frame * odom if frame is not None else odom, sensed)
        self._frame, self._anchored = frame, True

    def resume(self, pose: Pose2D, odometry: Pose2D) -> None:
        """Start the estimate at ``pose`` (map frame; the odometry then read ``odometry``) when
        the map frame is next set, instead of at the odometry through the frame: a restarted
        process resuming the estimate its predecessor kept (``agents.checkpoint``)."""
        self._resume = (pose, odometry)

    def update(self, map: TiledMap, frame: Pose2D | None) -> None:  # noqa: A002
        """Feed this tick's odometry, gyro and (when new) sonar reading to the estimator."""
        self._anchor(frame)
        self.estimator.step(self._sensed(with_sonar=True), map)

    def shared_walls(self, frame: Pose2D | None) -> tuple[list[SharedDirection], list[SharedLine]]:
        """The wall directions and lines the estimator offers the teammates (map frame); none
        before the map frame is set."""
        if frame is None:
            return [], []
        self._anchor(frame)
        return self.estimator.shared_directions(), self.estimator.shared_lines()

    def hear_wall(self, frame: Pose2D | None, sender: str, shared: SharedDirection | SharedLine) -> bool:
        """A teammate's wall direction or line given to the estimator, once the map frame is set
        (the estimate anchored in it first, so the anchoring does not wipe it); True when it
        changed the estimate."""
        if frame is None:
            return False
        self._anchor(frame)
        if isinstance(shared, SharedLine):
            return self.estimator.hear_line(sender, shared)
        return self.estimator.hear_direction(sender, shared)

    def ready(self) -> bool:
        """True once the robot may move (the estimator is calibrated)."""
        return self.estimator.ready()

    def pose(self, frame: Pose2D | None) -> Pose2D:
        """The estimate (map frame once ``frame`` is set, else the odometry frame)."""
        self._anchor(frame)
        return self.estimator.pose()

    def position_sigma(self) -> float:
        """The position's standard deviation along its worst axis (m)."""
        cov = self.estimator.covariance()[:2, :2]
        return math.sqrt(max(0.0, float(max(cov[0, 0], cov[1, 1]) + abs(cov[0, 1]))))

    def _gyro(self) -> GyroHeading | None:
        heading = getattr(self.estimator, "heading", None)  # the gyro estimators' (GyroOdometry, MonteCarlo)
        return heading if isinstance(heading, GyroHeading) else None

    def gyro_calibration(self) -> tuple[float, float] | None:
        """The gyro's bias (rad/s) and the standing time it was learnt from (s); None without a
        gyro or before the first standing tick."""
        gyro = self._gyro()
        if gyro is None or self.body.yaw_angle() is None or gyro.standing_time <= 0:
            return None
        return gyro.bias, gyro.standing_time

    def restore_gyro(self, bias: float, standing_time: float) -> None:
        """Take the gyro's bias learnt before (``GyroHeading.restore``; harmless on a body whose
        gyro turns out to be missing: the estimator then ignores it); nothing for an estimator
        without a gyro model."""
        gyro = self._gyro()
        if gyro is not None:
            gyro.restore(bias, standing_time)
