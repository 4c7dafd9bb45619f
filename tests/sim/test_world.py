"""SimWorld and SimBody: walking, turning, bumping, odometry, determinism, the NAO model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from sim_script import drive_script

from bt_nao.bodies.base import Body
from bt_nao.geometry import Pose2D, wrap_angle
from dart_sim.nao import JOINT_NAMES, TORSO_HEIGHT, NaoModel
from dart_sim.rooms import Box, Room, StartSpec
from dart_sim.sonar import ROBOT_RADIUS
from dart_sim.world import ODOMETRY_START_REACH, SimConfig, SimWorld

QUIET = SimConfig(noise=False)


def since_start(body, start: Pose2D) -> Pose2D:
    """The body's odometry relative to what it read at the start (``start``)."""
    return start.inverse() * body.odometry()


def run_until_done(world: SimWorld, limit: float = 600.0) -> None:
    end = world.time + limit
    while not all(b.motion_done() for b in world.bodies):
        assert world.time < end, "motion never finished"
        world.step()


def test_bodies_named_with_spec(default_room):
    world = SimWorld(default_room, 3, config=QUIET)
    assert [b.name for b in world.bodies] == ["nao1", "nao2", "nao3"]
    b = world.bodies[0]
    assert isinstance(b, Body)
    assert (b.spec.kind, b.spec.width, b.spec.length) == ("nao", 0.30, 0.30)
    assert [s.name for s in b.spec.sonars] == ["left", "right"]
    # odometry starts where each body's walk engine left it, seeded, not at zero
    assert len({body.odometry() for body in world.bodies}) == 3
    assert all(body.odometry() != Pose2D() for body in world.bodies)
    assert world.true_pose("nao2") == default_room.start_poses(3)[1]
    with pytest.raises(KeyError, match="nao9"):
        world.true_pose("nao9")


def test_commands_return_at_once_and_execute_during_step(default_room):
    world = SimWorld(default_room, 1, config=QUIET)
    b = world.bodies[0]
    b.walk(0.5)
    assert not b.motion_done()
    assert world.true_pose("nao1") == default_room.start_poses(1)[0]
    world.step()
    assert world.true_pose("nao1").x == pytest.approx(3.0 + 0.01)
    assert b.now() == pytest.approx(0.1)


@settings(max_examples=15, deadline=None)
@given(distance=st.floats(-0.8, 0.8), angle=st.floats(-3.5, 3.5))
def test_walk_and_turn_reach_the_commanded_amount(distance, angle):
    room = Room("t", np.array([[0.0, 0.0], [6.0, 0.0], [6.0, 6.0], [0.0, 6.0]]), [], StartSpec(), "<test>")
    world = SimWorld(room, 1, config=QUIET, start_poses=[Pose2D(3.0, 3.0, 0.4)])
    b = world.bodies[0]
    o0 = b.odometry()
    b.turn(angle)
    run_until_done(world)
    b.walk(distance)
    run_until_done(world)
    p = world.true_pose("nao1")
    start = Pose2D(3.0, 3.0, 0.4)
    expected = Pose2D(start.x, start.y, wrap_angle(start.theta + angle)).ahead(distance)
    assert p.x == pytest.approx(expected.x, abs=1e-9) and p.y == pytest.approx(expected.y, abs=1e-9)
    assert wrap_angle(p.theta - expected.theta) == pytest.approx(0.0, abs=1e-9)
    assert not b.bumped()
    # noise off: odometry is exactly the motion relative to the start (after its start reading)
    rel = start.inverse() * p
    o = since_start(b, o0)
    assert (o.x, o.y) == pytest.approx((rel.x, rel.y), abs=1e-9)
    assert wrap_angle(o.theta - rel.theta) == pytest.approx(0.0, abs=1e-9)
    assert world.path_length("nao1") == pytest.approx(abs(distance), abs=1e-9)


def test_walk_takes_distance_over_speed(make_room):
    world = SimWorld(make_room(), 1, config=QUIET, start_poses=[Pose2D(1.0, 2.5, 0.0)])
    world.bodies[0].walk(1.0)
    run_until_done(world)
    assert world.time == pytest.approx(10.0, abs=0.1 + 1e-9)
    world.bodies[0].turn(math.pi / 2)
    t0 = world.time
    run_until_done(world)
    assert world.time - t0 == pytest.approx(math.pi, abs=0.1 + 1e-9)


