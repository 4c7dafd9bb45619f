"""``bt-nao sim``: a whole simulated exploration, every agent in one process.

The loop is the simulated clock: the DART world advances one step, every robot agent ticks once
(at its tick rate of that clock), the control agent ticks, and every simulated 10 s the control
agent's global map is scored against the room's ground truth. The run ends when every robot has
reached Finish (then a few simulated seconds more let the map sync settle) or at ``max_sim_time``.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from bt_nao.agents.control import ControlAgent
from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.behaviours.tuning import Tuning
from bt_nao.bodies.nao_spec import PROFILES
from bt_nao.comms.bus import Bus
from bt_nao.comms.buses import LoopbackNetwork, open_bus
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import LogWriter, RecordingBus, read_log
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from bt_nao.localisation import DEFAULT_ESTIMATOR, ESTIMATORS, LocalisationConfig
from bt_nao.map import save_outputs
from bt_nao.policies import POLICY_NAMES
from bt_nao.tools.live_views import LiveViews, check_view_flags, open_views
from bt_nao.tools.pose_error import PoseErrors, WalkErrors
from bt_nao.tools.progress import Progress
from bt_nao.tools.replay import rebuild_map
from dart_sim.ground_truth import GroundTruth
from dart_sim.noise import NOISE_LEVELS
from dart_sim.rooms import DEFAULT_ROOM_PATH, load_room
from dart_sim.world import ODOMETRY_STARTS, SimConfig, SimWorld

POLICIES = POLICY_NAMES  # the policies' registry: one list of names
SETTLE_TIME = 3.0  # simulated seconds after the last robot finishes, for the map sync to converge
CURVE_PERIOD = 10.0  # simulated seconds between coverage samples


@dataclass
class SimOptions:
    """The flags of ``bt-nao sim`` (interfaces.md section 1)."""

    room: str | None = None
    resolution: float = 0.02
    robots: int = 2
    policy: str = "coordinated"
    seed: int = 0
    noise: bool = True
    noise_level: str = "default"  # a name of dart_sim.noise.NOISE_LEVELS; no effect with noise off
    bus: str = "lcm"
    lcm_url: str = "udpm://239.255.76.67:7667?ttl=0"
    max_sim_time: float = 7200.0
    speed: float | None = None
    out: str | None = None
    quiet: bool = False
    web: str | None = None  # HOST:PORT of the live dashboard
    foxglove: str | None = None  # HOST:PORT of the Foxglove bridge
    sonar_backend: str = "numpy"  # walls and boxes raycast by "numpy" (exact slab test) or "dart"
    estimator: str = DEFAULT_ESTIMATOR  # bt_nao.localisation.ESTIMATORS
    odometry_start: str = "seeded"  # each body's start odometry: "seeded" (drawn from the seed) or "zero"
    policy_tuning: dict[str, Any] = field(default_factory=dict)  # fields of the policy's tuning to override

    def validate(self) -> None:
        if not 1 <= self.robots <= 8:
            raise InputError(f"--robots: must be 1 to 8, got {self.robots}")
        if self.policy not in POLICIES:
            raise InputError(f"--policy: must be one of {', '.join(POLICIES)}, got {self.policy!r}")
        if self.noise_level not in NOISE_LEVELS:
            raise InputError(f"--noise-level: must be one of {', '.join(NOISE_LEVELS)}, got {self.noise_level!r}")
        if self.bus not in ("lcm", "loopback"):
            raise InputError(f"--bus: must be lcm or loopback, got {self.bus!r}")
        if not (self.resolution > 0 and math.isfinite(self.resolution)):
            raise InputError(f"--resolution: must be a positive number of metres, got {self.resolution}")
        if not (self.max_sim_time > 0 and math.isfinite(self.max_sim_time)):
            raise InputError(f"--max-sim-time: must be positive, got {self.max_sim_time}")
        if self.sonar_backend not in ("numpy", "dart"):
            raise InputError(f"--sonar-backend: must be numpy or dart, got {self.sonar_backend!r}")
        if self.estimator not in ESTIMATORS:
            raise InputError(f"--estimator: must be one of {', '.join(ESTIMATORS)}, got {self.estimator!r}")
        if self.odometry_start not in ODOMETRY_STARTS:
            raise InputError(f"--odometry-start: must be one of {', '.join(ODOMETRY_STARTS)}, got {self.odometry_start!r}")
        if self.speed is not None and not (self.speed > 0 and math.isfinite(self.speed)):
            raise InputError(f"--speed: must be positive, got {self.speed}")
        check_view_flags(self.web, self.foxglove)


@dataclass
class SimRun:
    """A finished run: its stats (stats.json) and the control agent holding the global map."""

    stats: dict
    control: ControlAgent
    agents: list[RobotAgent]
    out_dir: Path
    world: SimWorld
    bus_names: list[str] = field(default_factory=list)
    views: LiveViews = field(default_factory=lambda: LiveViews([]))  # still up: the caller waits, then closes


def resolve_room_path(room: str | None) -> Path:
    """The room file: as given, else relative to the checkout, else the packaged default."""
    if room is None:
        return Path(DEFAULT_ROOM_PATH)
    path = Path(room)
    if path.exists():
        return path
    packaged = Path(DEFAULT_ROOM_PATH).parent.parent.parent / room
    if packaged.exists():
        return packaged
    raise InputError(f"--room: {room}: no such file")


def deployment_poses(room_poses: list[Pose2D]) -> list[Pose2D]:
    """Each robot's start pose relative to the first robot: the deployment's arrangement."""
    first = room_poses[0].inverse()
    return [first * p for p in room_poses]


def localisation_config(config: SimConfig) -> LocalisationConfig:
    """The estimator's model of a simulated body: exact with noise off, else the defaults widened
    to the noise level's sonar and per-command walk and turn errors (as a real robot's localiser
    is configured for its own sensors)."""
    if not config.noise:
        return LocalisationConfig.for_sensors(exact=True)
    return LocalisationConfig.for_errors(sonar_sigma=config.sonar_sigma, walk_sigma=config.odom_command_scale_sigma,
                                         turn_sigma=config.odom_command_turn_sigma,
                                         sonar_range=PROFILES[config.sonar_profile].max_range)


def agent_tuning(config: SimConfig) -> Tuning:
    """The leaves' numbers for a simulated body: a sonar that drops echoes (noise on, at a level
    whose ``sonar_missing_rate`` is above 0, as a NAO's does) has a reading that heard nothing
    outvoted by the two before it (``Tuning.for_sonar``), else one vote (the runs at the other
    levels as before)."""
    return Tuning.for_sonar(drops_echoes=config.noise and config.sonar_missing_rate > 0.0)


def run_sim(opts: SimOptions) -> SimRun:
    """Run one exploration and write every output of interfaces.md section 1 into the out dir."""
    opts.validate()
    wall_start = time.monotonic()
    room_path = resolve_room_path(opts.room)
    room = load_room(room_path, resolution=opts.resolution)
    out_dir = Path(opts.out or f"runs/{datetime.now(UTC).strftime('%Y%m%dT%H%M%SZ')}")
    out_dir.mkdir(parents=True, exist_ok=True)

    config = SimConfig(noise=opts.noise, sonar_backend=opts.sonar_backend,
                       odometry_start=opts.odometry_start).with_noise_level(opts.noise_level)
    world = SimWorld(room, opts.robots, seed=opts.seed, config=config)
    names = [body.name for body in world.bodies]
    room_poses = [world.true_pose(n) for n in names]
    arrangement = deployment_poses(room_poses)

    network = LoopbackNetwork(seed=opts.seed, clock=lambda: world.time) if opts.bus == "loopback" else None

    log_writer = LogWriter(out_dir / "run.lcmlog")

    def bus_for(agent: str) -> Bus:
        # Every agent's publications are recorded where they are sent: each message once, in
        # simulated time, whatever the network then loses.
        if network is not None:
            bus = network.endpoint(agent)
        else:
            bus = open_bus("lcm", opts.lcm_url, allow_fallback=True, network=_fallback_network(world, opts), agent=agent)
        return RecordingBus(bus, log_writer, clock=lambda: world.time)

    agents = [
        RobotAgent(
            body,
            Link(bus_for(body.name), body.name, clock=lambda: world.time),
            AgentConfig(name=body.name, team=names, start_pose=pose, policy=opts.policy, seed=opts.seed,
                        policy_tuning=dict(opts.policy_tuning),
                        team_poses=dict(zip(names, arrangement, strict=True)), estimator=opts.estimator,
                        localisation=localisation_config(config), tuning=agent_tuning(config)),
        )
        for body, pose in zip(world.bodies, arrangement, strict=True)
    ]
    control = ControlAgent(Link(bus_for("control"), "control", clock=lambda: world.time), names)
    truth = GroundTruth(room)
    start_xy = (room_poses[0].x, room_poses[0].y)

    pose_errors = {name: PoseErrors() for name in names}
    walk_errors = {name: WalkErrors() for name in names}
    progress = Progress(not opts.quiet)
    curve: list[list[float]] = []
    next_sample = 0.0
    finished_at: float | None = None
    map_frame = Pose2D()
    coverage = 0.0
    views = open_views(control, opts.web, opts.foxglove, curve=curve)
    try:
        while world.time < opts.max_sim_time:
            step_wall = time.monotonic()
            world.step()
            for agent in agents:
                agent.tick()
            control.tick(world.time)
            views.update()
            map_frame = _map_frame(agents, names, room_poses)
            _sample_pose_errors(agents, world, map_frame, pose_errors, walk_errors)
            if world.time >= next_sample:
                coverage = truth.coverage(control.map, map_frame, start_xy)
                curve.append([round(world.time, 3), round(coverage, 5)])
                next_sample += CURVE_PERIOD
                progress.show(world.time, coverage, " ".join(f"{a.config.name}:{a.state}" for a in agents))
            if finished_at is None and all(agent.finished for agent in agents):
                finished_at = world.time
            if finished_at is not None and world.time - finished_at >= SETTLE_TIME:
                break
            if opts.speed:
                lag = world.config.step / opts.speed - (time.monotonic() - step_wall)
                if lag > 0:
                    time.sleep(lag)
    except BaseException:
        views.close()
        raise
    finally:
        progress.close()
        links = [agent.link for agent in agents] + [control.link]
        traffic = {"count": sum(link.totals()["sent"] for link in links),
                   "bytes": sum(link.totals()["sent_bytes"] for link in links)}
        for link in links:
            link.close()
        log_writer.close()

    coverage = truth.coverage(control.map, map_frame, start_xy)
    curve.append([round(world.time, 3), round(coverage, 5)])
    views.finish()
    own = own_coverage(out_dir / "run.lcmlog", names, truth, map_frame, start_xy)
    save_outputs(control.map, out_dir)
    stats = {
        "room": room.name,
        "robots": opts.robots,
        "policy": opts.policy,
        "policy_tuning": dict(opts.policy_tuning),
        "seed": opts.seed,
        "finished": finished_at is not None,
        "map_frame": [round(map_frame.x, 4), round(map_frame.y, 4), round(map_frame.theta, 4)],
        "sim_time_s": round(world.time, 3),
        "wall_time_s": round(time.monotonic() - wall_start, 3),
        "coverage": round(coverage, 5),
        "coverage_curve": curve,
        "per_robot": [
            {
                "name": agent.config.name,
                "path_length_m": round(world.path_length(agent.config.name), 3),
                "final_state": agent.state,
                "coverage": round(own[agent.config.name], 5),
                "pose_error": pose_errors[agent.config.name].summary(),
                "walk_error": walk_errors[agent.config.name].summary(),
            }
            for agent in agents
        ],
        "overlap": round(sum(own.values()) - 1.0, 5),  # the benchmark's measure: sum of per-robot coverage - 1
        "obstacle_iou": round(truth.obstacle_iou(control.map, map_frame), 5),
        "messages": dict(traffic),
        "false_free_rate": round(truth.false_free_rate(control.map, map_frame), 6),
        "bus": opts.bus,
        "noise": opts.noise,
        "noise_level": opts.noise_level,
        "estimator": opts.estimator,
        "negotiation": _negotiation(agents),
    }
    (out_dir / "stats.json").write_text(json.dumps(stats, indent=2) + "\n")
    return SimRun(stats=stats, control=control, agents=agents, out_dir=out_dir, world=world, views=views)


def own_coverage(log_path: Path, names: list[str], truth: GroundTruth, map_frame: Pose2D,
                 start_xy: tuple[float, float]) -> dict[str, float]:
    """Per robot, the coverage of the cells it discovered itself (its own map updates in the
    run's log); their sum minus one is the overlap (ground explored more than once, once the
    room is covered)."""
    events = list(read_log(log_path))
    return {name: truth.coverage(rebuild_map(events, sender=name)[0], map_frame, start_xy) for name in names}


def _fallback_network(world: SimWorld, opts: SimOptions) -> LoopbackNetwork:
    """The one loopback network every agent falls back to when multicast cannot be opened."""
    cached = getattr(world, "_fallback_network", None)
    if cached is None:
        cached = LoopbackNetwork(seed=opts.seed, clock=lambda: world.time)
        world._fallback_network = cached  # type: ignore[attr-defined]
    return cached


def _sample_pose_errors(agents: list[RobotAgent], world: SimWorld, map_frame: Pose2D,
                        errors: dict[str, PoseErrors], walks: dict[str, WalkErrors]) -> None:
    """One sample per robot that has its map frame: estimate and raw odometry against truth,
    and the estimate's error per motion command."""
    to_map = map_frame.inverse()
    for agent in agents:
        frame = agent.ctx.map_frame
        if frame is None:
            continue
        truth, estimate = to_map * world.true_pose(agent.name), agent.ctx.pose()
        errors[agent.name].add(truth, estimate, frame * agent.body.odometry())
        walks[agent.name].add(truth, estimate, not agent.body.motion_done())


