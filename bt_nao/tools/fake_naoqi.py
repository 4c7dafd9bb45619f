"""The NAOqi services of one simulated NAO, as libqi serves them: ALMotion, ALMemory, ALSonar
and ALRobotPosture over a ``SimBody``, for ``bt-nao naoqi-sim``.

Only what the NAOqi body uses, with NAOqi's semantics where they matter to it:

- ``ALMotion.moveTo(x, y, theta)`` (robot frame) returns when the motion has ended, as NAOqi's
  does: the call's future completes when the simulated body is idle again (arrived, stopped by
  ``stopMove`` or a newer ``moveTo``, or halted by a contact). Only straight walks (``y = theta
  = 0``) and turns in place (``x = y = 0``) exist here; anything else is an error, as is moving
  while resting (``wakeUp`` first). ``getRobotPosition(True)`` is the body's odometry.
- ``ALMemory``: the sonar keys (refreshed only while ``ALSonar`` has a subscriber), the z gyro
  and integrated heading, the foot bumpers (all four pressed while the body is halted by a
  contact), ``robotHasFallen``; ``insertData`` sets any key (a test raises a fall with it:
  there is no fall manager here, the motion goes on until a client stops it).
  ``ALRobotPosture.goToPosture`` stands the robot up again (it clears ``robotHasFallen``).

Every method takes the world's lock: libqi calls them on its own threads while the simulation
loop steps the world.
"""

from __future__ import annotations

import math
import threading

from bt_nao.bodies.naoqi_keys import ANGLE_Z, BATTERY, BUMPERS, FALLEN, GYRO_Z, encode_sonar
from dart_sim.body import SimBody


class FakeNao:
    """One NAO's service objects (``services()``) over ``body``; ``settle()`` completes the
    moveTo futures of ended motions (the simulation loop calls it after each step)."""

    def __init__(self, body: SimBody, lock: threading.RLock) -> None:
        import qi

        self._qi = qi
        self.body, self.lock = body, lock
        self.awake = False
        self.posture = "Crouch"
        self.sonar_subscribers: set[str] = set()
        self.memory: dict[str, object] = {FALLEN: 0.0, BATTERY: 1.0}  # a charged robot; a test may lower it
        self._sonar = encode_sonar(body.sonar(), body.spec.sonars)  # frozen while nobody subscribes
        self._promise = None
        self.calls: list[str] = []  # every ALMotion call, in order (for tests and logs)

    def services(self) -> dict[str, object]:
        return {"ALMotion": _Motion(self), "ALMemory": _Memory(self), "ALSonar": _Sonar(self),
                "ALRobotPosture": _Posture(self)}

    def settle(self) -> None:
        """Complete the pending moveTo once the body is idle (under the lock)."""
        if self._promise is not None and self.body.motion_done():
            self._finish()

    def _finish(self) -> None:
        promise, self._promise = self._promise, None
        if promise is not None:
            promise.setValue(None)

    def values(self, keys: list[str]) -> list[object]:
        """The current values of ``keys`` (RuntimeError naming an unknown key, as ALMemory)."""
        if self.sonar_subscribers:
            self._sonar = encode_sonar(self.body.sonar(), self.body.spec.sonars)
        return [self._value(str(k)) for k in keys]

    def _value(self, key: str) -> object:
        if key in self.memory:
            return self.memory[key]
        if key in self._sonar:
            return self._sonar[key]
        if key == GYRO_Z:
            return _finite(self.body.yaw_rate())
        if key == ANGLE_Z:
            return _finite(self.body.yaw_angle())
        if key in BUMPERS:
            return 1.0 if self.body.bumped() else 0.0
        raise RuntimeError(f"ALMemory: key {key!r} not found")

    def move_to(self, x: float, y: float, theta: float):
        self.calls.append(f"moveTo {x:g} {y:g} {theta:g}")
        if not self.awake:
            raise RuntimeError("ALMotion.moveTo: the robot is resting (stiffness off): call wakeUp first")
        if y != 0.0 or (x != 0.0 and theta != 0.0):
            raise RuntimeError("ALMotion.moveTo (naoqi-sim): only straight walks (y = theta = 0) "
                               f"or turns in place (x = y = 0), got ({x}, {y}, {theta})")
        self._finish()  # a newer moveTo ends the previous one, as on NAOqi
        promise = self._qi.Promise()
        if x != 0.0:
            self.body.walk(x)
        else:
            self.body.turn(theta)
        self._promise = promise
        self.settle()
        return promise.future()

    def stop_move(self) -> None:
        self.calls.append("stopMove")
        self.body.stop()
        self._finish()


