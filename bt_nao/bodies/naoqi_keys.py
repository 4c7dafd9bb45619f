"""The ALMemory keys a NAO body reads, and how a sonar reading travels in them: one encoding,
used by the NAOqi body (``decode_sonar``) and by the fake NAOqi of ``bt-nao naoqi-sim``
(``encode_sonar``), so both sides cannot drift apart.

A NAO writes each transducer's echoes, nearest first, in ``Device/SubDeviceList/US/<Side>/
Sensor/Value`` then ``Value1`` ... ``Value9`` (metres). A slot without an echo holds a value
outside ``[0, max_range]`` (``NO_ECHO``: NAOqi writes 5.0 or more, or a negative value on an
error). Something closer than the minimum range makes the NAO report a distance below it; the
project reads that as presence only (``SonarReading.presence``), as the simulated NAO reports
it, and the fake writes 0.0 there.
"""

from __future__ import annotations

from collections.abc import Sequence

from bt_nao.bodies.base import SonarReading, SonarSpec
from bt_nao.errors import is_finite_number

ECHO_SLOTS = 10
NO_ECHO = 5.0
SIDES = {"left": "Left", "right": "Right"}  # SonarSpec.name -> the side's name in the keys

GYRO_Z = "Device/SubDeviceList/InertialSensor/GyroscopeZ/Sensor/Value"  # rad/s, counter-clockwise
ANGLE_Z = "Device/SubDeviceList/InertialSensor/AngleZ/Sensor/Value"  # rad, integrated heading
BUMPERS = tuple(f"Device/SubDeviceList/{foot}/Bumper/{side}/Sensor/Value"
                for foot in ("LFoot", "RFoot") for side in ("Left", "Right"))  # 1.0 pressed
BATTERY = "Device/SubDeviceList/Battery/Charge/Sensor/Value"  # charge, 0 to 1
FALLEN = "robotHasFallen"  # raised by ALMotion's fall manager; > 0.5 while the robot is down


def sonar_keys(side: str) -> tuple[str, ...]:
    """The ten echo keys of one side ("left" or "right"), nearest echo first."""
    base = f"Device/SubDeviceList/US/{SIDES[side]}/Sensor/Value"
    return (base,) + tuple(f"{base}{i}" for i in range(1, ECHO_SLOTS))


def encode_sonar(reading: SonarReading, specs: Sequence[SonarSpec]) -> dict[str, float]:
    """The key -> value pairs a NAO would hold for ``reading``."""
    out: dict[str, float] = {}
    for spec in specs:
        keys = sonar_keys(spec.name)
        values = [NO_ECHO] * ECHO_SLOTS
        if reading.presence.get(spec.name, False):
            values[0] = 0.0
        else:
            for i, echo in enumerate(reading.echoes.get(spec.name, ())[:ECHO_SLOTS]):
                values[i] = float(echo)
        out.update(zip(keys, values, strict=True))
    return out


def decode_sonar(values: dict[str, float], specs: Sequence[SonarSpec], stamp: float) -> SonarReading:
    """The SonarReading that the key -> value pairs ``values`` hold (see the module docstring).
    A missing or non-numeric value counts as no echo."""
    echoes: dict[str, tuple[float, ...]] = {}
    presence: dict[str, bool] = {}
    for spec in specs:
        raw = [_number(values.get(key)) for key in sonar_keys(spec.name)]
        first = raw[0]
        presence[spec.name] = 0.0 <= first < spec.min_range
        if presence[spec.name]:
            echoes[spec.name] = ()
            continue
        echoes[spec.name] = tuple(v for v in raw if spec.min_range <= v <= spec.max_range)
    return SonarReading(stamp=stamp, echoes=echoes, presence=presence)


def _number(value: object) -> float:
    if not is_finite_number(value):
        return -1.0
    return float(value)


def sensor_keys(specs: Sequence[SonarSpec]) -> tuple[str, ...]:
    """Every key the body reads in one ``ALMemory.getListData`` call, in a fixed order."""
    keys: list[str] = []
    for spec in specs:
        keys.extend(sonar_keys(spec.name))
    return (*keys, GYRO_Z, ANGLE_Z, *BUMPERS, FALLEN, BATTERY)