@pytest.mark.parametrize("bumper", ["cylinder", "box"])
def test_walking_into_a_wall_stops_and_bumps(make_room, bumper):
    cfg = SimConfig(noise=False, bumper=bumper)
    world = SimWorld(make_room(6.0, 5.0), 1, config=cfg, start_poses=[Pose2D(4.0, 2.5, 0.0)])
    b = world.bodies[0]
    b.walk(5.0)
    run_until_done(world)
    assert b.bumped()
    x = world.true_pose("nao1").x
    # stopped with the bumper at the wall (within one substep), never through it
    assert 6.0 - 0.145 - 0.01 <= x <= 6.0 - 0.145
    assert world.path_length("nao1") == pytest.approx(x - 4.0)
    b.walk(-0.5)  # the next command clears the flag
    assert not b.bumped()
    run_until_done(world)
    assert not b.bumped()
    assert world.true_pose("nao1").x == pytest.approx(x - 0.5)


def test_a_robot_placed_against_a_wall_can_walk_away_but_not_further_in(make_room):
    world = SimWorld(make_room(6.0, 5.0), 1, config=QUIET, start_poses=[Pose2D(5.9, 2.5, 0.0)])
    b = world.bodies[0]
    b.walk(0.3)
    run_until_done(world)
    assert b.bumped() and world.true_pose("nao1").x == 5.9
    b.turn(math.pi / 2)  # turning in place goes no deeper
    run_until_done(world)
    assert not b.bumped()
    b.turn(math.pi / 2)
    run_until_done(world)
    b.walk(0.5)  # now facing away from the wall
    run_until_done(world)
    assert not b.bumped()
    assert world.true_pose("nao1").x == pytest.approx(5.4)


def test_walking_into_a_box_at_an_angle_bumps(make_room):
    box = Box((3.0, 2.5), (0.6, 0.6), 0.6, 0.5)
    world = SimWorld(make_room(6.0, 5.0, [box]), 1, config=QUIET, start_poses=[Pose2D(1.0, 2.6, 0.0)])
    b = world.bodies[0]
    b.walk(3.0)
    run_until_done(world)
    assert b.bumped()
    p = world.true_pose("nao1")
    corners = box.corners()
    # the bumper (radius 0.145) touches the box: the nearest box point is about 0.145 away
    from dart_sim.polygon import point_in_polygon, segment_distance

    d = segment_distance(p.x, p.y, corners, np.roll(corners, -1, axis=0)).min()
    assert 0.145 - 1e-3 <= d <= 0.145 + 0.012
    assert not point_in_polygon(np.array([p.x]), np.array([p.y]), corners)[0]


def test_two_robots_bump_into_each_other(make_room):
    world = SimWorld(make_room(8.0, 5.0), 2, config=QUIET,
                     start_poses=[Pose2D(2.0, 2.5, 0.0), Pose2D(6.0, 2.5, math.pi)])
    for b in world.bodies:
        b.walk(3.0)
    run_until_done(world)
    assert all(b.bumped() for b in world.bodies)
    gap = world.true_pose("nao1").distance_to(world.true_pose("nao2"))
    assert 0.29 - 1e-9 <= gap <= 0.29 + 0.02


def test_turning_in_place_next_to_a_wall_with_a_cylinder_never_bumps(make_room):
    world = SimWorld(make_room(), 2, config=QUIET)  # back to back, 0.30 m apart
    world.bodies[0].turn(2 * math.pi)
    world.bodies[1].turn(-2 * math.pi)
    run_until_done(world)
    assert not any(b.bumped() for b in world.bodies)


