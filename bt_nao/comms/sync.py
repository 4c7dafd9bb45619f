"""Anti-entropy map sync: whatever the bus loses, every copy of the map converges.

Protocol (channels ``BTNAO_SYNC_DIGEST`` and ``BTNAO_SYNC_TILES``):

1. Every ``period`` each agent publishes a *summary* ``map_digest_t``: the root hash of its map
   (a hash over every non-empty tile's key and digest), about 60 bytes whatever the map's size.
2. A receiver whose root differs publishes its *full digest*: a 4-byte digest per non-empty
   tile (split into parts for a very large map), and switches to *fast mode*: its next summary
   goes out a quarter period later instead of a whole one.
3. A receiver of a full digest publishes, zlib-compressed in ``map_tiles_t`` messages of at most
   ~60 KB, every tile of its own whose digest differs. If the peer holds tiles it lacks, it
   publishes its own full digest so the peer answers likewise.
4. A received tile is max-merged (``TiledMap.merge_tile``) if it is plausible
   (``bt_nao.map.plausible``: next to a tile we hold or to where its sender stands; the tiles of
   one message are taken in as many passes as it takes, so a region arrives whole in any order;
   a tile left out is offered again by the next exchange). If the merged tile still differs
   from the one received, the sender is missing something we have, so we answer at once with
   the merged tile. Merge is a lattice join, so order, duplicates and crossing answers are
   harmless and the exchange stops as soon as both sides hold the same tile.

In steady state (every copy equal) only summaries travel. The same tile or full digest is not
sent twice within ``period / 4``. All-X tiles count as absent, so an allocated but empty tile
never looks like a difference. Map updates themselves (``BTNAO_MAP``) are applied with
``subscribe_updates``/``publish_update``: the same writer on both sides (``writers.apply``; the
receiver calls its two halves, ``shapes_of`` and ``write_shapes``, to judge the shapes between).
"""

from __future__ import annotations

import hashlib
import logging
import struct
import zlib
from collections.abc import Callable, Iterable
from dataclasses import dataclass

import numpy as np

from bt_nao.comms import channels
from bt_nao.comms.codec import msg_to_update, update_to_msg
from bt_nao.comms.link import Link, RateLimitedLog, Refused
from bt_nao.map.cells import Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.plausible import Point, why_shapes_implausible, why_tile_implausible
from bt_nao.map.updates import MapUpdate
from bt_nao.map.writers import apply, shapes_of, write_shapes
from bt_nao.msgs.bt_nao_msgs import map_digest_t, map_tile_t, map_tiles_t, map_update_t

log = logging.getLogger(__name__)

MAX_MESSAGE_BYTES = 60_000
_MAX_DIGEST_TILES = 6000  # 8 bytes each: ~48 KB per digest message
TileKey = tuple[int, int]
ChangeHandler = Callable[[set[TileKey]], None]
Anchors = Callable[[str], Iterable[Point]]  # sender -> the positions it last reported


def no_anchors(sender: str) -> tuple[Point, ...]:
    """An agent that keeps no positions of its peers."""
    return ()


def short_digest(digest: bytes) -> int:
    """The first 4 bytes of a tile digest as the signed int32 carried by ``map_digest_t``."""
    return struct.unpack(">i", digest[:4])[0]


def encode_tile(key: TileKey, array: np.ndarray) -> map_tile_t:
    """One tile, zlib-compressed, as a ``map_tile_t``."""
    tile = map_tile_t()
    tile.tx, tile.ty = int(key[0]), int(key[1])
    tile.data = zlib.compress(np.ascontiguousarray(array, dtype=np.uint8).tobytes(), 6)
    tile.size = len(tile.data)
    return tile


def decode_tile(tile: map_tile_t, side: int) -> np.ndarray:
    """The ``side x side`` cell array of a received tile; ValueError if it does not inflate to
    exactly that many valid cell values (a bomb is cut off at the expected size)."""
    inflater = zlib.decompressobj()
    try:
        raw = inflater.decompress(bytes(tile.data), side * side + 1)
    except zlib.error as exc:
        raise ValueError(f"tile ({tile.tx},{tile.ty}): not zlib data: {exc}") from None
    if len(raw) != side * side or not inflater.eof:
        raise ValueError(f"tile ({tile.tx},{tile.ty}): inflates to the wrong size for side {side}")
    array = np.frombuffer(raw, dtype=np.uint8).reshape(side, side)
    if int(array.max(initial=0)) > max(Cell):
        raise ValueError(f"tile ({tile.tx},{tile.ty}): cell value {int(array.max())} is not a Cell")
    return array


