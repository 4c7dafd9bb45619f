"""The localisation layer: each robot's pose in the shared map frame, with an uncertainty.

Below the behaviours, beside the map: fed with odometry increments, the gyro's yaw where the
body has one, and every sonar reading, corrected against the robot's own map copy. Start with
``estimator`` (the ``PoseEstimator`` interface, ``MonteCarlo``, ``DeadReckoning``), then
``motion`` (odometry and gyro), ``sonar_model`` and ``field`` (the cone-aware likelihood
field), ``config`` (every number) and ``localiser`` (one robot's body fed to an estimator).
See ``docs/localisation.md`` for the choices and their figures.
"""

from bt_nao.localisation.config import LocalisationConfig
from bt_nao.localisation.estimator import (
    DEFAULT_ESTIMATOR,
    ESTIMATORS,
    DeadReckoning,
    GyroOdometry,
    MonteCarlo,
    PoseEstimator,
    Sensed,
    SharedDirection,
    SharedLine,
    make_estimator,
)
from bt_nao.localisation.localiser import Localiser

__all__ = [
    "DEFAULT_ESTIMATOR",
    "ESTIMATORS",
    "DeadReckoning",
    "GyroOdometry",
    "LocalisationConfig",
    "Localiser",
    "MonteCarlo",
    "PoseEstimator",
    "Sensed",
    "SharedDirection",
    "SharedLine",
    "make_estimator",
]
