"""Anti-entropy: copies converge whatever the network loses, duplicates or reorders."""

from __future__ import annotations

import math
import random
import zlib

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.comms import channels
from bt_nao.comms.buses import LoopbackNetwork
from bt_nao.comms.codec import update_to_msg
from bt_nao.comms.link import Link
from bt_nao.comms.sync import MapSync, decode_tile, encode_tile, pack_tiles, publish_update, subscribe_updates
from bt_nao.geometry import Pose2D
from bt_nao.map import apply
from bt_nao.map.cells import CELLS_PER_METRE, Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.plausible import Plausibility
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.msgs.bt_nao_msgs import map_tile_t, map_tiles_t

STEP = 0.01  # simulated seconds per loop


class Agent:
    def __init__(self, net: LoopbackNetwork, name: str, clock) -> None:
        self.link = Link(net.endpoint(name), name, clock=clock)
        self.map = TiledMap()
        self.changes: list[set] = []
        self.sync = MapSync(self.link, self.map, on_change=self.changes.append)
        subscribe_updates(self.link, self.map)

    def step(self, now: float) -> None:
        self.sync.poll(now)
        self.link.handle()


class Walker:
    """Random updates along one random walk from the origin, as a robot makes them: each starts
    where the last ended (a receiver takes only marks next to what it holds or to the sender)."""

    def __init__(self, rng: random.Random) -> None:
        self.rng, self.at = rng, Pose2D(0.0, 0.0, 0.0)

    def update(self) -> MapUpdate:
        rng = self.rng
        start = Pose2D(self.at.x, self.at.y, rng.uniform(-3.1, 3.1))
        if abs(start.x) > 4 or abs(start.y) > 4:  # stay in an 8 m room: head back to the middle
            start = Pose2D(start.x, start.y, math.atan2(-start.y, -start.x))
        end = start.ahead(rng.uniform(0.05, 1.0))
        self.at = end
        if rng.random() < 0.3:
            return MapUpdate(UpdateKind.OBSTACLE, end, start, d_left=rng.uniform(0.2, 1), d_right=rng.uniform(0.2, 1))
        return MapUpdate(UpdateKind.FREE_SEGMENT, end, start)


def _run(agents, clock, until: float, robots=(), rng=None, updates_until: float = -1.0) -> float | None:
    """Step everyone to ``until``; robots publish an update every 0.2 s before ``updates_until``.
    Returns the last time at which the copies differed (None if they never did)."""
    last_diff = None
    walkers = [Walker(rng) for _ in robots]
    while clock.t < until:
        if rng is not None and clock.t < updates_until and round(clock.t / STEP) % 20 == 0:
            for robot, walker in zip(robots, walkers, strict=True):
                publish_update(robot.link, robot.map, walker.update())
        for agent in agents:
            agent.step(clock.t)
        if any(a.map != agents[0].map for a in agents[1:]):
            last_diff = clock.t
        clock.advance(STEP)
    return last_diff


@pytest.mark.parametrize("seed", [0, 1])
def test_copies_converge_within_2_s_despite_30_percent_faults(clock, seed):
    net = LoopbackNetwork(seed=seed, loss=0.3, duplicate=0.3, reorder=0.3, delay=0.01, clock=clock)
    robots = [Agent(net, f"nao{i}", clock) for i in (1, 2, 3)]
    control = Agent(net, "control", clock)
    everyone = [*robots, control]
    last_update = 4.0
    last_diff = _run(everyone, clock, last_update + 3.0, robots, random.Random(seed), last_update)
    assert net.stats.lost > 100 and net.stats.duplicated > 100 and net.stats.reordered > 100
    assert last_diff is not None and last_diff >= last_update - 0.5  # the faults did cause differences
    assert last_diff - last_update < 2.0
    assert all(a.map == control.map for a in robots)
    assert control.map.counts()[Cell.O] > 10_000
    assert sum(a.sync.stats.tiles_merged for a in everyone) > 0  # sync repaired something
    assert control.changes  # on_change fired


def test_a_late_joiner_catches_up(clock):
    net = LoopbackNetwork(seed=5, loss=0.3, clock=clock)
    robots = [Agent(net, "nao1", clock), Agent(net, "nao2", clock)]
    _run(robots, clock, 3.0, robots, random.Random(5), 3.0)
    late = Agent(net, "late", clock)
    assert late.map != robots[0].map
    _run([*robots, late], clock, clock.t + 2.0)
    assert late.map == robots[0].map == robots[1].map


