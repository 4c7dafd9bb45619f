"""The bus interface: encoded LCM bytes on named channels.

Both implementations (``LcmBus`` over UDP multicast, ``LoopbackBus`` in process) move the same
encoded bytes, so the loopback bus exercises the same codec as the network.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

Handler = Callable[[str, bytes], None]


class Subscription(Protocol):
    channel_pattern: str


class Bus(Protocol):
    """Publish bytes on a channel; subscribe a handler to a channel regex; handle what is pending."""

    def publish(self, channel: str, data: bytes) -> None: ...

    def subscribe(self, pattern: str, handler: Handler) -> Subscription: ...

    def unsubscribe(self, subscription: Subscription) -> None: ...

    def handle(self, timeout: float = 0.0) -> int:
        """Dispatch pending messages to their handlers, waiting at most ``timeout`` seconds for
        the first; return how many were dispatched."""
        ...

    def close(self) -> None: ...
