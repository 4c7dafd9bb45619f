"""The progress bar of ``bt-nao sim``: coverage, simulated time and every robot's state.

On a terminal it is one line redrawn in place (``\\r``, padded over the previous text); when the
stream is not a terminal (a log file, a pipe, CI) each update is a line of its own, so the log
stays readable. Updates come at most every ``min_interval`` wall seconds.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO

WIDTH = 30  # characters of the bar


class Progress:
    """See the module docstring; ``enabled=False`` (``--quiet``) shows nothing."""

    def __init__(self, enabled: bool, stream: TextIO | None = None, min_interval: float = 0.2) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.min_interval = min_interval
        self._last = -float("inf")
        self._shown = 0  # characters on the terminal line now
        self._drawn = False

    @staticmethod
    def line(sim_time: float, coverage: float, states: str) -> str:
        filled = int(WIDTH * min(1.0, max(0.0, coverage)))
        return f"[{'#' * filled}{'.' * (WIDTH - filled)}] coverage {coverage:6.1%}  sim {sim_time:7.1f} s  {states[:60]}"

    def show(self, sim_time: float, coverage: float, states: str) -> None:
        now = time.monotonic()
        if not self.enabled or now - self._last < self.min_interval:
            return
        self._last = now
        text = self.line(sim_time, coverage, states)
        if self.tty:
            self.stream.write("\r" + text.ljust(self._shown))
            self._shown = len(text)
        else:
            self.stream.write(text + "\n")
        self._drawn = True
        self.stream.flush()

    def close(self) -> None:
        """End the terminal line (nothing to do off a terminal)."""
        if self.enabled and self.tty and self._drawn:
            self.stream.write("\n")
            self.stream.flush()