def test_partitioned_teams_merge_after_heal(clock):
    net = LoopbackNetwork(seed=2, clock=clock)
    agents = [Agent(net, n, clock) for n in ("a", "b", "c")]
    net.partition([["a"], ["b", "c"]])
    _run(agents, clock, 2.0, agents, random.Random(2), 2.0)
    assert agents[0].map != agents[1].map and agents[1].map == agents[2].map
    net.heal()
    _run(agents, clock, clock.t + 2.0)
    assert agents[0].map == agents[1].map == agents[2].map


def test_in_sync_agents_send_only_digests(clock):
    net = LoopbackNetwork(clock=clock)
    agents = [Agent(net, n, clock) for n in ("a", "b")]
    walker = Walker(random.Random(3))
    _run(agents, clock, 0.5)  # both published their first digest
    for _ in range(5):
        publish_update(agents[0].link, agents[0].map, walker.update())
    _run(agents, clock, 5.0)
    assert agents[0].map == agents[1].map and agents[0].map.counts()[Cell.O] > 0
    assert all(a.sync.stats.tiles_sent == 0 for a in agents)
    assert all(a.sync.stats.digests_sent == 5 for a in agents)


def test_bad_tiles_are_counted_and_leave_the_map_alone(clock):
    net = LoopbackNetwork(clock=clock)
    victim = Agent(net, "v", clock)
    attacker = Link(net.endpoint("x"), "x", clock=clock)
    before = victim.map.copy()
    side = victim.map.tile_cells
    bad = [
        map_tile_t(),  # empty data
        encode_tile((0, 0), np.zeros((side, side // 2), np.uint8)),  # wrong size
        encode_tile((0, 0), np.full((side, side), 9, np.uint8)),  # not a Cell
    ]
    bomb = map_tile_t()
    bomb.data = zlib.compress(bytes(side * side * 50))
    bomb.size = len(bomb.data)
    for msg in pack_tiles(side, [*bad, bomb]):
        attacker.send(channels.SYNC_TILES, msg)
    other_side = map_tiles_t()
    other_side.tile_cells, other_side.num_tiles, other_side.tiles = 60, 1, [encode_tile((0, 0), np.ones((60, 60), np.uint8))]
    attacker.send(channels.SYNC_TILES, other_side)
    victim.link.handle()
    assert victim.sync.stats.bad_tiles == 5
    assert victim.map == before and not victim.changes


def test_tile_codec_and_packing_limits():
    rng = np.random.default_rng(0)
    side = 120
    arrays = [rng.integers(0, 5, (side, side), dtype=np.uint8) for _ in range(12)]
    tiles = [encode_tile((i, -i), a) for i, a in enumerate(arrays)]
    for tile, array in zip(tiles, arrays, strict=True):
        assert np.array_equal(decode_tile(tile, side), array)
    msgs = pack_tiles(side, tiles)
    assert len(msgs) > 1
    assert all(len(m.encode()) <= 60_000 for m in msgs)
    assert [(t.tx, t.ty) for m in msgs for t in m.tiles] == [(i, -i) for i in range(12)]


def test_full_digests_split_into_parts_still_converge(clock, monkeypatch):
    from bt_nao.comms import sync

    monkeypatch.setattr(sync, "_MAX_DIGEST_TILES", 2)
    net = LoopbackNetwork(seed=9, loss=0.2, clock=clock)
    agents = [Agent(net, n, clock) for n in ("a", "b")]
    rng = random.Random(9)
    _run(agents, clock, 0.5)
    net.partition([["a"], ["b"]])
    for agent in agents:
        walker = Walker(rng)
        for _ in range(6):
            publish_update(agent.link, agent.map, walker.update())
    assert len(agents[0].map.tile_keys()) > 4
    net.heal()
    _run(agents, clock, clock.t + 3.0)
    assert agents[0].map == agents[1].map
    assert max(a.sync.stats.digests_sent for a in agents) > 6  # summaries plus multi-part full lists


_tile_sets = st.lists(
    st.tuples(st.integers(-1, 1), st.integers(-1, 1), st.integers(0, 4), st.integers(0, 2**32 - 1)), min_size=1, max_size=6
)


# The seed's priority order, written out here so that the expectation below owes nothing to the
# map's own merge: X < XO < XH < H < O, and a cell keeps the highest state it was ever given.
PRIORITY = ["X", "XO", "XH", "H", "O"]


def by_hand_join(received: list[tuple[tuple[int, int], np.ndarray]]) -> dict[tuple[int, int], list[list[str]]]:
    """Cell by cell: the highest state (in ``PRIORITY``) any delivered copy of a tile gave it."""
    joined: dict[tuple[int, int], list[list[str]]] = {}
    for key, array in received:
        side = len(array)
        cells = joined.setdefault(key, [["X"] * side for _ in range(side)])
        for i in range(side):
            for j in range(side):
                state = Cell(int(array[i][j])).name
                if PRIORITY.index(state) > PRIORITY.index(cells[i][j]):
                    cells[i][j] = state
    return {key: cells for key, cells in joined.items() if any(c != "X" for row in cells for c in row)}


@settings(max_examples=25, deadline=None)
@given(_tile_sets, st.randoms(use_true_random=False))
def test_received_tiles_give_the_join_whatever_the_order_and_duplicates(specs, shuffler):
    side = 30
    tiles, arrays = [], []
    for tx, ty, top, seed in specs:
        array = np.random.default_rng(seed).integers(0, top + 1, (side, side), dtype=np.uint8)
        tiles.append(encode_tile((tx, ty), array))
        arrays.append(((tx, ty), array))
    deliveries = tiles + [shuffler.choice(tiles) for _ in range(len(tiles))]
    shuffler.shuffle(deliveries)
    net = LoopbackNetwork()
    sender = Link(net.endpoint("s"), "s")
    receiver = Link(net.endpoint("r"), "r")
    grid = TiledMap(side)
    MapSync(receiver, grid)
    for tile in deliveries:
        for msg in pack_tiles(side, [tile]):
            sender.send(channels.SYNC_TILES, msg)
    receiver.handle()
    expected = by_hand_join(arrays)
    assert grid.tile_keys() == sorted(expected)
    for key, cells in expected.items():
        got = grid.tile(key)
        assert [[Cell(int(v)).name for v in row] for row in got] == cells, key


def _room(agent: Agent) -> None:
    """Four 4 m walks: the receiver's map of a small room."""
    for y in (0.0, 1.0, 2.0, 3.0):
        apply(agent.map, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(4.0, y), Pose2D(0.0, y)))


def test_bit_flipped_copies_of_an_update_never_mark_far_from_the_map(clock):
    """Every single-bit flip of a real update, as a hostile publisher without the team key sends
    them (LCM has no checksum, so many still decode): the far ones are refused and counted, and
    nothing lands farther from the map than one observation beyond the plausible gap (without
    the check a flipped exponent put marks 35 m off)."""
    net = LoopbackNetwork(clock=clock)
    victim = Agent(net, "v", clock)
    _room(victim)
    before = victim.map.bounds()
    msg = update_to_msg(MapUpdate(UpdateKind.OBSTACLE, Pose2D(1.5, 1.0, 0.3), Pose2D(1.0, 1.0, 0.3),
                                  d_left=2.0, d_right=2.2))
    msg.sender, msg.seq, msg.utime = "nao1", 7, 123
    data = msg.encode()
    outsider = net.endpoint("x")
    for bit in range(len(data) * 8):
        flipped = bytearray(data)
        flipped[bit // 8] ^= 1 << (bit % 8)
        outsider.publish(channels.MAP, bytes(flipped))
        victim.link.handle()
    limits, side = Plausibility(), victim.map.tile_cells
    slack = int((limits.max_gap + limits.max_span) * CELLS_PER_METRE) + side
    after = victim.map.bounds()
    assert after[0] >= before[0] - slack and after[1] >= before[1] - slack
    assert after[2] <= before[2] + slack and after[3] <= before[3] + slack
    assert victim.link.totals()["refused"] >= 20


def _tiles_from(sender: Link, keys, side: int) -> None:
    for msg in pack_tiles(side, [encode_tile(key, np.full((side, side), int(Cell.O), np.uint8)) for key in keys]):
        sender.send(channels.SYNC_TILES, msg)


def test_a_region_arrives_whole_in_any_order_and_a_far_tile_is_left_out(clock):
    net = LoopbackNetwork(clock=clock)
    victim = Agent(net, "v", clock)
    _room(victim)
    peer = Link(net.endpoint("p"), "p", clock=clock)
    side = victim.map.tile_cells
    corridor = [(k, 0) for k in range(4, 12)]  # 9.6 m of tiles leading away from the room
    far = (90, 0)  # a flipped tile key: 108 m off
    order = [*reversed(corridor), far]
    random.Random(4).shuffle(order)
    _tiles_from(peer, order, side)
    victim.link.handle()
    assert set(corridor) <= set(victim.map.tile_keys()) and far not in victim.map.tile_keys()
    assert victim.sync.stats.far_tiles == 1 and victim.sync.stats.tiles_merged >= len(corridor)
