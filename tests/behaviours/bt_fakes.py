"""A small 2-D kinematic stand-in for the simulated NAO, for unit tests of pure behaviour logic.

Rooms are rectangles with axis-aligned boxes; the body is a disc of radius 0.14 m (inside its
0.30 m square footprint) that moves at the BodySpec speeds and stops on contact; the sonar casts
a few rays per transducer against the walls and boxes. The subtree tests against the real DART
SimBody live in test_subtrees_sim.py; this fake only keeps the logic tests fast and independent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bt_nao.bodies.base import Body, BodySpec, SonarReading, SonarSpec
from bt_nao.geometry import Pose2D, wrap_angle

SPEC = BodySpec(
    kind="fake",
    width=0.30,
    length=0.30,
    sonars=(
        SonarSpec("left", 0.05, 0.05, 0.3, math.radians(25)),
        SonarSpec("right", 0.05, -0.05, 0.3, math.radians(-25)),
    ),
)
RADIUS = 0.14


@dataclass
class FakeWorld:
    """A rectangle ``[0, w] x [0, h]`` with boxes ``(x0, y0, x1, y1)``; ``time`` in seconds."""

    w: float
    h: float
    boxes: list[tuple[float, float, float, float]] = field(default_factory=list)
    time: float = 0.0
    bodies: list[FakeBody] = field(default_factory=list)

    def add(self, name: str, pose: Pose2D) -> FakeBody:
        body = FakeBody(name, self, pose)
        self.bodies.append(body)
        return body

    def segments(self) -> list[tuple[float, float, float, float]]:
        out = [(0, 0, self.w, 0), (self.w, 0, self.w, self.h), (self.w, self.h, 0, self.h), (0, self.h, 0, 0)]
        for x0, y0, x1, y1 in self.boxes:
            out += [(x0, y0, x1, y0), (x1, y0, x1, y1), (x1, y1, x0, y1), (x0, y1, x0, y0)]
        return out

    def clearance(self, x: float, y: float, me: FakeBody | None = None) -> float:
        """Distance from (x, y) to the nearest wall, box or other body's disc."""
        best = min(x, y, self.w - x, self.h - y)
        for x0, y0, x1, y1 in self.boxes:
            dx, dy = max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1)
            best = min(best, math.hypot(dx, dy))
        for other in self.bodies:
            if other is not me:
                best = min(best, math.hypot(other.pose.x - x, other.pose.y - y) - RADIUS)
        return best

    def step(self, dt: float = 0.1) -> None:
        self.time += dt
        for body in self.bodies:
            body.advance(dt)


def _ray(ox: float, oy: float, angle: float, seg: tuple[float, float, float, float]) -> float:
    dx, dy = math.cos(angle), math.sin(angle)
    x0, y0, x1, y1 = seg
    ex, ey = x1 - x0, y1 - y0
    denom = dx * ey - dy * ex
    if abs(denom) < 1e-12:
        return math.inf
    t = ((x0 - ox) * ey - (y0 - oy) * ex) / denom
    u = ((x0 - ox) * dy - (y0 - oy) * dx) / denom
    return t if t > 0 and 0 <= u <= 1 else math.inf


class FakeBody(Body):
    """Kinematic body of a FakeWorld (see the module docstring)."""

    def __init__(self, name: str, world: FakeWorld, pose: Pose2D) -> None:
        self.name, self.world, self.spec = name, world, SPEC
        self.start = pose
        self.pose = pose
        self.remaining_walk = 0.0
        self.remaining_turn = 0.0
        self._bumped = False
        self.commands: list[str] = []

    def walk(self, distance: float) -> None:
        self.commands.append(f"walk {distance:.2f}")
        self.remaining_walk, self.remaining_turn, self._bumped = distance, 0.0, False

    def turn(self, angle: float) -> None:
        self.commands.append(f"turn {angle:.2f}")
        self.remaining_turn, self.remaining_walk, self._bumped = angle, 0.0, False

    def stop(self) -> None:
        self.remaining_walk = self.remaining_turn = 0.0

    def motion_done(self) -> bool:
        return self.remaining_walk == 0.0 and self.remaining_turn == 0.0

    def bumped(self) -> bool:
        return self._bumped

    def now(self) -> float:
        return self.world.time

    def odometry(self) -> Pose2D:
        return self.start.inverse() * self.pose

    def advance(self, dt: float) -> None:
        if self.remaining_turn:
            step = math.copysign(min(abs(self.remaining_turn), self.spec.max_turn_rate * dt), self.remaining_turn)
            self.pose = Pose2D(self.pose.x, self.pose.y, wrap_angle(self.pose.theta + step))
            self.remaining_turn -= step
            if abs(self.remaining_turn) < 1e-9:
                self.remaining_turn = 0.0
        elif self.remaining_walk:
            step = math.copysign(min(abs(self.remaining_walk), self.spec.max_speed * dt), self.remaining_walk)
            nxt = self.pose.ahead(step)
            if self.world.clearance(nxt.x, nxt.y, self) < RADIUS:
                self._bumped = True
                self.remaining_walk = 0.0
                return
            self.pose = nxt
            self.remaining_walk -= step
            if abs(self.remaining_walk) < 1e-9:
                self.remaining_walk = 0.0

    def sonar(self) -> SonarReading:
        segs = self.world.segments()
        for other in self.world.bodies:
            if other is not self:  # other robots as a small square
                x, y, r = other.pose.x, other.pose.y, RADIUS
                segs += [(x - r, y - r, x + r, y - r), (x + r, y - r, x + r, y + r),
                         (x + r, y + r, x - r, y + r), (x - r, y + r, x - r, y - r)]
        echoes, presence = {}, {}
        for s in self.spec.sonars:
            ox, oy = self.pose.transform_point(s.x, s.y)
            best = math.inf
            for k in range(13):
                angle = self.pose.theta + s.yaw + s.cone * (k / 12 - 0.5)
                best = min(best, min(_ray(ox, oy, angle, seg) for seg in segs))
            presence[s.name] = best < s.min_range
            echoes[s.name] = (round(best, 2),) if s.min_range <= best <= s.max_range else ()
        stamp = math.floor(self.world.time * 10 + 1e-9) / 10
        return SonarReading(stamp=stamp, echoes=echoes, presence=presence)
