"""The simulated clock: one per world, shared by its bodies (and by anything else, such as a
loopback bus, that must see simulated rather than wall time)."""

from __future__ import annotations


class SimClock:
    """Simulated seconds since the world started; only the world advances it."""

    def __init__(self) -> None:
        self.time = 0.0
        self._ticks = 0
        self._tick = 0.0
        self._base = 0.0

    def now(self) -> float:
        """The current simulated time (s)."""
        return self.time

    def advance(self, dt: float) -> None:
        """Move time forward by ``dt`` seconds (ValueError if not positive and finite)."""
        if not (dt > 0.0 and dt < float("inf")):
            raise ValueError(f"dt: must be a positive finite number of seconds, got {dt}")
        # summing many 0.1 s steps drifts; keep whole steps exact by counting them
        if dt == self._tick:
            self._ticks += 1
        else:
            self._base = self.time
            self._tick, self._ticks = dt, 1
        self.time = self._base + self._ticks * self._tick
