"""The NAO H25 humanoid as a DART skeleton: 25 revolute joints, box/capsule/sphere shapes.

Dimensions follow Aldebaran's published H25 kinematics (neck 0.1265, shoulders 0.098 off centre
and 0.100 up, upper arm 0.105, lower arm 0.056, hand 0.058, hips 0.050 off centre and 0.085
down, thigh 0.100, tibia 0.1029, foot height 0.045): the torso stands 0.333 m above the sole at
the zero pose, the head top at about 0.58 m; masses add up to about 5.3 kg.

The two hip yaw-pitch joints of the real NAO are one motor, so here they are one joint
(``HipYawPitch``) between the torso and a pelvis carrying both legs: 2 head + 12 arm + 1 pelvis
+ 10 leg joints = 25 DoF. The root is a free joint driven kinematically from the commanded
velocity (as ALMotion.move does); the legs and arms follow a simple cosmetic gait.

The base frame of the robot is on the floor under the torso; the bumper is a vertical cylinder
(or box) around the base that fits inside the 0.30 m x 0.30 m footprint; the body's shapes stay
inside it at every gait phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import dartpy as dart
import numpy as np

from bt_nao.geometry import Pose2D

HIP_Z, HIP_Y = 0.085, 0.050
THIGH, TIBIA, FOOT_HEIGHT = 0.100, 0.1029, 0.04519
TORSO_HEIGHT = HIP_Z + THIGH + TIBIA + FOOT_HEIGHT  # torso origin above the sole at the zero pose: 0.333 m
NECK_Z, SHOULDER_Y, SHOULDER_Z = 0.1265, 0.098, 0.100
UPPER_ARM, ELBOW_Y, LOWER_ARM, HAND = 0.105, 0.015, 0.05595, 0.05775

X, Y, Z = (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)


@dataclass(frozen=True)
class Link:
    """One joint and the body it moves: name of the joint, parent body, axis, offset of the joint
    in the parent body's frame, body name, mass, shape ("box", size) / ("capsule_x|z", r, length)
    / ("sphere", r) and the shape's offset in the body frame."""

    joint: str
    parent: str
    axis: tuple[float, float, float]
    offset: tuple[float, float, float]
    body: str
    mass: float
    shape: tuple
    shape_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)


def _links() -> list[Link]:
    links = [
        Link("HeadYaw", "Torso", Z, (0, 0, NECK_Z), "Neck", 0.078, ("capsule_z", 0.02, 0.02), (0, 0, 0.01)),
        Link("HeadPitch", "Neck", Y, (0, 0, 0), "Head", 0.605, ("sphere", 0.06), (0.0, 0, 0.065)),
        Link("HipYawPitch", "Torso", Z, (0, 0, -HIP_Z), "Pelvis", 0.140, ("box", (0.05, 0.14, 0.03)), (0, 0, 0.02)),
    ]
    for side, s in (("L", 1.0), ("R", -1.0)):
        links += [
            Link(f"{side}ShoulderPitch", "Torso", Y, (0, s * SHOULDER_Y, SHOULDER_Z), f"{side}Shoulder", 0.093,
                 ("sphere", 0.025)),
            Link(f"{side}ShoulderRoll", f"{side}Shoulder", Z, (0, 0, 0), f"{side}Biceps", 0.158,
                 ("capsule_x", 0.022, UPPER_ARM - 0.02), (UPPER_ARM / 2, s * ELBOW_Y / 2, 0)),
            Link(f"{side}ElbowYaw", f"{side}Biceps", X, (UPPER_ARM, s * ELBOW_Y, 0), f"{side}Elbow", 0.065,
                 ("sphere", 0.02)),
            Link(f"{side}ElbowRoll", f"{side}Elbow", Z, (0, 0, 0), f"{side}ForeArm", 0.078,
                 ("capsule_x", 0.02, LOWER_ARM - 0.01), (LOWER_ARM / 2, 0, 0)),
            Link(f"{side}WristYaw", f"{side}ForeArm", X, (LOWER_ARM, 0, 0), f"{side}Hand", 0.175,
                 ("box", (0.05, 0.03, 0.04)), (0.03, 0, 0)),
            Link(f"{side}Hand", f"{side}Hand", Y, (HAND, 0, 0), f"{side}Fingers", 0.010,
                 ("box", (0.025, 0.02, 0.02)), (0.01, 0, 0)),
            Link(f"{side}HipRoll", "Pelvis", X, (0, s * HIP_Y, 0), f"{side}Hip", 0.141, ("sphere", 0.03)),
            Link(f"{side}HipPitch", f"{side}Hip", Y, (0, 0, 0), f"{side}Thigh", 0.390,
                 ("capsule_z", 0.035, THIGH - 0.04), (0, 0, -THIGH / 2)),
            Link(f"{side}KneePitch", f"{side}Thigh", Y, (0, 0, -THIGH), f"{side}Tibia", 0.301,
                 ("capsule_z", 0.03, TIBIA - 0.04), (0, 0, -TIBIA / 2)),
            Link(f"{side}AnklePitch", f"{side}Tibia", Y, (0, 0, -TIBIA), f"{side}Ankle", 0.134, ("sphere", 0.025)),
            Link(f"{side}AnkleRoll", f"{side}Ankle", X, (0, 0, 0), f"{side}Foot", 0.172,
                 ("box", (0.16, 0.085, 0.02)), (0.02, 0, -FOOT_HEIGHT + 0.01)),
        ]
    return links


