"""Heading and distance scale from the walls (``walls.WallAligned``), against synthetic data:
exact nearest-in-cone echoes of a known room along scripted back-and-forth walks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic import SPECS, reading, room_map

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.localisation import LocalisationConfig, Sensed, make_estimator
from bt_nao.localisation.walls import WallAligned, range_slope

RIGHT = next(s for s in SPECS if s.yaw < 0)


def laps(est, *, legs: int, gyro_drift: float = 0.0, odometry_scale: float = 1.0,
         slip: tuple[int, float] = (0, 0.0)) -> tuple[Pose2D, Pose2D]:
    """Walk ``legs`` times 2.8 m, along +x and back in turn, at y = -0.2 in ``room_map`` (the wall y = -1
    0.8 m to the side, the walls x = -1 and x = 3 ahead at the ends), turning on the spot at each
    end; 1 cm and one sonar reading per 0.1 s tick. The gyro drifts ``gyro_drift`` rad per s, the
    odometry reports distances ``odometry_scale`` times too long, and at the start of leg
    ``slip[0]`` it reports a sideways step of ``slip[1]`` m that never happened. Returns
    (estimate, truth)."""
    m, walls = room_map()
    truth, odom, t = Pose2D(-0.5, -0.2, 0.0), Pose2D(), 0.0
    est.reset(truth, Sensed(t, odom, False, 0.0))
    for leg in range(legs):
        if slip[1] and leg == slip[0]:
            odom = odom * Pose2D(0.0, slip[1], 0.0)
        for _ in range(280):
            t += 0.1
            truth, odom = truth * Pose2D(0.01, 0.0, 0.0), odom * Pose2D(0.01 * odometry_scale, 0.0, 0.0)
            est.step(Sensed(t, odom, True, odom.theta + gyro_drift * t, reading(truth, walls, t)), m)
        for _ in range(30):
            t += 0.1
            truth, odom = truth * Pose2D(0.0, 0.0, math.pi / 30), odom * Pose2D(0.0, 0.0, math.pi / 30)
            est.step(Sensed(t, odom, True, odom.theta + gyro_drift * t), m)
    return est.pose(), truth


def test_the_range_slope_of_a_wall_beside_the_walk_follows_the_cone_edge() -> None:
    # parallel wall on the right (normal -90 degrees): the range does not change
    assert range_slope(np.array([-math.pi / 2]), RIGHT.yaw, RIGHT.cone / 2)[0] == pytest.approx(0.0, abs=1e-12)
    # a wall ahead inside the cone: the range falls by the distance walked
    assert range_slope(np.array([-0.2]), RIGHT.yaw, RIGHT.cone / 2)[0] == pytest.approx(-math.cos(0.2))
    # converging by 5 degrees: the nearest point is on the cone's edge, 35 degrees off the normal
    converging = range_slope(np.array([math.radians(-85)]), RIGHT.yaw, RIGHT.cone / 2)[0]
    assert converging == pytest.approx(-math.sin(math.radians(5)) / math.cos(math.radians(30)), rel=1e-9)
    # ... which brute-force echoes of the test room confirm
    _, walls = room_map()
    start = Pose2D(0.0, -0.2, math.radians(-5))
    ranges = [reading(start * Pose2D(0.01 * k, 0.0, 0.0), walls, 0.0).nearest(RIGHT.name) for k in range(80)]
    measured = np.polyfit(0.01 * np.arange(80), ranges, 1)[0]
    assert measured == pytest.approx(converging, abs=0.01)


def test_a_drifting_gyro_is_held_true_by_the_wall_walked_past() -> None:
    cfg = LocalisationConfig(calibration_time=0.0)
    # a bias left by a poor calibration: 0.5 degree per 100 s (the default simulated gyro's bias
    # is 0.2 degree per minute before calibration), 2.2 degrees over the 14 legs
    drift = math.radians(0.5) / 100.0
    gyro_only, truth = laps(make_estimator("gyro", SPECS, cfg), legs=14, gyro_drift=drift)
    walls = WallAligned(SPECS, cfg)
    estimate, same = laps(walls, legs=14, gyro_drift=drift)
    assert same == truth
    assert abs(math.degrees(wrap_angle(gyro_only.theta - truth.theta))) > 2.0
    assert abs(math.degrees(wrap_angle(estimate.theta - truth.theta))) < 0.5
    assert walls.corrections >= 4
    # the wall's direction was learnt at the start, when the heading was still true
    assert min(abs(math.remainder(d, math.pi / 2)) for d in walls.directions) < math.radians(0.2)
    assert estimate.distance_to(truth) < 0.5 * gyro_only.distance_to(truth)


def test_the_odometry_scale_is_learnt_from_the_walls_walked_toward() -> None:
    cfg = LocalisationConfig(calibration_time=0.0)
    # an odd number of legs, so the robot ends 2.8 m from its start (a scale error cancels on a
    # way there and back)
    gyro_only, truth = laps(make_estimator("gyro", SPECS, cfg), legs=7, odometry_scale=1.015)
    walls = WallAligned(SPECS, cfg)
    estimate, _ = laps(walls, legs=7, odometry_scale=1.015)
    assert walls.scale_updates >= 3
    assert walls.scale == pytest.approx(1 / 1.015, abs=0.003)
    assert estimate.distance_to(truth) < 0.5 * gyro_only.distance_to(truth)


def test_with_exact_sensors_the_walls_change_nothing() -> None:
    cfg = LocalisationConfig.exact_sensors()
    gyro_only, truth = laps(make_estimator("gyro", SPECS, cfg), legs=4)
    walls = WallAligned(SPECS, cfg)
    estimate, _ = laps(walls, legs=4)
    assert estimate == gyro_only and walls.scale == 1.0


def test_a_position_error_is_pulled_back_by_the_wall_lines_seen_before() -> None:
    cfg = LocalisationConfig(calibration_time=0.0)
    gyro_only, truth = laps(make_estimator("gyro", SPECS, cfg), legs=8, slip=(4, 0.04))
    walls = WallAligned(SPECS, cfg)
    estimate, _ = laps(walls, legs=8, slip=(4, 0.04))
    assert gyro_only.distance_to(truth) == pytest.approx(0.04, abs=0.005)  # the slip stays in the odometry
    assert walls.line_updates >= 4
    assert abs(estimate.y - truth.y) < 0.015  # the wall beside the walk (y = -1) puts it back
