"""Heading and distance scale from the walls (``walls.WallAligned``), against synthetic data:
exact nearest-in-cone echoes of a known room along scripted back-and-forth walks."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from synthetic import SPECS, reading, room_map

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.localisation import LocalisationConfig, Sensed, SharedDirection, SharedLine, make_estimator
from bt_nao.localisation.walls import WallAligned, _Run, range_slope
from bt_nao.map import Cell, TiledMap

RIGHT = next(s for s in SPECS if s.yaw < 0)
START = Pose2D(-0.5, -0.2, 0.0)  # every walk's start: 0.8 m from the wall y = -1, facing +x


class Walker:
    """A robot in ``room_map`` with exact sensors except what a test injects: ``walk`` and
    ``turn`` move it (1 cm or pi/30 and one tick of 0.1 s per step, a sonar reading per walking
    tick), ``stand`` keeps it still with readings, feeding ``est`` at every tick."""

    def __init__(self, est, start: Pose2D = START, gyro_drift: float = 0.0) -> None:
        self.est, self.gyro_drift = est, gyro_drift
        self.gyro_offset = 0.0  # a turn the gyro reported that never happened (rad)
        self.map, self.walls = room_map()
        self.truth, self.odom, self.t = start, Pose2D(), 0.0
        est.reset(start, Sensed(0.0, self.odom, False, 0.0))

    def _tick(self, moving: bool, seen: np.ndarray | None = None) -> None:
        self.t += 0.1
        sonar = reading(self.truth, seen, self.t) if seen is not None else None
        yaw = self.odom.theta + self.gyro_drift * self.t + self.gyro_offset
        self.est.step(Sensed(self.t, self.odom, moving, yaw, sonar), self.map)

    def walk(self, ticks: int, odometry_scale: float = 1.0) -> None:
        """Walk ``ticks`` cm ahead, the odometry reporting ``odometry_scale`` times that."""
        for _ in range(ticks):
            self.truth, self.odom = self.truth * Pose2D(0.01, 0.0, 0.0), self.odom * Pose2D(0.01 * odometry_scale, 0.0, 0.0)
            self._tick(True, self.walls)

    def turn(self, ticks: int = 30) -> None:
        """Turn on the spot by ``ticks`` x pi/30 (180 degrees by default), without readings."""
        for _ in range(ticks):
            self.truth, self.odom = self.truth * Pose2D(0.0, 0.0, math.pi / 30), self.odom * Pose2D(0.0, 0.0, math.pi / 30)
            self._tick(True)

    def stand(self, ticks: int, seen: np.ndarray | None = None) -> None:
        """Stand ``ticks`` ticks ranging ``seen`` (default: the room's walls), then start to move."""
        for _ in range(ticks):
            self._tick(False, self.walls if seen is None else seen)
        self._tick(True)  # moving again (not yet displaced): the stand ends

    def slip(self, sideways: float) -> None:
        """The odometry reports a sideways step that never happened."""
        self.odom = self.odom * Pose2D(0.0, sideways, 0.0)


def laps(est, *, legs: int, gyro_drift: float = 0.0, odometry_scale: float = 1.0,
         slip: tuple[int, float] = (0, 0.0)) -> tuple[Pose2D, Pose2D]:
    """Walk ``legs`` times 2.8 m, along +x and back in turn, at y = -0.2 in ``room_map`` (the wall y = -1
    0.8 m to the side, the walls x = -1 and x = 3 ahead at the ends), turning on the spot at each
    end. The gyro drifts ``gyro_drift`` rad per s, the odometry reports distances
    ``odometry_scale`` times too long, and at the start of leg ``slip[0]`` it reports a sideways
    step of ``slip[1]`` m that never happened. Returns (estimate, truth)."""
    robot = Walker(est, gyro_drift=gyro_drift)
    for leg in range(legs):
        if slip[1] and leg == slip[0]:
            robot.slip(slip[1])
        robot.walk(280, odometry_scale)
        robot.turn()
    return est.pose(), robot.truth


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
    # the filter learns the bias from the walls seen at different times, so it lags the drift
    # by less than the drift between two corrections (0.15 degree)
    assert abs(math.degrees(wrap_angle(estimate.theta - truth.theta))) < 0.25
    assert walls.corrections >= 4
    # the wall's direction was learnt at the start, when the heading was still true
    assert min(abs(math.remainder(d, math.pi / 2)) for d in walls.directions) < math.radians(0.2)
    assert estimate.distance_to(truth) < 0.5 * gyro_only.distance_to(truth)


def test_walls_seen_at_different_times_measure_the_gyros_bias() -> None:
    drift = math.radians(0.5) / 100.0  # as above: a bias the calibration stand left
    with_bias = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0))
    estimate, truth = laps(with_bias, legs=14, gyro_drift=drift)
    # the same filter without a bias state: only the heading's error is corrected
    without = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_bias_sigma=0.0, wall_bias_walk=0.0))
    lagging, _ = laps(without, legs=14, gyro_drift=drift)
    assert with_bias.heading.bias == pytest.approx(drift, rel=0.3)
    assert without.heading.bias == 0.0
    error = abs(wrap_angle(estimate.theta - truth.theta))
    assert error < 0.5 * abs(wrap_angle(lagging.theta - truth.theta))