def test_turning_in_place_a_little_clear_of_a_wall_is_not_checked(make_room):
    # 1 mm from the wall: the clearance map refuses the turn, the exact distance allows it (no
    # contact check made); touching the wall (or another robot) the checks are made as before
    world = SimWorld(make_room(6.0, 5.0), 1, config=QUIET, start_poses=[Pose2D(6.0 - 0.145 - 0.001, 2.5, 0.0)])
    world.bodies[0].turn(math.pi)
    run_until_done(world)
    assert world.contact_checks == 0 and not world.bodies[0].bumped()
    assert world.true_pose("nao1").theta == pytest.approx(math.pi)
    touching = SimWorld(make_room(6.0, 5.0), 1, config=QUIET, start_poses=[Pose2D(6.0 - 0.145, 2.5, 0.0)])
    touching.bodies[0].turn(math.pi)
    run_until_done(touching)
    assert touching.contact_checks > 0 and not touching.bodies[0].bumped()
    boxed = SimWorld(make_room(6.0, 5.0), 1, config=SimConfig(noise=False, bumper="box"),
                     start_poses=[Pose2D(6.0 - 0.2, 2.5, 0.0)])
    boxed.bodies[0].turn(0.5)  # a box bumper's corners sweep: checked while they can reach the wall
    run_until_done(boxed)
    assert boxed.contact_checks > 0


def test_stop_halts_motion(make_room):
    world = SimWorld(make_room(), 1, config=QUIET, start_poses=[Pose2D(1.0, 2.5, 0.0)])
    b = world.bodies[0]
    b.walk(2.0)
    world.run(1.0)
    b.stop()
    assert b.motion_done() and not b.bumped()
    x = world.true_pose("nao1").x
    world.run(1.0)
    assert world.true_pose("nao1").x == x == pytest.approx(1.1)


def test_bad_commands_raise(make_room):
    b = SimWorld(make_room(), 1, config=QUIET).bodies[0]
    for bad in (math.nan, math.inf, "1"):
        with pytest.raises(ValueError, match="nao1"):
            b.walk(bad)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="SimConfig.bumper_size"):
        SimConfig(bumper_size=0.31)
    with pytest.raises(ValueError, match="SimConfig.sonar_profile"):
        SimConfig(sonar_profile="v7")


def test_odometry_errors_grow_as_configured(make_room):
    cfg = SimConfig(odom_scale_error=0.05, odom_turn_scale_error=0.1, odom_heading_drift=0.02,
                    odom_noise=0.0, odom_turn_noise=0.0)
    world = SimWorld(make_room(8.0, 5.0), 1, config=cfg, start_poses=[Pose2D(1.0, 2.5, 0.0)])
    b = world.bodies[0]
    o0 = b.odometry()
    b.walk(1.0)
    run_until_done(world)
    # heading drift: 0.02 rad per metre accumulated along the metre
    assert since_start(b, o0).theta == pytest.approx(0.02, abs=1e-9)
    assert math.hypot(since_start(b, o0).x, since_start(b, o0).y) == pytest.approx(1.05, rel=1e-4)
    b.walk(2.0)
    run_until_done(world)
    assert since_start(b, o0).theta == pytest.approx(0.06, abs=1e-9)
    assert world.path_length("nao1") == pytest.approx(3.0)
    b.turn(1.0)
    run_until_done(world)
    assert since_start(b, o0).theta == pytest.approx(0.06 + 1.1, abs=1e-9)
    assert world.true_pose("nao1").theta == pytest.approx(1.0)


def test_odometry_noise_is_random_but_seeded(make_room):
    def final(seed):
        cfg = SimConfig(odom_noise=0.01, odom_scale_error=0.0, odom_heading_drift=0.0)
        w = SimWorld(make_room(8.0, 5.0), 1, seed=seed, config=cfg, start_poses=[Pose2D(1.0, 2.5, 0.0)])
        o0 = w.bodies[0].odometry()
        w.bodies[0].walk(4.0)
        run_until_done(w)
        return since_start(w.bodies[0], o0)

    a, b, c = final(3), final(3), final(4)
    assert a == b and a != c
    for p in (a, c):
        assert abs(p.x - 4.0) < 0.1 and p.x != 4.0


