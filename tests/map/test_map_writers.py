"""Writers: the geometry of each update kind, order independence, validation and atomicity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from bt_nao.map.cells import Cell
from bt_nao.map.grid import TiledMap
from bt_nao.map.raster import read_inside
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.map.writers import WRITERS, apply, shapes_of

K = UpdateKind
EDGE = 1e-6  # cells whose centre is this close to a shape's edge are ambiguous, not compared


def reference(update: MapUpdate, i0: int, j0: int, i1: int, j1: int) -> tuple[np.ndarray, np.ndarray]:
    """The spec's geometry in plain Python, cell by cell: ``(states, ambiguous)``."""
    states = np.zeros((i1 - i0, j1 - j0), dtype=np.uint8)
    ambiguous = np.zeros_like(states, dtype=bool)
    L, W, R = update.length, update.width, update.reach

    def local(pose: Pose2D, x: float, y: float) -> tuple[float, float]:
        return pose.inverse().transform_point(x, y)

    def in_box(u, v, u0, u1, v0, v1):
        inside = u0 <= u <= u1 and v0 <= v <= v1
        near = min(abs(u - u0), abs(u - u1), abs(v - v0), abs(v - v1)) < EDGE
        return inside, near

    def walk_shapes(a: Pose2D, b: Pose2D):
        out = [(a, (-L / 2, L / 2, -W / 2, W / 2)), (b, (-L / 2, L / 2, -W / 2, W / 2))]
        d = math.hypot(b.x - a.x, b.y - a.y)
        if d > 0:
            out.append((Pose2D(a.x, a.y, math.atan2(b.y - a.y, b.x - a.x)), (0, d, -W / 2, W / 2)))
        return [(p, box, Cell.O) for p, box in out]

    p = update.pose
    shapes = []
    if update.kind is K.FREE_POSITION:
        shapes = [(p, (-L / 2, L / 2, -W / 2, W / 2), Cell.O)]
    elif update.kind is K.FREE_SEGMENT:
        shapes = walk_shapes(update.pose_from, p)
    elif update.kind in (K.SUSPECTED_FREE, K.SUSPECTED_OBSTACLE):
        state = Cell.XO if update.kind is K.SUSPECTED_FREE else Cell.XH
        shapes = [(p, (L / 2, L / 2 + R, -W / 2, W / 2), state)]
    else:
        shapes = walk_shapes(update.pose_from, p) if update.pose_from else []
        left, right = update.d_left, update.d_right
        left, right = (right if math.isinf(left) else left), (left if math.isinf(right) else right)
        for d, v0, v1 in ((left, 0, W / 2), (right, -W / 2, 0)):
            if math.isinf(d):
                continue
            s = max(d, L / 2)
            if s > L / 2:
                shapes.append((p, (L / 2, s - 1e-6, v0, v1), Cell.O))
            shapes.append((p, (s, s + R, v0, v1), Cell.H))
    for a in range(i1 - i0):
        for b in range(j1 - j0):
            x, y = (i0 + a + 0.5) / 100, (j0 + b + 0.5) / 100
            for pose, box, state in shapes:
                inside, near = in_box(*local(pose, x, y), *box)
                ambiguous[a, b] |= near
                if inside:
                    states[a, b] = max(states[a, b], state)
    return states, ambiguous


CASES = [
    MapUpdate(K.FREE_POSITION, Pose2D(0.0, 0.0, 0.0)),
    MapUpdate(K.FREE_POSITION, Pose2D(-0.21, 0.33, 0.7), width=0.2, length=0.35),
    MapUpdate(K.FREE_SEGMENT, Pose2D(0.5, 0.4, 2.0), Pose2D(-0.1, 0.0, 0.3), width=0.25, length=0.2),
    MapUpdate(K.OBSTACLE, Pose2D(0.1, -0.2, -0.5), Pose2D(-0.3, 0.1, -0.5), d_left=0.4, d_right=0.55),
    MapUpdate(K.OBSTACLE, Pose2D(0.0, 0.0, math.pi / 2), d_left=math.inf, d_right=0.3, reach=0.1),
    MapUpdate(K.OBSTACLE, Pose2D(0.0, 0.0, 3.0), d_left=0.05, d_right=0.2, reach=0.15),
    MapUpdate(K.SUSPECTED_FREE, Pose2D(0.2, 0.1, 1.0), reach=0.25),
    MapUpdate(K.SUSPECTED_OBSTACLE, Pose2D(-0.2, -0.1, -2.5), width=0.35),
]