def test_after_the_calibration_a_standing_robot_keeps_refining_the_bias() -> None:
    bias, noise = math.radians(0.5) / 60, math.radians(0.01)  # 0.5 deg/min, 0.01 deg/s/sqrt(Hz)
    cfg = LocalisationConfig(calibration_time=20.0)
    walls_errors, average_errors = [], []
    for seed in range(10):
        rng = np.random.default_rng(seed)
        walls, average = WallAligned(SPECS, cfg), make_estimator("gyro", SPECS, cfg)
        angle, t = 0.0, 0.0
        for est in (walls, average):
            est.reset(Pose2D(), Sensed(t, Pose2D(), False, angle))
        while t < 600.0:
            t += 0.1
            angle += bias * 0.1 + rng.normal(0.0, noise * math.sqrt(0.1))
            for est in (walls, average):
                est.step(Sensed(t, Pose2D(), False, wrap_angle(angle)), TiledMap())
        assert not walls.heading.learning  # the filter holds the bias once the stand is over
        assert walls.pose() == Pose2D()  # standing: the heading does not move
        walls_errors.append(walls.heading.bias - bias)
        average_errors.append(average.heading.bias - bias)
    # the standing average forgets with its 20 s time constant: noise / sqrt(40 s) = 2.8e-5 rad/s
    # is left unknown; the filter weighs every stand against how far the bias may have walked
    rms = {name: math.sqrt(np.mean(np.square(e))) for name, e in (("walls", walls_errors), ("average", average_errors))}
    assert rms["walls"] < 0.7 * rms["average"]


def test_a_walk_with_an_uncertain_heading_widens_the_position_across_it() -> None:
    # the heading's error walks by q per sqrt(s) of motion, so after T s at v m/s along +x the
    # lateral error (the integral of v e) has a variance of v^2 q^2 T^3 / 3 beyond the random
    # walk's; along the walk only the odometry's own errors count
    q = 2e-3
    cfg = LocalisationConfig(calibration_time=0.0, wall_heading_walk=q)
    est = WallAligned(SPECS, cfg)
    est.reset(Pose2D(), Sensed(0.0, Pose2D(), False, 0.0))
    t, odom = 0.0, Pose2D()
    for _ in range(300):  # 3 m in 30 s, no sonar
        t, odom = t + 0.1, odom * Pose2D(0.01, 0.0, 0.0)
        est.step(Sensed(t, odom, True, 0.0), TiledMap())
    cov = est.covariance()
    random_walk = cfg.trans_per_sqrt_m ** 2 * 3.0
    assert cov[1, 1] - random_walk == pytest.approx(0.1 ** 2 * q ** 2 * 30.0 ** 3 / 3, rel=0.05)
    # ... and the distance scale's error, which the filter holds too (a state, like the bias)
    assert cov[0, 0] == pytest.approx(random_walk + ((cfg.trans_per_command ** 2 + cfg.wall_scale_sigma ** 2) * 9.0),
                                      rel=1e-6)
    assert cov[1, 2] > 0.0  # a heading too far left put the estimate left of the truth


