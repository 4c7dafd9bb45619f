"""Sonar: raycast geometry against analytic distances, range limits per profile, echoes."""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from sim_script import drive_script

from bt_nao.geometry import Pose2D
from dart_sim.nao import TORSO_BOX, TORSO_BOX_OFFSET
from dart_sim.raycast import BoxRaycaster
from dart_sim.rooms import Box, Room, StartSpec
from dart_sim.scene import LocalGroup, LocalIndex, StaticScene, make_detector
from dart_sim.sonar import PROFILES, SONAR_X, NumpyStatic, SonarArray, cone_directions, sonar_specs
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


def _statics(*boxes: Box) -> dict:
    """The walls of a 20 m room plus ``boxes``, for both sonar backends."""
    outline = np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 20.0], [0.0, 20.0]])
    room = Room("t", outline, list(boxes), StartSpec(), "<test>")
    scene = StaticScene(room)
    local = LocalGroup(scene, make_detector("dart"), 5.0)
    _KEEP.append((scene, local))  # DART drops shapes whose skeleton is garbage-collected
    numpy_static = NumpyStatic(BoxRaycaster(scene.pieces), LocalIndex(scene, 5.0).at(10.0, 10.0))
    return {"dart": local.at(10.0, 10.0), "numpy": numpy_static}


def _hits(sonar: SonarArray, static, origin, angle: float, elevation: float = 0.0):
    """(distance, echoed) of one ray, or None when it hits nothing within the sonar's reach."""
    d = np.array([[math.cos(elevation) * math.cos(angle), math.cos(elevation) * math.sin(angle), math.sin(elevation)]])
    o = np.asarray(origin, dtype=float)[None, :]
    dist, cosine, _ = sonar.static_hits(static, o, d)
    if not np.isfinite(dist[0]):
        return None
    return float(dist[0]), bool(sonar.accept(dist, cosine)[0])


SONAR = SonarArray(sonar_specs(PROFILES["source"]), max_incidence=math.radians(89.999))


@settings(max_examples=40, deadline=None)
@given(
    cx=st.floats(0.6, 2.2), cy=st.floats(-1.2, 1.2), yaw=st.floats(0.0, math.pi),
    sx=st.floats(0.3, 1.0), sy=st.floats(0.3, 1.0), ang=st.floats(-0.6, 0.6),
)
def test_raycast_matches_analytic_box_distance(cx, cy, yaw, sx, sy, ang):
    box = Box((10.0 + cx, 10.0 + cy), (sx, sy), yaw, 0.5)
    assume(not box.contains(np.array([10.0]), np.array([10.0]), margin=0.01)[0])  # sonars are never inside
    expected = ray_box_2d(10.0, 10.0, ang, box)
    statics = _statics(box)
    for backend, static in statics.items():
        got = _hits(SONAR, static, (10.0, 10.0, 0.3), ang)
        if expected > SONAR.length:
            assert got is None, backend
        else:
            assert got is not None and got[0] == pytest.approx(expected, abs=1e-6), backend


@settings(max_examples=30, deadline=None)
@given(
    cx=st.floats(0.6, 2.2), cy=st.floats(-1.2, 1.2), yaw=st.floats(0.0, math.pi), h=st.floats(0.1, 0.6),
    ang=st.floats(-0.6, 0.6), elev=st.floats(-0.5, 0.5),
)
def test_numpy_and_dart_raycasts_agree_in_3d(cx, cy, yaw, h, ang, elev):
    # low boxes and tilted rays: the rays may pass over a box or hit its top
    box = Box((10.0 + cx, 10.0 + cy), (0.5, 0.4), yaw, h)
    assume(not box.contains(np.array([10.0]), np.array([10.0]), margin=0.01)[0])
    statics = _statics(box)
    a = _hits(SONAR, statics["dart"], (10.0, 10.0, 0.38), ang, elev)
    b = _hits(SONAR, statics["numpy"], (10.0, 10.0, 0.38), ang, elev)
    assert (a is None) == (b is None)
    if a is not None:
        assert a[0] == pytest.approx(b[0], abs=1e-6)
        assert a[1] == b[1]


@pytest.mark.parametrize("heights", [(1.0, 1.0, 1.0), (1.0, 0.3, 0.6)])
def test_shared_origins_give_the_same_hits_as_one_origin_per_ray(heights):
    # a fan's origin once per transducer (as the world passes them) or repeated per ray: the
    # same numbers to the last bit, with one height for every piece or several
    boxes = [Box((11.2, 10.3), (0.6, 0.4), 0.3, heights[0]), Box((9.0, 9.5), (0.3, 0.8), 1.2, heights[1]),
             Box((10.2, 11.4), (1.5, 0.2), 0.0, heights[2])]
    raycaster = _statics(*boxes)["numpy"].raycaster
    sonar = SonarArray(sonar_specs(PROFILES["source"]))
    origins, dirs = sonar.fans([Pose2D(10.0, 10.0, 0.4), Pose2D(10.4, 10.6, -2.0), Pose2D(9.5, 10.2, 2.5)])
    per_ray = raycaster.cast(origins, dirs, sonar.length)
    shared = raycaster.cast(sonar.shared_origins(origins), dirs, sonar.length)
    assert len(sonar.shared_origins(origins)) == 6
    assert np.isfinite(per_ray[0]).any()
    for a, b in zip(per_ray, shared, strict=True):
        assert a.tobytes() == b.tobytes()