@pytest.mark.parametrize("update", CASES, ids=lambda u: u.text())
def test_cells_match_the_geometry_of_the_spec(update):
    grid = TiledMap()
    apply(grid, update)
    box = (-110, -110, 110, 110)
    expected, ambiguous = reference(update, *box)
    got = grid.read(*box)
    assert expected.any()
    assert np.array_equal(got[~ambiguous], expected[~ambiguous])


def test_footprint_is_the_robot_sized_square_around_the_pose():
    grid = TiledMap()
    assert apply(grid, MapUpdate(K.FREE_POSITION, Pose2D(0.0, 0.0, 0.0))) == {(0, 0)}
    assert grid.bounds() == (-15, -15, 15, 15)
    assert grid.counts()[Cell.O] == 900


def test_obstacle_marks_gap_free_and_block_beyond_per_side():
    grid = TiledMap()
    apply(grid, MapUpdate(K.OBSTACLE, Pose2D(0.0, 0.0, 0.0), d_left=0.4, d_right=0.6, reach=0.2))
    assert grid.get(30, 10) == Cell.O and grid.get(45, 10) == Cell.H and grid.get(65, 10) == Cell.X
    assert grid.get(45, -10) == Cell.O and grid.get(65, -10) == Cell.H and grid.get(85, -10) == Cell.X
    assert grid.get(0, 0) == Cell.X  # no pose_from: the footprint itself is not written
    assert grid.get(45, 20) == Cell.X  # nothing beyond the body's width


def test_obstacle_without_any_echo_writes_only_the_walk():
    walk = MapUpdate(K.FREE_SEGMENT, Pose2D(1.0, 0.0, 0.0), Pose2D(0.0, 0.0, 0.0))
    a, b = TiledMap(), TiledMap()
    apply(a, walk)
    apply(b, MapUpdate(K.OBSTACLE, walk.pose, walk.pose_from))
    assert a == b
    assert apply(TiledMap(), MapUpdate(K.OBSTACLE, Pose2D())) == set()


def test_suspected_marks_never_lower_a_cell():
    grid = TiledMap()
    apply(grid, MapUpdate(K.FREE_POSITION, Pose2D(0.3, 0.0, 0.0)))
    apply(grid, MapUpdate(K.SUSPECTED_OBSTACLE, Pose2D(0.0, 0.0, 0.0)))
    apply(grid, MapUpdate(K.SUSPECTED_FREE, Pose2D(0.0, 0.0, 0.0), reach=0.6))
    assert grid.get(30, 0) == Cell.O and grid.get(16, 0) == Cell.O  # the robot's footprint wins
    assert grid.get(50, 0) == Cell.XO  # beyond the footprint, only XO reached


def test_long_segment_is_written_in_blocks_exactly():
    grid = TiledMap()
    update = MapUpdate(K.FREE_SEGMENT, Pose2D(18.0, 13.0, 0.6), Pose2D(0.0, 0.0, 0.6), width=0.3, length=0.3)
    apply(grid, update)
    length = math.hypot(18.0, 13.0)
    area_cells = (length * 0.3 + 0.3 * 0.3) * 1e4
    assert abs(grid.counts()[Cell.O] - area_cells) < 0.01 * area_cells
    for box in ((-20, -20, 20, 20), (890, 630, 920, 670), (1780, 1280, 1820, 1320)):
        expected, ambiguous = reference(update, *box)
        assert np.array_equal(grid.read(*box)[~ambiguous], expected[~ambiguous])


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_any_order_with_duplicates_gives_the_same_map(updates, data):
    batch = data.draw(st.lists(updates, min_size=1, max_size=6))
    shuffled = data.draw(st.permutations(batch + data.draw(st.lists(st.sampled_from(batch), max_size=3))))
    a, b = TiledMap(), TiledMap()
    for u in batch:
        apply(a, u)
    for u in shuffled:
        apply(b, u)
    assert a == b


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_apply_reports_the_changed_tiles_and_uses_its_kinds_writer(updates, data):
    update = data.draw(updates)
    grid = TiledMap(tile_cells=60)
    apply(grid, data.draw(updates))
    before = grid.copy()
    changed = apply(grid, update)
    assert changed == {k for k in grid.tile_keys() if not np.array_equal(grid.tile(k), before.tile(k))}
    other = before.copy()
    WRITERS[update.kind](other, update)
    assert other == grid


