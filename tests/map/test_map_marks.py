"""The map-update builders: a sweep's strip follows the source's three cases, and every wing
rectangle beside it lies inside the cone its echo proves empty (checked corner by corner
against the sector, not against the builder's own arithmetic)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from bt_nao.map import Cell, TiledMap, apply
from bt_nao.map.marks import adds_unknown, cone_marks, sweep_mark, wing_marks
from bt_nao.map.raster import nearest_obstacle
from bt_nao.map.updates import MapUpdate, UpdateKind
from dart_sim.sonar import PROFILES, sonar_specs

LEFT, RIGHT = sonar_specs(PROFILES["source"])
SIDE = 0.30  # the NAO's footprint (m)


def mark(kind: UpdateKind, pose: Pose2D, **kwargs) -> MapUpdate:
    return MapUpdate(kind=kind, pose=pose, width=SIDE, length=SIDE, **kwargs)


def test_sweep_marks_an_obstacle_when_little_is_proven_else_free_up_to_the_reach() -> None:
    pose = Pose2D(1.0, 2.0, math.pi / 2)
    limits = {"min_reach": 0.10, "suspect_reach": 0.30, "free_reach": 1.5}
    near = sweep_mark(mark, pose, 0.05, **limits)
    assert (near.kind, near.pose, near.reach) == (UpdateKind.SUSPECTED_OBSTACLE, pose, 0.30)
    far = sweep_mark(mark, pose, 2.4, **limits, confirm=True)
    assert far.kind is UpdateKind.FREE_SEGMENT and far.pose_from == pose
    assert (far.pose.x, far.pose.y) == pytest.approx((1.0, 3.5))  # 1.5 m ahead along +y, not 2.4
    some = sweep_mark(mark, pose, 0.6, **limits)
    assert (some.kind, some.pose, some.reach) == (UpdateKind.SUSPECTED_FREE, pose, 0.6)


def corners(u: MapUpdate) -> list[tuple[float, float]]:
    """The corners of an ``XO POS`` rectangle for a robot at the origin facing +x."""
    x0 = u.pose.x + u.length / 2
    return [(x, u.pose.y + s * u.width / 2) for x in (x0, x0 + u.reach) for s in (-1, 1)]


@settings(max_examples=60, deadline=None)
@given(echo_l=st.floats(0.2, 3.5), echo_r=st.floats(0.2, 3.5), margin=st.floats(0.0, 0.05),
       pose_margin=st.floats(0.0, 0.025), fan=st.floats(0.3, 1.0))
def test_every_wing_lies_in_its_cone_short_of_its_echo(echo_l, echo_r, margin, pose_margin, fan) -> None:
    marks = wing_marks(Pose2D(), [(LEFT, echo_l), (RIGHT, echo_r)], SIDE, SIDE, fan_fraction=fan, margin=margin,
                       pose_margin=pose_margin, free_reach=1.5, depth=0.3, min_width=0.10)
    for u in marks:
        assert u.kind is UpdateKind.SUSPECTED_FREE and u.width >= 0.10 - 1e-9
        sonar, echo = (LEFT, echo_l) if u.pose.y > 0 else (RIGHT, echo_r)
        assert abs(u.pose.y) - u.width / 2 >= SIDE / 2 - 1e-9  # beside the footprint-wide strip
        for x, y in corners(u):
            dx, dy = x - sonar.x, y - sonar.y
            assert math.hypot(dx, dy) <= min(echo, sonar.max_range) - margin - pose_margin + 1e-9
            off = math.remainder(math.atan2(dy, dx) - sonar.yaw, 2 * math.pi)
            assert abs(off) <= sonar.cone / 2 * fan + 1e-9


def test_wings_mark_nothing_on_presence_and_once_for_a_sonar_on_both_sides() -> None:
    kw = {"fan_fraction": 0.8, "margin": 0.0, "pose_margin": 0.0, "free_reach": 1.5, "depth": 0.3, "min_width": 0.1}
    assert wing_marks(Pose2D(), [(LEFT, 0.0), (RIGHT, 0.0)], SIDE, SIDE, **kw) == []
    both = wing_marks(Pose2D(), [(LEFT, 1.6), (RIGHT, 1.6)], SIDE, SIDE, **kw)
    assert {u.pose.y > 0 for u in both} == {True, False} and len(both) == 6  # three bands a side at 1.6 m
    assert wing_marks(Pose2D(), [(LEFT, 1.6), (LEFT, 1.6)], SIDE, SIDE, **kw) == \
        wing_marks(Pose2D(), [(LEFT, 1.6)], SIDE, SIDE, **kw)
    # a robot elsewhere marks the same rectangles moved with it
    moved = wing_marks(Pose2D(2.0, 1.0, math.pi / 2), [(LEFT, 1.6)], SIDE, SIDE, **kw)
    here = wing_marks(Pose2D(), [(LEFT, 1.6)], SIDE, SIDE, **kw)
    for a, b in zip(moved, here, strict=True):
        assert (a.pose.x, a.pose.y) == pytest.approx((2.0 - b.pose.y, 1.0 + b.pose.x))


def rect_corners(u: MapUpdate) -> list[tuple[float, float]]:
    """The four corners (map frame) of an ``XO POS`` rectangle at any pose."""
    p = u.pose
    return [tuple(p * Pose2D(u.length / 2 + a, s * u.width / 2, 0.0))[:2] for a in (0.0, u.reach) for s in (-1, 1)]


@settings(max_examples=60, deadline=None)
@given(echo_l=st.floats(0.05, 4.0), echo_r=st.floats(0.05, 4.0), margin=st.floats(0.0, 0.08),
       fan=st.floats(0.3, 1.0), slack=st.floats(0.0, 0.1), x=st.floats(-3, 3), y=st.floats(-3, 3),
       theta=st.floats(-math.pi, math.pi))
def test_every_cone_mark_lies_in_its_cone_short_of_its_echo(echo_l, echo_r, margin, fan, slack, x, y, theta) -> None:
    pose = Pose2D(x, y, theta)
    marks = cone_marks(pose, [(LEFT, echo_l), (RIGHT, echo_r)], fan_fraction=fan, margin=margin, reach=1.5,
                       depth=0.15, min_width=0.10, angle_slack=slack)

    def fits(u: MapUpdate, sonar, echo: float) -> bool:
        for cx, cy in rect_corners(u):
            local = (pose * Pose2D(sonar.x, sonar.y, sonar.yaw)).inverse() * Pose2D(cx, cy, 0.0)
            if math.hypot(local.x, local.y) > min(echo, sonar.max_range, 1.5) - margin + 1e-9:
                return False
            if abs(math.atan2(local.y, local.x)) > sonar.cone / 2 * fan - slack + 1e-9:
                return False
        return True

    for u in marks:
        assert u.kind is UpdateKind.SUSPECTED_FREE and u.width >= 0.10 - 1e-9
        # the rectangle is in the cone of one of the two transducers (their cones overlap ahead)
        assert fits(u, LEFT, echo_l) or fits(u, RIGHT, echo_r), u


def test_cone_marks_fill_the_cone_up_to_the_echo_and_nothing_on_presence() -> None:
    kw = {"fan_fraction": 0.8, "margin": 0.0, "reach": 1.5, "depth": 0.15, "min_width": 0.1}
    assert cone_marks(Pose2D(), [(LEFT, 0.0), (RIGHT, 0.0)], **kw) == []
    near = cone_marks(Pose2D(), [(LEFT, 0.6)], **kw)
    far = cone_marks(Pose2D(), [(LEFT, 1.2)], **kw)
    area = [sum(u.width * u.reach for u in marks) for marks in (near, far)]
    # a sector's area grows with the square of its radius, and the bands lose a larger part of a
    # small one (the corners near the apex and the arc)
    assert area[1] > 4.0 * area[0] > 0
    sector = (math.radians(30) * 0.8) * 1.2 ** 2  # half angle x r^2
    assert 0.6 * sector < area[1] < sector
    # the farthest band ends short of the echo, and the reach caps an echo beyond it
    assert max(u.pose.distance_to(Pose2D(LEFT.x, LEFT.y)) + u.reach for u in far) <= 1.2 + 0.01
    assert cone_marks(Pose2D(), [(LEFT, math.inf)], **kw) == cone_marks(Pose2D(), [(LEFT, 1.5)], **kw)
    # turning while the reading was taken narrows the cone
    narrow = cone_marks(Pose2D(), [(LEFT, 1.2)], **kw, angle_slack=math.radians(10))
    assert sum(u.width * u.reach for u in narrow) < 0.7 * area[1]


def test_a_cone_mark_is_sent_only_where_it_adds_unknown_cells() -> None:
    grid = TiledMap()
    update = cone_marks(Pose2D(), [(LEFT, 1.2)], fan_fraction=0.8, margin=0.0, reach=1.5, depth=0.15,
                        min_width=0.1)[-1]
    assert adds_unknown(grid, update, 50)
    apply(grid, update)
    assert not adds_unknown(grid, update, 1)  # marked once: nothing new the second time


@settings(max_examples=60, deadline=None)
@given(cells=st.lists(st.tuples(st.integers(-60, 60), st.integers(-60, 60), st.sampled_from([1, 2, 3, 4])),
                      min_size=1, max_size=30),
       aim=st.floats(-math.pi, math.pi), half=st.floats(0.05, 1.5), reach=st.floats(0.05, 0.9))
def test_nearest_obstacle_is_the_nearest_h_or_xh_cell_centre_inside_the_cone(cells, aim, half, reach) -> None:
    """Against a brute-force scan of the cells written: only H and XH count, only inside the
    cone's angle and nearer than the reach, measured to the cell's centre."""
    grid = TiledMap()
    x, y = 0.303, -0.207  # the apex, off any cell centre
    for i, j, state in cells:
        grid.raise_cells(np.array([i]), np.array([j]), Cell(state))
    expected = math.inf
    for i, j, _ in cells:
        state = grid.get(i, j)
        cx, cy = (i + 0.5) / 100 - x, (j + 0.5) / 100 - y
        d, off = math.hypot(cx, cy), abs(math.remainder(math.atan2(cy, cx) - aim, 2 * math.pi))
        if state in (Cell.H, Cell.XH) and d < reach and off <= half + 1e-12:
            expected = min(expected, d)
    assert nearest_obstacle(grid, x, y, aim, half, reach) == pytest.approx(expected, abs=1e-9)
