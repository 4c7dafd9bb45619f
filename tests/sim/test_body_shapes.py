"""Other robots as the sonar's batched raycast sees them: shapes posed in numpy, against DART."""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np
import pytest

from bt_nao.geometry import Pose2D
from dart_sim.body_shapes import KINDS, BodyShapes
from dart_sim.nao import NaoModel
from dart_sim.raycast import dart_cast

N_ROBOTS = 3
DIST_TOL = 1e-6  # m: both are exact, so only rounding separates them (the sonar quantises to 1 cm)
COS_TOL = 1e-6
MIN_AGREEING = 0.999  # of the rays: a ray grazing a shape may hit by one method and miss by the other


def _random_positions(model: NaoModel, rng: np.random.Generator, k: int) -> np.ndarray:
    """DART positions: the simulator's gait postures (standing, walking at any phase) at a pose
    in a 4 m square, and every third one any joint angles and a tilted root."""
    pose = Pose2D(*rng.uniform(0.0, 4.0, 2), rng.uniform(-math.pi, math.pi))
    q = model.positions(pose, rng.uniform(0.0, 2.0 * math.pi), bool(rng.integers(2)))
    if k % 3 == 2:
        q[:3] = rng.normal(0.0, 0.3, 3)  # a tilted root: DART's FreeJoint exponential
        q[6:] = rng.uniform(-1.5, 1.5, len(q) - 6)
    return q


@pytest.fixture(scope="module")
def robots():
    """Three NAO models, a DART collision group of each one's body shapes, and their BodyShapes."""
    models = [NaoModel(f"shapes{i}") for i in range(N_ROBOTS)]
    detector = dart.collision.DARTCollisionDetector()
    groups = []
    for m in models:
        group = detector.createCollisionGroup()
        for node in m.body_shapes:
            group.addShapeFrame(node)
        groups.append(group)
    return models, groups, BodyShapes(models[0].skeleton, models[0].body_shapes)


def test_shapes_are_placed_where_dart_places_them(robots):
    models, _, shapes = robots
    rng = np.random.default_rng(1)
    by_kind = [n for kind in KINDS for n in models[0].body_shapes if n.getShape().getType() == kind]
    for k in range(60):
        q = _random_positions(models[0], rng, k)
        models[0].set_positions(q)
        want = np.array([n.getWorldTransform().matrix() for n in by_kind])
        assert np.abs(shapes.shape_transforms(q)[0] - want).max() < 1e-9


def _rays_near(centre: np.ndarray, rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``n`` rays from 0.3-2.8 m around ``centre`` (x, y), at heights 0-0.7 m, aimed at points
    spread over the robot standing there (many hit, many pass close by)."""
    ang, r = rng.uniform(0.0, 2.0 * math.pi, n), rng.uniform(0.3, 2.8, n)
    origins = np.stack([centre[0] + r * np.cos(ang), centre[1] + r * np.sin(ang), rng.uniform(0.0, 0.7, n)], axis=1)
    aims = np.stack([centre[0] + rng.normal(0.0, 0.12, n), centre[1] + rng.normal(0.0, 0.12, n),
                     rng.uniform(-0.05, 0.65, n)], axis=1)
    dirs = aims - origins
    return origins, dirs / np.linalg.norm(dirs, axis=1)[:, None]


def test_batched_raycast_agrees_with_dart(robots):
    # many random poses and postures of three robots; each batch of rays aims at one of them and
    # is cast against that robot only, by the batched method (all three robots posed at once) and
    # by DART's detector on the same skeleton, posed with the same positions
    models, groups, shapes = robots
    rng = np.random.default_rng(2)
    option, result = dart.collision.RaycastOption(), dart.collision.RaycastResult()
    length = 3.05
    n_rays = hits = agree = 0
    for k in range(150):
        q = np.array([_random_positions(m, rng, k + i) for i, m in enumerate(models)])
        for m, qi in zip(models, q, strict=True):
            m.set_positions(qi)
        bodies = shapes.pose(q)
        target = int(rng.integers(N_ROBOTS))
        origins, dirs = _rays_near(q[target, 3:5], rng, 64)
        want, want_cos, _ = dart_cast(groups[target], origins, dirs, length, None, option, result, False)
        got, got_cos = bodies.cast(origins, dirs, np.full(len(dirs), target))
        got = np.where(got <= length, got, np.inf)
        both = np.isfinite(want) & np.isfinite(got)
        same = (np.isfinite(want) == np.isfinite(got))
        same[both] = (np.abs(want[both] - got[both]) <= DIST_TOL) & (np.abs(want_cos[both] - got_cos[both]) <= COS_TOL)
        n_rays += len(dirs)
        hits += int(both.sum())
        agree += int(same.sum())
    assert hits > 0.3 * n_rays  # the rays do meet the robots (and many pass close by)
    assert agree >= MIN_AGREEING * n_rays


def test_postures_are_cached_and_still_exact(robots):
    models, groups, shapes = robots
    q = models[0].positions(Pose2D(1.0, 1.0, 0.4), 1.0, True)
    first = shapes.pose(q[None])
    moved = q.copy()
    moved[2:5] = (1.3, 3.0, 2.0)  # same posture elsewhere: the cached root-frame shapes, turned
    again = shapes.pose(moved[None])
    assert np.array_equal(first.columns[:, 3], again.columns[:, 3])
    models[0].set_positions(moved)
    origins, dirs = _rays_near(moved[3:5], np.random.default_rng(4), 64)
    want, _, _ = dart_cast(groups[0], origins, dirs, 3.0, None, dart.collision.RaycastOption(),
                           dart.collision.RaycastResult(), False)
    got, _ = again.cast(origins, dirs, np.zeros(len(dirs), dtype=int))
    hit = np.isfinite(want)
    assert hit.any() and np.allclose(got[hit], want[hit], atol=DIST_TOL)


def test_unsupported_shapes_are_refused():
    skeleton = dart.dynamics.Skeleton("cylinder")
    _, body = skeleton.createFreeJointAndBodyNodePair(None)
    node = body.createShapeNode(dart.dynamics.CylinderShape(0.1, 0.3))
    node.createCollisionAspect()
    with pytest.raises(ValueError, match="CylinderShape"):
        BodyShapes(skeleton, [node])
