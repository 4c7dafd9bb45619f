"""The dashboard's state and the stream of changes pushed to every page.

``DashboardHub.pull(source)`` runs on the thread that ticks the control agent: it compares the
source with what was last pushed and appends one *delta* event holding only what changed (the
map tiles whose ``TiledMap.stamp`` moved, poses, path points, tree nodes, chat lines, curve
points). The hub keeps its own copy of everything pushed, so a page that connects (or
reconnects) gets the whole state at once from the server thread without touching the agent.
Each event carries ``t_bus`` (wall time at which the first map packet it reflects reached the
agent's bus) so the page can measure the bus-to-screen delay.

Tiles travel as base64 of zlib-compressed cell values (``tile_cells`` squared bytes, ``[ix, iy]``
C order, the same bytes as the sync's ``map_tile_t``); the page colours them with the palette
of ``bt_nao.map.cells.COLOURS`` sent in the full state: never whole images.
"""

from __future__ import annotations

import base64
import json
import math
import threading
import zlib
from collections import deque
from dataclasses import dataclass, field

from bt_nao.map.cells import COLOURS, RESOLUTION, Cell
from bt_nao.map.grid import TILE_OFFSET
from bt_nao.map.tiles import TileKey
from bt_nao.tools.tree_merge import TreeMerge
from bt_nao.tools.web.source import ControlSource, wall_clock

PATH_STEP = 0.02  # metres a robot moves before its path gets a new point
AREA_PERIOD = 1.0  # source seconds between explored-area samples when no coverage curve is given
BACKLOG = 512  # events kept for pages that fall behind; beyond that a page gets the full state


def encode_tile(cells) -> str:
    """A tile's cells as the page receives them: base64 of the zlib stream of the raw bytes."""
    return base64.b64encode(zlib.compress(cells.tobytes(), 6)).decode("ascii")


@dataclass
class _Robot:
    path: list[tuple[float, float]] = field(default_factory=list)
    shown: dict = field(default_factory=dict)  # what the pages were last told of it
    tree: TreeMerge = field(default_factory=TreeMerge)
    tree_seen: object | None = None  # the whole tree last folded (the control agent's object)