def test_grazing_hits_give_no_echo_and_hide_what_is_behind():
    sonar = SonarArray(sonar_specs(PROFILES["source"]), max_incidence=math.radians(60.0))
    wall = Box((12.0, 10.0), (0.2, 18.0), 0.0, 1.0)  # face at x = 11.9, normal -x
    a = math.radians(70.0)
    behind = Box((11.45 + 2.5 * math.cos(a), 2.0 + 2.5 * math.sin(a)), (0.4, 0.4), a, 0.5)  # faces the ray
    for backend, static in _statics(wall).items():
        for deg, echoed in ((30.0, True), (55.0, True), (70.0, False)):
            got = _hits(sonar, static, (11.45, 2.0, 0.3), math.radians(deg))
            assert got is not None and got[1] is echoed, (backend, deg)
            assert got[0] == pytest.approx(0.45 / math.cos(math.radians(deg)), abs=1e-6)
        alone = _hits(sonar, _statics(behind)[backend], (11.45, 2.0, 0.3), a)
        assert alone == (pytest.approx(2.3, abs=1e-6), True)
        shadowed = _hits(sonar, _statics(wall, behind)[backend], (11.45, 2.0, 0.3), a)
        assert shadowed is not None and shadowed[1] is False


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


@pytest.mark.parametrize("backend", ["numpy", "dart"])
@pytest.mark.parametrize("gap", [0.3, 0.77, 1.234, 2.5])
def test_wall_at_known_distance(make_room, gap, backend):
    reading = _robot_facing_wall(make_room, gap, sonar_backend=backend).bodies[0].sonar()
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
    # the other robot is seen where it is now, after it moved
    world.bodies[1].walk(-0.5)
    while not world.bodies[1].motion_done():
        world.step()
    r = world.bodies[0].sonar()
    assert 1.25 <= min(r.nearest("left"), r.nearest("right")) <= 1.45


@pytest.mark.parametrize("robots", ["numpy", "dart"])
@pytest.mark.parametrize("gap", [0.4, 0.8, 1.3, 2.8])
def test_robot_standing_in_front_is_heard_at_its_range(make_room, gap, robots):
    # nao2 faces nao1 ``gap`` m away (base to base); the nearest point of it a sonar ray meets is
    # its torso's front face, reached by the horizontal ray closest to straight ahead
    world = SimWorld(make_room(10.0, 10.0), 2, config=SimConfig(noise=False, sonar_robots=robots),
                     start_poses=[Pose2D(3.0, 5.0, 0.0), Pose2D(3.0 + gap, 5.0, math.pi)])
    front = TORSO_BOX_OFFSET[0] + TORSO_BOX[0] / 2.0
    ahead = min(abs(math.atan2(d[1], d[0])) for d in SONAR.dirs[0] if abs(d[2]) < 1e-12)
    expected = (gap - SONAR_X - front) / math.cos(ahead)
    r = world.bodies[0].sonar()
    for side in ("left", "right"):
        assert r.echoes[side] == (pytest.approx(expected, abs=0.006),), side


def test_robot_backends_agree_along_a_walk(default_room):
    # four robots walking near each other, noise on: every reading of the batched numpy raycast
    # of other robots equals the per-ray DART raycast's, and a second run repeats it exactly
    traces, robot_echoes = {}, 0
    for name, robots in (("numpy", "numpy"), ("again", "numpy"), ("dart", "dart")):
        world = SimWorld(default_room, 4, seed=5, config=SimConfig(sonar_robots=robots))
        trace = []

        def observe(i, body, world=world, trace=trace):
            nonlocal robot_echoes
            trace.append(body.sonar())
            raw = world._robots[i].sonar._cache_raw  # reflector ids -1..-4: the robots
            robot_echoes += any(-4 <= owner <= -1 for hits in raw for _, owner in hits)

        drive_script(world, observe, steps=300)
        traces[name] = trace
    assert traces["numpy"] == traces["again"] == traces["dart"]
    assert robot_echoes > 3 * 100  # the robots did hear each other (about 15 % of the readings)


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


@pytest.mark.parametrize("room_file", ["dungeon/img_10001.png", "house_expo/house_expo_room_1451.json"])
def test_backends_agree_along_a_walk_in_large_rooms(shared_dir, room_file):
    # large rooms: each robot's raycasts only see the pieces near it (rebuilt as it moves)
    from dart_sim.rooms import load_room

    room = load_room(shared_dir / "rooms" / room_file, resolution=0.02)
    traces = {}
    for backend in ("numpy", "dart"):
        world = SimWorld(room, 2, config=SimConfig(noise=False, sonar_backend=backend))
        trace = []
        k = 0
        for _ in range(400):
            for b in world.bodies:
                if b.motion_done():
                    b.turn(1.1) if k % 2 else b.walk(1.5)
                    k += 1
            world.step()
            trace.append(tuple(b.sonar() for b in world.bodies))
        traces[backend] = trace
    assert len(room.obstacles()) > 40
    assert traces["numpy"] == traces["dart"]
    assert any(r.echoes["left"] for step in traces["numpy"] for r in step)
