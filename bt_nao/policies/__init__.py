"""Exploration policies: the swappable decisions of the one lifecycle tree, one module each.

The tree (``trees/explore.xml``) is the same for every policy; its decision leaves ask the
robot's policy, through the hooks of ``bt_nao.behaviours.policy.Policy`` (the one list of what a
policy decides, and which leaf asks). Each policy's numbers are its own frozen dataclass beside
it (``make_policy(name, overrides)`` changes them by name).

- ``seed`` (``seed.py``): the source document, faithfully.
- ``coordinated`` (``coordinated.py``, ours, the default): targets by information gain minus
  geodesic distance, claimed on BTNAO_CLAIM; surveys only where unknown cells are left.
- ``frontier`` (``frontier.py``): Yamauchi's nearest frontier with explore_lite's cost.

Shared parts: ``areas`` (the four neighbouring areas, walks over ground already walked),
``tours`` (the turns of a survey), ``reach`` (what a route can reach on the coarse map, frontier
cells, route distances), ``sweep`` (the sonar-sweep look of frontier and coordinated); the map
updates themselves are built in ``bt_nao.map.marks``.

Common to all (a termination guard the source does not have): a target reached
``Tuning.max_target_visits`` times and still undetermined is given up (never a target or a cut
point again; it plans as an obstacle if it holds an obstacle mark, else as free), so a cell the
sensors cannot resolve cannot hold a robot forever (``RobotContext.given_up``).
"""

from __future__ import annotations

from typing import Any

from bt_nao.behaviours.policy import Pick, Policy
from bt_nao.policies.coordinated import CoordinatedPolicy, CoordinatedTuning
from bt_nao.policies.frontier import FrontierPolicy, FrontierTuning
from bt_nao.policies.seed import SeedPolicy, SeedTuning

#: every policy by its name (``--policy``): the one list of policy names
POLICIES: dict[str, type[SeedPolicy]] = {"seed": SeedPolicy, "frontier": FrontierPolicy,
                                         "coordinated": CoordinatedPolicy}
POLICY_NAMES = tuple(POLICIES)
DEFAULT_POLICY = "coordinated"

__all__ = ["DEFAULT_POLICY", "POLICIES", "POLICY_NAMES", "CoordinatedPolicy", "CoordinatedTuning", "FrontierPolicy",
           "FrontierTuning", "Pick", "Policy", "SeedPolicy", "SeedTuning", "make_policy"]


def make_policy(name: str, overrides: dict[str, Any] | None = None) -> Policy:
    """The policy called ``name``, its tuning's fields overridden by ``overrides``; ValueError
    naming the known policies for an unknown name, InputError naming the field for a bad one."""
    try:
        cls = POLICIES[name]
    except KeyError:
        raise ValueError(f"policy {name!r}: expected one of {', '.join(POLICIES)}") from None
    if not overrides:
        return cls()
    return cls(cls.TUNING.from_dict(overrides, source=f"policy {name}"))