LINKS = _links()
JOINT_NAMES = tuple(link.joint for link in LINKS)
TORSO_MASS = 1.05
TORSO_BOX = (0.09, 0.14, 0.19)
TORSO_BOX_OFFSET = (-0.005, 0.0, 0.05)
POSTURES = 1024  # gait postures kept by NaoModel.positions


def _iso(translation=(0.0, 0.0, 0.0), rotation: np.ndarray | None = None) -> dart.math.Isometry3:
    t = dart.math.Isometry3()
    t.set_identity()
    if rotation is not None:
        t.set_rotation(rotation)
    t.set_translation(np.asarray(translation, dtype=float))
    return t


def _shape(spec: tuple) -> tuple[dart.dynamics.Shape, np.ndarray | None]:
    """A DART shape and the rotation that aligns it (capsules lie along z in DART)."""
    kind = spec[0]
    if kind == "box":
        return dart.dynamics.BoxShape(np.asarray(spec[1], dtype=float)), None
    if kind == "sphere":
        return dart.dynamics.SphereShape(spec[1]), None
    if kind == "capsule_z":
        return dart.dynamics.CapsuleShape(spec[1], spec[2]), None
    if kind == "capsule_x":
        return dart.dynamics.CapsuleShape(spec[1], spec[2]), dart.math.eulerXYZToMatrix(np.array([0.0, math.pi / 2, 0.0]))
    raise ValueError(f"unknown shape kind {kind!r}")


