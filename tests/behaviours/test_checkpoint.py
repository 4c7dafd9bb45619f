"""The pose checkpoint file: a record survives a round trip, a bad file is no record."""

from __future__ import annotations

import dataclasses
import logging
import math

import pytest

from bt_nao.agents.checkpoint import PoseCheckpoint, PoseRecord
from bt_nao.agents.robot import AgentConfig
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D

RECORD = PoseRecord("nao1", Pose2D(0.3, -0.2, 1.0), Pose2D(1.5, 0.5, 0.25), Pose2D(2.0, 1.0, 1.5), 230.5, (2e-4, 61.2))


def test_a_record_survives_the_file_and_replaces_the_last(tmp_path):
    store = PoseCheckpoint(tmp_path / "nao2.pose.json")
    assert store.load() is None  # nothing kept yet
    store.save(PoseRecord("nao2", Pose2D(), Pose2D(), Pose2D(), 0.0))
    store.save(RECORD)
    assert store.load() == RECORD
    store.save(dataclasses.replace(RECORD, gyro=None))  # a body without a gyro
    assert store.load().gyro is None
    assert [p.name for p in tmp_path.iterdir()] == ["nao2.pose.json"]  # no temporary file left


GOOD = '"init_odom": [0, 0, 0], "pose": [0, 0, 0], "odometry": [0, 0, 0]'


@pytest.mark.parametrize("text", ["", "{", "[]", '{"winner": "nao1"}', '{"winner": 3, "stamp": 1, ' + GOOD + '}',
                                  '{"winner": "nao1", ' + GOOD + '}', '{"winner": "nao1", "stamp": "1", ' + GOOD + '}',
                                  '{"winner": "nao1", "stamp": 1, "init_odom": [0, 0], "pose": [0, 0, 0], "odometry": [0, 0, 0]}',
                                  '{"winner": "nao1", "stamp": 1, "init_odom": [0, 0, 0], "pose": [NaN, 0, 0], "odometry": [0, 0, 0]}',
                                  '{"winner": "nao1", "stamp": 1, "gyro": [0.001], ' + GOOD + '}',
                                  '{"winner": "nao1", "stamp": 1, "gyro": [0.001, -5], ' + GOOD + '}',
                                  '{"winner": "nao1", "stamp": 1, "gyro": [Infinity, 60], ' + GOOD + '}'])
def test_a_bad_file_is_no_record_and_says_why(tmp_path, caplog, text):
    path = tmp_path / "nao2.pose.json"
    path.write_text(text)
    with caplog.at_level(logging.WARNING):
        assert PoseCheckpoint(path).load() is None
    assert "no pose to resume" in caplog.text and str(path) in caplog.text


def test_a_record_belongs_to_one_frame_and_moves_with_the_odometry():
    assert RECORD.same_frame("nao1", Pose2D(0.3, -0.2, 1.0))
    assert not RECORD.same_frame("nao2", Pose2D(0.3, -0.2, 1.0))  # another winner
    assert not RECORD.same_frame("nao1", Pose2D(0.3, -0.19, 1.0))  # another life's first odometry
    assert RECORD.fresh(230.5, 300.0) and RECORD.fresh(530.5, 300.0)
    assert not RECORD.fresh(531.0, 300.0)  # too old: another run's
    assert not RECORD.fresh(10.0, 300.0)  # from the clock's future: another run's (a sim clock starts at 0)
    assert RECORD.resumed(RECORD.odometry).distance_to(RECORD.pose) < 1e-12
    # the odometry walked 1 m straight ahead since: so did the estimate, along its own heading
    ahead = RECORD.resumed(RECORD.odometry * Pose2D(1.0, 0.0, 0.0))
    assert math.isclose(ahead.x, 1.5 + math.cos(0.25)) and math.isclose(ahead.y, 0.5 + math.sin(0.25))
    assert math.isclose(ahead.theta, 0.25)


@pytest.mark.parametrize(("period", "age"), [(0.0, 300.0), (math.nan, 300.0), (1.0, -1.0)])
def test_an_agent_config_with_a_bad_checkpoint_period_or_age_is_refused(period, age):
    with pytest.raises(InputError, match="checkpoint_period"):
        AgentConfig(name="nao1", checkpoint="nao1.pose.json", checkpoint_period=period, checkpoint_max_age=age)
