"""Target claims of the coordinated policy: who is heading for which coarse cell, until when.

Each robot holds at most one claim (a new one replaces its old one). A claim lapses at its expiry
time unless renewed, so the claims of a robot that fell silent stop steering the others. Two
robots claiming the same cell: the higher utility keeps it (ties: the smaller name), the other
must pick elsewhere. Expiry times are in the claimant's clock (seconds); the team shares one
clock in simulation and NTP-synchronised clocks on real robots.
"""

from __future__ import annotations

from dataclasses import dataclass, field

Target = tuple[int, int]


@dataclass(frozen=True)
class Claim:
    sender: str
    target: Target
    expiry: float
    utility: float


@dataclass
class ClaimBook:
    """The claims this robot knows of, its own included."""

    me: str
    claims: dict[str, Claim] = field(default_factory=dict)

    def receive(self, sender: str, target: Target, expiry: float, utility: float, release: bool = False) -> None:
        """Record a claim (or its release) from ``sender``."""
        if release:
            old = self.claims.get(sender)
            if old is not None and old.target == tuple(target):
                del self.claims[sender]
            return
        self.claims[sender] = Claim(sender, (int(target[0]), int(target[1])), float(expiry), float(utility))

    def active(self, now: float) -> dict[str, Claim]:
        """The claims that have not lapsed at ``now`` (lapsed ones are forgotten)."""
        for sender in [s for s, c in self.claims.items() if c.expiry <= now]:
            del self.claims[sender]
        return dict(self.claims)

    def taken_by_others(self, now: float, utility_of: dict[Target, float] | None = None) -> set[Target]:
        """Cells another robot holds at ``now``. With ``utility_of`` (my utility per cell), a
        cell I value more than its claimant (ties: smaller name first) is not counted as taken."""
        taken: set[Target] = set()
        for claim in self.active(now).values():
            if claim.sender == self.me:
                continue
            if utility_of is not None and claim.target in utility_of:
                mine = utility_of[claim.target]
                if mine > claim.utility or (mine == claim.utility and self.me < claim.sender):
                    continue
            taken.add(claim.target)
        return taken

    def mine(self, now: float) -> Claim | None:
        return self.active(now).get(self.me)
