"""What ``bt-nao record`` does: write every packet heard on a bus into an LCM event log."""

from __future__ import annotations

import signal
import time
from dataclasses import dataclass

from bt_nao.comms.bus import Bus
from bt_nao.comms.logfile import LogWriter


@dataclass
class RecordResult:
    events: int
    bytes: int
    seconds: float


class Recorder:
    """Records ``bus`` traffic on channels matching ``channel`` into ``writer`` until ``stop``
    is called, a SIGINT/SIGTERM arrives (in ``run``) or ``duration`` elapses."""

    def __init__(self, bus: Bus, writer: LogWriter, channel: str = ".*") -> None:
        self.bus, self.writer = bus, writer
        self._stop = False
        bus.subscribe(channel, lambda ch, data: writer.write(ch, data, int(time.time() * 1e6)))

    def stop(self, *_: object) -> None:
        self._stop = True

    def run(self, duration: float | None = None) -> RecordResult:
        """Record until stopped; returns what was written. Signals are handled only while it runs."""
        start = time.monotonic()
        old = {s: signal.signal(s, self.stop) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            while not self._stop and (duration is None or time.monotonic() - start < duration):
                self.bus.handle(0.05)
                self.writer.flush()  # idle or busy, the file is never more than ~100 ms behind
        finally:
            for s, handler in old.items():
                signal.signal(s, handler)
            self.writer.close()
        return RecordResult(self.writer.events, self.writer.bytes, time.monotonic() - start)