def test_start_odometry_is_seeded_zero_or_given(default_room):
    """A NAO's odometry is relative to where its walk engine started: each body starts with a
    pose drawn from the seed (within ODOMETRY_START_REACH m, any heading), exactly zero with
    odometry_start="zero", or the poses given; the true start pose is the room's either way."""
    def starts(seed: int = 0, **kw) -> list[Pose2D]:
        return [b.odometry() for b in SimWorld(default_room, 4, seed=seed, **kw).bodies]

    seeded = starts()
    assert seeded == starts() and seeded != starts(seed=1)
    assert len(set(seeded)) == 4
    assert all(0.0 < math.hypot(p.x, p.y) <= ODOMETRY_START_REACH for p in seeded)
    headings = [p.theta for q in range(6) for p in starts(seed=q)]
    assert min(headings) < -2.0 and max(headings) > 2.0 and all(-math.pi <= h < math.pi for h in headings)
    # the draws do not touch the other generators: same start poses, same sonar readings
    zero = SimWorld(default_room, 4, config=SimConfig(odometry_start="zero"))
    assert [b.odometry() for b in zero.bodies] == [Pose2D()] * 4
    given_starts = [Pose2D(1.0, -2.0, 0.5 * k) for k in range(4)]
    assert starts(odometry_starts=given_starts) == given_starts
    world = SimWorld(default_room, 4)
    assert [world.true_pose(b.name) for b in world.bodies] == [zero.true_pose(b.name) for b in zero.bodies]
    assert [b.sonar() for b in world.bodies] == [b.sonar() for b in zero.bodies]
    with pytest.raises(ValueError, match="odometry_start"):
        SimConfig(odometry_start="random")
    with pytest.raises(ValueError, match="odometry_starts"):
        SimWorld(default_room, 2, odometry_starts=[Pose2D()])


def _script(world: SimWorld) -> list:
    """``SCRIPT``, driven on every body; returns everything observable, step by step."""
    trace = []
    drive_script(world, lambda i, b: trace.append((world.true_pose(b.name), b.odometry(), b.sonar(), b.bumped())))
    return trace


def test_same_seed_same_run(default_room):
    a = _script(SimWorld(default_room, 2, seed=5))
    b = _script(SimWorld(default_room, 2, seed=5))
    c = _script(SimWorld(default_room, 2, seed=6))
    assert a == b
    assert a != c


def test_nao_model_matches_the_real_robot():
    m = NaoModel("n")
    assert m.skeleton.getNumDofs() - 6 == 25 == len(JOINT_NAMES)
    assert m.mass() == pytest.approx(5.3, abs=0.1)
    assert m.height() == pytest.approx(0.58, abs=0.01)
    assert pytest.approx(0.333, abs=5e-4) == TORSO_HEIGHT
    lf, rf = m.bodies["LFoot"].getWorldTransform().translation(), m.bodies["RFoot"].getWorldTransform().translation()
    assert lf[1] - rf[1] == pytest.approx(0.10)  # hips 0.05 m off centre
    torso = m.bodies["Torso"].getWorldTransform().translation()
    assert torso[2] == pytest.approx(TORSO_HEIGHT)


def test_body_stays_inside_the_footprint_at_every_gait_phase():
    m = NaoModel("n")
    for walking in (False, True):
        for phase in np.linspace(0.0, 2 * math.pi, 25):
            m.set_state(Pose2D(2.0, -1.0, 0.7), phase, walking)
            xmin, ymin, xmax, ymax = m.body_extent()
            assert max(-xmin, xmax, -ymin, ymax) <= 0.15
            # other robots' sonars only consider rays entering this radius around the base
            assert math.hypot(max(-xmin, xmax), max(-ymin, ymax)) <= ROBOT_RADIUS
            # feet on the floor
            soles = [m.bodies[f].getWorldTransform().translation()[2] - 0.04519 for f in ("LFoot", "RFoot")]
            assert min(soles) == pytest.approx(0.0, abs=1e-6)


def test_legs_move_while_walking(make_room):
    world = SimWorld(make_room(), 1, config=QUIET, start_poses=[Pose2D(1.0, 2.5, 0.0)])
    q0 = world.model("nao1").skeleton.getPositions()[6:].copy()
    world.bodies[0].walk(1.0)
    world.run(1.0)
    q1 = world.model("nao1").skeleton.getPositions()
    assert np.abs(q1[6:] - q0).max() > 0.05
    assert q1[3] == pytest.approx(1.1)  # the skeleton is where the body is
    run_until_done(world)
    world.step()
    assert np.allclose(world.model("nao1").skeleton.getPositions()[6:], q0)  # standing again


