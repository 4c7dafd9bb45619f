"""An agent's typed connection to a bus: encode, number, sign, decode, verify, count.

``Link`` is what agents and behaviours use; the ``Bus`` below it only moves bytes. Nothing a
peer sends can raise into the agent's loop: corrupt, truncated or foreign packets, bad tags,
replays and handler exceptions are counted per channel in ``stats`` and logged with a
rate-limited warning.
"""

from __future__ import annotations

import collections
import logging
import math
import re
import struct
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np

from bt_nao.comms import signing
from bt_nao.comms.bus import Bus, Subscription
from bt_nao.comms.channels import check_channel
from bt_nao.comms.types import decode_strict

log = logging.getLogger(__name__)

MsgHandler = Callable[[str, object], None]
_RECENT = 4096  # packets we remember sending, to tell our echoes from an impostor's messages
_FRESH = 5.0  # s: a message in our name this recent that we did not send is an impostor's
_SIMILAR = 16  # our last packets per channel that a corrupted copy is compared with
_ALTERED = 4  # at most this many bytes off one of ours: a corrupted copy, not an impostor's message


@dataclass
class ChannelStats:
    """Counters of one channel as one Link sees it.

    ``messages``/``bytes``: received and delivered to a handler; ``undecodable``: corrupt,
    truncated or of another type; ``rejected``: unsigned, badly signed or replayed while a key is
    set; ``refused``: decoded, but the handler refused what it says (``Refused``: an impossible
    or implausible map update); ``dropped``: decoded but the handler raised otherwise; ``own``:
    our own echoes, ignored;
    ``sent``/``sent_bytes``: what this Link published; ``impostor``: messages in our name that
    we did not send (another agent uses our name: see ``Link.name_clash``)."""

    messages: int = 0
    bytes: int = 0
    undecodable: int = 0
    rejected: int = 0
    refused: int = 0
    dropped: int = 0
    own: int = 0
    impostor: int = 0
    sent: int = 0
    sent_bytes: int = 0


class Refused(ValueError):
    """Raised by a handler for a well-formed message whose content it will not take (an update
    no robot could have made): the Link counts it as ``refused`` and logs the reason."""


class RateLimitedLog:
    """At most one warning per key per ``interval`` wall seconds, with the number suppressed,
    on ``logger`` (default: this module's)."""

    def __init__(self, interval: float = 5.0, logger: logging.Logger | None = None) -> None:
        self.interval = interval
        self.log = logger or log
        self._last: dict[str, tuple[float, int]] = {}

    def warning(self, key: str, message: str, *args: object, **kwargs) -> None:
        now = time.monotonic()
        last, suppressed = self._last.get(key, (-math.inf, 0))
        if now - last < self.interval:
            self._last[key] = (last, suppressed + 1)
            return
        self._last[key] = (now, 0)
        extra = f" ({suppressed} similar suppressed)" if suppressed else ""
        self.log.warning(message + extra, *args, **kwargs)


