"""The error each motion command adds to the estimate, along and across the true displacement
(``pose_error.WalkErrors``, ``stats.json``'s ``per_robot[].walk_error``)."""

from __future__ import annotations

import math

import pytest

from bt_nao.geometry import Pose2D
from bt_nao.tools.pose_error import WalkErrors


def walk(errors: WalkErrors, start: Pose2D, true_end: Pose2D, estimated_end: Pose2D, ticks: int = 10) -> None:
    """A command from ``start`` (truth and estimate agree there) ending at the two poses, sampled
    ``ticks`` times on the way, then one standing sample."""
    errors.add(start, start, False)
    for k in range(1, ticks + 1):
        f = k / ticks
        truth = Pose2D(start.x + f * (true_end.x - start.x), start.y + f * (true_end.y - start.y), true_end.theta)
        estimate = Pose2D(start.x + f * (estimated_end.x - start.x), start.y + f * (estimated_end.y - start.y),
                          estimated_end.theta)
        errors.add(truth, estimate, True)
    errors.add(true_end, estimated_end, False)


def test_a_walk_that_went_short_of_its_odometry_shows_along_it() -> None:
    errors = WalkErrors()
    walk(errors, Pose2D(0.0, 0.0, 0.0), Pose2D(1.0, 0.0, 0.0), Pose2D(1.05, 0.0, 0.0))
    summary = errors.summary()
    assert summary["walks"] == 1 and summary["distance_m"] == pytest.approx(1.0)
    assert summary["along_rms_m"] == pytest.approx(0.05) and summary["across_rms_m"] == pytest.approx(0.0, abs=1e-9)


def test_a_sideways_drift_shows_across_the_walk_whatever_its_direction() -> None:
    errors = WalkErrors()
    heading = math.radians(120.0)
    start = Pose2D(2.0, 1.0, heading)
    true_end = start.ahead(0.8)
    drifted = Pose2D(true_end.x - 0.03 * math.sin(heading), true_end.y + 0.03 * math.cos(heading), heading)
    walk(errors, start, true_end, drifted)
    summary = errors.summary()
    assert summary["along_rms_m"] == pytest.approx(0.0, abs=1e-9)
    assert summary["across_rms_m"] == pytest.approx(0.03)


def test_turns_in_place_and_standing_are_no_walks() -> None:
    errors = WalkErrors()
    here = Pose2D(1.0, 1.0, 0.0)
    walk(errors, here, Pose2D(1.0, 1.0, 1.5), Pose2D(1.01, 1.0, 1.4))  # a turn (the estimate 1 cm off)
    for _ in range(5):
        errors.add(here, here, False)
    assert errors.summary() == {"walks": 0, "distance_m": 0.0, "along_rms_m": 0.0, "across_rms_m": 0.0}


def test_the_rms_is_over_the_walks() -> None:
    errors = WalkErrors()
    walk(errors, Pose2D(0.0, 0.0, 0.0), Pose2D(1.0, 0.0, 0.0), Pose2D(1.03, 0.0, 0.0))
    walk(errors, Pose2D(1.0, 0.0, 0.0), Pose2D(2.0, 0.0, 0.0), Pose2D(1.96, 0.0, 0.0))
    assert errors.summary()["along_rms_m"] == pytest.approx(math.sqrt((0.03 ** 2 + 0.04 ** 2) / 2), abs=1e-5)  # 5 decimals