def pack_tiles(side: int, tiles: Iterable[map_tile_t], limit: int = MAX_MESSAGE_BYTES) -> list[map_tiles_t]:
    """``map_tiles_t`` messages holding ``tiles``, each encoding to at most ``limit`` bytes
    unless one tile alone is larger (then it travels alone)."""
    out: list[map_tiles_t] = []
    batch: list[map_tile_t] = []
    size = 0
    for tile in tiles:
        tile_bytes = 8 + tile.size
        if batch and size + tile_bytes > limit - 256:  # 256: header, sender name, signed envelope
            out.append(_tiles_msg(side, batch))
            batch, size = [], 0
        batch.append(tile)
        size += tile_bytes
    if batch:
        out.append(_tiles_msg(side, batch))
    return out


def _tiles_msg(side: int, batch: list[map_tile_t]) -> map_tiles_t:
    msg = map_tiles_t()
    msg.tile_cells, msg.num_tiles, msg.tiles = side, len(batch), batch
    return msg


@dataclass
class SyncStats:
    digests_sent: int = 0
    digests_received: int = 0
    tiles_sent: int = 0
    tiles_received: int = 0
    tiles_merged: int = 0  # received tiles that raised at least one cell
    bad_tiles: int = 0  # corrupt, wrong size or wrong tile side
    far_tiles: int = 0  # implausible: far from every tile we hold and from the sender
    bytes_sent: int = 0