def test_the_wall_that_corrects_the_heading_also_corrects_what_the_heading_displaced() -> None:
    # a turn the gyro over-reports by 2 degrees (the heading model loose enough to expect it):
    # the next leg, 2.8 m along the wall, is walked 2 degrees off and ends 9.7 cm sideways. The
    # wall's direction at its end corrects the heading and, through their correlation, the
    # position by what that heading had displaced it; a filter that only turned the estimate
    # about where it stands would leave the 9.7 cm (and the wall line, 5 cm beyond its gate,
    # would be taken for a new one)
    cfg = LocalisationConfig(calibration_time=0.0, wall_heading_walk=5e-3)
    ends = {}
    for name in ("gyro", "walls"):
        robot = Walker(make_estimator(name, SPECS, cfg))
        robot.walk(280)
        robot.turn()
        robot.gyro_offset = math.radians(2.0)
        robot.walk(280)
        robot.turn()
        ends[name] = (robot.est.pose(), robot.truth)
    (gyro_only, truth), (estimate, _) = ends["gyro"], ends["walls"]
    assert abs(gyro_only.y - truth.y) == pytest.approx(0.097, abs=0.003)
    assert abs(estimate.y - truth.y) < 0.5 * abs(gyro_only.y - truth.y)
    assert abs(math.degrees(wrap_angle(estimate.theta - truth.theta))) < 0.5


class WanderingGyro(Walker):
    """A ``Walker`` whose gyro's error walks by ``q`` rad per sqrt(s) of motion."""

    def __init__(self, est, rng: np.random.Generator, q: float) -> None:
        super().__init__(est)
        self.rng, self.q = rng, q

    def _tick(self, moving: bool, seen: np.ndarray | None = None) -> None:
        if moving:
            self.gyro_offset += float(self.rng.normal(0.0, self.q * math.sqrt(0.1)))
        super()._tick(moving, seen)


def test_the_position_sigma_across_the_walk_is_honest() -> None:
    # a gyro whose error walks as the filter's model says: across the walk the position's error
    # over its own sigma has an RMS near 1 (a filter that ignores what the heading's error does
    # to the position believes itself several times too well; one that spreads a walk's distance
    # error across it several times too poorly)
    q = 3e-3
    normalised = []
    for seed in range(8):
        est = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_heading_walk=q))
        robot = WanderingGyro(est, np.random.default_rng(seed), q)
        for _ in range(6):
            robot.walk(280)
            robot.turn()
            normalised.append((est.pose().y - robot.truth.y) / math.sqrt(est.covariance()[1, 1]))
    assert 0.6 < math.sqrt(np.mean(np.square(normalised))) < 1.4


@pytest.mark.parametrize("step_at", [0.15, 0.3, 0.45])
def test_a_step_in_the_wall_is_within_the_pieces_claimed_slope_sigma(step_at: float) -> None:
    # a 0.6 m piece of a wall parallel to the walk (true slope 0) with a 1 cm jog, as a floor
    # plan's outline steps (HouseExpo): the least-squares slope errs by up to 1.5 cm / 0.6 m
    # (1.4 degree) however many readings there are, and the piece must say so
    est = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0))
    s = np.arange(61) * 0.01
    r = 0.5 + 0.01 * (s > step_at)
    est._runs[RIGHT.name] = _Run(Pose2D(), 0.0, 0.0, list(s), list(r), points=[(0.0, 0.0)] * len(s))
    (piece,) = est._fit(RIGHT)
    assert abs(piece.slope) > 0.01  # the step does turn the fit (0.6 to 1.4 degree)
    assert abs(piece.slope) < 2.0 * piece.sigma_slope


def test_the_odometry_scale_is_learnt_from_the_walls_walked_toward() -> None:
    # the odometry's only error is one constant scale: no walk errs on its own
    cfg = LocalisationConfig(calibration_time=0.0, trans_per_command=0.0)
    # an odd number of legs, so the robot ends 2.8 m from its start (a scale error cancels on a
    # way there and back)
    gyro_only, truth = laps(make_estimator("gyro", SPECS, cfg), legs=7, odometry_scale=1.015)
    walls = WallAligned(SPECS, cfg)
    estimate, _ = laps(walls, legs=7, odometry_scale=1.015)
    assert walls.scale_updates >= 3
    assert walls.scale == pytest.approx(1 / 1.015, abs=0.003)
    assert estimate.distance_to(truth) < 0.5 * gyro_only.distance_to(truth)


