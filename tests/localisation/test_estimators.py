"""The pose estimators against synthetic data: a known map, exact echoes, scripted motion."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from synthetic import SPECS, reading, room_map

from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.localisation import GyroOdometry, LocalisationConfig, MonteCarlo, Sensed, make_estimator
from bt_nao.localisation.motion import GyroHeading
from bt_nao.map import TiledMap


def survey(est, truth: Pose2D, walls: np.ndarray, m: TiledMap, looks: int = 12, gyro: bool = True) -> Pose2D:
    """Turn on the spot through ``looks`` headings (exact odometry and gyro), one reading each."""
    t, pose = 0.0, truth
    for _ in range(looks):
        for _ in range(5):  # a turn in 5 ticks
            t += 0.1
            pose = Pose2D(pose.x, pose.y, wrap_angle(pose.theta + 2 * math.pi / looks / 5))
            est.step(Sensed(t, pose, True, pose.theta if gyro else None), m)
        t += 0.1
        est.step(Sensed(t, pose, False, pose.theta if gyro else None, reading(pose, walls, t)), m)
    return pose


def test_monte_carlo_recovers_a_known_pose_from_echoes() -> None:
    m, walls = room_map()
    truth = Pose2D(0.8, 0.4, 0.3)
    est = MonteCarlo(SPECS, LocalisationConfig(particles=300, min_travel=0.0, min_rotation=0.0), seed=1)
    # the estimate starts 6 cm off; the particles spread over where it could be
    est.reset(Pose2D(0.85, 0.36, 0.3), Sensed(0.0, truth, False, truth.theta), spread=(0.05, 0.05, 0.0))
    end = survey(est, truth, walls, m)
    assert est.corrections >= 10
    assert est.pose().distance_to(end) < 0.02


def test_monte_carlo_recovers_the_heading_after_a_five_degree_error() -> None:
    m, walls = room_map()
    truth = Pose2D(1.2, 0.2, -1.0)
    est = MonteCarlo(SPECS, LocalisationConfig(particles=400, min_travel=0.0, min_rotation=0.0), seed=2)
    start = Pose2D(truth.x, truth.y, truth.theta + math.radians(5.0))
    est.reset(start, Sensed(0.0, truth, False, None), spread=(0.02, 0.02, math.radians(4.0)))
    end = survey(est, truth, walls, m, gyro=False)
    error = abs(math.degrees(wrap_angle(est.pose().theta - end.theta)))
    assert error < 1.5  # from 5 degrees


def test_a_standing_robot_learns_its_gyro_bias_and_holds_its_heading() -> None:
    rng = np.random.default_rng(0)
    bias, noise = math.radians(0.5) / 60, math.radians(0.01)  # 0.5 deg/min, 0.01 deg/s/sqrt(Hz)
    est = GyroOdometry(LocalisationConfig(calibration_time=60.0))
    angle, t = 0.0, 0.0
    est.reset(Pose2D(), Sensed(t, Pose2D(), False, angle))
    assert not est.ready()
    while t < 120.0:
        t += 0.1
        angle += bias * 0.1 + rng.normal(0.0, noise * math.sqrt(0.1))
        est.step(Sensed(t, Pose2D(), False, wrap_angle(angle)), TiledMap())
    assert est.ready()
    assert est.heading.bias == pytest.approx(bias, abs=0.3 * bias)
    assert est.pose() == Pose2D()  # standing: the heading does not move, whatever the gyro integrated
    # now turning: the bias is taken off what the gyro reports
    for _ in range(100):
        t += 0.1
        angle += 0.05 + bias * 0.1
        est.step(Sensed(t, Pose2D(), True, wrap_angle(angle)), TiledMap())
    assert est.pose().theta == pytest.approx(5.0 - 2 * math.pi, abs=math.radians(0.2))


def test_a_standing_gyro_that_turns_is_not_taken_for_bias() -> None:
    heading = GyroHeading(20.0)
    heading.increment(0.0, 0.0, False)
    assert heading.increment(0.3, 0.1, False) == pytest.approx(0.3)  # pushed: a turn, not bias
    assert heading.bias == 0.0


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.sampled_from(["walk", "turn"]), st.floats(-1.0, 1.0)), min_size=1, max_size=12),
       st.sampled_from(["gyro", "odometry"]))
def test_with_exact_odometry_and_gyro_the_estimate_stays_within_one_cell(moves, name) -> None:
    est = make_estimator(name, SPECS, LocalisationConfig(calibration_time=0.0))
    frame = Pose2D(0.3, -0.2, 2.0)  # map frame != odometry frame
    odom, t = Pose2D(1.0, 2.0, 0.5), 0.0
    est.reset(frame * odom, Sensed(t, odom, False, 0.0))
    m = TiledMap()
    for kind, amount in moves:
        for _ in range(10):
            t += 0.1
            odom = odom * (Pose2D(amount / 10, 0.0, 0.0) if kind == "walk" else Pose2D(0.0, 0.0, amount / 10))
            est.step(Sensed(t, odom, True, odom.theta - 0.5), m)
        t += 0.1
        est.step(Sensed(t, odom, False, odom.theta - 0.5), m)
        truth = frame * odom
        assert est.pose().distance_to(truth) < 0.01
        assert abs(wrap_angle(est.pose().theta - truth.theta)) < math.radians(0.5)


def test_a_walks_distance_error_grows_with_its_length_and_a_stand_starts_a_new_walk() -> None:
    # a walk engine errs by one draw per walk: 1 m in 100 ticks is trans_per_command x 1 m (1 sigma),
    # not x sqrt(100) x 1 cm; two 0.5 m walks with a stand between are two independent draws
    cfg = LocalisationConfig(calibration_time=0.0, trans_per_command=0.05, trans_per_sqrt_m=0.0)

    def walked(stops: tuple[int, ...]) -> float:
        est, odom, t = GyroOdometry(cfg), Pose2D(), 0.0
        est.reset(Pose2D(), Sensed(t, odom, False, 0.0))
        for k in range(100):
            t += 0.1
            odom = odom * Pose2D(0.01, 0.0, 0.0)
            est.step(Sensed(t, odom, k not in stops, 0.0), TiledMap())
        return math.sqrt(est.covariance()[0, 0])

    assert walked(()) == pytest.approx(0.05 * 1.0, rel=0.03)
    assert walked((50,)) == pytest.approx(0.05 * math.sqrt(0.49 ** 2 + 0.01 ** 2 + 0.5 ** 2), rel=0.03)


def test_an_unknown_estimator_is_refused_with_the_names() -> None:
    with pytest.raises(ValueError, match="walls, gyro, mcl, odometry"):
        make_estimator("kalman", SPECS)


def test_a_bad_localisation_number_or_switch_is_refused_by_name() -> None:
    with pytest.raises(ValueError, match="wall_gate: must be a finite number >= 0"):
        LocalisationConfig(wall_gate=-1.0)
    with pytest.raises(ValueError, match="wall_stand_lines: must be True or False"):
        LocalisationConfig(wall_stand_lines=1)


@pytest.mark.parametrize("estimator", ["walls", "gyro"])
@pytest.mark.parametrize("policy", ["seed", "coordinated"])
def test_with_noise_off_the_estimators_invent_nothing(tmp_path, policy, estimator) -> None:
    """Exact sensors: the run is the dead-reckoning run, cell for cell."""
    from bt_nao.tools.sim_run import SimOptions, run_sim

    room = str(Path(__file__).resolve().parents[1] / "behaviours" / "rooms" / "tiny.json")
    maps = []
    for name in (estimator, "odometry"):
        run = run_sim(SimOptions(room=room, robots=2, policy=policy, noise=False, bus="loopback", quiet=True,
                                 estimator=name, max_sim_time=900.0, out=str(tmp_path / name)))
        assert run.stats["finished"]
        assert all(r["pose_error"]["estimate"]["max_m"] == 0.0 for r in run.stats["per_robot"])
        maps.append(run.control.map)
    assert maps[0] == maps[1]


def test_the_command_line_offers_every_estimator_and_defaults_to_the_default() -> None:
    # the CLI spells the names out (it does not import numpy to build its parser): keep them one list
    from bt_nao.localisation import DEFAULT_ESTIMATOR, ESTIMATORS
    from bt_nao.tools.cli import build_parser

    sim = build_parser()._subparsers._group_actions[0].choices["sim"]
    action = next(a for a in sim._actions if a.dest == "estimator")
    assert tuple(action.choices) == ESTIMATORS and action.default == DEFAULT_ESTIMATOR
    run = build_parser()._subparsers._group_actions[0].choices["run"]
    action = next(a for a in run._actions if a.dest == "estimator")
    assert tuple(action.choices) == ESTIMATORS and action.default == DEFAULT_ESTIMATOR


def test_the_simulated_bodys_model_takes_each_levels_own_walk_and_sonar_errors() -> None:
    from bt_nao.tools.sim_run import localisation_config
    from dart_sim.noise import sim_config_for
    from dart_sim.world import SimConfig

    nao, default = localisation_config(sim_config_for("nao")), localisation_config(sim_config_for("default"))
    assert nao.trans_per_command == pytest.approx(0.05) and nao.rot_per_command == pytest.approx(0.10)
    assert nao.wall_max_residual == pytest.approx(1.5 * 0.02)  # a 2 cm sonar's lines are less straight
    assert default.trans_per_command == 0.0  # the default odometry errs by one constant scale, learnt
    assert nao.wall_stand_lines and not default.wall_stand_lines  # the V6 sonar's 0.8 m; the source's 3 m
    assert nao.wall_line_lever == 0.0 < default.wall_line_lever  # a 5 % walk's x-y tie is real
    # a real NAO (bt-nao run): the same rule from its sonar profile's range
    assert LocalisationConfig.for_sensors(exact=False, sonar_range=0.8).wall_stand_lines
    assert not LocalisationConfig.for_sensors(exact=False, sonar_range=2.55).wall_stand_lines  # a V5
    assert localisation_config(SimConfig(noise=False)) == LocalisationConfig.exact_sensors()


def test_a_simulated_sonar_that_drops_echoes_has_them_outvoted() -> None:
    from bt_nao.tools.sim_run import agent_tuning
    from dart_sim.noise import sim_config_for
    from dart_sim.world import SimConfig

    assert agent_tuning(sim_config_for("nao")).sonar_votes == 3  # 1 % of echoes dropped
    assert agent_tuning(sim_config_for("default")).sonar_votes == 1
    assert agent_tuning(SimConfig(noise=False).with_noise_level("nao")).sonar_votes == 1  # noise off: none dropped
