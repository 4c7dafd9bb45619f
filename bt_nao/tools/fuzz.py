"""Fuzz targets: every decoder and loader fed mutated, truncated and random bytes.

A ``Target`` takes one input (bytes) and returns True if it was accepted, False if it was
rejected the documented way (a counted rejection on the bus, an ``InputError`` from a loader);
anything else it raises is a crash. The targets:

- ``packet:<type>``: an LCM packet of that message type published on its channel to a real robot
  agent (one DART body), a control agent and a keyed link (the team-key path), handled by them;
  rejected when no link delivered it (undecodable or unsigned), a crash when a handler raised;
- ``room``: a room file (``dart_sim.rooms.load_room``: JSON parsing and the room checks);
- ``map_yaml`` / ``map_pgm``: the map_server pair (``bt_nao.map.io.load_map_yaml``), one file
  mutated at a time;
- ``tree``: a BehaviorTree.CPP XML file (``bt_nao.behaviours.loader.check_file``);
- ``log``: an LCM event log (``bt_nao.comms.logfile.read_log``, every event read).

``mutate(rng, seed)`` makes one input from a valid one: bit flips, truncation, byte insertions,
overwrites, splices, or plain random bytes. The bench (``bench/fuzz_bench.py``) drives it with
``random.Random``; the tests drive the same targets with hypothesis.
"""

from __future__ import annotations

import random
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from bt_nao.agents.control import ControlAgent
from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.loader import check_file, default_tree_path
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import LogWriter, read_log
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.comms.types import ALL_TYPES
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap, load_map_yaml, save_map_yaml
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs import bt_nao_msgs as m
from dart_sim.rooms import DEFAULT_ROOM_PATH, load_room
from dart_sim.world import SimConfig, SimWorld

#: the channel each message type travels on (nested-only types go where a foreign tool might put them)
CHANNEL_OF: dict[type, str] = {
    m.map_update_t: channels.MAP, m.negotiation_t: channels.NEGO, m.control_t: channels.CONTROL,
    m.target_claim_t: channels.CLAIM, m.map_digest_t: channels.SYNC_DIGEST, m.map_tiles_t: channels.SYNC_TILES,
    m.robot_pose_t: channels.pose_channel("nao2"), m.tree_status_t: channels.tree_channel("nao2"),
    m.chat_t: channels.CHAT, m.signed_t: channels.MAP, m.pose2d_t: channels.MAP, m.map_tile_t: channels.SYNC_TILES,
    m.tree_node_t: channels.tree_channel("nao2"), m.walls_t: channels.WALLS,
}
KEY = b"fuzz-team-key-0123456789"
FILE_TARGETS = ("room", "map_yaml", "map_pgm", "tree", "log")
TARGET_NAMES = tuple(f"packet:{t.__name__}" for t in ALL_TYPES) + FILE_TARGETS


def mutate(rng: random.Random, seed: bytes) -> bytes:
    """One fuzz input derived from ``seed`` (see the module docstring)."""
    data = bytearray(seed)
    for _ in range(rng.choice((1, 1, 1, 2, 3, 8))):
        op = rng.randrange(7)
        if op == 0 and data:  # flip one bit
            data[rng.randrange(len(data))] ^= 1 << rng.randrange(8)
        elif op == 1 and data:  # truncate
            del data[rng.randrange(len(data)):]
        elif op == 2:  # insert random bytes
            at = rng.randrange(len(data) + 1)
            data[at:at] = rng.randbytes(rng.randrange(1, 16))
        elif op == 3 and data:  # overwrite with an extreme byte
            data[rng.randrange(len(data))] = rng.choice((0x00, 0x7F, 0x80, 0xFF))
        elif op == 4 and len(data) > 2:  # duplicate a slice
            i = rng.randrange(len(data) - 1)
            j = rng.randrange(i + 1, len(data))
            at = rng.randrange(len(data))
            data[at:at] = data[i:j]
        elif op == 5 and data:  # delete a slice
            i = rng.randrange(len(data))
            del data[i:i + rng.randrange(1, 32)]
        elif op == 6:  # random bytes instead
            return rng.randbytes(rng.randrange(0, 256))
    return bytes(data)