def test_a_parallel_wall_far_beyond_a_known_line_is_another_wall() -> None:
    # a robot whose position grows uncertain as it walks (10 cm per sqrt(m) across, 0.36 m
    # along after 9 m) passes a wall it learns as a line, then, 3 m beyond its end, a wall
    # parallel to it 30 cm farther away, inside the line's gate: taken for the same wall, it
    # pulled the estimate 29 cm toward itself (measured with the reach unbounded)
    def walk(reach: float) -> tuple[float, WallAligned]:
        walls = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, trans_per_sqrt_m=0.05, wall_line_reach=reach))
        robot = Walker(walls)
        near = np.stack([np.linspace(-1.0, 3.0, 401), np.full(401, -1.005)], axis=1)
        far = np.stack([np.linspace(6.0, 9.0, 301), np.full(301, -1.305)], axis=1)
        beyond = [np.stack([np.linspace(-2.0, 40.0, 4201), np.full(4201, y)], axis=1) for y in (3.5, -4.0)]  # out of range
        robot.walls = np.concatenate([near, far, *beyond])
        robot.walk(900)
        robot.turn(1)  # the walk's readings are fitted when it ends
        return walls.pose().distance_to(robot.truth), walls
    unbounded, _ = walk(1e9)
    assert unbounded > 0.2  # measured 0.29
    error, walls = walk(LocalisationConfig().wall_line_reach)
    assert len(walls.lines) == 2 and walls.line_updates == 0
    assert error < 0.01  # measured 0.000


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


def approach(est, last_scale: float = 1.0, seen: np.ndarray | None = None,
             mapped: np.ndarray | None = None) -> tuple[Pose2D, Pose2D]:
    """Learn the wall x = 3 walking 3 m toward it (to 0.5 m), walk 1.2 m back and 1 m toward it
    again with the odometry reporting ``last_scale`` times the distance, and stand 0.7 m before
    it ranging ``seen``, the points ``mapped`` marked H on the robot's map. The last approach is
    too short a range span to make a line of its own (``wall_min_span`` 0.9 m). Returns
    (estimate, truth)."""
    robot = Walker(est)
    robot.walk(300)
    robot.turn()
    robot.walk(120)
    robot.turn()
    robot.walk(100, last_scale)
    if mapped is not None:
        robot.map.raise_cells(np.floor(mapped[:, 0] * 100).astype(int), np.floor(mapped[:, 1] * 100).astype(int), Cell.H)
    robot.stand(20, seen)
    return est.pose(), robot.truth


def test_a_standing_robot_ranges_the_wall_ahead_against_its_learnt_line() -> None:
    cfg = LocalisationConfig(calibration_time=0.0, wall_min_span=0.9)
    walls = WallAligned(SPECS, cfg)
    estimate, truth = approach(walls, last_scale=1.04)  # 4 cm too far
    assert walls.stand_updates >= 1
    assert abs(estimate.x - truth.x) < 0.012
    unused = WallAligned(SPECS, replace(cfg, wall_stand_readings=10 ** 9))
    without, _ = approach(unused, last_scale=1.04)
    assert unused.stand_updates == 0 and abs(without.x - truth.x) > 0.035
    assert walls.scale != unused.scale  # 0.8 sigma off its line: it teaches the scale too


def test_a_stand_far_off_its_line_moves_the_position_not_the_scale() -> None:
    # 12 cm too far is 2.5 sigma (inside the 3-sigma gate, outside wall_stand_scale_gate): likelier
    # a wrong line than a wrong scale, and through the scale's tie to the whole run's
    # displacement it would move the other axis too (a stand 2.9 sigma off once moved it 9 cm)
    cfg = LocalisationConfig(calibration_time=0.0, wall_min_span=0.9)
    walls = WallAligned(SPECS, cfg)
    estimate, truth = approach(walls, last_scale=1.12)
    unused = WallAligned(SPECS, replace(cfg, wall_stand_readings=10 ** 9))
    without, _ = approach(unused, last_scale=1.12)
    assert walls.stand_updates >= 1 and abs(estimate.x - truth.x) < abs(without.x - truth.x) - 0.08
    assert walls.scale == unused.scale
    taught = WallAligned(SPECS, replace(cfg, wall_stand_scale_gate=100.0))
    approach(taught, last_scale=1.12)
    assert taught.scale != unused.scale  # without the scale gate it would have


