"""What ``bt-nao run`` does: one robot agent in its own process, as it runs next to (or on) a
robot: the same tree, body interface and bus as ``bt-nao sim``, one process per robot.

- ``--body naoqi``: a ``NaoqiBody`` on the robot's NAOqi (``--url``), a real NAO or one of
  ``bt-nao naoqi-sim``'s. The agent's clock is wall time times ``--speed`` (1 on a real robot;
  against ``naoqi-sim --speed X`` give the same X, so that a tick, a timeout or a claim's expiry
  lasts as long in the agent's time as in the simulation's).
- ``--body sim``: the agent hosts its own world with this one robot (``--room``), stepped
  before each tick; its clock is the world's, paced at ``--speed``. Robots that must meet in
  one room run against ``naoqi-sim`` instead.

The loop: the body's poll (``NaoqiBody.refresh`` or the world's step), then ``RobotAgent.tick``,
at ``tick_hz`` of the agent's clock. When the robot reaches Finish the agent stays
``SETTLE_TIME`` more (its map sync answers the team) and ends, unless ``--stay``. A fall
pauses the tree (the body has already stopped the motion); the next ``start`` order from the
chat resumes it. SIGTERM or SIGINT stop the robot and end the process; on every exit the body
is closed (a NAO is stopped and put to rest).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.tuning import Tuning
from bt_nao.bodies.nao_spec import PROFILES, nao_spec
from bt_nao.bodies.naoqi_session import check_url
from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL, LcmBus
from bt_nao.comms.link import Link
from bt_nao.errors import InputError
from bt_nao.localisation import DEFAULT_ESTIMATOR, ESTIMATORS, LocalisationConfig

log = logging.getLogger(__name__)

BODIES = ("naoqi", "sim")
SETTLE_TIME = 3.0  # agent seconds after Finish, for the map sync to converge
CATCH_UP = 5  # ticks late before the loop stops trying to catch up and resets its schedule


@dataclass
class RunOptions:
    """The flags of ``bt-nao run``."""

    name: str
    body: str = "naoqi"
    url: str | None = None
    user: str | None = None
    token: str | None = None
    lcm_url: str = DEFAULT_LCM_URL
    team: list[str] = field(default_factory=list)
    speed: float = 1.0
    policy: str = "coordinated"
    seed: int = 0
    estimator: str = DEFAULT_ESTIMATOR
    sonar_profile: str = "source"
    exact_sensors: bool = False  # the estimator's model: noiseless sensors (a naoqi-sim --no-noise rehearsal)
    room: str | None = None  # --body sim only
    noise: bool = True  # --body sim only
    max_time: float | None = None  # agent seconds before giving up (None: no limit)
    stay: bool = False  # keep running after Finish
    checkpoint: str | None = None  # the file the pose estimate is kept in (agents.checkpoint)

    def validate(self) -> None:
        if not self.name or not self.name.replace("_", "").replace("-", "").isalnum():
            raise InputError(f"--name {self.name!r}: must be letters, digits, '-' or '_'")
        if self.body not in BODIES:
            raise InputError(f"--body: must be one of {', '.join(BODIES)}, got {self.body!r}")
        if self.body == "naoqi":
            if not self.url:
                raise InputError("--url: required with --body naoqi (e.g. tcp://192.168.1.10:9559)")
            check_url(self.url, self.user, self.token)
        elif self.url:
            raise InputError("--url: only with --body naoqi")
        if self.team and self.name not in self.team:
            raise InputError(f"--team {','.join(self.team)}: does not include --name {self.name}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"--speed: must be a positive number, got {self.speed}")
        if self.estimator not in ESTIMATORS:
            raise InputError(f"--estimator: must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.sonar_profile not in PROFILES:
            raise InputError(f"--sonar-profile: must be one of {', '.join(PROFILES)}, got {self.sonar_profile!r}")
        if self.max_time is not None and not (math.isfinite(self.max_time) and self.max_time > 0):
            raise InputError(f"--max-time: must be positive, got {self.max_time}")
        if self.checkpoint is not None and not Path(self.checkpoint).resolve().parent.is_dir():
            raise InputError(f"--checkpoint {self.checkpoint}: its directory does not exist")
        if not self.lcm_url.startswith(("udpm://", "memq://", "file://")):
            raise InputError(f"--lcm-url {self.lcm_url!r}: must be an LCM URL such as udpm://239.255.76.67:7667?ttl=0")


@dataclass
class RunResult:
    name: str
    finished: bool
    state: str
    ticks: int
    agent_time: float  # agent seconds from the first tick to the end
    reason: str  # "finished", "max-time" or "stopped"


def scaled_wall_clock(speed: float) -> Callable[[], float]:
    """Wall time (Unix seconds) times ``speed``: shared by every process on a machine, and by
    NTP-synchronised robots at speed 1 (claims' expiry times are compared across robots)."""
    return lambda: time.time() * speed


def _naoqi_body(opts: RunOptions):
    from bt_nao.bodies.naoqi import NaoqiBody
    from bt_nao.bodies.naoqi_session import NaoqiSession

    body = NaoqiBody(opts.name, NaoqiSession(opts.url or "", opts.user, opts.token),
                     nao_spec(opts.sonar_profile), clock=scaled_wall_clock(opts.speed))
    body.start()
    return body, body.refresh, body.close


def _sim_body(opts: RunOptions):
    from bt_nao.tools.sim_run import resolve_room_path
    from dart_sim.rooms import load_room
    from dart_sim.world import SimConfig, SimWorld

    room = load_room(resolve_room_path(opts.room))
    world = SimWorld(room, 1, seed=opts.seed, config=SimConfig(noise=opts.noise, sonar_profile=opts.sonar_profile))
    return world.bodies[0], world.step, lambda: None


def run_agent(opts: RunOptions, stop: threading.Event | None = None) -> RunResult:
    """Run the agent until it finished (and settled), ``max_time`` or ``stop``."""
    opts.validate()
    stop = stop or threading.Event()
    bus = LcmBus(opts.lcm_url)  # the bus first: no robot stands up for an agent that cannot talk
    try:
        body, poll, close = _naoqi_body(opts) if opts.body == "naoqi" else _sim_body(opts)
        try:
            link = Link(bus, opts.name, clock=body.now)
            exact = opts.exact_sensors or (opts.body == "sim" and not opts.noise)
            config = AgentConfig(name=opts.name, team=list(opts.team) or [opts.name], policy=opts.policy,
                                 seed=opts.seed, estimator=opts.estimator,
                                 localisation=LocalisationConfig.for_sensors(
                                     exact=exact, sonar_range=PROFILES[opts.sonar_profile].max_range),
                                 # a NAO's sonar drops echoes: no single "nothing in range" counts
                                 tuning=Tuning.for_sonar(drops_echoes=opts.body == "naoqi"),
                                 checkpoint=opts.checkpoint)
            return _loop(RobotAgent(body, link, config), body, poll, opts, stop)
        finally:
            close()
    finally:
        bus.close()


def _loop(agent: RobotAgent, body, poll: Callable[[], None], opts: RunOptions, stop: threading.Event) -> RunResult:
    wall_period = 1.0 / (agent.config.tick_hz * opts.speed)
    start = body.now()
    finished_at: float | None = None
    reason = "stopped"
    due = time.monotonic()
    while not stop.is_set():
        poll()
        if getattr(body, "fallen", False) and not agent.paused:
            agent.paused = True  # the body stopped the motion; a person stands it up and restarts
            log.error("%s: fallen: tree paused until the next start order", opts.name)
        agent.tick()
        now = body.now()
        if agent.finished and finished_at is None:
            finished_at = now
            log.info("%s: finished after %.1f s", opts.name, now - start)
        if finished_at is not None and not opts.stay and now - finished_at >= SETTLE_TIME:
            reason = "finished"
            break
        if opts.max_time is not None and now - start >= opts.max_time:
            reason = "max-time"
            break
        due += wall_period
        wait = due - time.monotonic()
        if wait > 0:
            stop.wait(wait)
        elif wait < -CATCH_UP * wall_period:
            due = time.monotonic()  # too late to catch up: keep the period from now on
    body.stop()
    return RunResult(opts.name, agent.finished, agent.state, agent.ticks, body.now() - start, reason)
