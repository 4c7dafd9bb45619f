"""The tuning numbers of the exploration behaviours, in one typed, documented place.

Every distance is in metres, every angle in radians, every time in seconds (the body's clock).
Defaults follow the source document where it gives a number (one robot step = one 30 cm coarse
cell; 90-degree survey steps) and the NAO's sonar facts (15 cm presence-only, 3 m range).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from bt_nao.errors import InputError


@dataclass(frozen=True)
class Tuning:
    """Numbers the leaves read; change them here (or with ``Tuning.from_dict``), never in a leaf."""

    # Move-discover: walk this far straight ahead (3 coarse cells) unless the sonar sees something.
    step_distance: float = 0.9
    # The walk stops when the nearest sonar echo (from the transducer) is closer than this.
    stop_distance: float = 0.30
    # The coordinated policy's stop distance: 10 cm between the footprint's front edge and an echo
    # straight ahead (the transducers sit 10 cm behind it), so a robot on the 30 cm grid gets
    # through a 0.7 m doorway, whose jambs a 0.30 m stop distance sees from either cell centre.
    coordinated_stop_distance: float = 0.20
    # ... unless the rest of the walk ends at least this far short of the echo.
    walk_clearance: float = 0.12
    # Survey: the suspected (XO/XH) rectangle ahead of the footprint is this deep (one coarse cell).
    survey_reach: float = 0.30
    # Survey: an echo closer than front edge + reach + margin makes the neighbour a suspected
    # obstacle; only a sonar that proves the whole rectangle empty (plus this margin) marks XO.
    sonar_margin: float = 0.05
    # Depth of the confirmed obstacle block marked at the sonar distance ("about its own size").
    obstacle_reach: float = 0.30
    # ... the coordinated policy's: thinner, so the block of a thin wall seen from one room does
    # not hide the next room's free cells behind it.
    coordinated_obstacle_reach: float = 0.20
    # Sonar-proven distances are shortened by this much. The echo is the best estimate of where
    # the obstacle is (1 cm steps, rounded), so no shortening: the evaluation's 2 cm tolerance
    # absorbs the half-centimetre rounding; raise it for a noisy sonar.
    obstacle_margin: float = 0.0
    # The worst-case correction for an echo that came from an oblique wall uses this fraction of
    # the half-strip's lateral offset from the transducer: 1.0 never overshoots but stops short of
    # a wall met square-on; 0.25 marks a square-on wall to within 0.2 cm at the stop distance
    # and overshoots a wall at the worst angle by under 2 cm (the map's accuracy: 1 cm cells,
    # 1 cm echo steps).
    echo_lateral_factor: float = 0.25
    # A sonar reading must be at least this much newer than the end of a motion to be used.
    sonar_settle: float = 0.05
    # Survey turn step (the source's 90 degrees).
    survey_step: float = math.pi / 2.0
    # Choose direction: an adjacent area is undetermined when at least this fraction of its fine
    # cells is X, XO or XH, and "suspected obstacle" when at least this fraction is XH.
    undetermined_fraction: float = 0.25
    # Negotiation: odometry distances closer than this count as a tie (half a 1 cm map cell).
    tie_tolerance: float = 0.005
    # Negotiation: re-send the own message every this many seconds while waiting for peers.
    nego_resend: float = 1.0
    # Negotiation: a teammate silent this long is reported by name (the robot keeps re-sending).
    nego_timeout: float = 30.0
    # A target that was reached this many times and is still undetermined is given up on (so a
    # cell the sensors cannot resolve, e.g. straddling a wall, cannot hold a robot forever).
    max_target_visits: int = 2
    # Coordinated policy: claims expire after this long unless renewed.
    claim_ttl: float = 60.0
    # Coordinated policy: utility = information gain (unknown coarse cells around the target)
    # minus this many per metre of geodesic route.
    distance_weight: float = 0.5
    # Frontier policy: a sonar sweep marks XO as deep as the sonar proves empty, up to this far
    # ahead of the footprint; less than min_free_reach proven (both policies): XH, as the source.
    max_free_reach: float = 0.9
    # Coordinated policy: a survey look confirms free (O) the strip the sonar proves empty, up to
    # this far ahead of the footprint.
    survey_free_reach: float = 1.5
    # Coordinated policy: the XO marked beside that strip (``sonar_wings``) stays within this
    # fraction of each sonar cone's half angle.
    survey_fan_fraction: float = 0.8
    min_free_reach: float = 0.10
    # Frontier policy (explore_lite): cost = potential_scale * distance - gain_scale * size.
    potential_scale: float = 1e-3
    gain_scale: float = 1.0
    min_frontier: float = 0.5
    # Publishing rates of the agent (bt_nao.agents.robot, docs/protocol.md): the pose every
    # pose_period; the tree's status as a delta when it changes (at most every
    # status_min_interval) and at least every status_period (which repairs a lost delta), and as
    # a full snapshot at least every status_full_period (0: every message full), which is how
    # long a listener that joins late waits for the whole tree.
    pose_period: float = 0.5
    status_period: float = 5.0
    status_min_interval: float = 0.5
    status_full_period: float = 30.0
    # A motion that has not finished after this long (commanded duration x factor + slack) is
    # stopped and reported as FAILURE, so a stuck body cannot hang a behaviour.
    motion_timeout_factor: float = 3.0
    motion_timeout_slack: float = 5.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
                raise InputError(f"tuning.{f.name}: must be a finite number, got {value!r}")
            if value < 0:
                raise InputError(f"tuning.{f.name}: must be >= 0, got {value!r}")
        if self.step_distance <= 0 or self.survey_reach <= 0 or self.survey_step <= 0:
            raise InputError("tuning: step_distance, survey_reach and survey_step must be positive")

    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "tuning") -> Tuning:
        """A Tuning with the given fields overridden; InputError naming ``source`` and the field
        on an unknown name or a bad value."""
        known = {f.name: f for f in fields(cls)}
        for key in values:
            if key not in known:
                raise InputError(f"{source}: unknown tuning field {key!r}")
        converted: dict[str, Any] = {}
        for key, value in values.items():
            want = int if known[key].type in ("int", int) else float
            try:
                converted[key] = want(value)
            except (TypeError, ValueError) as exc:
                raise InputError(f"{source}: {key}: expected a number, got {value!r}") from exc
        return replace(cls(), **converted)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)
