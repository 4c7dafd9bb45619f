"""Sensing leaves: fresh sonar readings and the questions asked of them.

The two sonar channels are told apart by their mount: "left" is the transducer mounted furthest
to the left (largest ``y`` in ``BodySpec.sonars``), "right" the one furthest to the right.
"""

from __future__ import annotations

import math

from py_trees.common import Status

from bt_nao.behaviours.base import Condition, Leaf, port
from bt_nao.bodies.base import Body, SonarSpec


def side_sonars(body: Body) -> tuple[SonarSpec | None, SonarSpec | None]:
    """(left, right) transducers of ``body`` (None when it has none; the same one for a body
    with a single sonar)."""
    sonars = sorted(body.spec.sonars, key=lambda s: s.y)
    if not sonars:
        return None, None
    return sonars[-1], sonars[0]


def sonar_names(body: Body) -> tuple[str | None, str | None]:
    """(left, right) transducer names of ``body`` (None when it has none)."""
    return tuple(s.name if s else None for s in side_sonars(body))  # type: ignore[return-value]


def side_distances(body: Body) -> tuple[float, float]:
    """Nearest echo (m) of the left and right transducers in the latest reading: 0.0 on
    presence (something nearer than the minimum range), inf when nothing is in range."""
    left, right = sonar_names(body)
    reading = body.sonar()
    return (reading.nearest(left) if left else math.inf, reading.nearest(right) if right else math.inf)


def within_range(body: Body, left: float, right: float) -> tuple[float, float]:
    """The left and right nearest echoes ``left``, ``right`` (m) as the distances their cones are
    proven empty: the transducer's range where nothing was in range (inf), since no echo says
    nothing of what lies beyond it (a NAO V6 sonar ranges 0.8 m: a wall 1 m ahead sends none)."""
    l_spec, r_spec = side_sonars(body)
    return (min(left, l_spec.max_range) if l_spec else left, min(right, r_spec.max_range) if r_spec else right)


class ReadSonar(Leaf):
    """Wait for a sonar reading taken after this leaf started (plus ``Tuning.sonar_settle``), so
    a reading from before a turn is never used. RUNNING until then; SUCCESS with the nearest
    ``d_left``/``d_right`` (inf = nothing in range, 0 = presence below the minimum range)."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {
        "d_left": port(float, "nearest left echo (m)"),
        "d_right": port(float, "nearest right echo (m)"),
    }

    def start(self) -> None:
        self.after = self.ctx.now() + self.ctx.tuning.sonar_settle

    def act(self) -> Status:
        if self.ctx.body.sonar().stamp < self.after:
            return Status.RUNNING
        left, right = side_distances(self.ctx.body)
        self.out("d_left", left)
        self.out("d_right", right)
        return Status.SUCCESS


class IsPathBlocked(Condition):
    """SUCCESS when ``blocked`` is true (the last walk was stopped by an obstacle), else FAILURE."""

    INPUT_PORTS = {"blocked": port(bool, "written by WalkDiscover")}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        return Status.SUCCESS if self.inp("blocked") else Status.FAILURE


class IsSurroundingKnown(Condition):
    """SUCCESS when the policy sees nothing left to learn around the robot (the survey can be
    skipped; the seed policy never skips), else FAILURE."""

    INPUT_PORTS = {}
    OUTPUT_PORTS = {}

    def act(self) -> Status:
        return Status.SUCCESS if self.ctx.policy.skip_survey(self.ctx) else Status.FAILURE
