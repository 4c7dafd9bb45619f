"""An in-process bus network with deterministic faults, for tests and the simulation.

``LoopbackNetwork`` moves the same encoded bytes as LCM between named endpoints. Faults (loss,
duplication, reordering, delay) are drawn from one ``random.Random(seed)`` in publication order,
so a single-threaded run with a given seed and clock is exactly reproducible. Delays are in the
clock's time: the simulation passes its simulated clock, so a 50 ms delay is 50 simulated ms.

As with LCM udpm, every endpoint hears its own publications (immediately and never lost: a host
does not lose its own multicast loop-back); faults apply between distinct endpoints only.
"""

from __future__ import annotations

import heapq
import itertools
import random
import re
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field

from bt_nao.comms.bus import Handler


@dataclass
class LoopbackSubscription:
    channel_pattern: str
    handler: Handler
    regex: re.Pattern[str] = field(repr=False)


@dataclass
class NetworkStats:
    """What the network did to the packets sent between distinct endpoints."""

    sent: int = 0
    lost: int = 0
    duplicated: int = 0
    reordered: int = 0
    partitioned: int = 0
    queued: int = 0  # copies put in an inbox (own echoes included)


class LoopbackBus:
    """One agent's endpoint on a ``LoopbackNetwork`` (implements the Bus protocol)."""

    def __init__(self, network: LoopbackNetwork, name: str) -> None:
        self.network = network
        self.name = name
        self._subs: list[LoopbackSubscription] = []
        # (deliver_time, order, channel, data); order breaks ties in publication order
        self._inbox: list[tuple[float, int, str, bytes]] = []
        self.closed = False

    def publish(self, channel: str, data: bytes) -> None:
        if self.closed:
            raise RuntimeError(f"loopback endpoint {self.name!r} is closed")
        self.network._publish(self, channel, bytes(data))

    def subscribe(self, pattern: str, handler: Handler) -> LoopbackSubscription:
        # LCM matches the whole channel name against the regex
        sub = LoopbackSubscription(pattern, handler, re.compile(pattern))
        with self.network._lock:
            self._subs.append(sub)
        return sub

    def unsubscribe(self, subscription: LoopbackSubscription) -> None:
        with self.network._lock:
            if subscription in self._subs:
                self._subs.remove(subscription)

    def pending(self) -> int:
        """How many packets are queued for this endpoint (deliverable now or later)."""
        return len(self._inbox)

    def handle(self, timeout: float = 0.0) -> int:
        """Dispatch the packets deliverable now (in delivery-time order); if there are none,
        wait up to ``timeout`` wall seconds for one (only useful with the wall clock and a
        publisher in another thread; with a simulated clock pass 0, as time does not move while
        we wait). Returns how many packets were dispatched. Packets published
        by the handlers themselves wait for the next call, so an echo can never loop forever."""
        net = self.network
        deadline = time.monotonic() + max(0.0, timeout)
        with net._cond:
            due = self._take_due()
            while not due and not self.closed and time.monotonic() < deadline:
                net._cond.wait(min(0.01, max(0.0, deadline - time.monotonic())))
                due = self._take_due()
            subs = list(self._subs)
        for channel, data in due:
            for sub in subs:
                if sub.regex.fullmatch(channel):
                    sub.handler(channel, data)
        return len(due)

    def _take_due(self) -> list[tuple[str, bytes]]:
        now = self.network.clock()
        due = []
        while self._inbox and self._inbox[0][0] <= now:
            _, _, channel, data = heapq.heappop(self._inbox)
            due.append((channel, data))
        return due

    def close(self) -> None:
        self.network._remove(self)
        self.closed = True