def _negotiation(agents: list[RobotAgent]) -> dict:
    """How the map origin was negotiated: the winner, the STEP2 rounds it took (0: the distances
    to the odometry origins decided) and every robot's INIT_NEGO odometry (simulation: drawn by
    ``SimConfig.odometry_start``)."""
    nego = agents[0].ctx.negotiation
    return {"winner": agents[0].winner, "step2_rounds": len(nego.step2),
            "init_odom": {a.config.name: [round(v, 4) for v in a.ctx.init_odom] for a in agents}}


def _map_frame(agents: list[RobotAgent], names: list[str], room_poses: list[Pose2D]) -> Pose2D:
    """The map frame in room coordinates: the negotiation winner's start pose (truth, sim only)."""
    for agent in agents:
        if agent.winner in names:
            return room_poses[names.index(agent.winner)]
    return room_poses[0]


def summary_table(stats: dict) -> str:
    """The end-of-run summary printed by ``bt-nao sim``."""
    lines = [
        f"room {stats['room']}  robots {stats['robots']}  policy {stats['policy']}  seed {stats['seed']}",
        f"finished {stats['finished']}  coverage {stats['coverage']:.1%}  false-free {stats['false_free_rate']:.3%}",
        f"simulated {stats['sim_time_s']:.1f} s  wall {stats['wall_time_s']:.1f} s  "
        f"messages {stats['messages']['count']}  bytes {stats['messages']['bytes']}",
        f"estimator {stats.get('estimator', '-')}; pose error RMS/max: position (m), heading (deg); "
        f"error added per walk RMS along/across (cm)",
        f"{'robot':<8} {'path (m)':>9}  {'final state':<12} {'estimate':>25}  {'odometry':>25}  {'per walk':>11}",
    ]
    for robot in stats["per_robot"]:
        errors = robot.get("pose_error", {})

        def cell(kind: str, errors=errors) -> str:
            e = errors.get(kind)
            return f"{e['rms_m']:.3f}/{e['max_m']:.3f} {e['rms_deg']:.2f}/{e['max_deg']:.2f}" if e else "-"

        walk = robot.get("walk_error")
        per_walk = f"{100 * walk['along_rms_m']:.1f}/{100 * walk['across_rms_m']:.1f}" if walk else "-"
        lines.append(f"{robot['name']:<8} {robot['path_length_m']:>9.2f}  {robot['final_state']:<12} "
                     f"{cell('estimate'):>25}  {cell('odometry'):>25}  {per_walk:>11}")
    return "\n".join(lines)