def test_a_nearer_unknown_reflector_is_not_taken_for_the_wall_behind_it() -> None:
    cfg = LocalisationConfig(calibration_time=0.0, wall_min_span=0.9)
    _, room = room_map()
    box = np.stack([np.full(60, 2.705), np.linspace(-0.5, 0.1, 60)], axis=1)  # a face 30 cm before the wall
    walls = WallAligned(SPECS, cfg)
    estimate, truth = approach(walls, seen=np.concatenate([room, box]))
    assert walls.stand_updates == 0
    assert estimate.distance_to(truth) < 0.005  # nothing moved it


def test_an_obstacle_on_the_map_nearer_than_the_wall_vetoes_the_stand() -> None:
    cfg = LocalisationConfig(calibration_time=0.0, wall_min_span=0.9)
    _, room = room_map()
    box = np.stack([np.full(60, 2.945), np.linspace(-0.5, 0.1, 60)], axis=1)  # 6 cm before the wall: inside the gate
    blind = WallAligned(SPECS, cfg)
    misled, truth = approach(blind, seen=np.concatenate([room, box]))
    assert blind.stand_updates >= 1 and misled.x - truth.x > 0.01  # taken for the wall: pulled toward it
    warned = WallAligned(SPECS, cfg)
    estimate, _ = approach(warned, seen=np.concatenate([room, box]), mapped=box)
    assert warned.stand_updates == 0
    assert estimate.distance_to(truth) < 0.005


def stand_before_an_unlined_wall(stand_lines: bool) -> tuple[WallAligned, Pose2D, Pose2D]:
    """Walk 2.8 m beside the wall y = -1 (the wall x = 3 ahead sends no echo while walking, so
    no walk makes its line), stand 0.65 m before x = 3, walk 1 m back with the odometry
    reporting 1.1 m and 1 m ahead again, and stand there once more. Returns (estimator,
    estimate, truth)."""
    cfg = LocalisationConfig(calibration_time=0.0, trans_per_command=0.05, wall_stand_lines=stand_lines)
    walls = WallAligned(SPECS, cfg)
    robot = Walker(walls, start=Pose2D(-0.5, -0.2, 0.05))  # 3 degrees: the wall's normal inside one cone by more than the margin
    room = robot.walls
    unlined = room[room[:, 0] < 2.99]
    robot.walls = unlined
    robot.walk(280)
    robot.stand(20, room)
    robot.turn()
    robot.walk(100, odometry_scale=1.1)
    robot.turn()
    robot.walk(100)
    robot.stand(20, room)
    return walls, walls.pose(), robot.truth


def test_a_stand_before_a_wall_no_walk_lined_makes_its_line_and_a_later_stand_ranges_it() -> None:
    walls, estimate, truth = stand_before_an_unlined_wall(stand_lines=True)
    assert walls.stand_lines >= 1 and walls.stand_updates >= 1
    assert abs(estimate.x - truth.x) < 0.02  # the 10 cm the walk back added, taken out
    unlined, without, _ = stand_before_an_unlined_wall(stand_lines=False)
    assert unlined.stand_lines == 0 and unlined.stand_updates == 0
    assert abs(without.x - truth.x) > 0.08


def square_tour(est, skew: float, cycles: int = 4, position: bool = False) -> np.ndarray:
    """Walk along the wall y = -1, then up and down beside the skewed wall x = 3, then back along
    y = -1, ``cycles`` times, with exact sensors: the heading error (deg) after every walk, or
    with ``position`` the position error (cm)."""
    robot = Walker(est)
    robot.map, robot.walls = room_map(3.0 + 3.0 * math.tan(skew))
    errors = []
    for _ in range(cycles):
        for ticks, turn in ((280, 15), (120, 30), (120, 45), (280, 30)):  # +x, +y, -y, -x
            robot.walk(ticks)
            pose = est.pose()
            errors.append(100.0 * math.hypot(pose.x - robot.truth.x, pose.y - robot.truth.y) if position
                          else math.degrees(wrap_angle(pose.theta - robot.truth.theta)))
            robot.turn(turn)
    return np.array(errors)


