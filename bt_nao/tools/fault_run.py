"""Fault scenarios: one whole simulated exploration on the loopback bus, with seeded network
faults and scheduled events, measured.

A ``Scenario`` names the faults (loss, duplication, reordering, delay: on every channel at once,
drawn by ``LoopbackNetwork`` from the run's seed) and ``Event``s at simulated times: a partition
and its healing, a robot crashing (its process gone: link closed, map and tree lost, the body
standing) and restarting with an empty map, a robot lost for good, the control agent going down
or coming up late, a hostile publisher. ``run_scenario`` runs it to the end: every robot still
alive has finished, then a quiescent phase (only the map sync talks, faults still on) until every
copy of the map (each live robot's and the control agent's) has the same root hash, at most
``Scenario.quiesce`` seconds. The result: coverage of the control agent's map, divergent cells
between the copies (cell for cell), the messages the links rejected, the time to converge.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bt_nao.agents.control import ControlAgent
from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.localisation import LocalisationConfig
from bt_nao.map import TiledMap
from bt_nao.msgs.bt_nao_msgs import control_t
from bt_nao.tools.attacker import Attacker
from bt_nao.tools.sim_run import deployment_poses
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room
from dart_sim.world import SimConfig, SimWorld

KILL_WAIT = 300.0  # s a "kill" waits at most for its robot to hold a claim
ACTIONS = ("partition", "heal", "crash", "restart", "kill", "control_down", "control_up", "attack")


@dataclass(frozen=True)
class Event:
    """At simulated time ``at``: ``action`` on ``target`` (a robot name; for a partition the
    groups, e.g. ``(("nao1", "control"), ("nao2",))``; for an attack the attacker's mode)."""

    at: float
    action: str
    target: str = ""
    groups: tuple[tuple[str, ...], ...] = ()

    def __post_init__(self) -> None:
        if self.action not in ACTIONS:
            raise ValueError(f"event at {self.at}: unknown action {self.action!r} (one of {', '.join(ACTIONS)})")


@dataclass(frozen=True)
class Scenario:
    """One fault scenario (see the module docstring)."""

    name: str
    room: str | Path
    robots: int = 2
    loss: float = 0.0
    duplicate: float = 0.0
    reorder: float = 0.0
    delay: float = 0.0
    events: tuple[Event, ...] = ()
    noise: bool = False  # False: every sensor exact; True: the default noise level
    key: bytes | None = None  # the team key (None: no authentication)
    control_late: bool = False  # no control agent until a "control_up" event (an operator starts the run)
    policy: str = "coordinated"
    max_time: float = 2000.0
    quiesce: float = 60.0
    attack_rate: float = 50.0  # hostile packets per second per channel


@dataclass
class FaultResult:
    """What one run of a scenario measured."""

    scenario: str
    seed: int
    finished: bool  # every live robot reached Finish
    converged: bool  # every copy of the map had the same root hash at the end
    coverage: float  # of the control agent's map, against the room's ground truth
    divergent_cells: int  # the most cells any copy differs from the control agent's map by
    rejected: int  # messages the links dropped as unsigned, badly signed or replayed
    undecodable: int  # packets the links could not decode (garbage)
    finish_time: float  # simulated s when the last live robot finished
    converge_time: float  # simulated s from then until every copy was equal
    sim_time: float
    wall_time: float
    lost: int = 0
    duplicated: int = 0
    reordered: int = 0
    partitioned: int = 0
    attack_packets: int = 0
    winner: str = ""
    step2_rounds: int = 0
    #: per robot, each life's (map frame, winner adopted from a WELCOME or None, lifecycle state at its end)
    lives: dict[str, list[tuple[object, str | None, str]]] = field(default_factory=dict, repr=False)
    #: per robot lost for good: the target it had claimed when it died, and whether a survivor
    #: still counted that claim at the end
    orphaned: dict[str, tuple[tuple[int, int] | None, bool]] = field(default_factory=dict, repr=False)
    maps: dict[str, TiledMap] = field(default_factory=dict, repr=False)


def divergent_cells(a: TiledMap, b: TiledMap) -> int:
    """How many cells differ between ``a`` and ``b``."""
    keys = set(a.tile_keys()) | set(b.tile_keys())
    return sum(int(np.count_nonzero(a.tile(k) != b.tile(k))) for k in keys)


class _Team:
    """The agents of one run, which events create and destroy."""

    def __init__(self, scenario: Scenario, seed: int) -> None:
        self.scenario, self.seed = scenario, seed
        # each robot keeps its pose where a restarted process finds it (a robot's own disk)
        self._disk = tempfile.TemporaryDirectory(prefix="bt_nao_robots_")
        room = load_room(Path(scenario.room))
        config = SimConfig(noise=scenario.noise, gait=False)
        if scenario.noise:
            config = config.with_noise_level("default")
        self.world = SimWorld(room, scenario.robots, seed=seed, config=config)
        self.truth = GroundTruth(room)
        self.names = [b.name for b in self.world.bodies]
        self.room_poses = {n: self.world.true_pose(n) for n in self.names}
        arrangement = deployment_poses(list(self.room_poses.values()))
        self.arrangement = dict(zip(self.names, arrangement, strict=True))
        clock: Callable[[], float] = lambda: self.world.time  # noqa: E731
        self.clock = clock
        self.net = LoopbackNetwork(seed=seed, loss=scenario.loss, duplicate=scenario.duplicate,
                                   reorder=scenario.reorder, delay=scenario.delay, clock=clock)
        self.robots: dict[str, RobotAgent] = {n: self.robot(n) for n in self.names}
        self.links: list[Link] = [a.link for a in self.robots.values()]
        self.control: ControlAgent | None = None if scenario.control_late else self.new_control()
        self.operator: Link | None = self.link("operator") if scenario.control_late else None
        self.attacker: Attacker | None = None
        self.retired: list[RobotAgent] = []
        self.orphaned: dict[str, tuple[int, int] | None] = {}

    def link(self, name: str) -> Link:
        link = Link(self.net.endpoint(name), name, key=self.scenario.key, clock=self.clock)
        return link

    def robot(self, name: str) -> RobotAgent:
        """A new robot process for body ``name``: an empty map, a fresh tree."""
        body = self.world.body(name)
        config = AgentConfig(name=name, team=self.names, start_pose=self.arrangement[name],
                             policy=self.scenario.policy, seed=self.seed, team_poses=dict(self.arrangement),
                             localisation=LocalisationConfig.for_sensors(exact=not self.scenario.noise),
                             checkpoint=Path(self._disk.name) / f"{name}.pose.json")
        return RobotAgent(body, self.link(name), config)

    def new_control(self) -> ControlAgent:
        return ControlAgent(self.link("control"), list(self.names))

    def fire(self, event: Event) -> bool:
        """Carry out ``event``; False to try again next step (a robot to kill for good is
        killed the first time it holds a target claim, at most ``KILL_WAIT`` s late, so that
        the others have a claim to take over)."""
        action, target = event.action, event.target
        if action == "kill":
            claim = self.robots[target].ctx.claims.claims.get(target)
            if claim is None and self.world.time < event.at + KILL_WAIT:
                return False
        if action == "partition":
            self.net.partition(event.groups)
        elif action == "heal":
            self.net.heal()
        elif action in ("crash", "kill"):
            agent = self.robots.pop(target)
            agent.body.stop()
            agent.link.close()
            self.retired.append(agent)
            if action == "kill":
                claim = agent.ctx.claims.claims.get(target)
                self.orphaned[target] = claim.target if claim is not None else None
        elif action == "restart":
            self.robots[target] = self.robot(target)
            self.links.append(self.robots[target].link)
        elif action == "control_down" and self.control is not None:
            self.control.link.close()
            self.control = None
        elif action == "control_up":
            self.control = self.new_control()
            self.links.append(self.control.link)
        elif action == "attack":
            self.attacker = Attacker(self.net.endpoint("intruder"), mode=target, rate=self.scenario.attack_rate,
                                     seed=self.seed, clock=self.clock)
        return True

    def maps(self) -> dict[str, TiledMap]:
        out = {name: agent.map for name, agent in self.robots.items()}
        if self.control is not None:
            out["control"] = self.control.map
        return out

    def roots(self) -> set[int]:
        syncs = [a.sync for a in self.robots.values()] + ([self.control.sync] if self.control else [])
        return {s.root() for s in syncs}

    def operate(self) -> None:
        """Without a control agent yet, an operator gives the start order every second until
        every robot has left Initial."""
        if self.operator is None or self.control is not None:
            return
        if int(self.world.time * 10) % 10 == 0 and any(a.state == "Initial" for a in self.robots.values()):
            msg = control_t()
            msg.command, msg.recipient = "start", "all"
            self.operator.send(channels.CONTROL, msg)

    def step(self) -> None:
        self.world.step()
        for agent in list(self.robots.values()):
            agent.tick()
        if self.control is not None:
            self.control.tick(self.world.time)
        self.operate()
        if self.attacker is not None:
            self.attacker.tick()


def run_scenario(scenario: Scenario, seed: int) -> FaultResult:
    """Run ``scenario`` with ``seed`` to its end (module docstring) and measure it."""
    wall = time.monotonic()
    team = _Team(scenario, seed)
    events = sorted(scenario.events, key=lambda e: e.at)
    finished_at: float | None = None
    converged_at: float | None = None
    while team.world.time < scenario.max_time:
        team.step()
        now = team.world.time
        while events and events[0].at <= now and team.fire(events[0]):
            events.pop(0)
        if events:
            continue
        if finished_at is None and team.robots and all(a.finished for a in team.robots.values()):
            finished_at = now
        if finished_at is not None and team.control is not None:
            if len(team.roots()) == 1:
                converged_at = now
                break
            if now - finished_at >= scenario.quiesce:
                break
    return _measure(scenario, seed, team, finished_at, converged_at, time.monotonic() - wall)


def _measure(scenario: Scenario, seed: int, team: _Team, finished_at: float | None, converged_at: float | None,
             wall: float) -> FaultResult:
    maps = team.maps()
    reference = maps.get("control") or next(iter(maps.values()))
    winner = next((a.winner for a in team.robots.values() if a.winner), "") or team.names[0]
    frame = team.room_poses[winner]
    start = team.room_poses[team.names[0]]
    totals = [link.totals() for link in team.links]
    stats = team.net.stats
    nego = next(iter(team.robots.values())).ctx.negotiation if team.robots else None
    return FaultResult(
        scenario=scenario.name, seed=seed,
        finished=finished_at is not None,
        converged=converged_at is not None,
        coverage=team.truth.coverage(reference, frame, (start.x, start.y)),
        divergent_cells=max((divergent_cells(reference, m) for m in maps.values()), default=0),
        rejected=sum(t["rejected"] for t in totals),
        undecodable=sum(t["undecodable"] for t in totals),
        finish_time=finished_at if finished_at is not None else team.world.time,
        converge_time=(converged_at - finished_at) if converged_at is not None and finished_at is not None else -1.0,
        sim_time=team.world.time, wall_time=wall,
        lost=stats.lost, duplicated=stats.duplicated, reordered=stats.reordered, partitioned=stats.partitioned,
        attack_packets=team.attacker.sent if team.attacker is not None else 0,
        winner=winner, step2_rounds=len(nego.step2) if nego else 0,
        maps=maps,
        lives=_lives(team),
        orphaned={name: (cell, any(name in a.ctx.claims.active(team.world.time) for a in team.robots.values()))
                  for name, cell in team.orphaned.items()},
    )


def _lives(team: _Team) -> dict[str, list[tuple[object, str | None, str]]]:
    lives: dict[str, list[tuple[object, str | None, str]]] = {}
    for agent in team.retired + list(team.robots.values()):
        lives.setdefault(agent.name, []).append((agent.map_frame, agent.ctx.negotiation.adopted, agent.state))
    return lives
