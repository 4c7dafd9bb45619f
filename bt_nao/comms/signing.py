"""Optional team authentication: HMAC-SHA256 envelopes and a replay window.

With a team key every message travels inside a ``signed_t`` envelope on its own channel. The tag
is HMAC-SHA256(key, len-prefixed channel | payload | sender | seq), so a tag copied to another
channel, another sender or another sequence number does not verify. Each sender numbers its
envelopes with one strictly increasing counter that starts at its clock in microseconds (so an
agent that restarts continues above its old numbers); a receiver keeps, per sender, the highest
number seen and a bitmap of the ``window`` numbers below it, and drops anything older than the
window or seen before. Reordering within the window is therefore accepted, replays are not.

The threat model (docs/protocol.md): an outsider on the same LAN segment who can inject, replay,
drop or reorder packets but does not know the key. Not covered: confidentiality (payloads are in
clear), a malicious team member (the key is shared), denial of service by flooding.
"""

from __future__ import annotations

import hashlib
import hmac
import os
import struct
from dataclasses import dataclass
from pathlib import Path

from bt_nao.errors import InputError
from bt_nao.msgs.bt_nao_msgs import signed_t

KEY_ENV = "BTNAO_TEAM_KEY"
TAG_BYTES = 32
ENVELOPE_FINGERPRINT = signed_t._get_packed_fingerprint()


def load_key(key_file: str | os.PathLike[str] | None = None, env: dict[str, str] | None = None) -> bytes | None:
    """The team key: the stripped bytes of ``key_file`` if given, else the ``BTNAO_TEAM_KEY``
    environment variable, else None (no authentication). InputError for an unreadable or empty
    key file, or a key shorter than 16 bytes."""
    env = os.environ if env is None else env
    if key_file is not None:
        path = Path(key_file)
        try:
            key = path.read_bytes().strip()
        except OSError as exc:
            raise InputError(f"{path}: cannot read the team key: {exc.strerror}") from exc
        source = str(path)
    elif env.get(KEY_ENV):
        key, source = env[KEY_ENV].encode(), f"${KEY_ENV}"
    else:
        return None
    if len(key) < 16:
        raise InputError(f"{source}: team key: {len(key)} bytes, need at least 16")
    return key


def tag_of(key: bytes, channel: str, payload: bytes, sender: str, seq: int) -> bytes:
    """The 32-byte HMAC-SHA256 tag of one envelope."""
    mac = hmac.new(key, digestmod=hashlib.sha256)
    for part in (channel.encode(), payload, sender.encode()):
        mac.update(struct.pack(">I", len(part)))  # length prefixes: no ambiguity between fields
        mac.update(part)
    mac.update(struct.pack(">q", seq))
    return mac.digest()


def seal(key: bytes, channel: str, payload: bytes, sender: str, seq: int) -> bytes:
    """The encoded ``signed_t`` envelope carrying ``payload``."""
    env = signed_t()
    env.sender, env.seq = sender, seq
    env.size, env.payload = len(payload), payload
    env.tag = tag_of(key, channel, payload, sender, seq)
    return env.encode()


def is_envelope(data: bytes) -> bool:
    return data[:8] == ENVELOPE_FINGERPRINT


def open_envelope(data: bytes) -> signed_t:
    """Decode an envelope; ValueError/struct.error if it is malformed or truncated."""
    env = signed_t.decode(data)
    if len(env.payload) != env.size or len(env.tag) != TAG_BYTES:
        raise ValueError("signed_t: truncated")
    return env


def verify(key: bytes, channel: str, env: signed_t) -> bool:
    """True when the envelope's tag is valid for this channel (constant-time comparison)."""
    return hmac.compare_digest(bytes(env.tag), tag_of(key, channel, bytes(env.payload), env.sender, env.seq))


@dataclass
class _SenderWindow:
    highest: int
    seen: int  # bit i set: highest - i was seen


class ReplayWindow:
    """Per-sender sliding window over sequence numbers (like IPsec's anti-replay window)."""

    def __init__(self, window: int = 256) -> None:
        if window < 1:
            raise ValueError("replay window must be >= 1")
        self.window = window
        self._senders: dict[str, _SenderWindow] = {}

    def accept(self, sender: str, seq: int) -> bool:
        """Record ``seq`` from ``sender``; return False if it is a replay (seen already) or older
        than the window below the highest number seen from that sender."""
        state = self._senders.get(sender)
        if state is None:
            self._senders[sender] = _SenderWindow(seq, 1)
            return True
        if seq > state.highest:
            shift = seq - state.highest
            state.seen = ((state.seen << shift) | 1) & ((1 << self.window) - 1) if shift < self.window else 1
            state.highest = seq
            return True
        offset = state.highest - seq
        if offset >= self.window or state.seen >> offset & 1:
            return False
        state.seen |= 1 << offset
        return True