class NaoModel:
    """One NAO skeleton: ``body_shapes`` (seen by other robots' sonars) and ``bumper`` (the shape
    checked for contact). ``set_state(pose, phase, walking)`` places and animates it."""

    def __init__(self, name: str, bumper: str = "cylinder", bumper_size: float = 0.29):
        self.name = name
        self.skeleton = dart.dynamics.Skeleton(name)
        self.root_joint, self.torso = self.skeleton.createFreeJointAndBodyNodePair(None)
        self.root_joint.setName(f"{name}_root")
        self.torso.setName("Torso")
        self.torso.setInertia(dart.dynamics.Inertia(TORSO_MASS, np.zeros(3), np.eye(3) * 1e-3))
        bodies = {"Torso": self.torso}
        self.body_shapes = [self._add_shape(self.torso, ("box", TORSO_BOX), TORSO_BOX_OFFSET)]
        for link in LINKS:
            joint, body = self.skeleton.createRevoluteJointAndBodyNodePair(bodies[link.parent])
            joint.setName(link.joint)
            joint.setAxis(np.asarray(link.axis, dtype=float))
            joint.setTransformFromParentBodyNode(_iso(link.offset))
            body.setName(link.body)
            body.setInertia(dart.dynamics.Inertia(link.mass, np.zeros(3), np.eye(3) * 1e-4))
            bodies[link.body] = body
            self.body_shapes.append(self._add_shape(body, link.shape, link.shape_offset))
        self.bodies = bodies
        self.dof_index = {link.joint: 6 + i for i, link in enumerate(LINKS)}
        # the bumper stands on the floor: the torso origin is TORSO_HEIGHT up, minus the gait's dip
        if bumper == "cylinder":
            bshape: dart.dynamics.Shape = dart.dynamics.CylinderShape(bumper_size / 2.0, 0.56)
        elif bumper == "box":
            bshape = dart.dynamics.BoxShape(np.array([bumper_size, bumper_size, 0.56]))
        else:
            raise ValueError(f"bumper: must be 'cylinder' or 'box', got {bumper!r}")
        self.bumper = self.torso.createShapeNode(bshape)
        self.bumper.createCollisionAspect()
        self.bumper.setRelativeTransform(_iso((0.0, 0.0, 0.29 - TORSO_HEIGHT)))
        self._q = np.zeros(self.skeleton.getNumDofs())
        self._postures: dict[tuple[float, bool], np.ndarray] = {}  # (phase, walking) -> torso height, joint angles
        self._rest = np.zeros(len(LINKS))
        for side, s in (("L", 1.0), ("R", -1.0)):
            self._rest[self.dof_index[f"{side}ShoulderPitch"] - 6] = 1.45  # arms hanging down
            self._rest[self.dof_index[f"{side}ElbowYaw"] - 6] = -s * 1.2
            self._rest[self.dof_index[f"{side}ElbowRoll"] - 6] = -s * 0.3
        self.set_state(Pose2D(), 0.0, False)

    @staticmethod
    def _add_shape(body, spec: tuple, offset) -> dart.dynamics.ShapeNode:
        shape, rot = _shape(spec)
        node = body.createShapeNode(shape)
        node.createCollisionAspect()
        node.setRelativeTransform(_iso(offset, rot))
        return node

    def mass(self) -> float:
        """Total mass of the skeleton (kg)."""
        return float(self.skeleton.getMass())

    def joint_angles(self, phase: float, walking: bool) -> tuple[np.ndarray, float]:
        """Joint angles (in LINKS order) and the torso height for a gait ``phase`` (rad).

        Standing: legs straight, torso 0.333 m up. Walking: bent knees, hips swinging in
        antiphase, feet kept flat; the torso is as high as the longer (stance) leg allows.
        """
        q = self._rest.copy()
        if not walking:
            return q, TORSO_HEIGHT
        drops = []
        for side, shift in (("L", 0.0), ("R", math.pi)):
            swing = math.sin(phase + shift)
            lift = max(0.0, math.cos(phase + shift))
            hip = -0.15 - 0.18 * swing  # negative pitch moves the leg forward
            knee = 0.30 + 0.25 * lift
            q[self.dof_index[f"{side}HipPitch"] - 6] = hip
            q[self.dof_index[f"{side}KneePitch"] - 6] = knee
            q[self.dof_index[f"{side}AnklePitch"] - 6] = -(hip + knee)
            q[self.dof_index[f"{side}ShoulderPitch"] - 6] = 1.45 + 0.2 * swing  # arms swing opposite
            drops.append(HIP_Z + THIGH * math.cos(hip) + TIBIA * math.cos(hip + knee) + FOOT_HEIGHT)
        return q, max(drops)

    def positions(self, pose: Pose2D, phase: float, walking: bool) -> np.ndarray:
        """The skeleton's DART position vector (free root joint: rotation vector, translation;
        then the joints in LINKS order) for the base at ``pose`` (room frame) and the gait
        posture at ``phase`` (the posture kept for the last ``POSTURES`` phases)."""
        posture = self._postures.get((phase, walking))
        if posture is None:
            q, height = self.joint_angles(phase, walking)
            posture = np.concatenate([[height], q])
            if len(self._postures) >= POSTURES:
                self._postures.clear()
            self._postures[(phase, walking)] = posture
        out = np.zeros(len(self._q))
        out[2], out[3], out[4] = pose.theta, pose.x, pose.y
        out[5:] = posture
        return out

    def set_positions(self, q: np.ndarray) -> None:
        """Pose the skeleton at DART positions ``q`` (as ``positions`` gives them)."""
        self._q[:] = q
        self.skeleton.setPositions(self._q)
        # keep the bumper standing on the floor whatever the torso height
        self.bumper.setRelativeTransform(_iso((0.0, 0.0, 0.29 - self._q[5])))

    def set_state(self, pose: Pose2D, phase: float, walking: bool) -> None:
        """Place the robot's base at ``pose`` (room frame) and set the gait posture."""
        self.set_positions(self.positions(pose, phase, walking))

    def set_base(self, pose: Pose2D) -> None:
        """Move only the base (for contact checks); posture unchanged."""
        self._q[2] = pose.theta
        self._q[3] = pose.x
        self._q[4] = pose.y
        self.root_joint.setPositions(self._q[:6])

    def body_extent(self) -> np.ndarray:
        """(xmin, ymin, xmax, ymax) of the body shapes' bounding boxes in the base frame."""
        world_to_base = np.linalg.inv(self._base_matrix())
        pts = []
        for node in self.body_shapes:
            bb = node.getShape().getBoundingBox()
            lo, hi = bb.getMin(), bb.getMax()
            corners = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
            pts.append((world_to_base @ node.getWorldTransform().matrix() @ corners.T).T[:, :3])
        allp = np.vstack(pts)
        return np.array([allp[:, 0].min(), allp[:, 1].min(), allp[:, 0].max(), allp[:, 1].max()])

    def height(self) -> float:
        """The highest point of the body above the floor (m)."""
        top = -math.inf
        for node in self.body_shapes:
            bb = node.getShape().getBoundingBox()
            m = node.getWorldTransform().matrix()
            lo, hi = bb.getMin(), bb.getMax()
            for x in (lo[0], hi[0]):
                for y in (lo[1], hi[1]):
                    for z in (lo[2], hi[2]):
                        top = max(top, float((m @ np.array([x, y, z, 1.0]))[2]))
        return top

    def _base_matrix(self) -> np.ndarray:
        c, s = math.cos(self._q[2]), math.sin(self._q[2])
        m = np.eye(4)
        m[:2, :2] = [[c, -s], [s, c]]
        m[0, 3], m[1, 3] = self._q[3], self._q[4]
        return m