class LoopbackNetwork:
    """Endpoints that hear each other's publications, with seeded faults.

    ``loss``, ``duplicate`` and ``reorder`` are per-packet probabilities; ``delay`` is the base
    latency in the clock's seconds. A reordered packet is held back by an extra random delay of
    up to ``reorder_window`` (default: 2 x delay, at least 50 ms) so later packets overtake it.
    """

    def __init__(
        self,
        seed: int = 0,
        loss: float = 0.0,
        duplicate: float = 0.0,
        reorder: float = 0.0,
        delay: float = 0.0,
        clock: Callable[[], float] | None = None,
        reorder_window: float | None = None,
    ) -> None:
        for name, p in (("loss", loss), ("duplicate", duplicate), ("reorder", reorder)):
            if not 0.0 <= p <= 1.0:
                raise ValueError(f"LoopbackNetwork {name}={p}: must be a probability in [0, 1]")
        if delay < 0:
            raise ValueError(f"LoopbackNetwork delay={delay}: must be >= 0")
        self.loss, self.duplicate, self.reorder, self.delay = loss, duplicate, reorder, delay
        self.reorder_window = max(2 * delay, 0.05) if reorder_window is None else reorder_window
        self.clock: Callable[[], float] = clock or time.monotonic
        self.stats = NetworkStats()
        self._rng = random.Random(seed)
        self._order = itertools.count()
        self._endpoints: list[LoopbackBus] = []
        self._group_of: dict[str, int] | None = None
        self._lock = threading.RLock()
        self._cond = threading.Condition(self._lock)
        #: targeted loss for tests: ``drop(source, dest, channel, data)`` True loses that copy
        #: (counted as lost; drawn after the seeded faults, so it does not shift them)
        self.drop: Callable[[str, str, str, bytes], bool] | None = None

    def endpoint(self, agent_name: str) -> LoopbackBus:
        """A new endpoint named ``agent_name`` (the name partitions refer to)."""
        bus = LoopbackBus(self, agent_name)
        with self._lock:
            self._endpoints.append(bus)
        return bus

    def partition(self, groups: Iterable[Iterable[str]]) -> None:
        """Cut the network: from now on only endpoints in the same group hear each other.
        Endpoints named in no group form one more group together. Packets already in flight
        are still delivered."""
        group_of: dict[str, int] = {}
        for index, group in enumerate(groups):
            for name in group:
                if name in group_of:
                    raise ValueError(f"partition: {name!r} is in two groups")
                group_of[name] = index
        with self._lock:
            self._group_of = group_of

    def heal(self) -> None:
        """Undo ``partition``: everyone hears everyone again."""
        with self._lock:
            self._group_of = None

    def _connected(self, a: str, b: str) -> bool:
        if self._group_of is None:
            return True
        return self._group_of.get(a, -1) == self._group_of.get(b, -1)

    def _publish(self, source: LoopbackBus, channel: str, data: bytes) -> None:
        with self._cond:
            now = self.clock()
            for dest in self._endpoints:
                if dest is source:
                    self._enqueue(dest, now, channel, data)
                    continue
                self.stats.sent += 1
                if not self._connected(source.name, dest.name):
                    self.stats.partitioned += 1
                    continue
                # always draw the same numbers per packet, so one fault does not shift the others
                lost, dup, reorder, extra = (
                    self._rng.random() < self.loss,
                    self._rng.random() < self.duplicate,
                    self._rng.random() < self.reorder,
                    self._rng.random() * self.reorder_window,
                )
                if lost or (self.drop is not None and self.drop(source.name, dest.name, channel, data)):
                    self.stats.lost += 1
                    continue
                when = now + self.delay
                if reorder:
                    self.stats.reordered += 1
                    when += extra
                self._enqueue(dest, when, channel, data)
                if dup:
                    self.stats.duplicated += 1
                    self._enqueue(dest, when + self.delay * 0.5, channel, data)
            self._cond.notify_all()

    def _enqueue(self, dest: LoopbackBus, when: float, channel: str, data: bytes) -> None:
        heapq.heappush(dest._inbox, (when, next(self._order), channel, data))
        self.stats.queued += 1

    def _remove(self, bus: LoopbackBus) -> None:
        with self._cond:
            if bus in self._endpoints:
                self._endpoints.remove(bus)
            bus._inbox.clear()
            self._cond.notify_all()
