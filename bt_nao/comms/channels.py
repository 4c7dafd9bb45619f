"""LCM channel names of the team (each at most 63 characters, the LCM limit).

One channel per message family; per-robot channels end with the robot's name so a spy or a
recorder can select one robot with a regex (``BTNAO_POSE_.*``).
"""

from __future__ import annotations

import re

PREFIX = "BTNAO_"
MAP = "BTNAO_MAP"  # map_update_t: COORDINATION messages
NEGO = "BTNAO_NEGO"  # negotiation_t
CHAT = "BTNAO_CHAT"  # chat_t
CONTROL = "BTNAO_CONTROL"  # control_t
CLAIM = "BTNAO_CLAIM"  # target_claim_t
SYNC_DIGEST = "BTNAO_SYNC_DIGEST"  # map_digest_t
SYNC_TILES = "BTNAO_SYNC_TILES"  # map_tiles_t
POSE_PREFIX = "BTNAO_POSE_"  # robot_pose_t, + robot name
WALLS = "BTNAO_WALLS"  # walls_t
TREE_PREFIX = "BTNAO_TREE_"  # tree_status_t, + robot name

ALL = PREFIX + ".*"  # regex matching every team channel
POSE_ALL = POSE_PREFIX + ".*"
TREE_ALL = TREE_PREFIX + ".*"
POSE_PATTERN = POSE_ALL  # aliases used by the agents
TREE_PATTERN = TREE_ALL

MAX_CHANNEL_LENGTH = 63
_NAME = re.compile(r"[A-Za-z0-9_.\-]+")


def check_channel(channel: str) -> str:
    """Return ``channel`` unchanged; raise ValueError if LCM cannot carry it."""
    if not channel or len(channel) > MAX_CHANNEL_LENGTH:
        raise ValueError(f"LCM channel {channel!r}: must be 1 to {MAX_CHANNEL_LENGTH} characters")
    return channel


def _per_robot(prefix: str, robot: str) -> str:
    if not _NAME.fullmatch(robot):
        raise ValueError(f"robot name {robot!r}: use letters, digits, '_', '-' or '.'")
    return check_channel(prefix + robot)


def pose_channel(robot: str) -> str:
    """The robot_pose_t channel of ``robot``; ValueError for a name LCM cannot carry."""
    return _per_robot(POSE_PREFIX, robot)


def tree_channel(robot: str) -> str:
    """The tree_status_t channel of ``robot``; ValueError for a name LCM cannot carry."""
    return _per_robot(TREE_PREFIX, robot)


def robot_of(channel: str) -> str | None:
    """The robot name of a per-robot channel, None for a team-wide one."""
    for prefix in (POSE_PREFIX, TREE_PREFIX):
        if channel.startswith(prefix) and len(channel) > len(prefix):
            return channel[len(prefix) :]
    return None