@dataclass
class Target:
    name: str
    seeds: list[bytes]
    run: Callable[[bytes], bool]


def _sample_messages() -> dict[type, bytes]:
    """A valid, non-trivial encoding of every message type."""
    from bt_nao.comms import signing
    from bt_nao.comms.codec import pose_to_msg, update_to_msg
    from bt_nao.comms.sync import encode_tile, pack_tiles

    out: dict[type, object] = {}
    upd = update_to_msg(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1.0, 0.2, 0.1), pose_from=Pose2D(0.2, 0.2, 0.1)))
    upd.sender, upd.seq = "nao2", 3
    out[m.map_update_t] = upd
    nego = m.negotiation_t()
    nego.sender, nego.step, nego.odom_pose, nego.number, nego.winner = "nao2", 1, pose_to_msg(Pose2D(0.3, 0.1, 0.2)), 77, ""
    out[m.negotiation_t] = nego
    ctl = m.control_t()
    ctl.sender, ctl.command, ctl.recipient = "control", "start", "all"
    out[m.control_t] = ctl
    claim = m.target_claim_t()
    claim.sender, claim.ci, claim.cj, claim.expiry_utime, claim.utility = "nao2", 3, 4, 60_000_000, 1.5
    out[m.target_claim_t] = claim
    digest = m.map_digest_t()
    digest.sender, digest.tile_cells, digest.root, digest.total_tiles = "nao2", 120, 12345, 2
    digest.part, digest.parts, digest.num_tiles, digest.tx, digest.ty, digest.digest = 1, 1, 2, [0, 1], [0, 0], [7, -9]
    out[m.map_digest_t] = digest
    grid = TiledMap()
    grid.merge_array(0, 0, np.full((50, 50), Cell.O, dtype=np.uint8))
    tiles = pack_tiles(120, [encode_tile(k, grid.tile(k)) for k in grid.tile_keys()])[0]
    tiles.sender = "nao2"
    out[m.map_tiles_t] = tiles
    out[m.map_tile_t] = tiles.tiles[0]
    pose = m.robot_pose_t()
    pose.sender, pose.state, pose.map_valid = "nao2", "Survey", True
    pose.map_pose, pose.odom_pose = pose_to_msg(Pose2D(1, 2, 0.5)), pose_to_msg(Pose2D(0.1, 0.2, 0.3))
    out[m.robot_pose_t] = pose
    node = m.tree_node_t()
    node.id, node.parent_id, node.name, node.type, node.status, node.feedback = 0, -1, "Explore", "Sequence", "RUNNING", ""
    status = m.tree_status_t()
    status.sender, status.tick_count, status.num_nodes, status.nodes = "nao2", 9, 1, [node]
    out[m.tree_node_t], out[m.tree_status_t] = node, status
    chat = m.chat_t()
    chat.sender, chat.recipient, chat.text = "nao2", "control", "status"
    out[m.chat_t] = chat
    out[m.pose2d_t] = pose_to_msg(Pose2D(1, 2, 3))
    walls = m.walls_t()
    walls.sender, walls.frame, walls.num_directions, walls.num_lines = "nao2", "nao1", 2, 1
    walls.direction_keys, walls.directions, walls.direction_sigmas = [5, 9], [0.01, -0.6], [0.008, 0.012]
    walls.line_keys, walls.line_normals, walls.line_offsets, walls.line_sigmas = [7], [-1.57], [1.02], [0.011]
    walls.line_starts, walls.line_ends = [-0.4], [2.2]
    out[m.walls_t] = walls
    encoded = {t: msg.encode() for t, msg in out.items()}
    encoded[m.signed_t] = signing.seal(KEY, channels.MAP, encoded[m.map_update_t], "nao2", 10**15)
    assert set(encoded) == set(ALL_TYPES)
    return encoded