def test_a_bent_wall_line_holds_the_position_along_it() -> None:
    # beside a wall 1.6 degree off square the line's offset changes by 2.8 cm per m along it: a
    # line taken as straight at the room's direction pulls the position by that as the robot
    # walks on (measured: 3.18 cm RMS, 6.75 max; with the bend in the direction measurements only,
    # not in the line, 2.89 / 4.75; no bends (the old default), 2.82 / 5.50); the line's bend moves it
    # along with the wall (1.63 / 2.45)
    skew = math.radians(1.6)
    exact = square_tour(WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_line_direction_sigma=1e-6)),
                        skew, position=True)
    assert np.sqrt(np.mean(exact ** 2)) > 2.5
    bent = square_tour(WallAligned(SPECS, LocalisationConfig(calibration_time=0.0)), skew, position=True)  # bends on: the default
    assert np.sqrt(np.mean(bent ** 2)) < 2.0 and bent.max() < 3.0


def test_a_wall_a_degree_off_square_is_learnt_as_a_bend_or_a_skew_not_taken_for_a_heading_error() -> None:
    # the source's rooms meet at right angles only roughly: a wall 1 degree off square, walked
    # beside again and again. Taken as exactly square (no bend) the learnt direction settles
    # between the two facings and every change of wall turns the heading (measured: 0.42 deg
    # RMS, 0.89 max)
    skew = math.radians(1.0)
    exact = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_line_direction_sigma=1e-6))
    assert np.sqrt(np.mean(square_tour(exact, skew) ** 2)) > 0.3
    # no bends, every wall direction no better than wall_direction_floor (measured 0.20, 0.46)
    square = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_line_direction_sigma=0.0))
    assert np.sqrt(np.mean(square_tour(square, skew) ** 2)) > 0.15
    # each line's own bend takes the wall's direction up (measured 0.07, 0.14)
    bent = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0))  # bends on: the default
    errors = square_tour(bent, skew)
    assert np.sqrt(np.mean(errors ** 2)) < 0.1 and np.abs(errors).max() < 0.2
    bends = sorted(math.degrees(bend) for _, _, bend in bent.lines)
    assert bends[-1] - bends[0] == pytest.approx(1.0, abs=0.3)  # the two walls' bends, 1 degree apart
    # ... and so does the skew of the facing, where walls are off square by facing (measured
    # 0.06, 0.10)
    skewed = WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_square_sigma=math.radians(1.0)))
    errors = square_tour(skewed, skew)
    assert np.sqrt(np.mean(errors ** 2)) < 0.1 and np.abs(errors).max() < 0.2  # measured 0.05, 0.09
    assert len(skewed.directions) == 1 and abs(math.degrees(skewed.directions[0])) < 0.2
    (learnt,) = skewed.skews.values()
    assert abs(abs(math.degrees(learnt)) - 1.0) < 0.3  # the skew itself, learnt


def heading_error(robot: Walker) -> float:
    """The estimate's heading error (degrees)."""
    return math.degrees(wrap_angle(robot.est.pose().theta - robot.truth.theta))


def tour(robot: Walker, legs: int = 2) -> None:
    for _ in range(legs):
        robot.walk(280)
        robot.turn()


DRIFT = math.radians(0.5) / 100.0  # a bias the calibration stand left, as above
SHARING = LocalisationConfig(calibration_time=0.0, wall_share_lines=False)  # the directions alone (both on by default)


def walker_met_walls_late(hear: list | None = None) -> Walker:
    """A robot whose gyro drifts ``DRIFT``, hearing the directions ``hear`` first, turning on
    the spot for 300 s with no wall in sight (its heading 1.5 degrees off by then, and the
    filter's heading sigma grown with the bias's), then walking two legs past the wall."""
    robot = Walker(WallAligned(SPECS, SHARING), gyro_drift=DRIFT)
    for shared in hear or []:
        assert not robot.est.hear_direction("nao1", shared)  # no direction of its own yet: not taken
    for _ in range(50):
        robot.turn(60)
    assert heading_error(robot) == pytest.approx(1.5, abs=0.01)
    tour(robot)
    return robot


def teammate_directions() -> list:
    teammate = Walker(WallAligned(SPECS, SHARING), gyro_drift=DRIFT)
    tour(teammate)
    offered = teammate.est.shared_directions()
    assert offered and all(d.sigma > 0 for d in offered)
    assert min(abs(math.remainder(d.direction, math.pi / 2)) for d in offered) < math.radians(0.2)
    return offered


