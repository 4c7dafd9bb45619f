"""Robots' bodies as analytic primitives, for the sonar's batched raycast of other robots.

Why: a DART raycast costs 3-10 us per ray from Python, and asking DART where a robot's 26 shapes
are costs about 65 us per robot; with four robots seeing each other at every reading that was
most of the simulator's time. ``BodyShapes`` reads a skeleton's kinematic tree (a free root
joint, revolute joints: their fixed transforms and axes) and its collision shapes (boxes,
spheres, capsules: sizes and offsets) from DART once. ``pose(q)`` then places every shape of M
robots from their DART position vectors (the vector ``Skeleton.setPositions`` takes) with the
transforms DART computes, in a few batched numpy products, as the ``Bodies`` that
``body_rays.py`` intersects rays with exactly. The shapes in the root body's frame depend on the
joint angles only; they are kept for the last ``POSTURE_CACHE`` postures, so a robot standing, or
walking through gait phases it has been through, costs one rotation.
``tests/sim/test_body_shapes.py`` checks the transforms and the raycasts against DART's.
"""

from __future__ import annotations

import dartpy as dart
import numpy as np

from dart_sim.body_rays import Bodies, ShapeSizes

POSTURE_CACHE = 1024
POSTURE_DIGITS = 12  # rad
KINDS = ("BoxShape", "SphereShape", "CapsuleShape")
# w @ CROSS is the cross-product matrix [w]x of w (3,), flattened row by row
CROSS = np.array([[0, 0, 0, 0, 0, -1, 0, 1, 0], [0, 0, 1, 0, 0, 0, -1, 0, 0], [0, -1, 0, 1, 0, 0, 0, 0, 0]], dtype=float)


def _matrix(iso: dart.math.Isometry3) -> np.ndarray:
    """The 4 x 4 homogeneous matrix of a DART isometry."""
    return np.array(iso.matrix(), dtype=float)


def _rotations(w: np.ndarray) -> np.ndarray:
    """The rotation matrices (M, 3, 3) of rotation vectors ``w`` (M, 3) (Rodrigues:
    I + sin(a)/a [w]x + (1 - cos a)/a^2 [w]x^2, a = |w|); a turn about z alone is built directly."""
    if not w[:, :2].any():  # robots on the floor: the common case, at a third of the cost
        c, s = np.cos(w[:, 2]), np.sin(w[:, 2])
        out = np.zeros((len(w), 3, 3))
        out[:, 0, 0], out[:, 0, 1], out[:, 1, 0], out[:, 1, 1], out[:, 2, 2] = c, -s, s, c, 1.0
        return out
    angle = np.sqrt((w * w).sum(axis=1))
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    k1 = np.where(small, 1.0, np.sin(safe) / safe)[:, None, None]
    k2 = np.where(small, 0.5, (1.0 - np.cos(safe)) / (safe * safe))[:, None, None]
    cross = (w @ CROSS).reshape(-1, 3, 3)
    return np.eye(3) + k1 * cross + k2 * (cross @ cross)


def _revolute_terms(axes: np.ndarray, parent: np.ndarray, child_inv: np.ndarray) -> tuple[np.ndarray, ...]:
    """A revolute joint's transform P R(q) C^-1, with R(q) = I + sin q K + (1 - cos q) K^2 (K the
    unit axis's cross-product matrix), is A0 + sin q A1 + (1 - cos q) A2: the three fixed
    matrices (J, 4, 4) of joints with ``axes`` (J, 3) and transforms ``parent``, ``child_inv``."""
    k = np.zeros((len(axes), 4, 4))
    k[:, :3, :3] = (axes @ CROSS).reshape(-1, 3, 3)
    return parent @ child_inv, parent @ k @ child_inv, parent @ k @ k @ child_inv


def _depth_levels(order: list[int], depth: list[int], parent_of: list[int]) -> list[tuple[slice, np.ndarray]]:
    """Per depth d >= 1 of a tree whose bodies are listed by depth in ``order``: the slice of
    ``order`` holding the bodies at depth d, and their parents' positions within depth d - 1's."""
    position = {b: k for k, b in enumerate(order)}
    levels = []
    for d in range(1, max(depth) + 1):
        members = [b for b in order if depth[b] == d]
        first_parent = min(position[b] for b in order if depth[b] == d - 1)
        levels.append((slice(position[members[0]], position[members[-1]] + 1),
                       np.array([position[parent_of[b]] - first_parent for b in members], dtype=int)))
    return levels


