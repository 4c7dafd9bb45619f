"""The Bus over real LCM (UDP multicast), and ``open_bus`` which picks a bus by name.

The URL always carries a ``recv_buf_size`` (2 MiB unless given) so bursts of sync tiles are not
dropped by a small default socket buffer. ``ttl=0`` keeps every packet on this host.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from urllib.parse import parse_qsl, urlencode, urlsplit, urlunsplit

import lcm

from bt_nao.comms.bus import Bus, Handler
from bt_nao.comms.loopback import LoopbackNetwork

log = logging.getLogger(__name__)

DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"
RECV_BUF_SIZE = 2 * 1024 * 1024
MULTICAST_FIX = (
    "LCM could not open UDP multicast on {url}: {error}. Give the loopback interface a multicast "
    "route: `sudo ip route add 224.0.0.0/4 dev lo` (and `sudo ip link set lo multicast on`), "
    "or use --bus loopback"
)


class MulticastUnavailable(RuntimeError):
    """LCM could not open its multicast socket; the message says how to fix it."""


def with_recv_buf(url: str, size: int = RECV_BUF_SIZE) -> str:
    """``url`` with a ``recv_buf_size`` query parameter added when it has none."""
    parts = urlsplit(url)
    query = parse_qsl(parts.query, keep_blank_values=True)
    if parts.scheme == "udpm" and not any(k == "recv_buf_size" for k, _ in query):
        query.append(("recv_buf_size", str(size)))
    return urlunsplit(parts._replace(query=urlencode(query)))


@dataclass(frozen=True)
class LcmSubscription:
    channel_pattern: str
    lcm_subscription: lcm.LCMSubscription


MAX_BATCH = 1000  # packets one handle() call dispatches at most

class LcmBus:
    """The Bus protocol over ``lcm.LCM``. Raises ``MulticastUnavailable`` if the URL cannot be
    opened (the message names the fix)."""

    def __init__(self, url: str = DEFAULT_LCM_URL, allow_fallback: bool = False) -> None:
        # allow_fallback is honoured by open_bus, which can return another kind of bus
        self.url = with_recv_buf(url)
        try:
            self._lcm = lcm.LCM(self.url)
        except Exception as exc:  # the binding raises RuntimeError with the C library's reason
            raise MulticastUnavailable(MULTICAST_FIX.format(url=self.url, error=exc)) from exc
        self.closed = False

    def fileno(self) -> int:
        """The socket to select() on for incoming messages."""
        return self._lcm.fileno()

    def publish(self, channel: str, data: bytes) -> None:
        try:
            self._lcm.publish(channel, bytes(data))
        except OSError as exc:
            raise MulticastUnavailable(MULTICAST_FIX.format(url=self.url, error=exc)) from exc

    def subscribe(self, pattern: str, handler: Handler) -> LcmSubscription:
        return LcmSubscription(pattern, self._lcm.subscribe(pattern, handler))

    def unsubscribe(self, subscription: LcmSubscription) -> None:
        if self._lcm is not None:
            self._lcm.unsubscribe(subscription.lcm_subscription)

    def handle(self, timeout: float = 0.0) -> int:
        """Dispatch the messages already received (at most ``MAX_BATCH``, so a flood arriving
        faster than we handle it cannot keep the caller here for ever), waiting up to
        ``timeout`` s for the first; return how many were dispatched. A signal arriving during
        the wait ends it early."""
        count = 0
        wait_ms = max(0, int(round(timeout * 1000)))
        while count < MAX_BATCH and self._wait_one(wait_ms):
            count += 1
            wait_ms = 0  # then drain what is already queued, without waiting
        return count

    def _wait_one(self, wait_ms: int) -> bool:
        try:
            return self._lcm.handle_timeout(wait_ms) > 0
        except OSError:
            # the C call's select() was interrupted by a signal (EINTR): nothing was handled, and
            # the caller's signal handler has run; a broken socket would fail on publish too
            return False

    def close(self) -> None:
        # lcm.LCM has no close(); dropping the last reference closes the sockets
        self.closed = True
        self._lcm = None  # type: ignore[assignment]


_fallback_network: LoopbackNetwork | None = None


def shared_loopback_network() -> LoopbackNetwork:
    """The process-wide loopback network that fallback buses share (so agents in one process
    that all fell back still hear each other)."""
    global _fallback_network
    if _fallback_network is None:
        _fallback_network = LoopbackNetwork()
    return _fallback_network


def open_bus(
    name: str,
    url: str = DEFAULT_LCM_URL,
    allow_fallback: bool = False,
    network: LoopbackNetwork | None = None,
    agent: str = "agent",
) -> Bus:
    """A bus by name: ``"lcm"`` (UDP multicast at ``url``) or ``"loopback"`` (an endpoint named
    ``agent`` on ``network``, or on the process-wide shared network if None). With
    ``allow_fallback``, an LCM bus that cannot open multicast logs a warning and returns the
    loopback endpoint instead; without it ``MulticastUnavailable`` is raised. ValueError for an
    unknown name."""
    if name == "loopback":
        return (network or shared_loopback_network()).endpoint(agent)
    if name != "lcm":
        raise ValueError(f"bus {name!r}: expected 'lcm' or 'loopback'")
    try:
        return LcmBus(url)
    except MulticastUnavailable as exc:
        if not allow_fallback:
            raise
        log.warning("%s; falling back to the in-process loopback bus", exc)
        return (network or shared_loopback_network()).endpoint(agent)