def test_a_teammates_direction_heard_before_any_of_its_own_is_taken_once_it_has_one() -> None:
    """Traced at the default noise (gen:L:2 seed 3): nao1 met its first straight wall 250 s in,
    its heading 0.75 degree off by the gyro's drift, learnt the room's directions with that error
    and kept it (pose 16 cm off at worst, false-free 1.20 %); nao2 had learnt them at 90 s. A
    teammate's direction heard before the robot has one of its own is not adopted whole (it would
    be the teammate's alone, and this robot's walls' part of it never offered back: on
    gen:multi:0 s4 a robot adopted a direction 0.7 degree off and its teammate never heard the
    truer one); heard again once the robot learnt its own, it is fused and pulls the heading."""
    offered = teammate_directions()
    alone, late = walker_met_walls_late(), walker_met_walls_late(hear=offered)
    assert abs(heading_error(alone)) > 1.4 and abs(heading_error(late)) > 1.4  # learnt with the error
    assert late.est.shared_updates == 0
    assert [late.est.hear_direction("nao1", d) for d in offered] == [True] * len(offered)
    assert abs(heading_error(late)) < 0.8 and late.est.shared_updates == len(offered)


def test_a_teammates_direction_is_fused_into_the_same_direction_learnt_off() -> None:
    """Heard after the robot learnt the direction itself 1.5 degrees off: one direction (within
    the gate), fused by the variances, and the heading moves with it through their covariance
    as far as when the teammate's came first."""
    offered = teammate_directions()
    late = walker_met_walls_late()
    own = late.est.shared_directions()
    assert own and abs(heading_error(late)) > 1.4
    assert [late.est.hear_direction("nao1", d) for d in offered] == [True] * len(offered)
    assert abs(heading_error(late)) < 0.8 and late.est.shared_updates == len(offered)
    assert abs(late.est.directions[0] - offered[0].direction) < abs(own[0].direction - offered[0].direction) / 2
    # taken once; and offered on as it was before the teammate's went in
    assert not any(late.est.hear_direction("nao1", d) for d in offered)
    assert late.est.shared_directions() == own


@pytest.mark.parametrize("direction, sigma", [(math.nan, 0.01), (0.0, math.inf), (0.0, 0.0), (0.0, -0.01), (math.inf, 0.01)])
def test_a_direction_that_is_not_a_number_or_has_no_spread_changes_nothing(direction: float, sigma: float) -> None:
    robot = Walker(WallAligned(SPECS, SHARING))
    tour(robot, legs=1)
    before, cov = robot.est.pose(), robot.est._p.copy()
    assert not robot.est.hear_direction("nao1", SharedDirection(1, direction, sigma))
    assert robot.est.pose() == before and np.array_equal(robot.est._p, cov) and robot.est.shared_updates == 0


def test_no_directions_are_shared_with_sharing_off_or_from_exact_sensors() -> None:
    off = Walker(WallAligned(SPECS, LocalisationConfig(calibration_time=0.0, wall_share=False, wall_share_lines=True)))
    tour(off)
    assert off.est.directions and off.est.shared_directions() == [] and off.est.lines and off.est.shared_lines() == []
    assert not off.est.hear_direction("nao1", SharedDirection(1, 0.01, 0.01))
    # lines are shared only with wall_share_lines on too; both with the defaults
    directions = Walker(WallAligned(SPECS, SHARING))
    tour(directions)
    assert directions.est.shared_directions() and directions.est.lines and directions.est.shared_lines() == []
    assert not directions.est.hear_line("nao1", SharedLine(1, 0.0, 1.0, 0.01, 0.0, 1.0))
    default = Walker(WallAligned(SPECS, LocalisationConfig(calibration_time=0.0)))
    tour(default)
    assert default.est.shared_directions() and default.est.shared_lines()
    exact = Walker(WallAligned(SPECS, LocalisationConfig.exact_sensors()))
    tour(exact)
    assert exact.est.directions and exact.est.shared_directions() == [] and exact.est.shared_lines() == []
    # the estimators that learn no walls offer none and take none
    for name in ("gyro", "mcl", "odometry"):
        est = make_estimator(name, SPECS)
        assert est.shared_directions() == [] and not est.hear_direction("nao1", SharedDirection(1, 0.0, 0.01))
        assert est.shared_lines() == [] and not est.hear_line("nao1", SharedLine(1, 0.0, 1.0, 0.01, 0.0, 1.0))