class BodyShapes:
    """The kinematic tree and collision shapes of a skeleton, read from DART once; ``pose(q)``
    places the shapes of ``shape_nodes`` (boxes, spheres, capsules) for any number of robots built
    alike. Supports a FreeJoint root (positions 0-5) and 1-dof RevoluteJoints (all a NaoModel has).

    Bodies are kept in order of depth in the tree (``_order``: body indices), so that each depth's
    transforms follow from the previous depth's in one batched product."""

    def __init__(self, skeleton: dart.dynamics.Skeleton, shape_nodes: list):
        self.n_dofs = skeleton.getNumDofs()
        self.n_bodies = skeleton.getNumBodyNodes()
        self._read_root(skeleton.getBodyNode(0))
        self._read_joints([skeleton.getBodyNode(i) for i in range(self.n_bodies)])
        self._read_shapes(shape_nodes)
        self._postures: dict[bytes, np.ndarray] = {}

    def _read_root(self, root_body) -> None:
        root = root_body.getParentJoint()
        if root.getType() != "FreeJoint" or root.getIndexInSkeleton(0) != 0:
            raise ValueError(f"BodyShapes: the root joint must be a FreeJoint, got {root.getType()}")
        parent, child = _matrix(root.getTransformFromParentBodyNode()), _matrix(root.getTransformFromChildBodyNode())
        # None: the identity (the usual root), no product needed
        self._root_parent = None if np.array_equal(parent, np.eye(4)) else parent
        self._root_child_inv = None if np.array_equal(child, np.eye(4)) else np.linalg.inv(child)

    def _read_joints(self, bodies: list) -> None:
        parent_of, depth = [-1], [0]
        for body in bodies[1:]:
            joint = body.getParentJoint()
            if joint.getType() != "RevoluteJoint":
                raise ValueError(f"BodyShapes: joint {joint.getName()} is a {joint.getType()}, not a RevoluteJoint")
            parent_of.append(body.getParentBodyNode().getIndexInSkeleton())  # DART lists parents first
            depth.append(depth[parent_of[-1]] + 1)
        self._order = sorted(range(len(bodies)), key=lambda i: depth[i])  # stable: the root first
        position = {b: k for k, b in enumerate(self._order)}
        joints = [bodies[b].getParentJoint() for b in self._order[1:]]
        self._dofs = np.array([j.getIndexInSkeleton(0) for j in joints], dtype=int)
        self._joint_terms = _revolute_terms(
            np.array([j.getAxis() for j in joints], dtype=float).reshape(-1, 3),
            np.array([_matrix(j.getTransformFromParentBodyNode()) for j in joints]).reshape(-1, 4, 4),
            np.array([np.linalg.inv(_matrix(j.getTransformFromChildBodyNode())) for j in joints]).reshape(-1, 4, 4))
        self._levels = _depth_levels(self._order, depth, parent_of)
        self._position = position

    def _read_shapes(self, shape_nodes: list) -> None:
        kinds: dict[str, list] = {kind: [] for kind in KINDS}
        for node in shape_nodes:
            shape = node.getShape()
            if shape.getType() not in kinds:
                raise ValueError(f"BodyShapes: {node.getName()} is a {shape.getType()}, not a box, sphere or capsule")
            kinds[shape.getType()].append((node, shape))
        order = [node for kind in KINDS for node, _ in kinds[kind]]
        self._shape_body = np.array([n.getBodyNodePtr().getIndexInSkeleton() for n in order], dtype=int)
        self._shape_offset = np.array([_matrix(n.getRelativeTransform()) for n in order]).reshape(-1, 4, 4)
        spheres = np.array([s.getRadius() for _, s in kinds["SphereShape"]])
        caps = np.array([s.getRadius() for _, s in kinds["CapsuleShape"]])
        cap_half = np.array([s.getHeight() / 2.0 for _, s in kinds["CapsuleShape"]])
        half = np.array([s.getSize() / 2.0 for _, s in kinds["BoxShape"]]).reshape(-1, 3).T[:, :, None]
        self.sizes = ShapeSizes(  # the quadrics: the spheres, both caps of every capsule, the capsules' sides
            box_half=np.array([-half, half]),
            radius=np.concatenate([spheres, caps, caps, caps])[:, None],
            half_length=np.concatenate([np.zeros(len(spheres) + 2 * len(caps)), cap_half])[:, None],
        )
        self._select, self._partner, self._offset0 = self._column_maps(len(kinds["BoxShape"]), len(spheres), cap_half)

    def _column_maps(self, n_box: int, n_sphere: int, cap_half: np.ndarray) -> tuple[np.ndarray, ...]:
        """Constant matrices (4 bodies, columns) taking the bodies' transforms in the root frame,
        laid out as (3, 4 bodies) (rows 0-2 of each body's 4 x 4, bodies in ``_order``), to the
        vectors of ``Bodies.columns`` and to the vectors their offsets dot them with, and the
        offsets' constant part (columns,)."""
        def vec(k: int, j: int) -> np.ndarray:  # picks column j (axes 0-2, centre 3) of shape k's transform
            out = np.zeros(4 * self.n_bodies)
            pos = self._position[int(self._shape_body[k])]
            out[4 * pos:4 * pos + 4] = self._shape_offset[k][:, j]
            return out

        boxes, spheres = range(n_box), range(n_box, n_box + n_sphere)
        capsules = range(n_box + n_sphere, len(self._shape_body))
        zero = np.zeros(4 * self.n_bodies)
        box_axes = [vec(k, j) for j in range(3) for k in boxes]
        centres = ([vec(k, 3) for k in spheres] + [vec(k, 3) + h * vec(k, 2) for k, h in zip(capsules, cap_half, strict=True)]
                   + [vec(k, 3) - h * vec(k, 2) for k, h in zip(capsules, cap_half, strict=True)]
                   + [vec(k, 3) for k in capsules])
        axes = [zero] * (n_sphere + 2 * len(capsules)) + [vec(k, 2) for k in capsules]
        select = np.array(box_axes + centres + axes).T
        partner = np.array([vec(k, 3) for j in range(3) for k in boxes] + [0.5 * c for c in centres]
                           + [zero] * (n_sphere + 2 * len(capsules)) + [vec(k, 3) for k in capsules]).T
        offset0 = np.zeros(select.shape[1])
        offset0[3 * n_box:3 * n_box + len(centres)] = 0.5 * self.sizes.radius[:, 0] ** 2
        return select, partner, offset0

    def root_transforms(self, q: np.ndarray) -> np.ndarray:
        """The root body's world transforms (M, 4, 4) at DART positions ``q`` (M, dofs): DART's
        FreeJoint, the exponential of the rotation vector q[0:3], then the translation q[3:6]."""
        joint = np.zeros((len(q), 4, 4))
        joint[:, :3, :3] = _rotations(q[:, :3])
        joint[:, :3, 3] = q[:, 3:6]
        joint[:, 3, 3] = 1.0
        if self._root_parent is not None:
            joint = self._root_parent @ joint
        return joint if self._root_child_inv is None else joint @ self._root_child_inv

    def _chain(self, angles: np.ndarray) -> np.ndarray:
        """Every body's transform (M, bodies, 4, 4) in the root body's frame, bodies in
        ``_order``, for the joint positions ``angles`` (M, dofs - 6) (DART's, after the root's)."""
        theta = angles[:, self._dofs - 6, None, None]
        a0, a1, a2 = self._joint_terms
        local = a0 + np.sin(theta) * a1 + (1.0 - np.cos(theta)) * a2  # (M, bodies - 1, 4, 4)
        chain = np.empty((len(angles), self.n_bodies, 4, 4))
        chain[:, 0] = np.eye(4)
        previous = chain[:, 0:1]
        for members, parents in self._levels:
            chain[:, members] = previous[:, parents] @ local[:, members.start - 1:members.stop - 1]
            previous = chain[:, members]
        return chain

    def shape_transforms(self, q: np.ndarray) -> np.ndarray:
        """The world transforms (M, shapes, 4, 4) of the shapes (boxes, spheres, capsules in that
        order) at DART positions ``q`` (M, dofs), as ``ShapeNode.getWorldTransform`` gives them."""
        q = np.atleast_2d(q)
        at = [self._position[int(b)] for b in self._shape_body]
        return self.root_transforms(q)[:, None] @ self._chain(q[:, 6:])[:, at] @ self._shape_offset

    def _root_frame(self, angles: np.ndarray) -> np.ndarray:
        """``Bodies.columns`` (M, 4, columns) of M robots with joint positions ``angles``, in the
        root body's frame."""
        chain = self._chain(angles)[:, :, :3, :]  # (M, bodies, 3, 4)
        rows = chain.transpose(0, 2, 1, 3).reshape(len(angles), 3, 4 * self.n_bodies)
        vectors = rows @ self._select
        offsets = self._offset0 - (vectors * (rows @ self._partner)).sum(axis=1)
        return np.concatenate([vectors, offsets[:, None, :]], axis=1)

    def _postured(self, angles: np.ndarray) -> np.ndarray:
        """The root-frame columns of M robots (stacked), from the posture cache where a robot's
        joint positions were seen before, to ``POSTURE_DIGITS`` decimals (a gait phase that came
        back round by float additions differs in its last bits; the shapes then move by less than
        1e-12 m)."""
        keys = [row.tobytes() for row in angles.round(POSTURE_DIGITS)]
        if len(self._postures) + len(keys) > POSTURE_CACHE:
            self._postures.clear()
        missing = [i for i, key in enumerate(keys) if key not in self._postures]
        if missing:
            for key, columns in zip([keys[i] for i in missing], self._root_frame(angles[missing]), strict=True):
                self._postures[key] = columns
        return np.array([self._postures[key] for key in keys])  # a copy: the caller may turn it

    def pose(self, q: np.ndarray) -> Bodies:
        """The shapes of M robots at DART positions ``q`` (M, dofs), ready for ``Bodies.cast``."""
        q = np.atleast_2d(q)
        columns = self._postured(q[:, 6:])
        # turn the vectors with the root; the offsets (dot products of a shape's own vectors) stay
        if self._root_parent is None and self._root_child_inv is None and not q[:, :2].any():
            c, s = np.cos(q[:, 2, None]), np.sin(q[:, 2, None])  # on the floor: a turn about z
            x, y = columns[:, 0], columns[:, 1]
            columns[:, 0], columns[:, 1] = c * x - s * y, s * x + c * y
            return Bodies(base=q[:, 3:6], columns=columns, sizes=self.sizes)
        root = self.root_transforms(q)
        columns[:, :3] = root[:, :3, :3] @ columns[:, :3]
        return Bodies(base=root[:, :3, 3], columns=columns, sizes=self.sizes)
