"""A recorded run played into a fresh control agent, for the views of ``bt-nao replay`` and for
``bt-nao export``.

``LogFeed`` publishes a log's events, in log time, on a private loopback network to a
``ReplayControl``: a control agent that hears them exactly as the run's control agent did
(global map through the same writers and sync tiles, robots' poses and trees, chat) but never
speaks, so the replay shows what was said and nothing more. Its clock is the log's time in
seconds from the first event. ``advance(dt)`` moves on, ``seek(t)`` jumps (backwards: a new agent
is built and fed up to ``t``, and ``on_rebuild(agent)`` tells the views), ``pause``/``play``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from bt_nao.agents.control import ControlAgent, ControlConfig, Reply
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import LogEvent
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.errors import InputError

REPLAY_AGENT = "replay"


class ReplayControl(ControlAgent):
    """A control agent that listens only: no start order, no answers, no map sync, no
    announcements (a robot falling silent is still marked lost, as the run's agent saw it)."""

    def _execute(self, text: str) -> Reply:
        return Reply("")

    def tick(self, now: float) -> None:
        self._now = now
        self.link.handle(0.0)
        self.roster.check(now)


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


@dataclass
class PlaybackState:
    duration: float
    paused: bool

    def as_dict(self) -> dict:
        return {"duration": round(self.duration, 3), "paused": self.paused}


class LogFeed:
    """The log's events fed to a ``ReplayControl`` (see the module docstring)."""

    def __init__(self, events: list[LogEvent], on_rebuild: Callable[[ControlAgent], None] | None = None) -> None:
        if not events:
            raise InputError("the log holds no events")
        self.events = events
        self.t0 = events[0].timestamp
        self.duration = (events[-1].timestamp - self.t0) / 1e6
        self.paused = False
        self.on_rebuild = on_rebuild
        self._build()

    def _build(self) -> None:
        self.clock = _Clock()
        network = LoopbackNetwork(clock=self.clock)
        self._feeder = network.endpoint("log")
        self.agent = ReplayControl(Link(network.endpoint(REPLAY_AGENT), REPLAY_AGENT, clock=self.clock), [],
                                   ControlConfig(name=REPLAY_AGENT, auto_start=False))
        self._next = 0

    @property
    def position(self) -> float:
        return self.clock.t

    def state(self) -> dict:
        return PlaybackState(self.duration, self.paused).as_dict()

    def time_of(self, event: LogEvent) -> float:
        return (event.timestamp - self.t0) / 1e6

    def advance_to(self, t: float) -> int:
        """Feed every event up to log time ``t`` (clamped to the log) and tick the agent once per
        event time; returns how many were fed."""
        t = min(max(t, 0.0), self.duration)
        fed = 0
        while self._next < len(self.events) and self.time_of(self.events[self._next]) <= t:
            event = self.events[self._next]
            self.clock.t = self.time_of(event)
            self._feeder.publish(event.channel, event.data)
            self._next += 1
            fed += 1
            if self._next == len(self.events) or self.events[self._next].timestamp != event.timestamp:
                self.agent.tick(self.clock.t)
        self.clock.t = t
        self.agent.tick(t)
        return fed

    def advance(self, dt: float) -> int:
        """Move on ``dt`` log seconds unless paused."""
        return 0 if self.paused else self.advance_to(self.clock.t + dt)

    def seek(self, t: float) -> None:
        """Jump to log time ``t``; backwards means a new agent fed from the start."""
        if t >= self.clock.t:
            self.advance_to(t)
            return
        self.agent.link.close()
        self._build()
        self.advance_to(t)
        if self.on_rebuild is not None:
            self.on_rebuild(self.agent)

    def command(self, action: str, t: float | None) -> None:
        """A playback command from a view: pause, play or seek (to ``t``)."""
        if action == "pause":
            self.paused = True
        elif action == "play":
            self.paused = False
        elif action == "seek" and t is not None:
            self.seek(t)

    @property
    def done(self) -> bool:
        return self._next >= len(self.events)
