"""What the ``bt-nao spy`` command shows: one row per channel, built from raw packets.

Works from bytes alone (no Java, no display): the type comes from the fingerprint, a signed
envelope is opened (not verified: the spy holds no key) to show the inner type, and the last
message's text form is ``bt_nao.comms.codec.text_of``.
"""

from __future__ import annotations

import struct
from collections import deque
from dataclasses import dataclass, field

from bt_nao.comms import signing
from bt_nao.comms.codec import text_of
from bt_nao.comms.types import decode_strict, type_of


@dataclass
class ChannelRow:
    channel: str
    type: str = "?"
    count: int = 0
    bytes: int = 0
    undecodable: int = 0
    last: str = ""
    recent: deque[tuple[float, int]] = field(default_factory=deque, repr=False)

    def as_dict(self, now: float, window: float, elapsed: float) -> dict[str, object]:
        span = max(min(window, elapsed), 1e-9)
        recent = [(t, n) for t, n in self.recent if now - t <= window]
        return {
            "channel": self.channel,
            "type": self.type,
            "count": self.count,
            "rate_hz": round(len(recent) / span, 3),
            "bandwidth_bps": round(sum(n for _, n in recent) / span, 1),
            "bytes": self.bytes,
            "undecodable": self.undecodable,
            "last": self.last,
        }


def describe(channel: str, data: bytes) -> tuple[str, str | None]:
    """``(type name, text form)`` of one packet; the text is None when it cannot be decoded."""
    label = ""
    if signing.is_envelope(data):
        try:
            data = bytes(signing.open_envelope(data).payload)
        except (ValueError, struct.error, UnicodeError):
            return "signed_t", None
        label = "signed:"
    msg_type = type_of(data)
    if msg_type is None:
        return label + f"unknown {data[:8].hex()}", None
    try:
        msg = decode_strict(msg_type, data)
    except (ValueError, struct.error, UnicodeError, OverflowError, MemoryError):
        return label + msg_type.__name__, None
    return label + msg_type.__name__, text_of(channel, msg)


class SpyTable:
    """Per-channel counters; ``window`` is the span (s) the rate and bandwidth average over."""

    def __init__(self, window: float = 2.0, start: float = 0.0) -> None:
        self.window, self.start = window, start
        self.rows: dict[str, ChannelRow] = {}

    def on_packet(self, channel: str, data: bytes, now: float) -> None:
        row = self.rows.get(channel)
        if row is None:
            row = self.rows[channel] = ChannelRow(channel)
        type_name, text = describe(channel, data)
        row.type = type_name
        row.count += 1
        row.bytes += len(data)
        if text is None:
            row.undecodable += 1
        else:
            row.last = text
        row.recent.append((now, len(data)))
        while row.recent and now - row.recent[0][0] > self.window:
            row.recent.popleft()

    def snapshot(self, now: float) -> list[dict[str, object]]:
        """The rows, sorted by channel, as JSON-ready dicts."""
        elapsed = now - self.start
        return [self.rows[c].as_dict(now, self.window, elapsed) for c in sorted(self.rows)]

    def render(self, now: float, width: int = 120) -> str:
        """The table as text, one line per channel, cut to ``width`` columns."""
        head = f"{'channel':<22} {'type':<18} {'count':>7} {'Hz':>7} {'B/s':>9} {'bad':>4}  last"
        lines = [head, "-" * min(width, len(head) + 20)]
        for r in self.snapshot(now):
            line = (
                f"{r['channel']:<22} {r['type']:<18} {r['count']:>7} {r['rate_hz']:>7.1f} "
                f"{r['bandwidth_bps']:>9.0f} {r['undecodable']:>4}  {r['last']}"
            )
            lines.append(line[:width])
        if not self.rows:
            lines.append("(nothing heard yet)")
        return "\n".join(lines)
