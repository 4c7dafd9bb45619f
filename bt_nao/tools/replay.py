"""What ``bt-nao replay`` does: rebuild the global map from a log, and play a log onto a bus.

The map is rebuilt offline from the two things that carry cells: every ``map_update_t`` on
``BTNAO_MAP`` (through the same writer the agents use) and every tile on ``BTNAO_SYNC_TILES``
(max-merged). Both are joins in the cell lattice, so the result does not depend on the order
in which the log recorded them. Signed envelopes are opened; with a key only valid ones count.
"""

from __future__ import annotations

import logging
import struct
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from bt_nao.comms import channels, signing
from bt_nao.comms.bus import Bus
from bt_nao.comms.codec import msg_to_update
from bt_nao.comms.logfile import LogEvent
from bt_nao.comms.sync import decode_tile
from bt_nao.comms.types import decode_strict
from bt_nao.map.grid import TiledMap
from bt_nao.map.writers import apply
from bt_nao.msgs.bt_nao_msgs import map_tiles_t, map_update_t

log = logging.getLogger(__name__)


@dataclass
class ReplaySummary:
    events: int = 0
    updates: int = 0
    tiles: int = 0
    skipped: int = 0  # undecodable, invalid, unverifiable or of another tile side
    senders: set[str] = field(default_factory=set)


def event_payload(event: LogEvent, key: bytes | None = None) -> bytes | None:
    """The message bytes a logged event carries (a signed envelope opened), or None when a key
    is given and the event is not validly signed with it."""
    data = event.data
    if signing.is_envelope(data):
        env = signing.open_envelope(data)
        if key is not None and not signing.verify(key, event.channel, env):
            return None
        return bytes(env.payload)
    return None if key is not None else data


def rebuild_map(events: Iterable[LogEvent], key: bytes | None = None, tile_cells: int | None = None,
                sender: str | None = None) -> tuple[TiledMap, ReplaySummary]:
    """The map that the log's map updates and sync tiles add up to, and what was used. The
    tile side is ``tile_cells`` or else the first sync message's (120 if the log has none).
    With ``sender``, only that agent's own map updates: what it discovered itself (sync tiles
    are left out, they carry what it heard from others too)."""
    events = list(events)
    summary = ReplaySummary(events=len(events))
    decoded: list[tuple[str, object]] = []
    wanted = (channels.MAP,) if sender is not None else (channels.MAP, channels.SYNC_TILES)
    for event in events:
        if event.channel not in wanted:
            continue
        msg_type = map_update_t if event.channel == channels.MAP else map_tiles_t
        try:
            payload = event_payload(event, key)
            if payload is None:
                summary.skipped += 1
                continue
            decoded.append((event.channel, decode_strict(msg_type, payload)))
        except (ValueError, struct.error, UnicodeError) as exc:
            summary.skipped += 1
            log.warning("event %d on %s: undecodable: %s", event.eventnum, event.channel, exc)
    if tile_cells is None:
        tile_cells = next((m.tile_cells for c, m in decoded if c == channels.SYNC_TILES), 120)
    grid = TiledMap(tile_cells)
    for channel, msg in decoded:
        if sender is not None and msg.sender != sender:
            continue
        summary.senders.add(msg.sender)
        try:
            if channel == channels.MAP:
                apply(grid, msg_to_update(msg))
                summary.updates += 1
            elif msg.tile_cells != tile_cells:
                summary.skipped += msg.num_tiles
            else:
                for tile in msg.tiles:
                    grid.merge_tile((tile.tx, tile.ty), decode_tile(tile, tile_cells))
                    summary.tiles += 1
        except ValueError as exc:
            summary.skipped += 1
            log.warning("%s from %r: not applied: %s", channel, msg.sender, exc)
    return grid, summary


def play(events: Iterable[LogEvent], bus: Bus, speed: float = 1.0, sleep: Callable[[float], None] = time.sleep) -> int:
    """Publish the events onto ``bus`` keeping their spacing divided by ``speed`` (0 or inf: as
    fast as possible); returns how many were published."""
    first: int | None = None
    start = time.monotonic()
    count = 0
    for event in events:
        if first is None:
            first = event.timestamp
        if speed > 0 and speed != float("inf"):
            wait = (event.timestamp - first) / 1e6 / speed - (time.monotonic() - start)
            if wait > 0:
                sleep(wait)
        bus.publish(event.channel, event.data)
        count += 1
    return count
