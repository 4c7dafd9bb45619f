"""A control agent's state as Foxglove messages: the channels shared by the bridge and the export.

``FoxglovePublisher.publish(source, now)`` logs to a ``foxglove.Context`` whatever changed; the
context's sink is the WebSocket server (``foxglove_bridge``) or an MCAP file (``mcap_export``),
so a live run and an exported log show the same topics:

| topic | schema | what |
|---|---|---|
| ``/map`` | ``foxglove.Grid`` | the global map over its bounds, 1 cm cells, frame ``map``; fields ``red, green, blue, alpha`` (the source's colours) and ``state`` (0 X, 1 XO, 2 XH, 3 H, 4 O); at most every ``map_period`` s, when it changed |
| ``/tf`` | ``foxglove.FrameTransforms`` | ``map`` -> ``<robot>`` for every robot with a map pose |
| ``/robots/<robot>/path`` | ``foxglove.PosesInFrame`` | the robot's path so far, frame ``map`` |
| ``/robots/<robot>/tree`` | JSON (``bt_nao.TreeStatus``) | lifecycle state, tick, running nodes and every node's status |
| ``/chat`` | ``foxglove.Log`` | every chat line (``name`` = sender, message ``"to <recipient>: <text>"``) |
"""

from __future__ import annotations

import math

import foxglove
import numpy as np
from foxglove.channels import FrameTransformsChannel, GridChannel, LogChannel, PosesInFrameChannel
from foxglove.messages import (
    FrameTransform,
    FrameTransforms,
    Grid,
    Log,
    LogLevel,
    PackedElementField,
    PackedElementFieldNumericType,
    Pose,
    PosesInFrame,
    Quaternion,
    Timestamp,
    Vector2,
    Vector3,
)

from bt_nao.map.cells import COLOUR_LUT, RESOLUTION
from bt_nao.map.grid import TiledMap
from bt_nao.tools.tree_merge import TreeMerge
from bt_nao.tools.web.source import ControlSource

MAP_FRAME = "map"
PATH_STEP = 0.02  # metres between path points
TREE_SCHEMA = {
    "type": "object",
    "title": "bt_nao.TreeStatus",
    "properties": {
        "robot": {"type": "string"}, "state": {"type": "string"}, "tick": {"type": "integer"},
        "running": {"type": "array", "items": {"type": "string"}},
        "nodes": {"type": "array", "items": {"type": "object", "properties": {
            "id": {"type": "integer"}, "parent": {"type": "integer"}, "name": {"type": "string"},
            "type": {"type": "string"}, "status": {"type": "string"}, "feedback": {"type": "string"}}}},
    },
}
_U8 = PackedElementFieldNumericType.Uint8
GRID_FIELDS = [PackedElementField(name=n, offset=k, type=_U8) for k, n in enumerate(("red", "green", "blue", "alpha", "state"))]
CELL_STRIDE = len(GRID_FIELDS)


def grid_bytes(grid: TiledMap) -> tuple[bytes, int, int, int, int]:
    """``(data, columns, rows, i0, j0)``: the map over its bounds as ``/map``'s cells, row 0 at
    the lowest y (the Grid's origin corner), each cell ``red, green, blue, alpha, state``."""
    cells, i0, j0 = grid.to_array()
    if cells.size == 0:
        cells = np.zeros((1, 1), dtype=np.uint8)
    rows = cells.T  # [iy, ix]: row j, column i
    out = np.empty(rows.shape + (CELL_STRIDE,), dtype=np.uint8)
    out[..., :3] = COLOUR_LUT[rows]
    out[..., 3] = 255
    out[..., 4] = rows
    return out.tobytes(), rows.shape[1], rows.shape[0], i0, j0


def _stamp(t: float) -> Timestamp:
    return Timestamp.from_epoch_secs(max(0.0, t))


def _pose(x: float, y: float, theta: float) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=0.0),
                orientation=Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2)))


