"""``HOST:PORT`` flags (``--web``, ``--foxglove``): parsed once, with a one-line error."""

from __future__ import annotations

from bt_nao.errors import InputError

DEFAULT_HOST = "127.0.0.1"  # loopback unless the user names another address


def parse_address(flag: str, value: str) -> tuple[str, int]:
    """``(host, port)`` from ``HOST:PORT`` or ``:PORT`` (loopback); InputError naming the flag
    for anything else. Port 0 asks the system for a free port."""
    host, sep, port_text = value.rpartition(":")
    if not sep:
        raise InputError(f"{flag} {value!r}: expected HOST:PORT, e.g. 127.0.0.1:8080")
    host = host.strip("[]") or DEFAULT_HOST
    try:
        port = int(port_text)
    except ValueError:
        raise InputError(f"{flag} {value!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise InputError(f"{flag} {value!r}: port must be 0 to 65535, got {port}")
    if any(c.isspace() for c in host):
        raise InputError(f"{flag} {value!r}: host {host!r} is not an address")
    return host, port