class DashboardHub:
    """Everything the pages show, and the deltas since (see the module docstring)."""

    def __init__(self, period: float = 0.03) -> None:
        self.period = period  # wall seconds between pulls (bounds the push rate)
        self._lock = threading.Condition()
        self._events: deque[dict] = deque(maxlen=BACKLOG)
        self.seq = 0
        self.epoch = 0  # bumped by reset(): every page must take the full state again
        self.closed = False
        self.bytes_pushed = 0
        self.extra: dict = {}  # extra full-state fields, e.g. the replay's playback state
        self._clear()

    def _clear(self) -> None:
        self.tile_cells = 120
        self._tiles: dict[TileKey, tuple[int, str]] = {}
        self._bounds: list[float] | None = None  # the known cells' box in metres, for the page's "fit"
        self._map_version = -1
        self._robots: dict[str, _Robot] = {}
        self._chat: list[dict] = []
        self._curve: list[list[float]] = []
        self._curve_label = "coverage"
        self._now = 0.0
        self._last_pull = -math.inf
        self._t_bus: float | None = None
        self._next_area = 0.0

    # -- the owner thread ----------------------------------------------------------------------
    def map_arrived(self) -> None:
        """A map packet reached the bus: remember when, for the next event's ``t_bus``."""
        if self._t_bus is None:
            self._t_bus = wall_clock()

    def pull(self, source: ControlSource, force: bool = False) -> dict | None:
        """Append and return the delta since the last pull (None if nothing changed or the last
        pull was less than ``period`` ago and ``force`` is false; forced, it says at least the
        time, so a page's clock is right after a pause)."""
        wall = wall_clock()
        if not force and wall - self._last_pull < self.period:
            return None
        with self._lock:  # the server threads read the copies while a page connects
            self._last_pull = wall
            return self._pull(source, force)

    def _pull(self, source: ControlSource, force: bool = False) -> dict | None:
        event: dict = {}
        grid = source.map
        self.tile_cells = grid.tile_cells
        if grid.version == self._map_version:
            self._t_bus = None  # the map packets heard since the last pull changed nothing
        else:
            keys = grid.tile_keys() if self._map_version < 0 else sorted(grid.changed_since(self._map_version))
            tiles = {}
            for key in keys:
                stamp = grid.stamp(key)
                if self._tiles.get(key, (-1, ""))[0] != stamp:
                    tiles[key] = (stamp, encode_tile(grid.tile(key)))
            self._map_version = grid.version
            if tiles:
                event["tiles"] = [{"k": list(k), "d": d} for k, (_, d) in tiles.items()]
                self._tiles.update(tiles)
                self._bounds = _metres(grid.bounds())
                event["bounds"] = self._bounds
        self._pull_robots(source, event)
        chat = source.chat_log()
        if len(chat) > len(self._chat):
            new = [{"from": s, "to": r, "text": t} for s, r, t in chat[len(self._chat):]]
            self._chat.extend(new)
            event["chat"] = new
        self._now = source.now()
        self._pull_curve(source, event)
        if not event and not force:
            return None
        event["now"] = self._now
        if self._t_bus is not None and "tiles" in event:
            event["t_bus"] = self._t_bus
            self._t_bus = None
        self._append(event)
        return event

    def _pull_robots(self, source: ControlSource, event: dict) -> None:
        robots: dict = {}
        paths: dict = {}
        trees: dict = {}
        for info in source.robots():
            robot = self._robots.setdefault(info.name, _Robot())
            pose = None if info.pose is None else [round(v, 4) for v in info.pose]  # 0.1 mm, 0.006 deg
            shown = {"state": info.state, "pose": pose, "lost": info.lost, "battery": info.battery,
                     "stopped": info.stopped}
            if shown != robot.shown:
                robot.shown = shown
                robots[info.name] = shown
                if info.pose is not None and (
                        not robot.path or math.dist(robot.path[-1], info.pose[:2]) >= PATH_STEP):
                    point = (round(info.pose[0], 3), round(info.pose[1], 3))
                    robot.path.append(point)
                    paths[info.name] = [point]
            if info.tree is not None and info.tree is not robot.tree_seen:
                robot.tree_seen = info.tree
                before = robot.tree.changes
                if robot.tree.fold(info.tree):
                    tree = robot.tree
                    trees[info.name] = {"tick": tree.tick_count, "nodes": tree.changed_since(before),
                                        "running": tree.running()}
        for key, value in (("robots", robots), ("paths", paths), ("trees", trees)):
            if value:
                event[key] = value

    def _pull_curve(self, source: ControlSource, event: dict) -> None:
        if source.curve is not None:
            new = source.curve[len(self._curve):]
            if new:
                new = [list(p) for p in new]
                self._curve.extend(new)
                event["curve"] = new
            return
        self._curve_label = "explored area (m²)"
        if self._now >= self._next_area:
            self._next_area = self._now + AREA_PERIOD
            counts = source.map.counts()
            area = (counts[Cell.O] + counts[Cell.XO]) * RESOLUTION * RESOLUTION
            point = [round(self._now, 3), round(area, 4)]
            if not self._curve or self._curve[-1][1] != point[1]:
                self._curve.append(point)
                event["curve"] = [point]

    def _append(self, event: dict) -> None:
        with self._lock:
            self.seq += 1
            event["seq"] = self.seq
            event["t_push"] = wall_clock()
            self._events.append(event)
            self._lock.notify_all()

    def set_extra(self, **fields) -> None:
        """Change extra state (e.g. playback) and push it as a delta."""
        with self._lock:
            self.extra.update(fields)
        self._append(dict(fields))

    def reset(self, source: ControlSource) -> None:
        """Forget everything pushed and take ``source``'s state (a replay seeked backwards): every
        page resynchronises with the full state, never with a half-built one."""
        with self._lock:
            self._clear()
            self._events.clear()
            self.epoch += 1
            self._last_pull = wall_clock()
            self._pull(source)
            self._lock.notify_all()

    def close(self) -> None:
        with self._lock:
            self.closed = True
            self._lock.notify_all()

    # -- the server threads --------------------------------------------------------------------
    def full(self) -> dict:
        """The whole state now, as a page that just connected needs it."""
        with self._lock:
            return {
                "seq": self.seq, "epoch": self.epoch, "now": self._now,
                "resolution": RESOLUTION, "tile_cells": self.tile_cells,
                "palette": {int(c): "#{:02x}{:02x}{:02x}".format(*COLOURS[c]) for c in Cell},
                "tile_offset": TILE_OFFSET,
                "tiles": [{"k": list(k), "d": d} for k, (_, d) in self._tiles.items()], "bounds": self._bounds,
                "robots": {n: r.shown for n, r in self._robots.items() if r.shown},
                "paths": {n: r.path for n, r in self._robots.items()},
                "trees": {n: {"tick": r.tree.tick_count, "nodes": r.tree.as_list(), "running": r.tree.running()}
                          for n, r in self._robots.items() if r.tree.nodes},
                "chat": list(self._chat), "curve": list(self._curve), "curve_label": self._curve_label,
                **self.extra,
            }

    def wait(self, seq: int, epoch: int, timeout: float) -> tuple[str, list[dict] | dict | None]:
        """What a page at ``(seq, epoch)`` needs next, waiting up to ``timeout`` s:
        ("delta", events), ("full", state) when it fell behind or the hub was reset,
        ("idle", None) on timeout, ("closed", None) once the hub is closed."""
        with self._lock:
            self._lock.wait_for(lambda: self.closed or self.epoch != epoch or self.seq > seq, timeout)
            if self.closed:
                return "closed", None
            if self.epoch != epoch or (self._events and self._events[0]["seq"] > seq + 1):
                return "full", None
            if self.seq <= seq:
                return "idle", None
            return "delta", [e for e in self._events if e["seq"] > seq]

    def count(self, nbytes: int) -> None:
        with self._lock:
            self.bytes_pushed += nbytes


def _metres(box: tuple[int, int, int, int] | None) -> list[float] | None:
    """A half-open box of cells as ``[x0, y0, x1, y1]`` in metres."""
    return None if box is None else [round(v * RESOLUTION, 3) for v in box]


def dumps(obj) -> str:
    """Compact JSON for the wire."""
    return json.dumps(obj, separators=(",", ":"))
