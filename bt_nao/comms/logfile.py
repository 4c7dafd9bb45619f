"""LCM event logs: a writer that flushes often, a reader that survives a cut-off file, and a
bus tap that records every publication.

The format is LCM's (what ``lcm-logger`` writes and ``lcm-logplayer`` plays): a sequence of
events, each ``sync word 0xEDA1DA01 | event number int64 | timestamp int64 (µs) | channel length
int32 | data length int32 | channel | data``, all big-endian. We write it ourselves rather than
through ``lcm.EventLog`` because that binding cannot flush, and a recorder that is killed must
leave a usable file; and we read it ourselves because ``lcm.EventLog`` gives up on a truncated
event, whereas a log cut off mid-event should replay up to the cut.
"""

from __future__ import annotations

import logging
import os
import struct
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from bt_nao.comms.bus import Bus, Handler, Subscription
from bt_nao.errors import InputError

log = logging.getLogger(__name__)

SYNC_WORD = 0xEDA1DA01
_HEADER = struct.Struct(">IqqII")
_SYNC_BYTES = struct.pack(">I", SYNC_WORD)
MAX_CHANNEL = 1024
MAX_DATA = 256 * 1024 * 1024


@dataclass(frozen=True)
class LogEvent:
    eventnum: int
    timestamp: int  # microseconds
    channel: str
    data: bytes


class LogWriter:
    """Appends events to an LCM log at ``path`` (created or truncated), flushing to the OS at
    most ``flush_interval`` s after a write (checked on every write) and on ``flush``/``close``."""

    def __init__(self, path: str | os.PathLike[str], flush_interval: float = 0.1) -> None:
        self.path = Path(path)
        self._file = open(self.path, "wb")  # noqa: SIM115  closed by close()
        self.flush_interval = flush_interval
        self.events = 0
        self.bytes = 0
        self._last_flush = time.monotonic()

    def write(self, channel: str, data: bytes, utime: int | None = None) -> None:
        """Append one event; ``utime`` defaults to the wall clock in microseconds."""
        if utime is None:
            utime = int(time.time() * 1e6)
        chan = channel.encode()
        self._file.write(_HEADER.pack(SYNC_WORD, self.events, int(utime), len(chan), len(data)))
        self._file.write(chan)
        self._file.write(data)
        self.events += 1
        self.bytes += _HEADER.size + len(chan) + len(data)
        if time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        self._file.flush()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_log(path: str | os.PathLike[str]) -> Iterator[LogEvent]:
    """The events of the LCM log at ``path``, in file order.

    A log cut off inside an event ends at the last whole event with a warning; garbage between
    events is skipped up to the next sync word with a warning. InputError if the file cannot be
    opened or does not start with an event."""
    path = Path(path)
    try:
        blob = path.read_bytes()
    except OSError as exc:
        raise InputError(f"{path}: cannot read the log: {exc.strerror}") from exc
    if not _SYNC_BYTES.startswith(blob[:4]):  # a file cut inside the first sync word is only truncated
        raise InputError(f"{path}: byte 0: not an LCM event log (no sync word 0xEDA1DA01)")
    pos = 0
    while pos < len(blob):
        if len(blob) - pos < _HEADER.size:
            log.warning("%s: truncated at byte %d (inside an event header); replaying up to there", path, pos)
            return
        sync, eventnum, utime, chan_len, data_len = _HEADER.unpack_from(blob, pos)
        if sync != SYNC_WORD or chan_len > MAX_CHANNEL or data_len > MAX_DATA:
            found = blob.find(_SYNC_BYTES, pos + 1)
            log.warning("%s: byte %d: bad event header, skipping to the next sync word", path, pos)
            if found < 0:
                return
            pos = found
            continue
        start = pos + _HEADER.size
        end = start + chan_len + data_len
        if end > len(blob):
            log.warning("%s: truncated at byte %d (inside event %d); replaying up to there", path, pos, eventnum)
            return
        channel = blob[start : start + chan_len].decode("utf-8", "replace")
        yield LogEvent(eventnum, utime, channel, blob[start + chan_len : end])
        pos = end


class RecordingBus:
    """A Bus that records everything published through it into ``writer`` (with ``clock`` in
    seconds as the event time) and forwards it to ``bus``. In a one-process simulation, every
    agent's bus wrapped with the same writer records the whole run exactly once."""

    def __init__(self, bus: Bus, writer: LogWriter, clock=time.time) -> None:
        self.bus, self.writer, self.clock = bus, writer, clock

    def publish(self, channel: str, data: bytes) -> None:
        self.writer.write(channel, data, int(self.clock() * 1e6))
        self.bus.publish(channel, data)

    def subscribe(self, pattern: str, handler: Handler) -> Subscription:
        return self.bus.subscribe(pattern, handler)

    def unsubscribe(self, subscription: Subscription) -> None:
        self.bus.unsubscribe(subscription)

    def handle(self, timeout: float = 0.0) -> int:
        return self.bus.handle(timeout)

    def close(self) -> None:
        self.bus.close()
