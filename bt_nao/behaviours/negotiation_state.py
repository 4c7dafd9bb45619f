"""The source's negotiation of the map origin, as pure bookkeeping (no bus, no tree).

Rules (source section 3.4.2, generalised to 1..N robots):

1. On the start order every robot sends ``INIT_NEGO X`` with X its odometry position.
2. When it holds an INIT_NEGO from every teammate, the robot whose position is closest to its own
   odometry origin wins.
3. If several share the smallest distance (within ``tie_tolerance``), those tied send
   ``STEP2 NUM`` with a random number for round 1; the highest number wins; a tie at the highest
   number repeats the draw among the robots tied there (round 2, 3, ...) until one is left.
4. Everyone then sends ``READY``; a robot starts mapping when it holds a READY from everyone.

Every robot evaluates the same rules on the same messages, so they all agree on the winner
without a coordinator. Messages may arrive in any order and twice; :meth:`receive` tells a
duplicate apart so the agent can answer a peer that is still waiting (re-sent messages mean the
peer lost ours).

A robot that restarts mid-run does not negotiate again (its odometry has moved, so the rules
could pick another winner): a teammate done negotiating answers its INIT_NEGO with a WELCOME
carrying the winner and the restarted robot's first INIT_NEGO odometry, which :meth:`adopt`
takes as the result.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


@dataclass
class Negotiation:
    """The record of one robot's negotiation; ``decide()`` is the rule book."""

    me: str
    team: list[str]
    tie_tolerance: float = 0.005
    init: dict[str, float] = field(default_factory=dict)  # sender -> distance to own origin
    init_pose: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # sender -> INIT_NEGO odometry
    step2: dict[int, dict[str, int]] = field(default_factory=dict)  # round -> sender -> number
    ready: dict[str, str] = field(default_factory=dict)  # sender -> winner as the sender saw it
    sent_step2: dict[int, int] = field(default_factory=dict)  # round -> my number
    ignored: int = 0  # messages from robots outside the team or for rounds that do not exist
    adopted: str | None = None  # the winner a teammate's WELCOME gave this (restarted) robot

    def __post_init__(self) -> None:
        if self.me not in self.team:
            raise ValueError(f"{self.me!r} is not in the team {self.team}")
        if len(set(self.team)) != len(self.team):
            raise ValueError(f"team has duplicate names: {self.team}")

    # -- receiving ---------------------------------------------------------------------------
    def receive_init(self, sender: str, x: float, y: float, theta: float = 0.0) -> bool:
        """Record an INIT_NEGO; return False for a duplicate or a stranger's message."""
        if sender not in self.team or not (math.isfinite(x) and math.isfinite(y) and math.isfinite(theta)):
            self.ignored += 1
            return False
        if sender in self.init:
            return False
        self.init[sender] = math.hypot(x, y)
        self.init_pose[sender] = (float(x), float(y), float(theta))
        return True

    def done(self) -> bool:
        """True once the result is known and every teammate is ready (or it was adopted)."""
        return self.winner() is not None and self.all_ready()

    def adopt(self, sender: str, winner: str, own_init: tuple[float, float, float]) -> bool:
        """Take a teammate's WELCOME as the result: ``winner`` and our first INIT_NEGO odometry
        ``own_init``. False (nothing changes) if we are done already, the sender is a stranger
        or the winner is not a teammate."""
        if self.done() or sender not in self.team or winner not in self.team or not all(map(math.isfinite, own_init)):
            self.ignored += 1
            return False
        self.adopted = winner
        self.init[self.me] = math.hypot(own_init[0], own_init[1])
        self.init_pose[self.me] = tuple(float(v) for v in own_init)
        self.ready.setdefault(sender, winner)
        return True

    def receive_step2(self, sender: str, round_: int, number: int) -> bool:
        """Record a STEP2 draw; return False for a duplicate or a stranger's message."""
        if sender not in self.team or round_ < 1:
            self.ignored += 1
            return False
        book = self.step2.setdefault(round_, {})
        if sender in book:
            return False
        book[sender] = int(number)
        return True

    def receive_ready(self, sender: str, winner: str) -> bool:
        """Record a READY; return False for a duplicate or a stranger's message."""
        if sender not in self.team:
            self.ignored += 1
            return False
        if sender in self.ready:
            return False
        self.ready[sender] = winner
        return True

    # -- deciding ----------------------------------------------------------------------------
    def has_all_init(self) -> bool:
        return self.adopted is not None or all(name in self.init for name in self.team)

    def contenders(self, upto: int | None = None) -> tuple[int, list[str]]:
        """``(round, names)``: the robots still in the running and the STEP2 round they are in
        (0 = decided by distance, or INIT_NEGOs missing: names is then empty). With ``upto``,
        the robots tied going into that round (stopping there even if its draws are in)."""
        if self.adopted is not None:
            return 0, [self.adopted]
        if not self.has_all_init():
            return 0, []
        best = min(self.init[name] for name in self.team)
        names = sorted(n for n in self.team if self.init[n] - best <= self.tie_tolerance)
        round_ = 0
        while len(names) > 1:
            round_ += 1
            if upto is not None and round_ >= upto:
                return round_, names
            draws = self.step2.get(round_, {})
            if not all(n in draws for n in names):
                return round_, names
            top = max(draws[n] for n in names)
            names = sorted(n for n in names if draws[n] == top)
        return round_, names

    def winner(self) -> str | None:
        """The winner once the rules single one out; None while INIT_NEGOs or draws are missing."""
        _, names = self.contenders()
        return names[0] if len(names) == 1 else None

    def pending_draw(self) -> int | None:
        """The STEP2 round in which this robot must draw now (it is tied and has not drawn)."""
        round_, names = self.contenders()
        if len(names) > 1 and self.me in names and round_ not in self.sent_step2:
            return round_
        return None

    def record_own_draw(self, round_: int, number: int) -> None:
        self.sent_step2[round_] = number
        self.receive_step2(self.me, round_, number)

    def waiting_for_draws(self, round_: int | None = None) -> list[str]:
        """Tied robots whose STEP2 for ``round_`` (default: the current round) is missing."""
        round_, names = self.contenders(upto=round_)
        if len(names) <= 1:
            return []
        draws = self.step2.get(round_, {})
        return [n for n in names if n not in draws]

    def all_ready(self) -> bool:
        return self.adopted is not None or all(name in self.ready for name in self.team)

    def disagreements(self) -> list[str]:
        """Teammates whose READY names another winner than ours (should never happen)."""
        mine = self.winner()
        return sorted(n for n, w in self.ready.items() if w and mine and w != mine)