def test_a_teammates_wall_line_pulls_back_a_position_that_slipped_before_the_wall_was_seen() -> None:
    """The odometry reported a 4 cm sideways step that never happened before the robot's first
    wall, so its own line of the wall beside its walks (y = -1) carries the 4 cm; the teammate's
    line of that wall, placed true, fused with it by their variances, takes out part of it, and
    the robot's later walks past the wall more."""
    cfg = replace(SHARING, wall_share_lines=True)
    teammate = Walker(WallAligned(SPECS, cfg))
    tour(teammate)
    lines = teammate.est.shared_lines()
    beside = next(line for line in lines if abs(math.remainder(line.normal + math.pi / 2, 2 * math.pi)) < 0.01)
    assert beside.offset == pytest.approx(1.0, abs=0.005) and 0 < beside.sigma < 0.02 and beside.start < beside.end

    def slipped() -> Walker:
        robot = Walker(WallAligned(SPECS, cfg))
        robot.slip(0.04)
        tour(robot)
        return robot

    alone, heard = slipped(), slipped()
    own = heard.est.shared_lines()
    assert [heard.est.hear_line("nao1", line) for line in lines] == [True] * len(lines)
    assert abs(heard.est.pose().y - heard.truth.y) < 0.03
    tour(heard)
    tour(alone)
    assert abs(heard.est.pose().y - heard.truth.y) < 0.025 < 0.035 < abs(alone.est.pose().y - alone.truth.y)
    # taken once; a fused line offered on as it was before, one taken whole not offered at all
    assert not any(heard.est.hear_line("nao1", line) for line in lines)
    offered = heard.est.shared_lines()
    assert [line.key for line in offered] == [line.key for line in own] and heard.est.shared_line_updates == len(lines)
    assert [line.offset for line in offered] == pytest.approx([line.offset for line in own], abs=0.005)


@pytest.mark.parametrize("line", [SharedLine(1, math.nan, 1.0, 0.01, 0.0, 1.0), SharedLine(1, 0.0, 1.0, 0.0, 0.0, 1.0),
                                  SharedLine(1, 0.0, math.inf, 0.01, 0.0, 1.0), SharedLine(1, 0.0, 1.0, 0.01, 1.0, 0.0)])
def test_a_line_that_is_not_a_number_or_has_no_spread_changes_nothing(line: SharedLine) -> None:
    robot = Walker(WallAligned(SPECS, replace(SHARING, wall_share_lines=True)))
    tour(robot, legs=1)
    before, lines = robot.est.pose(), robot.est.lines
    assert not robot.est.hear_line("nao1", line)
    assert robot.est.pose() == before and robot.est.lines == lines and robot.est.shared_line_updates == 0


@pytest.mark.parametrize("lever", [0.0, 2.0])
def test_a_line_moves_the_position_across_its_normal_by_at_most_its_lever(lever: float) -> None:
    """A robot whose position is uncertain by 20 cm along x and 5 cm along y, correlated 0.95
    (as after a long trip at a shallow angle to x), learns the wall beside its walk (y = -1):
    the line's offset carries the y error and, through that tie, the x error too. A teammate's
    line of that wall, 4 cm off, then moves the position by at most ``wall_line_lever`` (2)
    times those 4 cm; without the limit (0) by over 3 times, most of it across the normal."""
    robot = Walker(WallAligned(SPECS, replace(SHARING, wall_share_lines=True, wall_line_lever=lever)))
    est = robot.est
    xy = [est.X, est.Y]
    est._p[np.ix_(xy, xy)] += np.array([[0.2 ** 2, 0.95 * 0.2 * 0.05], [0.95 * 0.2 * 0.05, 0.05 ** 2]])
    robot.walk(280)
    robot.turn()
    beside = next(line for line in est.shared_lines() if abs(math.remainder(line.normal + math.pi / 2, 2 * math.pi)) < 0.01)
    before = est.pose()
    assert est.hear_line("nao1", replace(beside, key=beside.key + 1000, offset=beside.offset + 0.04, sigma=0.01))
    moved = math.hypot(est.pose().x - before.x, est.pose().y - before.y)
    assert moved <= 2.0 * 0.04 + 1e-9 if lever else moved > 3.0 * 0.04
