"""The robot agent: one body, one local map, one bus link, one map sync and one lifecycle tree.

``RobotAgent.tick()`` is called at ``AgentConfig.tick_hz`` of the body's clock (the simulation
runner calls it after each world step). One tick:

1. handles what the bus has pending: peers' map updates are applied with the one writer
   (``writers.apply``), negotiation messages, claims, poses and control orders are recorded;
2. polls the anti-entropy map sync;
3. ticks the tree once (a leaf that raises is reported as FAILURE in the snapshot and logged;
   the agent keeps ticking);
4. publishes its pose (``robot_pose_t``, every ``PublishRates.pose_period``, with the battery where the
   body knows it) and the tree's status (``tree_status_t`` through
   ``bt_nao.comms.tree_status.TreeStatusEncoder``: a delta against the last full snapshot when
   the running leaf or its status changes, at most every ``PublishRates.status_min_interval``, at once
   after a crash, and at least every ``PublishRates.status_period``; a full snapshot at least every
   ``PublishRates.status_full_period``, and at the next tick when a listener asks for one with a
   ``control_t`` "snapshot" order), and what its estimator learnt of the walls (``walls_t``, every
   ``PublishRates.walls_period`` once it has some; a teammate's go to its estimator, see
   ``docs/protocol.md`` "Walls").

The bus handlers also answer a teammate that repeats a negotiation message (it is waiting and
may have lost ours) by re-sending our own message of that step, so the negotiation completes on
a lossy network even after this robot has moved on. A robot done negotiating answers a
teammate's INIT_NEGO with a WELCOME (the winner and that teammate's first INIT_NEGO odometry)
and nothing else: a robot restarted mid-run takes it instead of negotiating again, so it rejoins
in the same map frame and catches up the map through the sync; with a checkpoint file
(``AgentConfig.checkpoint``, ``agents.checkpoint``) it also resumes the pose estimate its
predecessor kept there, instead of the raw odometry through the frame.

Two robots started with the same name would corrupt each other's view of the team: once the
Link hears a fresh message in this robot's name that it did not send (``Link.name_clash``), the
agent stops its body, logs one error naming the clash, tells the team (a chat line for the user,
a last pose message by which its twin learns of the clash too, as the twin may have heard
nothing else from it) and then stays silent (``RobotAgent.error``).

The tree waits in its initial state until a ``control_t`` "start" order (recipient "all" or
this robot) arrives on BTNAO_CONTROL; a "stop" order stops the body at once and the tree is not
ticked until a "resume" (or "start"). The same orders also come as chat lines addressed to this
robot (``chat_t`` to its name or "all": ``start``, ``stop``, ``resume``, ``status``); every order
is acknowledged by a chat answer to its sender (``reply_to`` = the order's seq), and an unknown
chat line gets a helpful answer (``bt_nao.agents.chat``).
"""

from __future__ import annotations

import logging
import math
import random
from dataclasses import dataclass, field
from pathlib import Path

import py_trees
from py_trees.common import Status

from bt_nao.agents.chat import ROBOT_ORDERS, chat_reply, parse_order
from bt_nao.agents.checkpoint import PoseCheckpoint, PoseRecord
from bt_nao.behaviours.context import RobotContext
from bt_nao.behaviours.loader import lifecycle_states, load_tree
from bt_nao.behaviours.tuning import PublishRates, Tuning
from bt_nao.bodies.base import Body
from bt_nao.comms import channels
from bt_nao.comms.codec import msg_to_pose, pose_to_msg, update_to_msg
from bt_nao.comms.link import Link
from bt_nao.comms.sync import MapSync, subscribe_updates
from bt_nao.comms.tree_status import SNAPSHOT_ORDER, NodeInfo, TreeStatusEncoder
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from bt_nao.localisation import (
    DEFAULT_ESTIMATOR,
    LocalisationConfig,
    Localiser,
    SharedDirection,
    SharedLine,
    make_estimator,
)
from bt_nao.map import TiledMap
from bt_nao.map.updates import MapUpdate
from bt_nao.msgs.bt_nao_msgs import (
    chat_t,
    control_t,
    negotiation_t,
    robot_pose_t,
    target_claim_t,
    tree_status_t,
    walls_t,
)
from bt_nao.policies import DEFAULT_POLICY, make_policy

