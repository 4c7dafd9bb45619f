"""A hostile publisher for the reliability scenarios: an outsider on the team's bus who does not
know the team key.

It listens to everything (to replay or alter what it hears) and publishes, on every team channel,
``rate`` packets per second of the clock:

- ``garbage``: random bytes and truncated copies of packets it heard (never decodable);
- ``bitflip``: the garbage plus copies of heard packets with one bit flipped (without a team key
  a flipped copy that still decodes cannot be told from the real message: LCM has no checksum);
- ``forge``: the bit-flipped garbage plus well-formed but forged messages: map updates in a
  teammate's name marking a 1 m free segment through the room (plain, and sealed with a wrong
  key), verbatim replays of heard packets, and heard envelopes with one payload byte altered.

Its draws come from its own ``random.Random(seed)``, so an attacked run is reproducible.
"""

from __future__ import annotations

import random
from collections.abc import Callable

from bt_nao.comms import channels, signing
from bt_nao.comms.bus import Bus
from bt_nao.comms.codec import update_to_msg
from bt_nao.geometry import Pose2D
from bt_nao.map.updates import MapUpdate, UpdateKind

MODES = ("garbage", "bitflip", "forge")
TEAM_CHANNELS = (channels.MAP, channels.NEGO, channels.CLAIM, channels.CONTROL, channels.CHAT,
                 channels.SYNC_DIGEST, channels.SYNC_TILES, channels.WALLS)
WRONG_KEY = b"not-the-team-key-0123456789"


class Attacker:
    """See the module docstring; call ``tick()`` regularly (it publishes what is due)."""

    def __init__(self, bus: Bus, mode: str = "garbage", rate: float = 50.0, seed: int = 0,
                 clock: Callable[[], float] | None = None, victim: str = "nao1") -> None:
        if mode not in MODES:
            raise ValueError(f"attacker mode {mode!r}: one of {', '.join(MODES)}")
        self.bus, self.mode, self.rate, self.victim = bus, mode, rate, victim
        self.clock = clock or (lambda: 0.0)
        self.rng = random.Random(f"attacker:{seed}")
        self.heard: dict[str, bytes] = {}
        self.channels: list[str] = list(TEAM_CHANNELS)
        self.sent = 0
        self._last = self.clock()
        self._due = 0.0
        self._seq = 1
        self._mine: set[bytes] = set()  # what we published lately: our echoes are not samples
        bus.subscribe(channels.ALL, self._hear)

    def _hear(self, channel: str, data: bytes) -> None:
        if not data or data in self._mine:
            return
        self.heard[channel] = data
        if channel not in self.channels:
            self.channels.append(channel)  # per-robot pose and tree channels, as they appear

    def _garbage(self, channel: str) -> bytes:
        rng = self.rng
        sample = self.heard.get(channel)
        kind = rng.randrange(2 if self.mode == "garbage" else 3) if sample else 0
        if kind == 0:
            return rng.randbytes(rng.randrange(0, 200))
        if kind == 1:
            return sample[: rng.randrange(len(sample))]  # LCM decoders reject a short message
        flipped = bytearray(sample)
        flipped[rng.randrange(len(flipped))] ^= 1 << rng.randrange(8)
        return bytes(flipped)

    def _forged_update(self) -> bytes:
        """A well-formed map update in the victim's name: 1 m of free ground somewhere."""
        x, y, theta = (self.rng.uniform(-2, 2) for _ in range(3))
        msg = update_to_msg(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(x + 1.0, y, theta), pose_from=Pose2D(x, y, theta)))
        msg.sender, msg.seq, msg.utime = self.victim, self._seq, int(self.clock() * 1e6)
        self._seq += 1
        return msg.encode()

    def _forgery(self, channel: str) -> tuple[str, bytes]:
        rng = self.rng
        choice = rng.randrange(4)
        sample = self.heard.get(channel)
        if choice == 0 or not sample:
            return channels.MAP, self._forged_update()
        if choice == 1:
            return channels.MAP, signing.seal(WRONG_KEY, channels.MAP, self._forged_update(), self.victim, 1 << 60)
        if choice == 2:
            return channel, sample  # a verbatim replay
        altered = bytearray(sample)
        altered[len(altered) // 2] ^= 0x01  # inside the payload of an envelope
        return channel, bytes(altered)

    def tick(self) -> None:
        """Hear what is pending, then publish what is due since the last tick."""
        self.bus.handle(0.0)
        now = self.clock()
        self._due += max(0.0, now - self._last) * self.rate
        self._last = now
        while self._due >= 1.0:
            self._due -= 1.0
            for channel in list(self.channels):
                if self.mode == "forge" and self.rng.random() < 0.5:
                    out_channel, data = self._forgery(channel)
                else:
                    out_channel, data = channel, self._garbage(channel)
                if len(self._mine) > 4096:
                    self._mine.clear()
                self._mine.add(data)
                self.bus.publish(out_channel, data)
                self.sent += 1

    def close(self) -> None:
        self.bus.close()
