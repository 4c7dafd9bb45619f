"""The tuning numbers of the exploration leaves, in one typed, documented place.

Every distance is in metres, every angle in radians, every time in seconds (the body's clock).
Defaults follow the source document where it gives a number (one robot step = one 30 cm coarse
cell) and the NAO's sonar facts (15 cm presence-only, 3 m range).

Three kinds of numbers, three homes: ``Tuning`` (what the leaves read, whatever the policy),
``PublishRates`` (how often the agent publishes) and each policy's own dataclass beside the
policy (``bt_nao.policies``: ``SeedTuning``, ``CoordinatedTuning``, ``FrontierTuning``). All
share ``Numbers``: finite, non-negative, overridable by name (``from_dict``) with one-line errors.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any, ClassVar, Self

from bt_nao.errors import InputError, is_finite_number


@dataclass(frozen=True)
class Numbers:
    """A frozen set of named numbers: each finite and >= 0, those in ``POSITIVE`` > 0."""

    POSITIVE: ClassVar[tuple[str, ...]] = ()

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not is_finite_number(value):
                raise InputError(f"tuning.{f.name}: must be a finite number, got {value!r}")
            if value < 0:
                raise InputError(f"tuning.{f.name}: must be >= 0, got {value!r}")
        zero = [name for name in self.POSITIVE if getattr(self, name) <= 0]
        if zero:
            raise InputError(f"tuning: {', '.join(zero)} must be positive")

    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "tuning") -> Self:
        """These numbers with the given fields overridden; InputError naming ``source`` and the
        field on an unknown name or a bad value."""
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


DROPPED_ECHO_VOTES = 3  # readings that vote where a sonar drops echoes (``Tuning.sonar_votes``)


@dataclass(frozen=True)
class Tuning(Numbers):
    """Numbers the leaves read; change them here (or with ``Tuning.from_dict``), never in a leaf."""

    POSITIVE: ClassVar[tuple[str, ...]] = ("step_distance", "sonar_votes")

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.sonar_votes % 2 == 0:
            raise InputError(f"tuning.sonar_votes: must be odd (a median), got {self.sonar_votes}")

    @classmethod
    def for_sonar(cls, drops_echoes: bool) -> Tuning:
        """The defaults for a body whose sonar drops echoes (a NAO's, the simulation's ``nao``
        level: ``DROPPED_ECHO_VOTES`` votes) or never does (one vote: the reading as it is)."""
        return cls(sonar_votes=DROPPED_ECHO_VOTES if drops_echoes else 1)

    # Move-discover: walk this far straight ahead (3 coarse cells) unless the sonar sees something.
    step_distance: float = 0.9
    # A walk the sonar would stop goes on if the rest of it ends at least this far short of the echo.
    walk_clearance: float = 0.12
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
    # A reading that heard nothing in range is outvoted by the median of this many latest
    # readings (odd; ``echoes.EchoVote``): 1 for a sonar that never drops an echo, 3 for one that
    # does (a NAO's; the simulation picks it from its noise level), so no single dropped echo
    # proves a cone free through a wall.
    sonar_votes: int = 1
    # Marking while moving (MarkWhileMoving): a fresh reading is used once the body has walked
    # this far (m) or turned this much (rad) since the last one used; readings 1 cm apart say
    # nearly the same, and each use is a few map messages.
    moving_mark_travel: float = 0.10
    moving_mark_turn: float = 0.17
    # Negotiation: odometry distances closer than this count as a tie (half a 1 cm map cell).
    tie_tolerance: float = 0.005
    # Negotiation: re-send the own message every this many seconds while waiting for peers.
    nego_resend: float = 1.0
    # Negotiation: a teammate silent this long is reported by name (the robot keeps re-sending).
    nego_timeout: float = 30.0
    # A target that was reached this many times and is still undetermined is given up on (so a
    # cell the sensors cannot resolve, e.g. straddling a wall, cannot hold a robot forever).
    max_target_visits: int = 2
    # A motion that has not finished after this long (commanded duration x factor + slack) is
    # stopped and reported as FAILURE, so a stuck body cannot hang a behaviour.
    motion_timeout_factor: float = 3.0
    motion_timeout_slack: float = 5.0


@dataclass(frozen=True)
class PublishRates(Numbers):
    """How often the robot agent publishes its pose, its tree's status and its wall directions (s;
    ``bt_nao.agents.robot``, ``docs/protocol.md``): the pose every ``pose_period``; the tree's
    status as a delta when it changes (at most every ``status_min_interval``) and at least every
    ``status_period`` (which repairs a lost delta), and as a full snapshot at least every
    ``status_full_period`` (0: every message full), which is how long a listener that joins late
    waits for the whole tree."""

    pose_period: float = 0.5
    status_period: float = 5.0
    status_min_interval: float = 0.5
    status_full_period: float = 30.0
    walls_period: float = 2.0  # what the estimator learnt of the walls (walls_t), when it has something