log = logging.getLogger(__name__)

#: lifecycle state names: "Initial" and the BehaviorTree IDs of trees/explore.xml (read from it)
LIFECYCLE_STATES = lifecycle_states()
_STEPS = {"INIT_NEGO": negotiation_t.INIT_NEGO, "STEP2": negotiation_t.STEP2, "READY": negotiation_t.READY,
          "WELCOME": negotiation_t.WELCOME}


@dataclass
class AgentConfig:
    """One robot agent's configuration."""

    name: str
    team: list[str] = field(default_factory=list)  # every robot's name, this one included
    start_pose: Pose2D = Pose2D()  # where this body starts, in the shared deployment frame
    policy: str = DEFAULT_POLICY  # a name of bt_nao.policies.POLICIES
    policy_tuning: dict[str, float] = field(default_factory=dict)  # fields of that policy's tuning to override
    tick_hz: float = 10.0
    seed: int = 0  # seeds the negotiation draws
    tree_file: str | Path | None = None  # None: the shipped trees/explore.xml
    tuning: Tuning = field(default_factory=Tuning)
    rates: PublishRates = field(default_factory=PublishRates)
    # the deployment's start arrangement: each teammate's start pose (deployment frame); the
    # winner's entry is what a loser needs to correct its frame (default: two robots back to back)
    team_poses: dict[str, Pose2D] = field(default_factory=dict)
    sync_period: float = 1.0
    estimator: str = DEFAULT_ESTIMATOR  # a name of bt_nao.localisation.ESTIMATORS
    localisation: LocalisationConfig = field(default_factory=LocalisationConfig)
    # a file where the pose estimate is kept every checkpoint_period s, so that a restarted
    # process welcomed back into the same frame resumes it (agents.checkpoint); None: not kept
    checkpoint: str | Path | None = None
    checkpoint_period: float = 1.0
    checkpoint_max_age: float = 300.0  # s on the body's clock: an older record is another run's

    def __post_init__(self) -> None:
        if not self.name:
            raise InputError("agent config: name must not be empty")
        if not self.team:
            self.team = [self.name]
        if self.name not in self.team:
            raise InputError(f"agent config {self.name!r}: team {self.team} does not include it")
        if not (math.isfinite(self.tick_hz) and self.tick_hz > 0):
            raise InputError(f"agent config {self.name!r}: tick_hz must be > 0, got {self.tick_hz}")
        if not Pose2D(*self.start_pose).is_finite():
            raise InputError(f"agent config {self.name!r}: start_pose must be finite")
        if not (math.isfinite(self.checkpoint_period) and self.checkpoint_period > 0 and self.checkpoint_max_age >= 0):
            raise InputError(f"agent config {self.name!r}: checkpoint_period must be > 0 and checkpoint_max_age >= 0, "
                             f"got {self.checkpoint_period}, {self.checkpoint_max_age}")
        try:
            make_policy(self.policy, self.policy_tuning)
            make_estimator(self.estimator, ())
        except ValueError as exc:
            raise InputError(f"agent config {self.name!r}: {exc}") from None