BAD = [
    (MapUpdate(K.FREE_POSITION, Pose2D(math.nan, 0.0, 0.0)), "pose must be finite"),
    (MapUpdate(K.FREE_SEGMENT, Pose2D(), Pose2D(0.0, math.inf, 0.0)), "pose_from must be finite"),
    (MapUpdate(K.FREE_SEGMENT, Pose2D()), "pose_from is required"),
    (MapUpdate(K.SUSPECTED_FREE, Pose2D(), width=0.0), "width must be positive"),
    (MapUpdate(K.SUSPECTED_OBSTACLE, Pose2D(), reach=-0.1), "reach must be positive"),
    (MapUpdate(K.FREE_POSITION, Pose2D(), length=math.inf), "length must be positive"),
    (MapUpdate(K.OBSTACLE, Pose2D(), d_left=math.nan), "d_left must be >= 0"),
    (MapUpdate(K.OBSTACLE, Pose2D(), d_right=-0.2), "d_right must be >= 0"),
    (MapUpdate(K.FREE_POSITION, Pose2D(250.0, 0.0, 0.0)), "max_extent_m"),
    (MapUpdate(K.FREE_SEGMENT, Pose2D(1e300, 0.0, 0.0), Pose2D()), "max_extent_m"),
    # The walk fits, the obstacle block would not: nothing at all is written.
    (MapUpdate(K.OBSTACLE, Pose2D(1.0, 0.0, 0.0), Pose2D(0.0, 0.0, 0.0), d_left=199.5), "max_extent_m"),
]


@pytest.mark.parametrize(("update", "message"), BAD, ids=[m for _, m in BAD])
def test_bad_updates_raise_and_leave_the_map_unchanged(update, message):
    grid = TiledMap()
    apply(grid, MapUpdate(K.FREE_POSITION, Pose2D(0.5, 0.5, 0.0)))
    before = grid.copy()
    with pytest.raises(ValueError, match=message):
        apply(grid, update)
    assert grid == before and grid.version == before.version


def test_a_writer_refuses_another_kind():
    with pytest.raises(ValueError, match="writer for FREE_POSITION"):
        WRITERS[K.FREE_POSITION](TiledMap(), MapUpdate(K.SUSPECTED_FREE, Pose2D()))


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_read_inside_sees_exactly_the_cells_a_writer_marks(updates, data):
    update = data.draw(updates)
    grid = TiledMap()
    apply(grid, update)
    shapes = shapes_of(update)
    marked = read_inside(grid, [r for r, _ in shapes])
    # Every cell inside the update's shapes was raised; no other cell was.
    assert marked.size == sum(grid.counts()[c] for c in Cell if c != Cell.X)
    assert (marked > 0).all()
    assert read_inside(grid, []).size == 0


@settings(max_examples=30, deadline=None)
@given(st.data())
def test_a_failed_write_leaves_any_map_as_it_was(updates, data):
    grid = TiledMap()
    for u in data.draw(st.lists(updates, min_size=1, max_size=3)):
        apply(grid, u)
    good = data.draw(updates)
    assume(shapes_of(good))  # an OBSTACLE with no walk and no echo writes nothing, so cannot fail
    p = good.pose
    bads = [Pose2D(math.nan, p.y, p.theta), Pose2D(p.x, -math.inf, p.theta)]
    if grid.bounds() is not None:
        # Too far: 300 m from what the map holds, beyond its 200 m extent. (The earlier updates
        # may all have written nothing, and an empty map takes a write anywhere.)
        bads.append(Pose2D(p.x, p.y + 300.0, p.theta))
    bad = data.draw(st.sampled_from(bads))
    before = grid.copy()
    with pytest.raises(ValueError):
        apply(grid, MapUpdate(good.kind, bad, good.pose_from, good.d_left, good.d_right,
                              good.width, good.length, good.reach))
    assert grid == before and grid.version == before.version
