"""Between the map layer's ``MapUpdate`` and the wire's ``map_update_t``, and every message's
text form (as the source document writes it) for the spy, the logs and the chat window.

The round trip ``msg_to_update(update_to_msg(u)) == u`` is exact: poses and sizes are doubles
on the wire and an infinite sonar distance stays infinite.
"""

from __future__ import annotations

import math

from bt_nao.geometry import Pose2D
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs import bt_nao_msgs as m

_STEP_NAMES = {m.negotiation_t.INIT_NEGO: "INIT_NEGO", m.negotiation_t.STEP2: "STEP2", m.negotiation_t.READY: "READY",
               m.negotiation_t.WELCOME: "WELCOME"}


def pose_to_msg(pose: Pose2D) -> m.pose2d_t:
    msg = m.pose2d_t()
    msg.x, msg.y, msg.theta = float(pose.x), float(pose.y), float(pose.theta)
    return msg


def msg_to_pose(msg: m.pose2d_t) -> Pose2D:
    return Pose2D(msg.x, msg.y, msg.theta)


def update_to_msg(update: MapUpdate) -> m.map_update_t:
    """The wire form of ``update`` (sender, seq and utime are left for the Link to fill)."""
    msg = m.map_update_t()
    msg.kind = int(update.kind)
    msg.pose = pose_to_msg(update.pose)
    msg.has_pose_from = update.pose_from is not None
    msg.pose_from = pose_to_msg(update.pose_from or Pose2D())
    msg.d_left, msg.d_right = float(update.d_left), float(update.d_right)
    msg.width, msg.length, msg.reach = float(update.width), float(update.length), float(update.reach)
    return msg


def msg_to_update(msg: m.map_update_t) -> MapUpdate:
    """The ``MapUpdate`` a received message carries; ValueError for an unknown kind (the map's
    writers validate the geometry)."""
    try:
        kind = UpdateKind(msg.kind)
    except ValueError:
        raise ValueError(f"map_update_t from {msg.sender!r}: unknown kind {msg.kind}") from None
    return MapUpdate(
        kind=kind,
        pose=msg_to_pose(msg.pose),
        pose_from=msg_to_pose(msg.pose_from) if msg.has_pose_from else None,
        d_left=msg.d_left,
        d_right=msg.d_right,
        width=msg.width,
        length=msg.length,
        reach=msg.reach,
    )


def _pose_text(p: m.pose2d_t) -> str:
    return f"({p.x:.2f},{p.y:.2f},{math.degrees(p.theta):.0f})"


def _negotiation_text(msg: m.negotiation_t) -> str:
    name = _STEP_NAMES.get(msg.step, f"NEGO?{msg.step}")
    if msg.step == m.negotiation_t.INIT_NEGO:
        return f"INIT_NEGO {_pose_text(msg.odom_pose)}"
    if msg.step == m.negotiation_t.STEP2:
        return f"STEP2 {msg.number}"
    if msg.step == m.negotiation_t.WELCOME:
        return f"WELCOME winner {msg.winner} from {_pose_text(msg.odom_pose)}"
    return name


def _text(msg: object) -> str:
    if isinstance(msg, m.map_update_t):
        try:
            return msg_to_update(msg).text()
        except ValueError as exc:
            return str(exc)
    if isinstance(msg, m.negotiation_t):
        return _negotiation_text(msg)
    if isinstance(msg, m.robot_pose_t):
        where = _pose_text(msg.map_pose) if msg.map_valid else f"odom {_pose_text(msg.odom_pose)}"
        return f"{msg.state} at {where}"
    if isinstance(msg, m.tree_status_t):
        if not msg.full:
            return f"tick {msg.tick_count}, delta: {msg.num_changes} of {msg.tree_nodes} nodes changed since #{msg.snapshot}"
        running = [n.name for n in msg.nodes if n.status == "RUNNING"]
        return f"tick {msg.tick_count}, full #{msg.snapshot}: {msg.num_nodes} nodes" + (f", running {running[-1]}" if running else "")
    if isinstance(msg, m.chat_t):
        return f"to {msg.recipient}: {msg.text}"
    if isinstance(msg, m.control_t):
        return f"{msg.command} {msg.recipient}" + (f" {msg.argument}" if msg.argument else "")
    if isinstance(msg, m.target_claim_t):
        verb = "RELEASE" if msg.release else "CLAIM"
        return f"{verb} ({msg.ci},{msg.cj}) utility {msg.utility:.2f}"
    if isinstance(msg, m.map_digest_t):
        return (f"DIGEST {msg.num_tiles} of {msg.total_tiles} tiles" if msg.parts else f"SUMMARY {msg.total_tiles} tiles") + f" root {msg.root & 0xFFFFFFFF:08x}"
    if isinstance(msg, m.map_tiles_t):
        keys = " ".join(f"({t.tx},{t.ty})" for t in msg.tiles[:4])
        return f"TILES {msg.num_tiles}: {keys}" + (" ..." if msg.num_tiles > 4 else "")
    if isinstance(msg, m.walls_t):
        dirs = " ".join(f"{math.degrees(d):.2f}" for d in msg.directions[:4])
        return f"WALLS in {msg.frame}'s frame: {msg.num_directions} directions ({dirs} deg), {msg.num_lines} lines"
    if isinstance(msg, m.signed_t):
        return f"SIGNED seq {msg.seq}, {msg.size} bytes"
    return type(msg).__name__


def text_of(channel: str, msg: object) -> str:
    """The one-line text form of ``msg`` as heard on ``channel``: the source's words for the
    COORDINATION and NEGOTIATION messages (``FREE from X1 to X2``, ``INIT_NEGO X``, ``STEP2
    NUM``, ``READY``), a short summary for the others, prefixed with the sender when known."""
    sender = getattr(msg, "sender", "")
    body = _text(msg)
    return f"{sender}: {body}" if sender else body
