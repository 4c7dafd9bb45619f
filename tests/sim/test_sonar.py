"""Sonar: raycast geometry against analytic distances, range limits per profile, echoes."""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.geometry import Pose2D
from dart_sim.rooms import Box, Room, StartSpec
from dart_sim.scene import LocalGroup, StaticScene, make_detector
from dart_sim.sonar import PROFILES, SONAR_X, SonarArray, cone_directions, sonar_specs
from dart_sim.world import SimConfig, SimWorld

QUIET = SimConfig(noise=False)


def ray_box_2d(ox, oy, ang, box: Box) -> float:
    """Distance along a horizontal ray to an upright box (independent slab test), inf if missed."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    px, py = ox - box.center[0], oy - box.center[1]
    u0, v0 = c * px + s * py, -s * px + c * py
    du, dv = c * math.cos(ang) + s * math.sin(ang), -s * math.cos(ang) + c * math.sin(ang)
    tmin, tmax = -math.inf, math.inf
    for o, d, h in ((u0, du, box.size[0] / 2), (v0, dv, box.size[1] / 2)):
        if abs(d) < 1e-12:
            if abs(o) > h:
                return math.inf
            continue
        t1, t2 = (-h - o) / d, (h - o) / d
        tmin, tmax = max(tmin, min(t1, t2)), min(tmax, max(t1, t2))
    return tmin if tmax >= max(tmin, 0.0) and tmin >= 0 else math.inf


_KEEP: list = []


def _one_box_scene(box: Box, *more: Box):
    outline = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    room = Room("t", outline, [box, *more], StartSpec(), "<test>")
    scene = StaticScene(room)
    local = LocalGroup(scene, make_detector("dart"), 5.0)
    _KEEP.append((scene, local))  # DART drops shapes whose skeleton is garbage-collected
    return local.at(10.0, 10.0)


@settings(max_examples=60, deadline=None)
@given(
    cx=st.floats(1.0, 3.0), cy=st.floats(-1.5, 1.5), yaw=st.floats(0.0, math.pi),
    sx=st.floats(0.3, 1.2), sy=st.floats(0.3, 1.2), ang=st.floats(-0.6, 0.6),
)
def test_raycast_matches_analytic_box_distance(cx, cy, yaw, sx, sy, ang):
    box = Box((10.0 + cx, 10.0 + cy), (sx, sy), yaw, 0.5)
    group = _one_box_scene(box)
    sonar = SonarArray(sonar_specs(PROFILES["source"]), max_incidence=math.radians(89.999))
    origin = np.array([10.0, 10.0, 0.3])
    d = np.array([[math.cos(ang), math.sin(ang), 0.0]])
    hits = sonar._cast(origin, d, 5.0, [(group, None)])
    expected = ray_box_2d(10.0, 10.0, ang, box)
    if math.isinf(expected):
        assert hits == []
    else:
        assert len(hits) == 1
        assert hits[0][0] == pytest.approx(expected, abs=1e-6)


def test_grazing_hits_give_no_echo_and_hide_what_is_behind():
    wall = Box((12.0, 10.0), (0.2, 18.0), 0.0, 1.0)  # face at x = 11.9, normal -x
    group = _one_box_scene(wall)
    sonar = SonarArray(sonar_specs(PROFILES["source"]), max_incidence=math.radians(75.0))
    origin = np.array([10.0, 2.0, 0.3])
    for deg, echoed in ((60.0, True), (70.0, True), (80.0, False)):
        a = math.radians(deg)
        hits = sonar._cast(origin, np.array([[math.cos(a), math.sin(a), 0.0]]), 20.0, [(group, None)])
        assert bool(hits) is echoed, deg
        if echoed:
            assert hits[0][0] == pytest.approx(1.9 / math.cos(a), abs=1e-6)
    # a box facing the ray squarely, hidden behind the wall that the ray grazes
    a = math.radians(80.0)
    origin = np.array([11.0, 2.0, 0.3])
    ray = np.array([[math.cos(a), math.sin(a), 0.0]])
    behind = Box((11.0 + 12.0 * math.cos(a), 2.0 + 12.0 * math.sin(a)), (0.4, 0.4), a, 0.5)
    alone = sonar._cast(origin, ray, 20.0, [(_one_box_scene(behind), None)])
    assert alone and alone[0][0] == pytest.approx(11.8, abs=1e-6)
    assert sonar._cast(origin, ray, 20.0, [(_one_box_scene(wall, behind), None)]) == []


def test_cone_rays_stay_inside_the_cone():
    dirs = cone_directions(math.radians(25), math.radians(60), 24)
    assert len(dirs) == 24
    axis = np.array([math.cos(math.radians(25)), math.sin(math.radians(25)), 0.0])
    angles = np.degrees(np.arccos(np.clip(dirs @ axis, -1, 1)))
    assert angles.max() <= 30.0 + 1e-9
    assert angles.max() > 25.0  # the cone is filled to its edge
    assert np.allclose(np.linalg.norm(dirs, axis=1), 1.0)


def _robot_facing_wall(make_room, gap: float, profile: str = "source", n: int = 1, **cfg):
    """A robot facing the x = 10 wall of a 10 m x 10 m room, its sonars ``gap`` from the wall."""
    room = make_room(10.0, 10.0)
    pose = Pose2D(10.0 - SONAR_X - gap, 5.0, 0.0)
    config = SimConfig(noise=False, sonar_profile=profile, **cfg)
    return SimWorld(room, n, config=config, start_poses=[pose])


@pytest.mark.parametrize("gap", [0.3, 0.77, 1.234, 2.5])
def test_wall_at_known_distance(make_room, gap):
    reading = _robot_facing_wall(make_room, gap).bodies[0].sonar()
    for side in ("left", "right"):
        assert reading.echoes[side][0] == pytest.approx(gap, abs=0.006)
        assert not reading.presence[side]


PROFILE_CASES = [
    # gap,  source,        v5,            v6   (None: nothing, "P": presence only)
    (0.10, "P", "P", "P"),
    (0.22, 0.22, "P", 0.22),
    (0.60, 0.60, 0.60, 0.60),
    (1.50, 1.50, 1.50, None),
    (2.80, 2.80, None, None),
]


@pytest.mark.parametrize(("gap", "source", "v5", "v6"), PROFILE_CASES)
def test_range_limits_per_profile(make_room, gap, source, v5, v6):
    for profile, expected in (("source", source), ("v5", v5), ("v6", v6)):
        body = _robot_facing_wall(make_room, gap, profile).bodies[0]
        r = body.sonar()
        if expected == "P":
            assert r.presence["left"] and r.nearest("left") == 0.0, profile
            assert r.echoes["left"] == ()
        elif expected is None:
            assert not r.presence["left"] and r.echoes["left"] == (), profile
            assert r.nearest("left") == math.inf
        else:
            assert r.echoes["left"][0] == pytest.approx(expected, abs=0.006), profile
        spec = {s.name: s for s in body.spec.sonars}["left"]
        assert spec.min_range == PROFILES[profile].min_range


def test_alone_in_the_middle_hears_nothing_own_body_excluded(make_room):
    world = SimWorld(make_room(10.0, 10.0), 1, config=QUIET, start_poses=[Pose2D(5.0, 5.0, 0.3)])
    r = world.bodies[0].sonar()
    assert r.echoes == {"left": (), "right": ()}
    assert r.presence == {"left": False, "right": False}


def test_other_robot_is_an_obstacle(make_room):
    world = SimWorld(make_room(10.0, 10.0), 2, config=QUIET,
                     start_poses=[Pose2D(5.0, 5.0, 0.0), Pose2D(6.0, 5.0, math.pi)])
    for body in world.bodies:
        r = body.sonar()
        nearest = min(r.nearest("left"), r.nearest("right"))
        # 1 m between bases, minus the sonar's 5 cm mount and the other body's half depth
        assert 0.75 <= nearest <= 0.95


def test_echoes_quantised_sorted_at_most_ten(make_room):
    boxes = [Box((3.0 + 0.7 * k, 5.0 + (k % 3 - 1) * 0.8), (0.3, 0.3), 0.0, 0.5) for k in range(4)]
    world = SimWorld(make_room(10.0, 10.0, boxes), 1, config=QUIET, start_poses=[Pose2D(1.5, 5.0, 0.0)])
    r = world.bodies[0].sonar()
    total = 0
    for side in ("left", "right"):
        e = r.echoes[side]
        total += len(e)
        assert len(e) <= 10
        assert list(e) == sorted(e)
        assert all(abs(v * 100 - round(v * 100)) < 1e-6 for v in e)
    assert total >= 3  # several boxes give several echoes


def test_noise_is_seeded_and_bounded(make_room):
    def readings(seed):
        room = make_room(10.0, 10.0)
        w = SimWorld(room, 1, seed=seed, config=SimConfig(sonar_sigma=0.01),
                     start_poses=[Pose2D(10.0 - SONAR_X - 1.0, 5.0, 0.0)])
        out = []
        for _ in range(20):
            w.step()
            out.append(w.bodies[0].sonar().echoes["left"][0])
        return out

    a, b, c = readings(1), readings(1), readings(2)
    assert a == b
    assert a != c
    assert all(abs(v - 1.0) <= 0.05 for v in a)
    assert len(set(a)) > 1


def test_readings_at_ten_hertz(make_room):
    world = SimWorld(make_room(), 1, config=QUIET, start_poses=[Pose2D(3.0, 2.5, 0.0)])
    stamps = []
    for _ in range(8):
        world.step(0.05)
        stamps.append(world.bodies[0].sonar().stamp)
    assert stamps == pytest.approx([0.0, 0.1, 0.1, 0.2, 0.2, 0.3, 0.3, 0.4])


def test_detector_ray_support():
    # the reason for the DART detector: FCL cannot raycast at all
    group = make_detector("fcl").createCollisionGroup()
    assert not group.raycast(np.zeros(3), np.ones(3), dart.collision.RaycastOption(), dart.collision.RaycastResult())
