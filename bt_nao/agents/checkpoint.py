"""A robot's pose estimate, kept on disk so that a restarted process resumes it.

A robot agent whose process dies keeps its body and its odometry (a NAO's motion module runs
on), and a teammate's WELCOME puts the restarted agent back into the team's map frame; but the
estimate is gone: without this file the restarted agent starts again from the raw odometry
through the frame, with every error the estimator had taken out since the start (4.4 degrees
of heading after 230 s at the default noise level, traced on ``bench/reliability_bench.py``'s
crash seed 10). With it the agent saves its estimate and the odometry it was made at (every
``AgentConfig.checkpoint_period`` s), and on rejoining the same frame (the same winner, the
same first INIT_NEGO odometry) resumes from it, moved by the odometry since, if the record is
at most ``AgentConfig.checkpoint_max_age`` s old on the body's clock (an older one, or one from
the clock's future, is another run's): as nav2's AMCL keeps its last pose for the next start
(``save_pose_rate``).

The gyro's bias is the body's, not the frame's: a restarted agent takes it from a fresh record at
once (``AgentConfig.checkpoint_max_age``), instead of standing ``calibration_time`` (60 s) to
learn it again.

The file is one JSON object, written whole to a temporary file and renamed over the old one,
so a crash mid-write leaves the previous record. A file that is missing, unreadable or not a
record is no record (the agent logs why and starts from the odometry, as without one).
"""

from __future__ import annotations

import json
import logging
import math
import os
from dataclasses import dataclass
from pathlib import Path

from bt_nao.errors import is_finite_number
from bt_nao.geometry import Pose2D

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class PoseRecord:
    """The estimate ``pose`` (map frame) made when the body's odometry read ``odometry`` and its
    clock ``stamp`` (s), in the frame whose winner is ``winner`` and where this robot's first
    INIT_NEGO odometry was ``init_odom`` (what identifies the frame across lives)."""

    winner: str
    init_odom: Pose2D
    pose: Pose2D
    odometry: Pose2D
    stamp: float
    # the gyro's bias (rad/s) and the standing time (s) it was learnt from; None: no gyro, or
    # not calibrated yet
    gyro: tuple[float, float] | None = None

    def same_frame(self, winner: str | None, init_odom: Pose2D) -> bool:
        """Whether this record was made in the frame of ``winner`` and ``init_odom``."""
        a, b = self.init_odom, init_odom
        return winner == self.winner and math.hypot(a.x - b.x, a.y - b.y) < 1e-6 and abs(a.theta - b.theta) < 1e-9

    def fresh(self, now: float, max_age: float) -> bool:
        """Whether the record was made at most ``max_age`` s before ``now`` on the body's clock
        (a record from the clock's future is another run's: a simulated clock starts at 0)."""
        return 0.0 <= now - self.stamp <= max_age

    def resumed(self, odometry: Pose2D) -> Pose2D:
        """The estimate now that the odometry reads ``odometry``: the record's, moved by the
        odometry's motion since."""
        return self.pose * (self.odometry.inverse() * odometry)


class PoseCheckpoint:
    """The record file at ``path`` (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)

    def save(self, record: PoseRecord) -> None:
        """Replace the file's record by ``record`` (atomically)."""
        data = {"winner": record.winner, "stamp": record.stamp, "gyro": list(record.gyro) if record.gyro else None,
                **{k: list(getattr(record, k)) for k in ("init_odom", "pose", "odometry")}}
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps(data))
        os.replace(tmp, self.path)

    def load(self) -> PoseRecord | None:
        """The file's record; None (and a log line saying why) when there is none."""
        try:
            data = json.loads(self.path.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            log.warning("%s: no pose to resume (%s)", self.path, exc)
            return None
        try:
            poses = {k: _pose(data[k]) for k in ("init_odom", "pose", "odometry")}
            if not isinstance(data["winner"], str):
                raise ValueError("winner: not a name")
            stamp = _number(data["stamp"], "stamp")
            gyro = data.get("gyro")
            if gyro is not None:
                if not isinstance(gyro, list) or len(gyro) != 2 or _number(gyro[1], "gyro standing time") < 0:
                    raise ValueError(f"gyro: not (bias, standing time): {gyro!r}")
                gyro = (_number(gyro[0], "gyro bias"), float(gyro[1]))
        except (KeyError, TypeError, ValueError) as exc:
            log.warning("%s: no pose to resume (bad record: %s)", self.path, exc)
            return None
        return PoseRecord(data["winner"], **poses, stamp=stamp, gyro=gyro)


def _pose(value: object) -> Pose2D:
    """Three finite numbers (x m, y m, theta rad) as a pose; ValueError otherwise."""
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f"not a pose (x, y, theta): {value!r}")
    pose = Pose2D(*(float(v) for v in value))
    if not pose.is_finite():
        raise ValueError(f"not a finite pose: {value!r}")
    return pose


def _number(value: object, what: str) -> float:
    """A finite number as a float; ValueError naming ``what`` otherwise."""
    if not is_finite_number(value):
        raise ValueError(f"{what}: not a finite number: {value!r}")
    return float(value)
