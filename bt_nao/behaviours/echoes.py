"""What a body's two sonars say, as the leaves use it: which transducer is "left" and which
"right", each side's nearest echo, and the vote that keeps one odd reading from counting.

The two sonar channels are told apart by their mount: "left" is the transducer mounted furthest
to the left (largest ``y`` in ``BodySpec.sonars``), "right" the one furthest to the right.
Below the leaves (``RobotContext`` holds an ``EchoVote``); ``sensing`` holds the leaves.
"""

from __future__ import annotations

import math
from collections import deque

from bt_nao.bodies.base import Body, SonarReading, SonarSpec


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


class EchoVote:
    """Each side's nearest echo: the latest reading's, unless it heard nothing in range; then
    the median of the latest ``votes`` readings (odd), so one reading's dropped echo does not
    count. A NAO's sonar drops echoes (the simulation's ``nao`` level: 1 %), and "nothing in
    range" proves the cone free up to the sonar's range: a dropped echo before a wall would
    prove it free through the wall. An echo is never outvoted: a spurious one (an echo from
    nowhere) proves less, not more, and the latest echo is the one taken where the robot now
    stands and faces (a median of readings taken while turning would be placed at the wrong
    heading). One vote is the latest reading as it is. ``feed`` every reading the body gives (a
    reading already fed is ignored); the readings that vote are the latest ``votes`` fed."""

    def __init__(self, names: tuple[str | None, str | None], votes: int = 1) -> None:
        self.names = names  # (left, right) transducers, as ``sonar_names`` gives them
        self.votes = votes  # odd: ``Tuning`` checks
        self._readings: deque[tuple[float, float, float]] = deque(maxlen=votes)  # (stamp, left, right)

    def feed(self, reading: SonarReading) -> None:
        if self._readings and reading.stamp <= self._readings[-1][0]:
            return
        left, right = self.names
        self._readings.append((reading.stamp, reading.nearest(left) if left else math.inf,
                               reading.nearest(right) if right else math.inf))

    def distances(self) -> tuple[float, float]:
        """(left, right) nearest echoes (m; 0.0 presence, inf nothing in range): the latest
        reading's where it heard something, else the vote of the readings held (until ``votes``
        were fed, of an even count the nearer middle one: proving less free)."""
        if not self._readings:
            return math.inf, math.inf
        latest, middle = self._readings[-1], (len(self._readings) - 1) // 2
        return tuple(latest[side] if math.isfinite(latest[side]) else sorted(r[side] for r in self._readings)[middle]
                     for side in (1, 2))  # type: ignore[return-value]

    def since(self) -> float:
        """The stamp of the oldest reading that votes (-inf until ``votes`` readings were fed)."""
        return self._readings[0][0] if len(self._readings) == self.votes else -math.inf


def within_range(body: Body, left: float, right: float) -> tuple[float, float]:
    """The left and right nearest echoes ``left``, ``right`` (m) as the distances their cones are
    proven empty: the transducer's range where nothing was in range (inf), since no echo says
    nothing of what lies beyond it (a NAO V6 sonar ranges 0.8 m: a wall 1 m ahead sends none)."""
    l_spec, r_spec = side_sonars(body)
    return (min(left, l_spec.max_range) if l_spec else left, min(right, r_spec.max_range) if r_spec else right)
