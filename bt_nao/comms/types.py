"""The generated message classes, by name and by fingerprint.

The first 8 bytes of every encoded LCM message are its type's fingerprint; ``type_of`` maps them
back to the class, which is how the spy, the recorder and the replay recognise what they hear.
"""

from __future__ import annotations

from bt_nao.msgs import bt_nao_msgs as m

#: every top-level message type of the team (nested-only types such as pose2d_t included: they
#: have fingerprints too and a foreign tool could publish one)
ALL_TYPES: tuple[type, ...] = (
    m.chat_t,
    m.control_t,
    m.map_digest_t,
    m.map_tile_t,
    m.map_tiles_t,
    m.map_update_t,
    m.negotiation_t,
    m.pose2d_t,
    m.robot_pose_t,
    m.signed_t,
    m.target_claim_t,
    m.tree_node_t,
    m.tree_status_t,
    m.walls_t,
)

BY_FINGERPRINT: dict[bytes, type] = {t._get_packed_fingerprint(): t for t in ALL_TYPES}
BY_NAME: dict[str, type] = {t.__name__: t for t in ALL_TYPES}


def fingerprint(msg_type: type) -> bytes:
    """The 8-byte packed fingerprint that starts every encoding of ``msg_type``."""
    return msg_type._get_packed_fingerprint()


def type_of(data: bytes) -> type | None:
    """The message class whose fingerprint starts ``data``, None if it is not one of ours."""
    return BY_FINGERPRINT.get(bytes(data[:8]))


def decode_strict(msg_type: type, data: bytes):
    """Decode ``data`` as ``msg_type``; return the message.

    Raises ValueError for a wrong fingerprint and for bytes that are truncated, trail the
    message or are not its canonical encoding (generated decoders silently accept a short
    string or byte array, so the message is re-encoded and compared, and every array's length
    checked against its length field), struct.error for garbage.
    """
    data = bytes(data)
    msg = msg_type.decode(data)
    if msg.encode() != data:
        raise ValueError(f"{msg_type.__name__}: {len(data)} bytes are not a whole, canonical message")
    _check_lengths(msg)
    return msg


def _check_lengths(msg) -> None:
    """ValueError if a variable-length array is shorter than its length field says. A byte
    array cut at the end of a packet decodes short and re-encodes to the same short bytes
    (the encoder writes the length field and whatever bytes there are), so the canonical
    check alone lets a truncated packet through."""
    for name, dims in zip(msg.__slots__, msg.__dimensions__, strict=True):
        value = getattr(msg, name)
        if dims:
            for dim in dims[:1]:
                expected = getattr(msg, dim) if isinstance(dim, str) else dim
                if len(value) != expected:
                    raise ValueError(f"{type(msg).__name__}.{name}: {len(value)} items, the message says {expected}")
            items = value
        else:
            items = [value]
        for item in items:
            if hasattr(item, "__dimensions__"):
                _check_lengths(item)