def _finite(value: float | None) -> float:
    return float(value) if value is not None and math.isfinite(value) else 0.0


class _Service:
    def __init__(self, nao: FakeNao) -> None:
        self._nao = nao


class _Motion(_Service):
    def wakeUp(self) -> None:  # noqa: N802  (NAOqi's names)
        with self._nao.lock:
            self._nao.calls.append("wakeUp")
            self._nao.awake = True

    def rest(self) -> None:
        with self._nao.lock:
            self._nao.calls.append("rest")
            self._nao.stop_move()
            self._nao.awake = False
            self._nao.posture = "Crouch"

    def robotIsWakeUp(self) -> bool:  # noqa: N802
        with self._nao.lock:
            return self._nao.awake

    def moveInit(self) -> None:  # noqa: N802
        with self._nao.lock:
            self._nao.calls.append("moveInit")
            if not self._nao.awake:
                raise RuntimeError("ALMotion.moveInit: the robot is resting: call wakeUp first")

    def moveTo(self, x: float, y: float, theta: float):  # noqa: N802
        with self._nao.lock:
            return self._nao.move_to(float(x), float(y), float(theta))

    def stopMove(self) -> None:  # noqa: N802
        with self._nao.lock:
            self._nao.stop_move()

    def moveIsActive(self) -> bool:  # noqa: N802
        with self._nao.lock:
            return not self._nao.body.motion_done()

    def getRobotPosition(self, use_sensors: bool) -> list[float]:  # noqa: N802
        with self._nao.lock:
            odom = self._nao.body.odometry()
            return [float(odom.x), float(odom.y), float(odom.theta)]


class _Memory(_Service):
    def getData(self, key: str) -> object:  # noqa: N802
        with self._nao.lock:
            return self._nao.values([key])[0]

    def getListData(self, keys: list[str]) -> list[object]:  # noqa: N802
        with self._nao.lock:
            return self._nao.values(list(keys))

    def insertData(self, key: str, value: object) -> None:  # noqa: N802
        with self._nao.lock:
            self._nao.memory[str(key)] = value

    def getDataList(self, name_filter: str) -> list[str]:  # noqa: N802
        with self._nao.lock:
            return [k for k in self._nao.memory if str(name_filter) in k]


class _Sonar(_Service):
    def subscribe(self, name: str) -> None:
        with self._nao.lock:
            self._nao.sonar_subscribers.add(str(name))

    def unsubscribe(self, name: str) -> None:
        with self._nao.lock:
            self._nao.sonar_subscribers.discard(str(name))

    def getSubscribersInfo(self) -> list[str]:  # noqa: N802
        with self._nao.lock:
            return sorted(self._nao.sonar_subscribers)


class _Posture(_Service):
    def goToPosture(self, name: str, speed: float) -> bool:  # noqa: N802
        with self._nao.lock:
            if not self._nao.awake:
                return False  # NAOqi: no posture without stiffness
            self._nao.posture = str(name)
            self._nao.memory[FALLEN] = 0.0
            return True

    def getPosture(self) -> str:  # noqa: N802
        with self._nao.lock:
            return self._nao.posture

    def getPostureFamily(self) -> str:  # noqa: N802
        with self._nao.lock:
            fallen = float(self._nao.memory.get(FALLEN, 0.0) or 0.0) > 0.5
            return "LyingBelly" if fallen else ("Standing" if self._nao.posture.startswith("Stand") else "Crouching")