class FoxglovePublisher:
    """Logs a ``ControlSource`` to the channels above on ``context`` (see the module docstring).
    ``now`` is the time that paces the map (wall seconds live, log seconds in an export);
    ``log_time`` (ns) is handed to the sink when given (an export's message times)."""

    def __init__(self, context: foxglove.Context, map_period: float = 1.0, pose_period: float = 0.1) -> None:
        self.context = context
        self.map_period = map_period
        self.pose_period = pose_period
        self.map_channel = GridChannel("/map", context=context)
        self.tf_channel = FrameTransformsChannel("/tf", context=context)
        self.chat_channel = LogChannel("/chat", context=context)
        self._paths: dict[str, tuple[PosesInFrameChannel, list[tuple[float, float, float]]]] = {}
        self._trees: dict[str, tuple[foxglove.Channel, TreeMerge]] = {}
        self._tree_sent: dict[str, int] = {}  # robot -> TreeMerge.changes last published
        self._tree_seen: dict[str, object] = {}  # robot -> the whole tree last folded
        self._map_version = -1
        self._next_map = -math.inf
        self._next_pose = -math.inf
        self._chat_count = 0
        self.published = {"map": 0, "tf": 0, "path": 0, "tree": 0, "chat": 0}

    def restart(self) -> None:
        """Forget what was published: the next ``publish`` sends everything (a new agent)."""
        self._map_version, self._next_map, self._next_pose, self._chat_count = -1, -math.inf, -math.inf, 0
        for _channel, path in self._paths.values():
            path.clear()
        for name in self._trees:
            self._trees[name] = (self._trees[name][0], TreeMerge())
        self._tree_sent.clear()
        self._tree_seen.clear()

    def resend_latest(self) -> None:
        """Send the whole map and every tree again at the next ``publish`` (a client subscribed
        and must not wait for the next change, which may never come once a run is over)."""
        self._map_version, self._next_map = -1, -math.inf
        self._tree_sent.clear()

    def publish(self, source: ControlSource, now: float, stamp: float | None = None, log_time: int | None = None,
                force: bool = False) -> None:
        """Log what changed since the last call. ``stamp`` is the messages' timestamp in seconds
        (default: the source's clock)."""
        stamp = source.now() if stamp is None else stamp
        grid = source.map
        if grid.version != self._map_version and (force or now >= self._next_map):
            self._map_version, self._next_map = grid.version, now + self.map_period
            self._publish_map(grid, stamp, log_time)
        robots = source.robots()
        if force or now >= self._next_pose:
            self._next_pose = now + self.pose_period
            self._publish_poses(robots, stamp, log_time)
        states = {r.name: r.state for r in robots}
        for robot in robots:
            if robot.tree is not None and robot.tree is not self._tree_seen.get(robot.name):
                self._tree_seen[robot.name] = robot.tree
                self._fold_tree(robot.tree)
        for name, (channel, tree) in self._trees.items():
            if tree.changes != self._tree_sent.get(name):
                self._tree_sent[name] = tree.changes
                channel.log({"robot": name, "state": states.get(name, ""), "tick": tree.tick_count,
                             "running": tree.running(), "nodes": tree.as_list()}, log_time=log_time)
                self.published["tree"] += 1
        chat = source.chat_log()
        for sender, recipient, text in chat[self._chat_count:]:
            self.chat_channel.log(Log(timestamp=_stamp(stamp), level=LogLevel.Info, name=sender,
                                      message=f"to {recipient}: {text}"), log_time=log_time)
            self.published["chat"] += 1
        self._chat_count = len(chat)

    def _publish_map(self, grid: TiledMap, stamp: float, log_time: int | None) -> None:
        data, columns, _rows, i0, j0 = grid_bytes(grid)
        self.map_channel.log(Grid(
            timestamp=_stamp(stamp), frame_id=MAP_FRAME, pose=_pose(i0 * RESOLUTION, j0 * RESOLUTION, 0.0),
            column_count=columns, cell_size=Vector2(x=RESOLUTION, y=RESOLUTION),
            row_stride=columns * CELL_STRIDE, cell_stride=CELL_STRIDE, fields=GRID_FIELDS, data=data),
            log_time=log_time)
        self.published["map"] += 1

    def _publish_poses(self, robots, stamp: float, log_time: int | None) -> None:
        transforms = []
        for robot in robots:
            if robot.pose is None:
                continue
            x, y, theta = robot.pose
            transforms.append(FrameTransform(
                timestamp=_stamp(stamp), parent_frame_id=MAP_FRAME, child_frame_id=robot.name,
                translation=Vector3(x=x, y=y, z=0.0),
                rotation=Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))))
            if robot.name not in self._paths:
                self._paths[robot.name] = (PosesInFrameChannel(f"/robots/{robot.name}/path", context=self.context), [])
            channel, path = self._paths[robot.name]
            if not path or math.dist(path[-1][:2], (x, y)) >= PATH_STEP:
                path.append((x, y, theta))
                channel.log(PosesInFrame(timestamp=_stamp(stamp), frame_id=MAP_FRAME,
                                         poses=[_pose(*p) for p in path]), log_time=log_time)
                self.published["path"] += 1
        if transforms:
            self.tf_channel.log(FrameTransforms(transforms=transforms), log_time=log_time)
            self.published["tf"] += 1

    def _fold_tree(self, msg) -> None:
        if msg.sender not in self._trees:
            channel = foxglove.Channel(f"/robots/{msg.sender}/tree", schema=TREE_SCHEMA, context=self.context)
            self._trees[msg.sender] = (channel, TreeMerge())
        self._trees[msg.sender][1].fold(msg)
