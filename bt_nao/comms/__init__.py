"""Messaging between agents: LCM types on named channels (see docs/protocol.md).

- ``bus``: the Bus protocol (bytes on channels); ``lcm_bus`` (UDP multicast) and ``loopback``
  (in process, seeded faults) implement it; ``buses`` imports both plus ``open_bus``.
- ``link``: an agent's typed connection (fills sender/seq/utime, signs, decodes, counts).
- ``channels``: channel names; ``types``: the generated classes by fingerprint.
- ``codec``: MapUpdate <-> map_update_t and every message's text form.
- ``sync``: anti-entropy map sync; ``signing``: the optional team key.
- ``logfile``: LCM event logs (writer, tolerant reader, recording bus tap).
"""
