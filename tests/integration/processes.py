"""Helpers for tests that start ``bt-nao`` processes: start, read their output without
blocking, and kill every one of them, whatever happens."""

from __future__ import annotations

import contextlib
import queue
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


class Proc:
    """One ``bt-nao`` process; its stdout lines arrive in ``lines`` (a reader thread), its
    stderr goes to a file read at the end (``stderr()``)."""

    def __init__(self, args: list[str], log_dir: Path, name: str, stdin: str | None = None,
                 keep_stdin: bool = False) -> None:
        """``stdin``: text written to the process's standard input, which is then closed unless
        ``keep_stdin`` (more lines follow with ``write``, and ``close_stdin``)."""
        self.name = name
        self.err_path = log_dir / f"{name}.stderr"
        self._err = open(self.err_path, "w")  # noqa: SIM115  (closed in kill)
        piped = stdin is not None or keep_stdin
        self.popen = subprocess.Popen([*BT_NAO, *args], stdout=subprocess.PIPE, stderr=self._err,
                                      stdin=subprocess.PIPE if piped else subprocess.DEVNULL, text=True)
        if stdin is not None:
            self.write(stdin)
        if stdin is not None and not keep_stdin:
            self.close_stdin()
        self.lines: queue.Queue[str] = queue.Queue()
        self.out: list[str] = []
        threading.Thread(target=self._read, daemon=True).start()

    def write(self, text: str) -> None:
        """Send ``text`` to the process's standard input."""
        self.popen.stdin.write(text)
        self.popen.stdin.flush()

    def close_stdin(self) -> None:
        self.popen.stdin.close()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.put(line.rstrip("\n"))

    def wait_line(self, prefix: str, timeout: float) -> str:
        """The first stdout line starting with ``prefix`` (AssertionError with stderr on timeout
        or exit)."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            try:
                line = self.lines.get(timeout=0.1)
            except queue.Empty:
                if self.popen.poll() is not None and self.lines.empty():
                    break
                continue
            self.out.append(line)
            if line.startswith(prefix):
                return line
        raise AssertionError(f"{self.name}: no line {prefix!r} in {timeout} s; stderr:\n{self.stderr()}")

    def stderr(self) -> str:
        if not self._err.closed:
            self._err.flush()
        return self.err_path.read_text()

    def terminate(self, timeout: float = 10.0) -> int | None:
        """SIGTERM, then wait; SIGKILL if it does not end in ``timeout``."""
        if self.popen.poll() is None:
            self.popen.send_signal(signal.SIGTERM)
            try:
                self.popen.wait(timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait(5)
        return self.popen.returncode

    def kill(self) -> None:
        if self.popen.poll() is None:
            self.popen.kill()
            self.popen.wait(5)
        self._err.close()


@contextlib.contextmanager
def processes():
    """A list to start ``Proc`` objects into; every one is killed on the way out."""
    started: list[Proc] = []
    try:
        yield started
    finally:
        for proc in started:
            proc.kill()
