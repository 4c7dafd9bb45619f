"""2-D poses and rigid transforms (metres, radians, counter-clockwise, x forward/right, y left/up).

A ``Pose2D`` is both a pose and the transform that maps points from the pose's frame into the
frame the pose is expressed in, so ``frame_pose * local_pose`` composes and ``inverse()`` undoes.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

ANGLE_TIE = 1e-9  # rad: angles closer than this are a tie (float round-off, not a preference)


def wrap_angle(angle: float) -> float:
    """The same angle in [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def angle_between(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    """The unsigned angle between directions ``a`` and ``b`` (rad, element-wise, 0 to pi)."""
    return np.abs(np.angle(np.exp(1j * (np.asarray(a) - b))))


def sense_against(turned: float) -> float:
    """The sense (+1 counter-clockwise, -1 clockwise) of a turn that brings ``turned``, a sum of
    turns, back toward zero; counter-clockwise when the sum is zero up to ``ANGLE_TIE``. For the
    choices that are ties (a half turn either way, a heading half-way between two axes): they
    are made by this rule, never by round-off, so a pose that differs by 1e-15 (another start
    odometry) makes the same choice."""
    return -1.0 if turned > ANGLE_TIE else 1.0


class Pose2D(NamedTuple):
    """A pose ``(x, y, theta)``; also the transform from its own frame to its parent frame."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __mul__(self, other: Pose2D) -> Pose2D:  # type: ignore[override]
        """Compose: ``self`` applied after ``other`` (other is expressed in self's frame)."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            wrap_angle(self.theta + other.theta),
        )

    def inverse(self) -> Pose2D:
        """The transform from the parent frame back into this pose's frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2D(-c * self.x - s * self.y, s * self.x - c * self.y, wrap_angle(-self.theta))

    def transform_point(self, px: float, py: float) -> tuple[float, float]:
        """A point given in this pose's frame, expressed in the parent frame."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return (self.x + c * px - s * py, self.y + s * px + c * py)

    def ahead(self, distance: float) -> Pose2D:
        """The pose reached by walking ``distance`` straight ahead."""
        return Pose2D(
            self.x + distance * math.cos(self.theta),
            self.y + distance * math.sin(self.theta),
            self.theta,
        )

    def distance_to(self, other: Pose2D) -> float:
        """Euclidean distance between the two positions (headings ignored)."""
        return math.hypot(other.x - self.x, other.y - self.y)

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in self)


def bands_in_cone(radius: float, half_angle: float, depth: float, min_width: float = 0.0
                  ) -> list[tuple[float, float, float]]:
    """Rectangles ``(x0, x1, half_width)``, centred on the axis, inside a cone with its apex at
    the origin, its axis along +x, half angle ``half_angle`` (rad, below pi/2) and reach
    ``radius``: one per band of ``x``, ``depth`` deep from the apex outward, the last one cut at
    the arc. The binding corners are the near ones (the edges: ``half_width <= tan(half_angle)
    * x0``) and the far ones (the arc: ``x1^2 + half_width^2 <= radius^2``). Bands narrower than
    ``min_width`` (in full) are left out."""
    if not (0.0 < half_angle < math.pi / 2) or depth <= 0:
        raise ValueError(f"bands_in_cone: bad cone or bands ({half_angle=}, {depth=})")
    out, x0 = [], 0.0
    while x0 < radius - 1e-9:
        x1 = min(x0 + depth, radius)
        half = min(math.tan(half_angle) * x0, math.sqrt(max(0.0, radius * radius - x1 * x1)))
        if 2.0 * half >= max(min_width, 1e-9):
            out.append((x0, x1, half))
        x0 = x1
    return out


def bands_in_sector(apex: tuple[float, float], low: float, high: float, radius: float, inner: float,
                    start: float, stop: float, depth: float, min_width: float = 0.0) -> list[tuple[float, float, float, float]]:
    """Rectangles ``(x0, x1, y0, y1)`` inside a circular sector, one per band of ``x``.

    The sector has its apex at ``apex``, spans the directions ``low`` to ``high`` (rad,
    counter-clockwise from +x, ``-pi/2 < low <= high < pi/2``) and reaches ``radius``. The bands
    are ``depth`` deep from ``start`` up to ``stop``; each rectangle runs from ``y0 = inner``
    (above the apex) as far up as the sector allows. A sector no wider than a half plane is
    convex, so a rectangle whose four corners lie in it lies in it; the binding corners are the
    near top one (the upper edge), the far bottom one (the lower edge) and the far top one (the
    arc). Bands narrower than ``min_width`` are left out.
    """
    ax, ay = apex
    if not (-math.pi / 2 < low <= high < math.pi / 2) or inner < ay or depth <= 0:
        raise ValueError(f"bands_in_sector: bad sector or bands ({low=}, {high=}, {inner=}, {ay=}, {depth=})")
    out = []
    x0 = max(start, ax)
    while x0 + depth <= stop + 1e-9:
        x1 = x0 + depth
        if (x1 - ax) >= radius or inner - ay < math.tan(low) * (x1 - ax):
            break  # the arc or the lower edge cuts the band's bottom: farther bands fare no better
        y1 = min(ay + math.tan(high) * (x0 - ax), ay + math.sqrt(radius * radius - (x1 - ax) ** 2))
        if y1 - inner >= max(min_width, 1e-9):
            out.append((x0, x1, inner, y1))
        x0 = x1
    return out