class Link:
    """``agent``'s typed connection over ``bus``; with ``key``, every message is sent in an
    HMAC envelope and only valid, fresh envelopes are accepted (see ``signing``)."""

    def __init__(self, bus: Bus, agent: str, key: bytes | None = None, clock: Callable[[], float] = time.time) -> None:
        self.bus, self.agent, self.key, self.clock = bus, agent, key, clock
        self.stats: dict[str, ChannelStats] = {}
        self._seq: dict[str, int] = {}
        # envelopes are numbered per sender across all channels, from the clock in microseconds
        self._envelope_seq = max(0, int(clock() * 1e6))
        self._replay = signing.ReplayWindow()
        self._subs: list[Subscription] = []
        self._warn = RateLimitedLog()
        self._recent: set[int] = set()  # hashes of the packets we sent lately (to know our echoes)
        self._recent_order: collections.deque[int] = collections.deque()
        self._last_sent: dict[str, collections.deque[bytes]] = {}  # channel -> our last packets on it
        #: the first message heard in our name that we did not send: (channel, type name); set
        #: once, never cleared (two agents with one name corrupt each other's view of the team)
        self.name_clash: tuple[str, str] | None = None

    def _stats(self, channel: str) -> ChannelStats:
        stats = self.stats.get(channel)
        if stats is None:
            stats = self.stats[channel] = ChannelStats()
        return stats

    def send(self, channel: str, msg) -> int:
        """Publish ``msg`` on ``channel``, filling ``sender``, ``seq`` (per channel, from 1) and
        ``utime`` where the type has them, sealed in an envelope when keyed. Returns the number
        of bytes handed to the bus."""
        check_channel(channel)
        if hasattr(msg, "sender"):
            msg.sender = self.agent
        if hasattr(msg, "seq"):
            self._seq[channel] = msg.seq = self._seq.get(channel, 0) + 1
        if hasattr(msg, "utime"):
            msg.utime = int(self.clock() * 1e6)
        data = msg.encode()
        if self.key is not None:
            self._envelope_seq += 1
            data = signing.seal(self.key, channel, data, self.agent, self._envelope_seq)
        self._remember(channel, data)
        self.bus.publish(channel, data)
        stats = self._stats(channel)
        stats.sent += 1
        stats.sent_bytes += len(data)
        return len(data)

    def _remember(self, channel: str, data: bytes) -> None:
        self._last_sent.setdefault(channel, collections.deque(maxlen=_SIMILAR)).append(data)
        digest = hash(data)
        self._recent.add(digest)
        self._recent_order.append(digest)
        if len(self._recent_order) > _RECENT:
            self._recent.discard(self._recent_order.popleft())

    def subscribe(self, channel_regex: str, msg_type: type, handler: MsgHandler, include_own: bool = False) -> Subscription:
        """Call ``handler(channel, msg)`` for every valid ``msg_type`` message on a channel that
        fully matches ``channel_regex``; our own echoes are skipped unless ``include_own``.
        Returns the bus subscription."""
        re.compile(channel_regex)  # a bad regex is the caller's error: raise it here, not later

        def on_packet(channel: str, data: bytes) -> None:
            self._receive(channel, data, msg_type, handler, include_own)

        sub = self.bus.subscribe(channel_regex, on_packet)
        self._subs.append(sub)
        return sub

    def unsubscribe(self, sub: Subscription) -> None:
        self.bus.unsubscribe(sub)
        if sub in self._subs:
            self._subs.remove(sub)

    def _unwrap(self, channel: str, data: bytes, stats: ChannelStats) -> bytes | None:
        """The inner payload, or None (counted) when the packet fails the key's checks."""
        if not signing.is_envelope(data):
            if self.key is None:
                return data
            stats.rejected += 1
            self._warn.warning(f"unsigned:{channel}", "%s: dropped an unsigned message on %s", self.agent, channel)
            return None
        try:
            env = signing.open_envelope(data)
        except (ValueError, struct.error, UnicodeError) as exc:
            stats.undecodable += 1
            self._warn.warning(f"bad:{channel}", "%s: undecodable envelope on %s: %s", self.agent, channel, exc)
            return None
        if self.key is not None:
            if not signing.verify(self.key, channel, env):
                stats.rejected += 1
                self._warn.warning(f"tag:{channel}", "%s: dropped a badly signed message on %s", self.agent, channel)
                return None
            if env.sender == self.agent:
                return bytes(env.payload)  # our echo: not a replay, and must not move the window
            if not self._replay.accept(env.sender, env.seq):
                stats.rejected += 1
                self._warn.warning(
                    f"replay:{channel}", "%s: dropped a replayed message from %r on %s", self.agent, env.sender, channel
                )
                return None
        return bytes(env.payload)  # without a key we trust everything, signed or not

    def _receive(self, channel: str, data: bytes, msg_type: type, handler: MsgHandler, include_own: bool) -> None:
        stats = self._stats(channel)
        payload = self._unwrap(channel, data, stats)
        if payload is None:
            return
        try:
            msg = decode_strict(msg_type, payload)
        except (ValueError, struct.error, UnicodeError, OverflowError, MemoryError) as exc:
            stats.undecodable += 1
            self._warn.warning(
                f"decode:{channel}", "%s: undecodable %s on %s: %s", self.agent, msg_type.__name__, channel, exc
            )
            return
        if getattr(msg, "sender", None) == self.agent:
            if hash(data) not in self._recent:
                self._not_ours(channel, data, msg, stats)
                return
            if not include_own:
                stats.own += 1
                return
        stats.messages += 1
        stats.bytes += len(data)
        try:
            handler(channel, msg)
        except Refused as exc:
            stats.refused += 1
            self._warn.warning(f"refused:{channel}", "%s: refused a %s from %r on %s: %s", self.agent,
                               msg_type.__name__, getattr(msg, "sender", "?"), channel, exc)
        except Exception:
            stats.dropped += 1
            self._warn.warning(f"handler:{channel}", "%s: handler for %s raised", self.agent, channel, exc_info=True)

    def _corrupt_echo(self, channel: str, data: bytes) -> bool:
        """True if ``data`` differs from one of our last packets on ``channel`` in at most
        ``_ALTERED`` bytes (a bit-flipped copy of ours, not another agent's message)."""
        mine = np.frombuffer(data, dtype=np.uint8)
        for sent in self._last_sent.get(channel, ()):
            if len(sent) == len(data) and np.count_nonzero(np.frombuffer(sent, dtype=np.uint8) != mine) <= _ALTERED:
                return True
        return False

    def _not_ours(self, channel: str, data: bytes, msg, stats: ChannelStats) -> None:
        """A message in our name that we did not send lately. A stale one (its utime more than
        ``_FRESH`` s from our clock) is a replay of an old message of ours, one a few bytes off
        one of ours is a corrupted copy: both rejected. Any other means another agent uses our
        name (``name_clash``)."""
        if abs(getattr(msg, "utime", 0) / 1e6 - self.clock()) > _FRESH or self._corrupt_echo(channel, data):
            stats.rejected += 1
            self._warn.warning(f"own-copy:{channel}", "%s: dropped a replayed or altered copy of our own message on %s",
                               self.agent, channel)
            return
        stats.impostor += 1
        if self.name_clash is None:
            self.name_clash = (channel, type(msg).__name__)
            log.error("%s: another agent is also named %r: heard a %s on %s that we did not send",
                      self.agent, self.agent, type(msg).__name__, channel)

    def handle(self, timeout: float = 0.0) -> int:
        """Dispatch what the bus has pending (waiting up to ``timeout`` s for the first packet);
        return the number of packets dispatched. Never raises for a peer's packet."""
        return self.bus.handle(timeout)

    def totals(self) -> dict[str, int]:
        """Every counter summed over all channels."""
        total: dict[str, int] = dict.fromkeys(asdict(ChannelStats()), 0)
        for stats in self.stats.values():
            for name, value in asdict(stats).items():
                total[name] += value
        return total

    def close(self) -> None:
        """Unsubscribe everything and close the bus."""
        for sub in list(self._subs):
            self.unsubscribe(sub)
        self.bus.close()
