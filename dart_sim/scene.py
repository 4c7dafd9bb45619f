"""The room's solid pieces (walls and boxes) as one static DART skeleton, and the collision groups
the robots query.

DART's own detector raycasts exactly but tests every object in a group, and FCL (used for contact
checks, DART's detector being a little slower) does too; image rooms have hundreds of wall
rectangles. So each robot queries a *local* group holding only the pieces within reach of where
it stands, rebuilt when it has moved ``REFRESH`` metres: the groups stay small and exact. Rooms
with few pieces use one shared group and never rebuild.
"""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np

from dart_sim.rooms import Box, Room

SMALL_SCENE = 40  # up to this many pieces, one shared group serves everybody
REFRESH = 0.5  # a local group is rebuilt when its robot moved this far from the group's centre (m)


def make_detector(kind: str) -> dart.collision.CollisionDetector:
    """A fresh collision detector: ``dart`` (DART's own), ``fcl`` or ``bullet``."""
    if kind == "dart":
        return dart.collision.DARTCollisionDetector()
    if kind == "fcl":
        return dart.collision.FCLCollisionDetector()
    if kind == "bullet":
        return dart.collision.BulletCollisionDetector()
    raise ValueError(f"unknown collision detector {kind!r}")


class StaticScene:
    """Walls and boxes of a room as DART shape nodes, with per-piece bounding boxes for culling."""

    def __init__(self, room: Room):
        self.room = room
        self.pieces: list[Box] = room.obstacles()
        self.skeleton = dart.dynamics.Skeleton("room")
        _, self.body = self.skeleton.createWeldJointAndBodyNodePair(None)
        self.nodes = []
        lo, hi = [], []
        for box in self.pieces:
            shape = dart.dynamics.BoxShape(np.array([box.size[0], box.size[1], box.height]))
            node = self.body.createShapeNode(shape)
            node.createCollisionAspect()
            t = dart.math.Isometry3()
            t.set_identity()
            t.set_rotation(dart.math.eulerXYZToMatrix(np.array([0.0, 0.0, box.yaw])))
            t.set_translation(np.array([box.center[0], box.center[1], box.height / 2.0]))
            node.setRelativeTransform(t)
            self.nodes.append(node)
            c = box.corners()
            lo.append(c.min(axis=0))
            hi.append(c.max(axis=0))
        self.lo = np.array(lo).reshape(-1, 2)
        self.hi = np.array(hi).reshape(-1, 2)
        # the pieces' frames and half sizes, for signed_distance (called at every turn near a wall)
        self._cos = np.array([math.cos(b.yaw) for b in self.pieces])
        self._sin = np.array([math.sin(b.yaw) for b in self.pieces])
        self._centre = np.array([b.center for b in self.pieces]).reshape(-1, 2)
        self._half = np.array([b.size for b in self.pieces]).reshape(-1, 2) / 2.0
        # for clear_of: one product gives every piece's local u then v of a point [x, y, 1]
        c, s, cx, cy = self._cos, self._sin, self._centre[:, 0], self._centre[:, 1]
        self._frames = np.vstack([np.column_stack([c, s, -(c * cx + s * cy)]),
                                  np.column_stack([-s, c, s * cx - c * cy])]).reshape(-1, 3)
        self._half_uv = np.concatenate([self._half[:, 0], self._half[:, 1]])

    def signed_distance(self, x: float, y: float) -> float:
        """The 2-D distance from (x, y) to the nearest piece (negative inside one)."""
        if not self.pieces:
            return math.inf
        c, s, centre, half = self._cos, self._sin, self._centre, self._half
        dx, dy = x - centre[:, 0], y - centre[:, 1]
        qx = np.abs(c * dx + s * dy) - half[:, 0]
        qy = np.abs(-s * dx + c * dy) - half[:, 1]
        outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        inside = np.minimum(np.maximum(qx, qy), 0.0)
        return float((outside + inside).min())

    def clear_of(self, x: float, y: float, need: float) -> bool:
        """True when every piece lies at least ``need`` (> 0) from (x, y) in 2-D, to float
        rounding (callers keep a margin): ``signed_distance(x, y) >= need`` in fewer numpy calls
        (called at most motions near a wall)."""
        if not self.pieces:
            return True
        q = np.abs(self._frames @ (x, y, 1.0))
        q -= self._half_uv
        np.maximum(q, 0.0, out=q)  # per axis, how far outside the piece's slab
        q *= q
        n = len(self.pieces)
        return float((q[:n] + q[n:]).min()) >= need * need

    def near(self, x: float, y: float, radius: float) -> list[int]:
        """Indices of the pieces whose bounding box comes within ``radius`` of (x, y)."""
        dx = np.maximum(np.maximum(self.lo[:, 0] - x, x - self.hi[:, 0]), 0.0)
        dy = np.maximum(np.maximum(self.lo[:, 1] - y, y - self.hi[:, 1]), 0.0)
        return np.flatnonzero(dx * dx + dy * dy <= radius * radius).tolist()


class LocalGroup:
    """A collision group of the static pieces within ``reach`` + REFRESH of a moving centre."""

    def __init__(self, scene: StaticScene, detector: dart.collision.CollisionDetector, reach: float):
        self.scene = scene
        self.reach = reach
        self.group = detector.createCollisionGroup()
        self.group.setAutomaticUpdate(False)  # the pieces never move
        self.centre: tuple[float, float] | None = None
        self.rebuilds = 0
        self.static_all = len(scene.pieces) <= SMALL_SCENE
        if self.static_all:
            for node in scene.nodes:
                self.group.addShapeFrame(node)
            self.group.update()

    def at(self, x: float, y: float):
        """The group, covering everything within ``reach`` of (x, y)."""
        if self.static_all:
            return self.group
        if self.centre is None or math.hypot(x - self.centre[0], y - self.centre[1]) > REFRESH:
            self.group.removeAllShapeFrames()
            for i in self.scene.near(x, y, self.reach + REFRESH):
                self.group.addShapeFrame(self.scene.nodes[i])
            self.group.update()
            self.centre = (x, y)
            self.rebuilds += 1
        return self.group


class LocalIndex:
    """Like ``LocalGroup`` for the vectorised raycaster: the indices of the nearby pieces, within
    ``reach`` + ``refresh`` of a centre moved when the robot is ``refresh`` from it (an index is
    cheap to rebuild, and every piece it holds lengthens every slab test: a smaller ``refresh``
    than a DART group's pays)."""

    def __init__(self, scene: StaticScene, reach: float, refresh: float = REFRESH):
        self.scene = scene
        self.reach = reach
        self.refresh = refresh
        self.centre: tuple[float, float] | None = None
        self.indices = np.arange(len(scene.pieces))
        self.static_all = len(scene.pieces) <= SMALL_SCENE

    def at(self, x: float, y: float) -> np.ndarray:
        """Indices of every piece within ``reach`` of (x, y) (and possibly a few more)."""
        if not self.static_all and (self.centre is None
                                    or math.hypot(x - self.centre[0], y - self.centre[1]) > self.refresh):
            self.indices = np.array(self.scene.near(x, y, self.reach + self.refresh), dtype=int)
            self.centre = (x, y)
        return self.indices
