"""Ground truth: areas, reachability and the three map measures, against hand-computed values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap, apply
from bt_nao.map.updates import MapUpdate, UpdateKind
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import Box, Room, StartSpec


def rect_room(w: float, h: float, boxes=()) -> Room:
    return Room("t", np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]), list(boxes), StartSpec(), "<test>")


def test_free_area_is_outline_minus_boxes(default_room):
    gt = GroundTruth(default_room)
    boxes = sum(b.size[0] * b.size[1] for b in default_room.boxes)
    assert gt.free_area() == pytest.approx(30.0 - boxes, rel=1e-3)


def test_reachable_area_ignores_disconnected_parts():
    # a full-height partition leaves two parts; not a valid room, but a clear test
    room = rect_room(6.0, 4.0, [Box((2.0, 2.0), (0.2, 4.2), 0.0, 0.5)])
    gt = GroundTruth(room)
    assert gt.reachable_area((1.0, 1.0)) == pytest.approx(1.9 * 4.0, rel=1e-3)
    assert gt.reachable_area((5.0, 1.0)) == pytest.approx(3.9 * 4.0, rel=1e-3)
    with pytest.raises(ValueError, match="not in the free space"):
        gt.reachable((2.0, 2.0))


_GT10: list[GroundTruth] = []


@settings(max_examples=20, deadline=None)
@given(fx=st.floats(3.0, 7.0), fy=st.floats(3.0, 7.0), ft=st.floats(-math.pi, math.pi))
def test_coverage_of_a_walked_strip_in_any_map_frame(fx, fy, ft):
    if not _GT10:
        _GT10.append(GroundTruth(rect_room(10.0, 10.0)))
    gt = _GT10[0]
    frame = Pose2D(fx, fy, ft)
    tmap = TiledMap()
    # a 2 m walk in the map frame, footprint 0.30: a 2.30 m x 0.30 m strip, all inside the room
    apply(tmap, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(2.0, 0.0, 0.0), pose_from=Pose2D(0.0, 0.0, 0.0)))
    start = frame.transform_point(0.0, 0.0)
    cov = gt.coverage(tmap, frame, start)
    assert cov == pytest.approx(2.30 * 0.30 / 100.0, rel=0.03)
    assert gt.false_free_rate(tmap, frame) == 0.0


def test_coverage_counts_xo_but_not_obstacles():
    room = rect_room(4.0, 4.0)
    gt = GroundTruth(room)
    tmap = TiledMap()
    mask = np.ones((100, 100), dtype=bool)
    tmap.raise_mask(100, 100, mask, Cell.XO)  # 1 m x 1 m suspected free
    tmap.raise_mask(250, 250, mask, Cell.H)  # 1 m x 1 m obstacle: not coverage
    assert gt.coverage(tmap, Pose2D(), (2.0, 2.0)) == pytest.approx(1.0 / 16.0, rel=1e-6)
    assert gt.coverage(TiledMap(), Pose2D(), (2.0, 2.0)) == 0.0


def test_false_free_rate_counts_cells_beyond_the_tolerance():
    room = rect_room(4.0, 4.0)
    gt = GroundTruth(room)
    tmap = TiledMap()
    # a 1 m x 1 m free block whose right 30 cm lie beyond the wall at x = 4
    tmap.raise_mask(330, 100, np.ones((100, 100), dtype=bool), Cell.O)
    # cells with centres more than 2 cm outside: x > 4.02 => columns 403..429 -> 27 of 100
    assert gt.false_free_rate(tmap, Pose2D()) == pytest.approx(0.27, abs=0.011)
    inside = TiledMap()
    inside.raise_mask(100, 100, np.ones((50, 50), dtype=bool), Cell.O)
    assert gt.false_free_rate(inside, Pose2D()) == 0.0


def test_obstacle_iou_perfect_map_and_empty_map(default_room):
    gt = GroundTruth(default_room)
    from scipy import ndimage

    free = gt.free
    surface = ~free & ndimage.binary_dilation(free, structure=ndimage.generate_binary_structure(2, 1))
    ix, iy = np.nonzero(surface)
    frame = Pose2D(3.0, 2.2, 0.0)
    # H cells exactly on the surface, written in a map frame shifted by (3.0, 2.2)
    x = gt.grid.x0 + (ix + 0.5) * gt.resolution - frame.x
    y = gt.grid.y0 + (iy + 0.5) * gt.resolution - frame.y
    tmap = TiledMap()
    tmap.raise_cells(np.floor(x * 100).astype(int), np.floor(y * 100).astype(int), Cell.H)
    assert gt.obstacle_iou(tmap, frame) == pytest.approx(1.0)
    assert gt.obstacle_iou(TiledMap(), frame) == 0.0
    # the same map laid over the room in the wrong place scores badly
    assert gt.obstacle_iou(tmap, Pose2D(3.5, 2.2, 0.0)) < 0.3


@pytest.mark.parametrize("theta", [0.0, math.pi / 2, -math.pi / 2, math.pi])
def test_axis_aligned_frames_take_the_fast_path_with_the_same_result(default_room, theta):
    gt = GroundTruth(default_room)
    tmap = TiledMap()
    for k in range(12):
        apply(tmap, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.1 * k, 0.07 * k - 0.4, 0.3 * k),
                              pose_from=Pose2D(-0.2, 0.1 * k - 0.5, 0.0)))
        apply(tmap, MapUpdate(UpdateKind.SUSPECTED_FREE, Pose2D(0.2 * k - 1.0, -0.05 * k, -0.2 * k)))
    frame = Pose2D(3.0, 2.2, theta)
    start = (3.0, 2.2)
    fast = gt.coverage(tmap, frame, start)
    slow = gt.coverage(tmap, Pose2D(3.0, 2.2, theta + 1e-9), start)  # not axis-aligned: general path
    assert fast > 0.02
    assert fast == pytest.approx(slow, abs=2e-4)