class PacketHarness:
    """A robot agent, a control agent and a keyed link, each alone with an intruder on its own
    loopback network (so what one answers never reaches another: each count is the intruder's
    packet's alone)."""

    def __init__(self) -> None:
        room = load_room(DEFAULT_ROOM_PATH)
        self.world = SimWorld(room, 1, seed=0, config=SimConfig(noise=False, gait=False))
        clock = lambda: self.world.time  # noqa: E731
        nets = [LoopbackNetwork(seed=0, clock=clock) for _ in range(3)]
        self.robot = RobotAgent(self.world.bodies[0], Link(nets[0].endpoint("nao1"), "nao1", clock=clock),
                                AgentConfig(name="nao1", team=["nao1", "nao2"]))
        self.control = ControlAgent(Link(nets[1].endpoint("control"), "control", clock=clock), ["nao1", "nao2"])
        self.keyed = Link(nets[2].endpoint("keyed"), "keyed", key=KEY, clock=clock)
        for msg_type, channel in CHANNEL_OF.items():
            self.keyed.subscribe(channel, msg_type, lambda _c, _m: None)
        self.intruders = [net.endpoint("intruder") for net in nets]
        self.links = [self.robot.link, self.control.link, self.keyed]

    def _count(self, name: str) -> int:
        return sum(link.totals()[name] for link in self.links)

    def send(self, channel: str, data: bytes) -> bool:
        """Publish ``data`` on ``channel`` to all three; True if any delivered it to a handler."""
        delivered, dropped = self._count("messages"), self._count("dropped")
        for intruder, link in zip(self.intruders, self.links, strict=True):
            intruder.publish(channel, data)
            link.handle(0.0)
            intruder.handle(0.0)  # drain the answers
        if self._count("dropped") != dropped:
            raise RuntimeError(f"a handler raised on a packet for {channel}")
        return self._count("messages") != delivered


def _file_target(name: str, suffix: str, seed: bytes, load: Callable[[Path], object], tmp: Path) -> Target:
    path = tmp / f"fuzz{suffix}"

    def run(data: bytes) -> bool:
        path.write_bytes(data)
        try:
            load(path)
        except InputError:
            return False
        return True

    return Target(name, [seed], run)


def _map_pair_targets(tmp: Path) -> list[Target]:
    grid = TiledMap()
    cells = np.full((30, 20), Cell.O, dtype=np.uint8)
    cells[:, :3] = Cell.H
    cells[5, 5] = Cell.XO
    grid.merge_array(-7, 4, cells)
    yaml_path = tmp / "seed.yaml"
    pgm_path = save_map_yaml(grid, yaml_path)
    yaml_seed, pgm_seed = yaml_path.read_bytes(), pgm_path.read_bytes()
    def run_yaml(data: bytes) -> bool:
        yaml_path.write_bytes(data)
        pgm_path.write_bytes(pgm_seed)
        try:
            load_map_yaml(yaml_path)
        except InputError:
            return False
        return True

    def run_pgm(data: bytes) -> bool:
        yaml_path.write_bytes(yaml_seed)
        pgm_path.write_bytes(data)
        try:
            load_map_yaml(yaml_path)
        except InputError:
            return False
        return True

    return [Target("map_yaml", [yaml_seed], run_yaml), Target("map_pgm", [pgm_seed], run_pgm)]


def _log_target(tmp: Path, samples: dict[type, bytes]) -> Target:
    seed_path = tmp / "seed.lcmlog"
    with LogWriter(seed_path) as writer:
        for msg_type, data in samples.items():
            writer.write(CHANNEL_OF[msg_type], data, 1_000_000)

    def load(path: Path) -> None:
        for _ in read_log(path):
            pass

    return _file_target("log", ".lcmlog", seed_path.read_bytes(), load, tmp)


def targets(tmp: Path | None = None) -> list[Target]:
    """Every fuzz target, its files in ``tmp`` (default: a fresh temporary folder)."""
    tmp = Path(tmp or tempfile.mkdtemp(prefix="btnao-fuzz-"))
    samples = _sample_messages()
    harness = PacketHarness()
    out = [Target(f"packet:{t.__name__}", [samples[t]], lambda d, c=CHANNEL_OF[t]: harness.send(c, d))
           for t in ALL_TYPES]
    out.append(_file_target("room", ".json", Path(DEFAULT_ROOM_PATH).read_bytes(), load_room, tmp))
    out += _map_pair_targets(tmp)
    out.append(_file_target("tree", ".xml", default_tree_path().read_bytes(), check_file, tmp))
    out.append(_log_target(tmp, samples))
    assert tuple(t.name for t in out) == TARGET_NAMES
    return out