_WORLDS: dict[int, SimWorld] = {}


def _edges_facing_free_space(room: Room) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """(start, end, unit normal into the free space) of every wall and box edge."""
    from dart_sim.polygon import signed_area

    out = []
    ccw = signed_area(room.outline) > 0
    polygons = [(room.outline, ccw)] + [(box.corners(), signed_area(box.corners()) < 0) for box in room.boxes]
    for poly, left_is_free in polygons:
        for a, b in zip(poly, np.roll(poly, -1, axis=0), strict=True):
            d = (b - a) / np.linalg.norm(b - a)
            left = np.array([-d[1], d[0]])
            out.append((a, b, left if left_is_free else -left))
    return out


# the clearance map's shortcut, up to 0.5 m from a wall or box edge, and the exact one within
# 3 mm of where the bumper would touch: both sides of each shortcut's threshold
@pytest.mark.parametrize("shortcut, offsets", [("_clear", (0.0, 0.5)), ("_exactly_clear", (0.145, 0.168))])
def test_the_clearance_shortcuts_never_skip_a_contact(shortcut, offsets):
    from dart_sim.generator import generate_room

    cleared = []

    @settings(max_examples=60, deadline=None)
    @given(seed=st.integers(0, 5), edge=st.integers(0, 10**6), along=st.floats(0.0, 1.0), off=st.floats(*offsets),
           theta=st.floats(-math.pi, math.pi), travel=st.floats(0.0, 0.02))
    def check(seed, edge, along, off, theta, travel):
        if seed not in _WORLDS:
            _WORLDS[seed] = SimWorld(generate_room(seed), 1, config=QUIET)
        world = _WORLDS[seed]
        robot = world._robots[0]
        edges = _edges_facing_free_space(world.room)
        a, b, normal = edges[edge % len(edges)]
        x, y = a + along * (b - a) + off * normal
        pose = Pose2D(float(x), float(y), theta)
        assume(getattr(world, shortcut)(robot, pose, travel))  # the examples are the poses the shortcut clears
        cleared.append(pose)
        # FCL agrees: nothing touches the bumper anywhere along the increment, nor turning in place
        turned = [Pose2D(pose.x, pose.y, wrap_angle(theta + k * 0.7)) for k in range(1, 5)]
        assert not any(world._collides(robot, p) for p in [pose.ahead(travel * k / 4) for k in range(5)] + turned)

    check()
    # the property holds only where the shortcut skips the check: enough examples were there
    assert len(cleared) >= 50, len(cleared)


def test_clear_of_agrees_with_the_signed_distance():
    from dart_sim.generator import generate_room
    from dart_sim.scene import StaticScene

    rng = np.random.default_rng(3)
    for seed in range(3):
        scene = StaticScene(generate_room(seed))
        lo, hi = scene.lo.min(axis=0) - 0.5, scene.hi.max(axis=0) + 0.5
        for _ in range(300):
            x, y = rng.uniform(lo, hi)
            need = rng.uniform(0.01, 1.0)
            distance = scene.signed_distance(x, y)
            if abs(distance - need) > 1e-9:  # either side of the threshold, not on it
                assert scene.clear_of(x, y, need) == (distance >= need)


def test_the_clearance_shortcut_near_walls_and_box_corners(default_room):
    world = SimWorld(default_room, 1, config=QUIET)
    robot = world._robots[0]
    box = default_room.boxes[1]  # the rotated one
    cleared = 0
    for k in range(200):
        # towards the east wall, and towards the rotated box's corner
        for pose in (Pose2D(5.4 + 0.002 * k, 2.5, 0.0), Pose2D(box.corners()[0][0] - 0.6 + 0.003 * k, box.corners()[0][1], 0.0)):
            if world._clear(robot, pose, 0.01):
                cleared += 1
                assert not world._collides(robot, pose) and not world._collides(robot, pose.ahead(0.01))
    assert cleared > 50  # the shortcut does skip checks away from obstacles
