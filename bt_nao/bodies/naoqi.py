"""NaoqiBody: a real NAO (or the fake of ``bt-nao naoqi-sim``) behind the Body interface.

Every libqi call a tick makes is asynchronous (``_async=True``) and only polled: ``refresh()``,
which the agent's loop calls once before each tick, collects what came back and sends what is
due, and never waits.

- Motion: ``walk(d)`` is ``ALMotion.moveTo(d, 0, 0)``, ``turn(a)`` is ``moveTo(0, 0, a)``, both
  in the robot frame; ``stop()`` is ``stopMove``. A command is done once its moveTo future has
  finished *and* a sensor read sent after that has come back, so that odometry and bumpers are
  those of the motion's end when a behaviour sees it done.
- Sensors: one ``ALMemory.getListData`` of every key the body uses (``naoqi_keys``: both
  sonars' ten echoes, the z gyro and integrated heading, the four foot bumpers, the fall flag)
  and one ``ALMotion.getRobotPosition(True)`` (the odometry) are in flight at a time. A new
  sonar reading is stamped at most every ``SONAR_PERIOD`` of the body's clock (the NAO's sonar
  refreshes at 10 Hz).
- Bumpers: a foot bumper pressed while a walk runs stops it (``stopMove``); pressed during or
  at the end of any command it sets ``bumped()`` until the next command. A turn in place is not
  stopped by a bumper (toes touching a wall while turning away from it are no reason to stop).
- Falls: when ``robotHasFallen`` rises the motion is stopped at once and walk/turn are refused
  (logged, done at once) until the flag drops again (the robot was stood up).
- Link: when the link drops, a running command is held (not done) while ``NaoqiSession``
  reconnects; on reconnection the robot is stopped first (``stopMove``), the sonar
  re-subscribed, and the held command ends as done after the next read.

Start (``start()``, blocking, before the first tick): ``ALMotion.wakeUp`` (stiffness on),
``ALRobotPosture.goToPosture("StandInit")``, ``ALMotion.moveInit``, ``ALSonar.subscribe``.
``close()``: ``stopMove``, ``ALMotion.rest``, unsubscribe the sonar.

The clock is the caller's (``now()``): wall time on a real robot, wall time times the
rehearsal's speed factor against ``naoqi-sim --speed``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable

from bt_nao.bodies.base import Body, BodySpec, SonarReading
from bt_nao.bodies.nao_spec import nao_spec
from bt_nao.bodies.naoqi_keys import ANGLE_Z, BATTERY, BUMPERS, FALLEN, GYRO_Z, decode_sonar, sensor_keys
from bt_nao.bodies.naoqi_session import NaoqiError, NaoqiSession, qi_error_text
from bt_nao.comms.link import RateLimitedLog
from bt_nao.geometry import Pose2D

log = logging.getLogger(__name__)

SONAR_PERIOD = 0.1  # s of the body's clock between two sonar readings
SUBSCRIBER = "bt_nao"  # our name in ALSonar's subscriber list
STAND_POSTURE, POSTURE_SPEED = "StandInit", 0.5
IDLE, MOVING, SETTLING, HELD = "idle", "moving", "settling", "held"


class NaoqiBody(Body):
    """See the module docstring."""

    def __init__(self, name: str, session: NaoqiSession, spec: BodySpec | None = None,
                 clock: Callable[[], float] = time.time) -> None:
        self.name = name
        self.spec = spec or nao_spec()
        self.session = session
        self._clock = clock
        self._keys = sensor_keys(self.spec.sonars)
        self._values: dict[str, float] = {}
        self._odom = Pose2D()
        self._reading = SonarReading(stamp=-math.inf, echoes={s.name: () for s in self.spec.sonars},
                                     presence={s.name: False for s in self.spec.sonars})
        self._read = None  # (getListData future, getRobotPosition future, sequence number)
        self._issued = self._applied = 0  # sensor reads sent / the latest applied
        self._state = IDLE
        self._move = None  # the running command's moveTo future
        self._settle = 0  # the read that must be applied before a settling command is done
        self._bumped = False
        self._walking = False  # the running command is a walk (a bumper stops it)
        self._fallen = False
        self._warn = RateLimitedLog(logger=log)

    # --- set-up and tear-down (blocking, outside the ticks) -----------------------------------
    def start(self) -> None:
        """Connect, stiffen, stand, init the walk, start the sonars, take a first reading."""
        services = self.session.open()
        motion, posture, memory = services["ALMotion"], services["ALRobotPosture"], services["ALMemory"]
        step = "ALMotion.wakeUp"
        try:
            motion.wakeUp()
            step = "ALRobotPosture.goToPosture"
            if not posture.goToPosture(STAND_POSTURE, POSTURE_SPEED):
                raise RuntimeError(f"the robot did not reach {STAND_POSTURE}")
            step = "ALMotion.moveInit"
            motion.moveInit()
            step = "ALSonar.subscribe"
            services["ALSonar"].subscribe(SUBSCRIBER)
            step = "ALMemory (the fall flag and a first read)"
            if FALLEN not in memory.getDataList(FALLEN):  # raised by ALMotion only after a first fall
                memory.insertData(FALLEN, 0.0)
            self._apply(memory.getListData(list(self._keys)), motion.getRobotPosition(True))
        except RuntimeError as exc:
            self.close()  # leave the robot at rest, not half started
            raise NaoqiError(f"NAOqi at {self.session.url}: {step} failed: {qi_error_text(exc)}") from None

    def close(self) -> None:
        """Stop, rest (stiffness off) and unsubscribe the sonars, each tried even if another
        fails; quiet (one warning) if the link is down."""
        services = self.session.services
        if services:
            for service, call, args in (("ALMotion", "stopMove", ()), ("ALMotion", "rest", ()),
                                        ("ALSonar", "unsubscribe", (SUBSCRIBER,))):
                try:
                    getattr(services[service], call)(*args)
                except RuntimeError as exc:
                    log.warning("%s: NAOqi at %s: %s.%s failed: %s", self.name, self.session.url, service, call,
                                qi_error_text(exc))
        self.session.close()

    # --- the Body interface -------------------------------------------------------------------
    def walk(self, distance: float) -> None:
        self._command(distance, 0.0, "distance")

    def turn(self, angle: float) -> None:
        self._command(0.0, angle, "angle")

    def stop(self) -> None:
        if self._motion() is not None:
            self._motion().stopMove(_async=True)
        self._state, self._move = IDLE, None

    def motion_done(self) -> bool:
        return self._state == IDLE

    def odometry(self) -> Pose2D:
        return self._odom

    def sonar(self) -> SonarReading:
        return self._reading

    def bumped(self) -> bool:
        return self._bumped

    def now(self) -> float:
        return self._clock()

    def yaw_rate(self) -> float | None:
        return self._values.get(GYRO_Z)

    def yaw_angle(self) -> float | None:
        return self._values.get(ANGLE_Z)

    @property
    def fallen(self) -> bool:
        return self._fallen

    @property
    def link_up(self) -> bool:
        return not self.session.lost()

    # --- the poll, once before each tick ------------------------------------------------------
    def refresh(self) -> None:
        """Collect finished calls, send the next sensor read; never blocks."""
        if self.session.lost():
            if self.session.services or self._read is not None:
                self._on_lost()
            services = self.session.poll_reconnect()
            if services is None:
                return
            self._on_reconnected(services)
        if self._state == MOVING and self._move is not None and self._move.isFinished():
            if self._move.hasError() and not self.session.lost():
                self._warn.warning("moveTo", "%s: ALMotion.moveTo at %s failed: %s", self.name, self.session.url,
                                   qi_error_text(self._move.error()))
            self._settling()
        if self._read is not None and self._read[0].isFinished() and self._read[1].isFinished():
            values, position, seq = self._read
            self._read = None
            if values.hasError() or position.hasError():
                if self.session.lost():
                    return self._on_lost()
                self._warn.warning("read", "%s: NAOqi at %s: sensor read failed: %s", self.name, self.session.url,
                                   qi_error_text(values.error() if values.hasError() else position.error()))
            else:
                self._apply(values.value(), position.value())
                self._applied = seq
        if self._state == SETTLING and self._applied >= self._settle:
            self._state = IDLE
        if self._read is None and not self.session.lost():
            self._issued += 1
            self._read = (self._memory().getListData(list(self._keys), _async=True),
                          self._motion().getRobotPosition(True, _async=True), self._issued)

    # --- internals ----------------------------------------------------------------------------
    def _motion(self):
        return self.session.services.get("ALMotion")

    def _memory(self):
        return self.session.services.get("ALMemory")

    def _command(self, x: float, theta: float, what: str) -> None:
        amount = x if what == "distance" else theta
        if isinstance(amount, bool) or not isinstance(amount, int | float) or not math.isfinite(amount):
            raise ValueError(f"{self.name}: {what} must be a finite number, got {amount!r}")
        self._bumped = False
        if self._fallen:
            log.warning("%s: fallen: %s %s refused until the robot stands again", self.name, what, amount)
            self._state = IDLE
            return
        if self.session.lost():
            self._state = HELD  # ends, without moving, once the link is back and the robot stopped
            return
        if amount == 0.0:
            self._state = IDLE
            return
        self._move = self._motion().moveTo(float(x), 0.0, float(theta), _async=True)
        self._state, self._walking = MOVING, what == "distance"

    def _settling(self) -> None:
        """The command ended: done once a read sent from now on has come back."""
        self._state, self._move = SETTLING, None
        self._settle = self._issued + 1

    def _apply(self, values: list, position: list) -> None:
        self._values = dict(zip(self._keys, (float(v) if isinstance(v, int | float) else -1.0 for v in values),
                                strict=False))
        if len(position) >= 3 and all(math.isfinite(v) for v in position[:3]):
            self._odom = Pose2D(float(position[0]), float(position[1]), float(position[2]))
        now = self.now()
        if now - self._reading.stamp >= SONAR_PERIOD - 1e-9:
            self._reading = decode_sonar(self._values, self.spec.sonars, now)
        fallen = self._values.get(FALLEN, 0.0) > 0.5
        if fallen and not self._fallen:
            log.error("%s: the robot has fallen: motion stopped", self.name)
            self._halt()
        elif self._fallen and not fallen:
            log.warning("%s: the robot stands again", self.name)
        self._fallen = fallen
        if self._state in (MOVING, SETTLING) and any(self._values.get(k, 0.0) > 0.5 for k in BUMPERS):
            self._bumped = True
            if self._state == MOVING and self._walking:
                self._halt()

    def battery(self) -> float | None:
        """The charge ALMemory last reported (0 to 1), None before the first read or when the
        robot reports none."""
        charge = self._values.get(BATTERY)
        return charge if charge is not None and 0.0 <= charge <= 1.0 else None

    def _halt(self) -> None:
        """Stop the running command now; it ends as done after the next read."""
        if self._motion() is not None:
            self._motion().stopMove(_async=True)
        if self._state in (MOVING, HELD):
            self._settling()

    def _on_lost(self) -> None:
        log.error("%s: NAOqi link to %s lost: motion held, reconnecting", self.name, self.session.url)
        self.session.drop()
        self._read = None
        if self._state in (MOVING, SETTLING):
            self._state, self._move = HELD, None

    def _on_reconnected(self, services: dict) -> None:
        services["ALMotion"].stopMove(_async=True)  # first of all: the robot may still be walking
        services["ALSonar"].subscribe(SUBSCRIBER, _async=True)
        if self._state == HELD:
            self._settling()
