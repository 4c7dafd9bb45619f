"""An agent's typed connection to a bus: encode, number, sign, decode, verify, count.

``Link`` is what agents and behaviours use; the ``Bus`` below it only moves bytes. Nothing a
peer sends can raise into the agent's loop: corrupt, truncated or foreign packets, bad tags,
replays and handler exceptions are counted per channel in ``stats`` and logged with a
rate-limited warning.
"""

from __future__ import annotations

import logging
import math
import re
import struct
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass

from bt_nao.comms import signing
from bt_nao.comms.bus import Bus, Subscription
from bt_nao.comms.channels import check_channel
from bt_nao.comms.types import decode_strict

log = logging.getLogger(__name__)

MsgHandler = Callable[[str, object], None]


@dataclass
class ChannelStats:
    """Counters of one channel as one Link sees it.

    ``messages``/``bytes``: received and delivered to a handler; ``undecodable``: corrupt,
    truncated or of another type; ``rejected``: unsigned, badly signed or replayed while a key is
    set; ``dropped``: decoded but the handler raised; ``own``: our own echoes, ignored;
    ``sent``/``sent_bytes``: what this Link published."""

    messages: int = 0
    bytes: int = 0
    undecodable: int = 0
    rejected: int = 0
    dropped: int = 0
    own: int = 0
    sent: int = 0
    sent_bytes: int = 0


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
        self.bus.publish(channel, data)
        stats = self._stats(channel)
        stats.sent += 1
        stats.sent_bytes += len(data)
        return len(data)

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
        if not include_own and getattr(msg, "sender", None) == self.agent:
            stats.own += 1
            return
        stats.messages += 1
        stats.bytes += len(data)
        try:
            handler(channel, msg)
        except Exception:
            stats.dropped += 1
            self._warn.warning(f"handler:{channel}", "%s: handler for %s raised", self.agent, channel, exc_info=True)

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
