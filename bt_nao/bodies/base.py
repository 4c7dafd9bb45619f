"""The robot-body interface: everything a behaviour may ask of a robot.

Asynchronous by design: ``walk`` and ``turn`` return at once and their progress is polled with
``motion_done``, so a behaviour-tree tick never blocks. A simulated NAO, a real NAO and, one day,
a wheeled robot each implement this class in one module; behaviours cannot tell them apart.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field

from bt_nao.geometry import Pose2D

# The source's two-robot arrangement: the second robot stands back to back with the first, this
# far behind it (m, base centre to base centre), heading rotated by 180 degrees. One home for the
# simulator's start poses (dart_sim.rooms) and for the frame leaf that assumes the arrangement
# when no start pose is configured (bt_nao.behaviours.frame).
BACK_TO_BACK_GAP = 0.30


@dataclass(frozen=True)
class SonarSpec:
    """Geometry and limits of one sonar transducer, in the robot's base frame."""

    name: str
    x: float  # mount position ahead of the base centre (m)
    y: float  # mount position to the left of the base centre (m)
    z: float  # mount height above the floor (m)
    yaw: float  # axis direction, counter-clockwise from straight ahead (rad)
    cone: float = math.radians(60.0)  # full opening angle (rad)
    min_range: float = 0.15  # below this the sonar reports presence only, no distance (m)
    max_range: float = 3.0  # nothing is reported beyond this (m)


@dataclass(frozen=True)
class BodySpec:
    """What the map writers and behaviours need to know about a body's size and sensors."""

    kind: str  # "nao", ...
    width: float  # footprint across the walking direction (m): the swept width marked free
    length: float  # footprint along the walking direction (m)
    sonars: tuple[SonarSpec, ...] = ()
    max_speed: float = 0.1  # forward speed (m/s)
    max_turn_rate: float = 0.5  # (rad/s)


@dataclass(frozen=True)
class SonarReading:
    """One reading of every sonar: per transducer, echo distances (nearest first, metres).

    ``presence`` is true for a transducer that senses something closer than its minimum range
    (it then reports no distance, as the NAO does). An empty echo list and no presence means
    nothing within range.
    """

    stamp: float
    echoes: dict[str, tuple[float, ...]] = field(default_factory=dict)
    presence: dict[str, bool] = field(default_factory=dict)

    def nearest(self, name: str) -> float:
        """The nearest echo of transducer ``name`` (0.0 on presence, inf when nothing)."""
        if self.presence.get(name, False):
            return 0.0
        echoes = self.echoes.get(name, ())
        return echoes[0] if echoes else math.inf


class Body(ABC):
    """A robot body: commands return at once; progress is polled."""

    name: str
    spec: BodySpec

    @abstractmethod
    def walk(self, distance: float) -> None:
        """Start walking straight ``distance`` metres (negative: backwards). Returns at once."""

    @abstractmethod
    def turn(self, angle: float) -> None:
        """Start turning in place by ``angle`` radians (counter-clockwise positive)."""

    @abstractmethod
    def stop(self) -> None:
        """Stop any motion now (used when a behaviour is halted)."""

    @abstractmethod
    def motion_done(self) -> bool:
        """True when the last command finished, was stopped or was cut short by a bump."""

    @abstractmethod
    def odometry(self) -> Pose2D:
        """The body's own estimate of its pose relative to where it started (odometry frame)."""

    @abstractmethod
    def sonar(self) -> SonarReading:
        """The latest sonar reading (updated at the sensor's own rate)."""

    @abstractmethod
    def bumped(self) -> bool:
        """True when a contact stopped the last motion (cleared by the next command)."""

    @abstractmethod
    def now(self) -> float:
        """The body's clock in seconds (simulated time for a simulated body)."""

    # --- optional sensors: None where the body has none ---------------------------------------
    def yaw_rate(self) -> float | None:
        """The latest z gyro rate in rad/s, counter-clockwise positive (on a NAO the key
        ``Device/SubDeviceList/InertialSensor/GyroscopeZ/Sensor/Value``); it carries the gyro's
        bias and noise. None: this body has no gyro (the default)."""
        return None

    def yaw_angle(self) -> float | None:
        """The inertial unit's integrated heading in rad, wrapped to [-pi, pi), counter-clockwise
        positive, from wherever the unit started (on a NAO the key
        ``Device/SubDeviceList/InertialSensor/AngleZ/Sensor/Value``). It drifts with the gyro
        bias, so only differences between two readings mean anything: use
        ``wrap_angle(later - earlier)`` as the turn in between. None: this body has no gyro
        (the default)."""
        return None

    def battery(self) -> float | None:
        """The battery's charge, 0 to 1 (on a NAO ``ALBattery.getBatteryCharge() / 100``). None:
        unknown, e.g. a simulated body (the default)."""
        return None