class MapSync:
    """Keeps ``map`` converged with the peers on ``link`` (see the module docstring).

    Call ``poll(now)`` regularly with the same clock as the Link's; ``on_change(keys)`` is called
    with the keys of the tiles a peer's tiles raised; ``anchors(sender)`` are the positions the
    sender last reported (for the plausibility of its tiles)."""

    def __init__(self, link: Link, map: TiledMap, period: float = 1.0, on_change: ChangeHandler | None = None,  # noqa: A002
                 anchors: Anchors = no_anchors) -> None:
        if period <= 0:
            raise ValueError(f"MapSync period {period}: must be > 0")
        self.link, self.map, self.period, self.on_change, self.anchors = link, map, period, on_change, anchors
        self._warn = RateLimitedLog(logger=log)
        self.stats = SyncStats()
        self._now = link.clock()
        self._next_summary = self._now  # the first summary goes out on the first poll
        self._full_due: float | None = None
        self._last_full = -float("inf")
        self._sent_at: dict[tuple[TileKey, bytes], float] = {}
        self._empty: dict[bytes, bool] = {}  # digest -> the tile is all X
        self._root: tuple[int, int, dict[TileKey, bytes]] | None = None  # (map version, root, digests)
        self._parts: dict[str, dict[int, map_digest_t]] = {}  # full digests being assembled
        self._subs = [
            link.subscribe(channels.SYNC_DIGEST, map_digest_t, self._on_digest),
            link.subscribe(channels.SYNC_TILES, map_tiles_t, self._on_tiles),
        ]

    # ----- what we have --------------------------------------------------------------------------

    def _digests(self) -> dict[TileKey, bytes]:
        """Our digests without all-X tiles (an allocated empty tile is no news to anyone)."""
        return self._state()[1]

    def root(self) -> int:
        """The root hash of our map (equal roots: equal maps, up to a 2^-64 collision)."""
        return self._state()[0]

    def _state(self) -> tuple[int, dict[TileKey, bytes]]:
        if self._root is not None and self._root[0] == self.map.version:
            return self._root[1], self._root[2]
        if len(self._empty) > 100_000:
            self._empty.clear()
        digests = {}
        for key, digest in self.map.digests().items():
            empty = self._empty.get(digest)
            if empty is None:
                empty = self._empty[digest] = not self.map.tile(key).any()
            if not empty:
                digests[key] = digest
        h = hashlib.blake2b(digest_size=8)
        for key in sorted(digests):
            h.update(struct.pack(">ii", *key))
            h.update(digests[key])
        root = struct.unpack(">q", h.digest())[0]
        self._root = (self.map.version, root, digests)
        return root, digests

    # ----- sending --------------------------------------------------------------------------------

    def poll(self, now: float) -> None:
        """Publish our summary, or a requested full digest, if due at ``now``."""
        self._now = now
        if now >= self._next_summary:
            self.publish_summary()
            self._next_summary = now + self.period
        if self._full_due is not None and now >= self._full_due:
            self._full_due = None
            self.publish_full()

    def _hurry(self) -> None:
        """Fast mode: our next summary goes out a quarter period from now at the latest."""
        self._next_summary = min(self._next_summary, self._now + self.period / 4)

    def _request_full(self) -> None:
        """Publish our full digest at the next poll (or a quarter period after the last one)."""
        due = max(self._now, self._last_full + self.period / 4)
        self._full_due = due if self._full_due is None else min(self._full_due, due)

    def _digest_msg(self, root: int, total: int, part: int, parts: int, chunk) -> map_digest_t:
        msg = map_digest_t()
        msg.tile_cells, msg.root, msg.total_tiles = self.map.tile_cells, root, total
        msg.part, msg.parts, msg.num_tiles = part, parts, len(chunk)
        msg.tx = [k[0] for k, _ in chunk]
        msg.ty = [k[1] for k, _ in chunk]
        msg.digest = [short_digest(d) for _, d in chunk]
        return msg

    def _send_digest(self, msg: map_digest_t) -> None:
        self.stats.bytes_sent += self.link.send(channels.SYNC_DIGEST, msg)
        self.stats.digests_sent += 1

    def publish_summary(self) -> None:
        """Publish our root hash now."""
        root, digests = self._state()
        self._send_digest(self._digest_msg(root, len(digests), 0, 0, []))

    def publish_full(self) -> None:
        """Publish every tile digest now, in parts of at most ~48 KB."""
        root, digests = self._state()
        items = sorted(digests.items())
        parts = max(1, -(-len(items) // _MAX_DIGEST_TILES))
        for part in range(parts):
            chunk = items[part * _MAX_DIGEST_TILES : (part + 1) * _MAX_DIGEST_TILES]
            self._send_digest(self._digest_msg(root, len(items), part + 1, parts, chunk))
        self._last_full = self._now

    def send_tiles(self, keys: Iterable[TileKey]) -> int:
        """Publish our tiles ``keys`` (skipping empty ones and ones sent within a quarter period);
        return how many were sent."""
        digests = self._digests()
        tiles = []
        for key in sorted(set(keys)):
            digest = digests.get(key)
            if digest is None:
                continue
            sent = self._sent_at.get((key, digest))
            if sent is not None and self._now - sent < self.period / 4:
                continue
            self._sent_at[(key, digest)] = self._now
            tiles.append(encode_tile(key, self.map.tile(key)))
        for msg in pack_tiles(self.map.tile_cells, tiles):
            self.stats.bytes_sent += self.link.send(channels.SYNC_TILES, msg)
        self.stats.tiles_sent += len(tiles)
        if len(self._sent_at) > 4 * max(len(digests), 64):  # forget stale entries
            self._sent_at = {k: t for k, t in self._sent_at.items() if self._now - t < self.period}
        return len(tiles)

    # ----- receiving ------------------------------------------------------------------------------

    def _on_digest(self, channel: str, msg: map_digest_t) -> None:
        self.stats.digests_received += 1
        if msg.tile_cells != self.map.tile_cells:
            log.warning("%s: ignoring digests of %r with tile side %d", self.link.agent, msg.sender, msg.tile_cells)
            return
        if msg.parts <= 0:  # a summary
            if msg.root != self.root():
                self._hurry()
                self._request_full()
            return
        parts = self._parts.setdefault(msg.sender, {})
        if any(p.root != msg.root or p.parts != msg.parts for p in parts.values()):
            parts.clear()  # a newer full digest replaces an incomplete older one
        parts[msg.part] = msg
        if len(parts) < msg.parts:
            return
        del self._parts[msg.sender]
        theirs = {
            (int(x), int(y)): int(d)
            for p in parts.values()
            for x, y, d in zip(p.tx, p.ty, p.digest, strict=True)
        }
        ours = {k: short_digest(d) for k, d in self._digests().items()}
        differ = {k for k in ours.keys() | theirs.keys() if ours.get(k) != theirs.get(k)}
        if differ:
            self._hurry()
            self.send_tiles(differ & ours.keys())
        if theirs.keys() - ours.keys():
            self._request_full()  # they hold tiles we lack: tell them what we have

    def _on_tiles(self, channel: str, msg: map_tiles_t) -> None:
        side = self.map.tile_cells
        if msg.tile_cells != side:
            self.stats.bad_tiles += msg.num_tiles
            log.warning("%s: ignoring tiles of %r with tile side %d", self.link.agent, msg.sender, msg.tile_cells)
            return
        arrived: dict[TileKey, np.ndarray] = {}
        for tile in msg.tiles:
            self.stats.tiles_received += 1
            key = (int(tile.tx), int(tile.ty))
            try:
                array = decode_tile(tile, side)
                arrived[key] = np.maximum(arrived[key], array) if key in arrived else array  # a key twice: both count
            except ValueError as exc:
                self.stats.bad_tiles += 1
                log.warning("%s: bad tile from %r: %s", self.link.agent, msg.sender, exc)
        rose: set[TileKey] = set()
        answer: list[TileKey] = []
        anchors = list(self.anchors(msg.sender))
        while arrived:  # pass after pass: a tile next to one merged in this message is plausible now
            taken = [key for key in arrived if why_tile_implausible(self.map, key, anchors) is None]
            if not taken:
                break
            for key in taken:
                array = arrived.pop(key)
                try:
                    if self.map.merge_tile(key, array):
                        rose.add(key)
                except ValueError as exc:
                    self.stats.bad_tiles += 1
                    log.warning("%s: bad tile from %r: %s", self.link.agent, msg.sender, exc)
                    continue
                if not np.array_equal(self.map.tile(key), array):
                    answer.append(key)  # the sender lacks cells we hold
        if arrived:
            self.stats.far_tiles += len(arrived)
            key = next(iter(arrived))
            self._warn.warning("far-tiles", "%s: left out %d tiles from %r: tile %s: %s", self.link.agent, len(arrived),
                               msg.sender, key, why_tile_implausible(self.map, key, anchors))
        self.stats.tiles_merged += len(rose)
        if answer:
            self.send_tiles(answer)
        if rose and self.on_change is not None:
            self.on_change(rose)

    def close(self) -> None:
        for sub in self._subs:
            self.link.unsubscribe(sub)
        self._subs = []


def publish_update(link: Link, map: TiledMap, update: MapUpdate) -> set[TileKey]:  # noqa: A002
    """Apply ``update`` to our own ``map`` and send it on ``BTNAO_MAP``; return the changed tile
    keys. ValueError (nothing sent, map unchanged) for an invalid update."""
    changed = apply(map, update)
    link.send(channels.MAP, update_to_msg(update))
    return changed


def subscribe_updates(link: Link, map: TiledMap, on_change: ChangeHandler | None = None,  # noqa: A002
                      anchors: Anchors = no_anchors):
    """Apply every peer's ``map_update_t`` to ``map`` with the same writer; ``on_change(keys)``
    when cells rose. An invalid or implausible update (``bt_nao.map.plausible``; ``anchors(sender)``
    are the positions the sender last reported) is refused: the Link counts and logs it.
    Returns the subscription."""

    def on_update(channel: str, msg: map_update_t) -> None:
        try:
            update = msg_to_update(msg)
            shapes = shapes_of(update)  # validated: ValueError names the bad field
            doubt = why_shapes_implausible(map, shapes, anchors(msg.sender))
            changed = write_shapes(map, shapes) if doubt is None else set()  # the shapes once, not again in apply
        except ValueError as exc:  # a well-formed message carrying an impossible update
            raise Refused(str(exc)) from exc
        if doubt is not None:
            raise Refused(f"{update.kind.name}: {doubt}")
        if changed and on_change is not None:
            on_change(changed)

    return link.subscribe(channels.MAP, map_update_t, on_update)
