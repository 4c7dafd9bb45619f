"""The user's chat with a control agent on a terminal, or scripted through standard input.

``Console`` ticks the control agent on the wall clock and prints every chat line it hears or
announces (a robot's answer, "nao2 lost", ...) as it arrives.

- On a terminal (``interactive``): a prompt with readline editing and history
  (``~/.bt_nao_history``); a background thread ticks the agent and prints incoming lines above
  the prompt without losing what is being typed. Plain text on stdout: it works over SSH.
- Otherwise: one command a line from standard input; each command's answer is printed, then the
  robots' acknowledgements of an order are awaited (at most ``wait`` seconds), and the console
  exits after the last one: ``echo status | bt-nao control``.

Before the first command it listens ``listen`` seconds (or until ``ready()``, e.g. every robot
of ``--team`` heard), so ``status`` knows the robots.
"""

from __future__ import annotations

import contextlib
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from queue import Empty, Queue
from typing import Protocol, TextIO

from bt_nao.agents.control import ControlAgent, Reply

HISTORY = Path.home() / ".bt_nao_history"
QUIT = ("quit", "exit")


class Views(Protocol):
    """What the console needs of the live views served beside it (``--web``, ``--foxglove``)."""

    def update(self, force: bool = False) -> None: ...

    def close(self) -> None: ...


class Console:
    """See the module docstring."""

    def __init__(self, agent: ControlAgent, out: TextIO = sys.stdout, views: Views | None = None,
                 clock: Callable[[], float] = time.time, period: float = 0.02) -> None:
        self.agent, self.out, self.views, self.clock, self.period = agent, out, views, clock, period
        self._lock = threading.RLock()
        self._printer: Callable[[str], None] = self._print
        agent.on_chat = self._heard

    # -- printing -------------------------------------------------------------------------------
    def _print(self, line: str) -> None:
        self.out.write(line + "\n")
        self.out.flush()

    def _heard(self, sender: str, text: str) -> None:
        for k, line in enumerate(text.splitlines() or [""]):
            self._printer(f"{sender}: {line}" if k == 0 else f"{' ' * len(sender)}  {line}")

    # -- the agent's loop -----------------------------------------------------------------------
    def tick(self) -> None:
        with self._lock:
            self.agent.tick(self.clock())
            if self.views is not None:
                self.views.update()

    def run_for(self, seconds: float, until: Callable[[], bool] | None = None) -> bool:
        """Tick for ``seconds`` (or until ``until()``); True when ``until`` was met."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.tick()
            if until is not None and until():
                return True
            time.sleep(self.period)
        return until is None

    def execute(self, line: str) -> Reply:
        with self._lock:
            reply = self.agent.command(line)
        if reply.text:
            self._heard(self.agent.name, reply.text)
        return reply

    def await_acks(self, reply: Reply, wait: float) -> None:
        """Until every robot the order went to answered it, at most ``wait`` seconds; then a
        line naming those that did not."""
        if not reply.awaiting:
            return

        def answered() -> set[str]:
            return set(self.agent.acks.get(reply.order_seq, {}))

        self.run_for(wait, until=lambda: reply.awaiting <= answered())
        missing = sorted(reply.awaiting - answered())
        if missing:
            self._heard(self.agent.name, f"no answer within {wait:g} s from {', '.join(missing)}")

    # -- the two modes --------------------------------------------------------------------------
    def script(self, lines: Iterable[str], listen: float, wait: float,
               ready: Callable[[], bool] | None = None) -> int:
        """One command a line (blank lines and ``# comments`` skipped), after listening ``listen``
        seconds (or until ``ready()``); returns the exit code."""
        self.run_for(listen, until=ready)
        for raw in self._ticking(lines):
            line = raw.strip()
            if not line or line.startswith("#"):
                continue
            if line.lower() in QUIT:
                break
            self._printer(f"> {line}")
            self.await_acks(self.execute(line), wait)
        return 0

    def _ticking(self, lines: Iterable[str]) -> Iterator[str]:
        """``lines`` one by one, the agent ticking while the next is awaited: a script that
        keeps its standard input open (``start`` now, ``map save`` later) keeps the map in sync."""
        queue: Queue[str | None] = Queue()

        def read() -> None:
            try:
                for line in lines:
                    queue.put(line)
            finally:
                queue.put(None)

        threading.Thread(target=read, name="console-stdin", daemon=True).start()
        while True:
            try:
                line = queue.get(timeout=self.period)
            except Empty:
                self.tick()
                continue
            if line is None:
                return
            yield line

    def interactive(self, listen: float, wait: float, ready: Callable[[], bool] | None = None,
                    prompt: str = "bt-nao> ") -> int:
        """The terminal chat until ``quit``, ``exit`` or Ctrl-D; returns the exit code."""
        readline = _readline()
        stop = threading.Event()
        at_prompt = threading.Event()  # set while input() waits: a line then goes above the prompt
        self._printer = lambda line: (_print_above_prompt(self.out, readline, prompt, line) if at_prompt.is_set()
                                      else self._print(line))
        self._print(f"bt-nao control as '{self.agent.name}': type help for the commands, quit or Ctrl-D to leave")
        self.run_for(listen, until=ready)
        ticker = threading.Thread(target=self._tick_until, args=(stop,), daemon=True)
        ticker.start()
        try:
            while True:
                try:
                    at_prompt.set()
                    line = input(prompt).strip()
                except EOFError:
                    self.out.write("\n")
                    break
                finally:
                    at_prompt.clear()
                if line.lower() in QUIT:
                    break
                if line:
                    self.execute(line)  # the robots' answers print as they arrive
        finally:
            stop.set()
            ticker.join()
            self._printer = self._print
            if readline is not None:
                with contextlib.suppress(OSError):
                    readline.write_history_file(HISTORY)
        return 0

    def _tick_until(self, stop: threading.Event) -> None:
        while not stop.is_set():
            self.tick()
            stop.wait(self.period)


def _readline():
    """The readline module with our history loaded, or None where there is none."""
    try:
        import readline
    except ImportError:
        return None
    with contextlib.suppress(OSError):
        readline.read_history_file(HISTORY)
    readline.set_history_length(1000)
    return readline


def _print_above_prompt(out: TextIO, readline, prompt: str, line: str) -> None:
    """Print ``line`` on its own line and redraw the prompt with what was being typed."""
    typed = readline.get_line_buffer() if readline is not None else ""
    out.write(f"\r\x1b[K{line}\n{prompt}{typed}")
    out.flush()
