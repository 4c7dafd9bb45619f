"""The sonar's ALMemory encoding, against key values written by hand as a NAO holds them."""

from __future__ import annotations

import math

from bt_nao.bodies.base import SonarReading
from bt_nao.bodies.nao_spec import nao_spec
from bt_nao.bodies.naoqi_keys import (
    BUMPERS,
    FALLEN,
    GYRO_Z,
    decode_sonar,
    encode_sonar,
    sensor_keys,
    sonar_keys,
)

SPECS = nao_spec("v5").sonars  # 0.25 - 2.55 m
LEFT = "Device/SubDeviceList/US/Left/Sensor/Value"
RIGHT = "Device/SubDeviceList/US/Right/Sensor/Value"


def test_the_keys_are_naoqi_s():
    assert sonar_keys("left") == (LEFT, *(f"{LEFT}{i}" for i in range(1, 10)))
    assert sonar_keys("right")[9] == RIGHT + "9"
    assert "Device/SubDeviceList/LFoot/Bumper/Left/Sensor/Value" in BUMPERS
    assert "Device/SubDeviceList/RFoot/Bumper/Right/Sensor/Value" in BUMPERS
    keys = sensor_keys(SPECS)
    assert len(keys) == len(set(keys)) == 20 + 2 + 4 + 1
    assert GYRO_Z in keys and FALLEN in keys


def test_decode_echoes_presence_and_nothing():
    values = {LEFT: 0.95, LEFT + "1": 1.5, LEFT + "2": 5.0, LEFT + "3": 2.0,  # a slot after "no echo" still counts
              RIGHT: 0.1, RIGHT + "1": 1.0}  # below the 0.25 m minimum: presence only
    reading = decode_sonar(values, SPECS, stamp=3.0)
    assert reading.stamp == 3.0
    assert reading.echoes == {"left": (0.95, 1.5, 2.0), "right": ()}
    assert reading.presence == {"left": False, "right": True}
    nothing = decode_sonar({LEFT: 5.0, RIGHT: -1.0, RIGHT + "1": 2.6}, SPECS, stamp=0.0)  # error, beyond range
    assert nothing.echoes == {"left": (), "right": ()} and not any(nothing.presence.values())
    assert nothing.nearest("left") == math.inf
    garbage = decode_sonar({LEFT: "x", RIGHT: float("nan")}, SPECS, stamp=0.0)
    assert garbage.echoes == {"left": (), "right": ()}


def test_encode_then_decode_is_the_reading():
    reading = SonarReading(stamp=1.0, echoes={"left": (0.3, 0.8, 2.5), "right": ()},
                           presence={"left": False, "right": True})
    encoded = encode_sonar(reading, SPECS)
    assert encoded[LEFT] == 0.3 and encoded[LEFT + "3"] == 5.0 and encoded[RIGHT] == 0.0
    back = decode_sonar(encoded, SPECS, stamp=1.0)
    assert back == reading