class LinkOutbox:
    """The context's outbox over a Link (what the leaves send)."""

    def __init__(self, link: Link, clock) -> None:
        self.link, self.clock = link, clock

    def map_update(self, update: MapUpdate) -> None:
        self.link.send(channels.MAP, update_to_msg(update))

    def negotiation(self, step: str, odom: Pose2D | None = None, number: int = 0, round_: int = 0,
                    winner: str = "") -> None:
        msg = negotiation_t()
        msg.step = _STEPS[step]
        msg.odom_pose = pose_to_msg(odom or Pose2D())
        msg.number, msg.round, msg.winner = int(number), int(round_), winner
        self.link.send(channels.NEGO, msg)

    def claim(self, target: tuple[int, int], expiry: float, utility: float, release: bool = False) -> None:
        msg = target_claim_t()
        msg.ci, msg.cj = int(target[0]), int(target[1])
        msg.expiry_utime = int(expiry * 1e6)
        msg.utility, msg.release = float(utility), bool(release)
        self.link.send(channels.CLAIM, msg)


def _state_of(name: str) -> str | None:
    for part in reversed(name.split(".")):
        if part in LIFECYCLE_STATES:
            return part
    return None


class RobotAgent:
    """See the module docstring."""

    def __init__(self, body: Body, link: Link, config: AgentConfig) -> None:
        self.body, self.link, self.config = body, link, config
        self.name = config.name
        self._map = TiledMap()
        self.ctx = RobotContext(
            name=config.name, body=body, map=self._map, tuning=config.tuning, team=list(config.team),
            start_pose=Pose2D(*config.start_pose), team_poses=dict(config.team_poses),
            outbox=LinkOutbox(link, body.now), rng=random.Random(f"{config.seed}:{config.name}"),
            policy=make_policy(config.policy, config.policy_tuning),
            localiser=Localiser(body, make_estimator(config.estimator, body.spec.sonars, config.localisation,
                                                     seed=f"{config.seed}:{config.name}")),
            mark_sigmas=config.localisation.mark_sigmas, mark_limit=config.localisation.mark_limit,
        )
        self.tree = load_tree(self.ctx, config.tree_file)
        self.paused = False
        self.error: str | None = None  # set when the agent stopped for good (a name clash)
        self.ticks = 0
        self._nodes = self._index_nodes()
        self._status = TreeStatusEncoder(self._node_infos())
        self._last_status = -math.inf
        self._last_signature: tuple | None = None
        self._next_pose = self._next_status = self._next_full = -math.inf
        self._replied: dict[tuple[int, int], float] = {}
        self.checkpoint = PoseCheckpoint(config.checkpoint) if config.checkpoint is not None else None
        self._next_checkpoint = -math.inf
        self._restore_gyro()
        self.sync = MapSync(link, self._map, period=config.sync_period, anchors=self.peer_position)
        subscribe_updates(link, self._map, anchors=self.peer_position)
        link.subscribe(channels.NEGO, negotiation_t, self._on_negotiation)
        link.subscribe(channels.CONTROL, control_t, self._on_control)
        link.subscribe(channels.CLAIM, target_claim_t, self._on_claim)
        link.subscribe(channels.POSE_ALL, robot_pose_t, self._on_pose)
        link.subscribe(channels.CHAT, chat_t, self._on_chat)
        link.subscribe(channels.WALLS, walls_t, self._on_walls)
        self._next_walls = -math.inf
        self.walls_refused = 0  # teammates' wall directions and lines refused (not finite numbers, a sigma <= 0)

    # -- properties --------------------------------------------------------------------------
    @property
    def map(self) -> TiledMap:
        return self._map

    @property
    def state(self) -> str:
        """The current lifecycle state (the subtree the tree is in), e.g. "MoveDiscover";
        "Error" once the agent stopped for good."""
        if self.error is not None:
            return "Error"
        if self.ctx.finished:
            return "Finish"
        tip = self.tree.tip()
        if tip is None:
            return "Initial"
        return self._state_by_id.get(id(tip)) or "Initial"

    @property
    def finished(self) -> bool:
        return self.ctx.finished

    @property
    def map_frame(self) -> Pose2D | None:
        return self.ctx.map_frame

    @property
    def winner(self) -> str | None:
        return self.ctx.winner

    @property
    def crashes(self) -> list[tuple[str, str]]:
        """``(leaf name, message)`` of every leaf that raised so far."""
        return list(self.ctx.crashes)

    # -- the loop ----------------------------------------------------------------------------
    def tick(self) -> None:
        """One agent step (see the module docstring). Never raises for a peer's message or a
        behaviour's exception."""
        if self.error is not None:
            return
        now = self.body.now()
        self.link.handle(0.0)
        if self.link.name_clash is not None:
            self._stop_for_good()
            return
        self.ctx.localiser.update(self._map, self.ctx.map_frame)
        self.ctx.echo_vote.feed(self.body.sonar())  # the vote hears every reading, whichever leaves run
        try:
            self.sync.poll(now)
        except Exception:  # the sync is a repair mechanism: never let it stop the robot
            log.exception("%s: map sync failed", self.name)
        crashes = len(self.ctx.crashes)
        if not self.paused and self.ctx.localiser.ready():  # the tree waits for a calibrated gyro
            try:
                self.tree.tick_once()
            except Exception as exc:  # a composite or decorator failed: report and go on
                log.exception("%s: tree tick failed", self.name)
                self.ctx.crashes.append((self.tree.name, f"crashed: {type(exc).__name__}: {exc}"))
            self.ticks += 1
        if now >= self._next_pose:
            self._publish_pose()
            self._next_pose = now + self.config.rates.pose_period
        if now >= self._next_walls:
            self._publish_walls()
            self._next_walls = now + self.config.rates.walls_period
        if self.checkpoint is not None and now >= self._next_checkpoint:
            self._save_checkpoint()
            self._next_checkpoint = now + self.config.checkpoint_period
        tip = self.tree.tip()
        signature = (id(tip), tip.status if tip is not None else None)
        changed = signature != self._last_signature
        if len(self.ctx.crashes) > crashes:
            self._last_status = -math.inf  # report a crash at once
        # On change (at most every status_min_interval, so a flurry of changes is one message)
        # and at least every status_period.
        rates = self.config.rates
        if (changed and now - self._last_status >= rates.status_min_interval) or now >= self._next_status:
            full = now >= self._next_full
            self.link.send(channels.tree_channel(self.name),
                           self._status.message(self.tree_state(), self.ticks, full=full))
            if full:
                self._next_full = now + rates.status_full_period
            self._last_signature = signature
            self._last_status = now
            self._next_status = now + rates.status_period

    def _stop_for_good(self) -> None:
        channel, kind = self.link.name_clash
        self.error = f"another robot is also named {self.name!r} (heard a {kind} on {channel} that this one did not send); stopped"
        log.error("%s: %s", self.name, self.error)
        self.body.stop()
        self.paused = True
        self.sync.close()
        self.say(self.error)
        self._publish_pose()

    # -- bus handlers ------------------------------------------------------------------------
    def _on_control(self, channel: str, msg: control_t) -> None:
        if msg.recipient not in ("", "all", self.name):
            return
        if msg.command == SNAPSHOT_ORDER:  # a listener that joined late: the whole tree at the next tick
            self._next_status = self._next_full = -math.inf
        elif msg.command in ROBOT_ORDERS:
            self.say(self.obey(msg.command), recipient=msg.sender, reply_to=msg.seq)

    def _on_chat(self, channel: str, msg: chat_t) -> None:
        reply = chat_reply(msg, self.name, self.obey, lambda text: parse_order(text)[0] in ROBOT_ORDERS)
        if reply is not None:
            self.link.send(channels.CHAT, reply)

    def obey(self, order: str) -> str:
        """Carry out ``start``, ``stop``, ``resume`` or ``status``; return the answer to say.
        ``stop`` stops the body at once and the tree is not ticked until ``resume`` (or
        ``start``); anything else gets an answer listing what this robot understands."""
        command, _ = parse_order(order)
        if command == "start":
            self.ctx.start_ordered = True
            self.paused = False
            return "started"
        if command == "stop":
            self.paused = True
            self.body.stop()
            return "stopped"
        if command == "resume":
            self.paused = False
            return "resumed" if self.ctx.start_ordered else "resumed (still waiting for the start order)"
        if command == "status":
            return self.status_line()
        return f"unknown order {order.strip()!r}; a robot understands: {', '.join(ROBOT_ORDERS)}"

    def status_line(self) -> str:
        """One line: lifecycle state, paused or not, pose in the map frame (or not yet), battery."""
        where = "map frame not fixed yet"
        if self.ctx.map_frame is not None:
            p = self.ctx.pose()
            where = f"at ({p.x:.2f}, {p.y:.2f}) heading {math.degrees(p.theta):.0f} deg"
        battery = self.body.battery()
        charge = f", battery {battery:.0%}" if battery is not None else ""
        return f"{self.state}{' (stopped)' if self.paused else ''}, {where}{charge}"

    def say(self, text: str, recipient: str = "all", reply_to: int = 0) -> None:
        msg = chat_t()
        msg.recipient, msg.text, msg.reply_to = recipient, text, reply_to
        self.link.send(channels.CHAT, msg)

    def _on_negotiation(self, channel: str, msg: negotiation_t) -> None:
        nego = self.ctx.negotiation
        if msg.step == negotiation_t.WELCOME:
            self._on_welcome(msg)
            return
        if msg.step == negotiation_t.INIT_NEGO:
            new = nego.receive_init(msg.sender, msg.odom_pose.x, msg.odom_pose.y, msg.odom_pose.theta)
            mine = self.name in nego.init
            if nego.done() and msg.sender in nego.init_pose:
                # Done, every teammate had our INIT_NEGO: this is a restarted robot, and the
                # WELCOME is the only answer (our INIT_NEGO re-sent would let it negotiate a
                # frame of its own when the WELCOME is lost: crash seed 4 never finished).
                self._welcome(msg)
                return
        elif msg.step == negotiation_t.STEP2:
            new = nego.receive_step2(msg.sender, msg.round, msg.number)
            mine = msg.round in nego.sent_step2
        elif msg.step == negotiation_t.READY:
            new = nego.receive_ready(msg.sender, msg.winner)
            mine = self.name in nego.ready
        else:
            return
        # A repeated message means that peer is still waiting (it may have lost ours): answer.
        if not new and mine and msg.sender in nego.team:
            key = (msg.step, msg.round if msg.step == negotiation_t.STEP2 else 0)
            now = self.body.now()
            if now - self._replied.get(key, -math.inf) >= self.config.tuning.nego_resend / 2:
                self._replied[key] = now
                self._resend(msg.step, msg.round)

    def _welcome(self, msg: negotiation_t) -> None:
        """Answer a teammate's INIT_NEGO once we are done negotiating (at most every half
        ``nego_resend`` per nonce): the winner and its first INIT_NEGO odometry."""
        key = (negotiation_t.WELCOME, int(msg.number))
        now = self.body.now()
        if now - self._replied.get(key, -math.inf) < self.config.tuning.nego_resend / 2:
            return
        self._replied[key] = now
        self.ctx.outbox.negotiation("WELCOME", odom=Pose2D(*self.ctx.negotiation.init_pose[msg.sender]),
                                    number=msg.number, winner=self.ctx.negotiation.winner() or "")

    def _on_welcome(self, msg: negotiation_t) -> None:
        """A WELCOME answering our INIT_NEGO: take its winner and our first odometry."""
        if self.name not in self.ctx.negotiation.init or msg.number != self.ctx.nego_nonce:
            return  # not for us (another robot's rejoin, or an older life's)
        own = (msg.odom_pose.x, msg.odom_pose.y, msg.odom_pose.theta)
        if self.ctx.negotiation.adopt(msg.sender, msg.winner, own):
            self.ctx.init_odom = msg_to_pose(msg.odom_pose)
            log.info("%s: rejoined: %s says the winner is %s", self.name, msg.sender, msg.winner)
            self._resume_checkpoint(msg.winner)

    def _save_checkpoint(self) -> None:
        """Keep the estimate in the checkpoint file once it is in the map frame."""
        if self.ctx.map_frame is None or not self.ctx.winner:
            return
        record = PoseRecord(self.ctx.winner, self.ctx.init_odom, self.ctx.pose(), self.body.odometry(), self.body.now(),
                            self.ctx.localiser.gyro_calibration())
        try:
            self.checkpoint.save(record)
        except OSError as exc:
            log.warning("%s: pose not kept in %s (%s); not trying again", self.name, self.checkpoint.path, exc)
            self.checkpoint = None

    def _fresh_record(self) -> PoseRecord | None:
        """The checkpoint's record if it is fresh (``checkpoint_max_age``); None otherwise (a
        stale one is logged: it is another run's)."""
        record = self.checkpoint.load() if self.checkpoint is not None else None
        if record is None or record.fresh(self.body.now(), self.config.checkpoint_max_age):
            return record
        log.warning("%s: the pose in %s is from %.0f s, now is %.0f s: not resumed", self.name,
                    self.checkpoint.path, record.stamp, self.body.now())
        return None

    def _restore_gyro(self) -> None:
        """A restarted process: take the gyro's bias from a fresh record (the bias is the
        body's, whatever the frame), so the robot need not stand to learn it again."""
        record = self._fresh_record()
        if record is not None and record.gyro is not None:
            self.ctx.localiser.restore_gyro(*record.gyro)
            log.info("%s: took the gyro's bias kept in %s", self.name, self.checkpoint.path)

    def _resume_checkpoint(self, winner: str) -> None:
        """Rejoined: resume the estimate kept by the process before this one, if it was made
        in this very frame and lately (else the estimate starts from the odometry through the
        frame)."""
        record = self._fresh_record()
        if record is None or not record.same_frame(winner, self.ctx.init_odom):
            return
        self.ctx.localiser.resume(record.resumed(self.body.odometry()), self.body.odometry())
        log.info("%s: resumed the pose kept in %s", self.name, self.checkpoint.path)

    def _resend(self, step: int, round_: int) -> None:
        nego, out = self.ctx.negotiation, self.ctx.outbox
        if step == negotiation_t.INIT_NEGO:
            out.negotiation("INIT_NEGO", odom=self.ctx.init_odom, number=self.ctx.nego_nonce)
        elif step == negotiation_t.STEP2:
            out.negotiation("STEP2", number=nego.sent_step2[round_], round_=round_)
        else:
            out.negotiation("READY", winner=nego.ready[self.name])

    def _on_claim(self, channel: str, msg: target_claim_t) -> None:
        self.ctx.claims.receive(msg.sender, (msg.ci, msg.cj), msg.expiry_utime / 1e6, msg.utility, msg.release)

    def peer_position(self, name: str) -> list[tuple[float, float]]:
        """Where teammate ``name`` last said it stands (map frame), if it did."""
        pose = self.ctx.peer_poses.get(name)
        return [] if pose is None else [(pose.x, pose.y)]

    def _on_pose(self, channel: str, msg: robot_pose_t) -> None:
        if msg.map_valid and msg.sender in self.ctx.team:
            self.ctx.peer_poses[msg.sender] = msg_to_pose(msg.map_pose)

    def _on_walls(self, channel: str, msg: walls_t) -> None:
        """A teammate's wall directions and lines, in this robot's map frame (the same winner),
        go to the estimator; one whose figures are not finite numbers (or its sigma not above 0,
        a line's start after its end) is refused, counted and logged."""
        if msg.sender not in self.ctx.team or msg.frame != self.ctx.winner:
            return
        directions = map(SharedDirection, msg.direction_keys, msg.directions, msg.direction_sigmas)
        lines = map(SharedLine, msg.line_keys, msg.line_normals, msg.line_offsets, msg.line_sigmas, msg.line_starts,
                    msg.line_ends)
        for shared in [*directions, *lines]:
            if not shared.is_valid():
                self.walls_refused += 1
                log.warning("%s: %s's wall %s refused: %s", self.name, msg.sender,
                            "line" if isinstance(shared, SharedLine) else "direction", shared)
                continue
            self.ctx.localiser.hear_wall(self.ctx.map_frame, msg.sender, shared)

    # -- publishing --------------------------------------------------------------------------
    def _publish_walls(self) -> None:
        """The wall directions and lines the estimator learnt from this robot's own walls, when
        it has some (none before the map frame is set)."""
        directions, lines = self.ctx.localiser.shared_walls(self.ctx.map_frame)
        if not (directions or lines) or self.ctx.winner is None:
            return
        msg = walls_t()
        msg.frame, msg.num_directions, msg.num_lines = self.ctx.winner, len(directions), len(lines)
        msg.direction_keys = [d.key for d in directions]
        msg.directions = [d.direction for d in directions]
        msg.direction_sigmas = [d.sigma for d in directions]
        msg.line_keys = [line.key for line in lines]
        msg.line_normals = [line.normal for line in lines]
        msg.line_offsets = [line.offset for line in lines]
        msg.line_sigmas = [line.sigma for line in lines]
        msg.line_starts = [line.start for line in lines]
        msg.line_ends = [line.end for line in lines]
        self.link.send(channels.WALLS, msg)

    def _publish_pose(self) -> None:
        msg = robot_pose_t()
        odom = self.body.odometry()
        msg.odom_pose = pose_to_msg(odom)
        msg.map_valid = self.ctx.map_frame is not None
        msg.map_pose = pose_to_msg(self.ctx.pose())
        msg.state = self.state
        battery = self.body.battery()
        msg.battery = -1.0 if battery is None else float(battery)
        msg.stopped = self.paused
        self.link.send(channels.pose_channel(self.name), msg)

    def _index_nodes(self) -> list[tuple[py_trees.behaviour.Behaviour, int, int]]:
        """Every node in pre-order with a stable id and its parent's id (-1 for the root)."""
        out: list[tuple[py_trees.behaviour.Behaviour, int, int]] = []
        self._state_by_id: dict[int, str | None] = {}

        def visit(node: py_trees.behaviour.Behaviour, parent: int) -> None:
            me = len(out)
            out.append((node, me, parent))
            self._state_by_id[id(node)] = _state_of(node.name)
            for child in node.children:
                visit(child, me)

        visit(self.tree, -1)
        return out

    def _node_infos(self) -> list[NodeInfo]:
        """Every node's parts that never change (id, parent, name without the parent's prefix,
        type), in pre-order."""
        infos = []
        for node, me, parent in self._nodes:
            parent_name = self._nodes[parent][0].name if parent >= 0 else ""
            name = node.name
            if parent_name and name.startswith(parent_name + "."):
                name = name[len(parent_name) + 1:]
            infos.append(NodeInfo(me, parent, name, getattr(node, "behaviour_class_name", None) or type(node).__name__))
        return infos

    def tree_state(self) -> list[tuple[str, str]]:
        """Every node's (status, feedback) now, in pre-order; a crashed leaf is FAILURE with its
        crash message as feedback until it reruns."""
        state = []
        for node, _, _ in self._nodes:
            crash = getattr(node, "crash", None)
            status = Status.FAILURE if crash else node.status
            state.append((status.name if isinstance(status, Status) else str(status), crash or node.feedback_message or ""))
        return state

    def snapshot(self) -> tree_status_t:
        """The whole tree's status now as a full tree_status_t (what a listener reconstructs)."""
        msg = TreeStatusEncoder(self._status.infos).message(self.tree_state(), self.ticks, full=True)
        msg.sender = self.name
        return msg
