"""The NAO's size and sonars, one home for the simulated NAO (``dart_sim``) and the real one
(``bt_nao.bodies.naoqi``): both must describe the same body to the map writers and estimators.

Profiles: ``source`` (the source document: presence below 0.15 m, nothing beyond 3 m), ``v5``
(Aldebaran NAO V5 documentation: 0.25 - 2.55 m) and ``v6`` (NAO V6: 0.20 - 0.80 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from bt_nao.bodies.base import BodySpec, SonarSpec

FOOTPRINT = 0.30  # the body's footprint side used by map writers (m)
SONAR_X, SONAR_Y, SONAR_Z, SONAR_YAW = 0.05, 0.04, 0.38, math.radians(25.0)
WALK_SPEED = 0.1  # m/s: the NAO's walking speed, as the project drives it
TURN_RATE = 0.5  # rad/s


@dataclass(frozen=True)
class SonarProfile:
    name: str
    min_range: float
    max_range: float
    cone: float = math.radians(60.0)


PROFILES = {
    "source": SonarProfile("source", 0.15, 3.0),
    "v5": SonarProfile("v5", 0.25, 2.55),
    "v6": SonarProfile("v6", 0.20, 0.80),
}


def sonar_specs(profile: SonarProfile) -> tuple[SonarSpec, SonarSpec]:
    """The left and right transducers of a NAO, in the base frame (floor under the torso)."""
    return (
        SonarSpec("left", SONAR_X, SONAR_Y, SONAR_Z, SONAR_YAW, profile.cone, profile.min_range, profile.max_range),
        SonarSpec("right", SONAR_X, -SONAR_Y, SONAR_Z, -SONAR_YAW, profile.cone, profile.min_range, profile.max_range),
    )


def nao_spec(profile: str = "source", walk_speed: float = WALK_SPEED, turn_rate: float = TURN_RATE) -> BodySpec:
    """A NAO's BodySpec with the sonars of ``profile`` (a name of ``PROFILES``; ValueError
    listing them otherwise)."""
    if profile not in PROFILES:
        raise ValueError(f"sonar profile: must be one of {', '.join(sorted(PROFILES))}, got {profile!r}")
    return BodySpec(kind="nao", width=FOOTPRINT, length=FOOTPRINT, sonars=sonar_specs(PROFILES[profile]),
                    max_speed=walk_speed, max_turn_rate=turn_rate)
