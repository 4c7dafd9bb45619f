"""The chat protocol end to end: a user, the control agent and two simulated NAOs (real DART world,
real robot agents and trees) on the loopback bus, with the simulated clock."""

from __future__ import annotations

import math

from bt_nao.agents.control import ControlAgent, ControlConfig
from bt_nao.agents.robot import AgentConfig, RobotAgent
from bt_nao.comms import channels
from bt_nao.comms.link import Link
from bt_nao.comms.loopback import LoopbackNetwork
from bt_nao.localisation import LocalisationConfig
from bt_nao.map import load_map_yaml
from bt_nao.msgs.bt_nao_msgs import chat_t
from bt_nao.tools.sim_run import deployment_poses
from dart_sim.rooms import DEFAULT_ROOM_PATH, load_room
from dart_sim.world import SimConfig, SimWorld


class Deployment:
    """Two robots, a control agent (no auto start, robots lost after 2 s) and a user on the bus."""

    def __init__(self) -> None:
        self.world = w = SimWorld(load_room(DEFAULT_ROOM_PATH), 2, seed=0, config=SimConfig(noise=False, gait=False))
        self.net = LoopbackNetwork(seed=0, clock=lambda: w.time)
        names = [b.name for b in w.bodies]
        poses = deployment_poses([w.true_pose(n) for n in names])
        self.robots = {
            body.name: RobotAgent(body, Link(self.net.endpoint(body.name), body.name, clock=lambda: w.time),
                                  AgentConfig(name=body.name, team=names, start_pose=pose,
                                              team_poses=dict(zip(names, poses, strict=True)),
                                              localisation=LocalisationConfig.for_sensors(exact=True)))
            for body, pose in zip(w.bodies, poses, strict=True)
        }
        self.heard_by_control: list[tuple[str, str]] = []
        self.control = ControlAgent(Link(self.net.endpoint("control"), "control", clock=lambda: w.time), names,
                                    ControlConfig(auto_start=False, lost_timeout=2.0),
                                    on_chat=lambda sender, text: self.heard_by_control.append((sender, text)))
        self.user = Link(self.net.endpoint("user"), "user", clock=lambda: w.time)
        self.answers: list[chat_t] = []
        self.user.subscribe(channels.CHAT, chat_t, lambda _c, msg: self.answers.append(msg))
        self.silent: set[str] = set()  # robots whose process "hangs" (not ticked)

    def run(self, seconds: float, until=None) -> bool:
        end = self.world.time + seconds
        while self.world.time < end:
            self.world.step()
            for name, robot in self.robots.items():
                if name not in self.silent:
                    robot.tick()
            self.control.tick(self.world.time)
            self.user.handle(0.0)
            if until is not None and until():
                return True
        return until is None

    def say(self, text: str, recipient: str = "control") -> int:
        msg = chat_t()
        msg.recipient, msg.text = recipient, text
        self.user.send(channels.CHAT, msg)
        return msg.seq

    def answer_to(self, seq: int, sender: str = "control") -> str:
        """The answer to the user's line ``seq`` (after letting the bus deliver it)."""
        self.run(0.3, until=lambda: any(m.reply_to == seq and m.sender == sender for m in self.answers))
        found = [m.text for m in self.answers if m.reply_to == seq and m.sender == sender and m.recipient == "user"]
        assert found, f"no answer from {sender} to line {seq}"
        return found[0]

    def true_poses(self) -> dict[str, tuple[float, float, float]]:
        return {n: tuple(self.world.true_pose(n)) for n in self.robots}


def moved(a: dict, b: dict) -> float:
    return max(math.hypot(a[n][0] - b[n][0], a[n][1] - b[n][1]) + abs(a[n][2] - b[n][2]) for n in a)


def test_start_stop_resume_status_and_unknown_commands_over_the_chat(tmp_path) -> None:
    d = Deployment()
    before = d.true_poses()
    d.run(5.0)
    # no start order yet: every robot waits in its initial state and stands where it was put
    assert {v.state for v in d.control.robots.values()} == {"Initial"}
    assert moved(before, d.true_poses()) < 1e-6
    assert d.answer_to(d.say("status")).splitlines()[-1] == "waiting for the start order: nao1, nao2"

    reply = d.control.command("start")
    assert reply.text == "start order sent to all" and reply.awaiting == {"nao1", "nao2"}
    assert d.run(1.0, until=lambda: set(d.control.acks.get(reply.order_seq, {})) == {"nao1", "nao2"})
    assert set(d.control.acks[reply.order_seq].values()) == {"started"}
    assert d.run(120.0, until=lambda: moved(before, d.true_poses()) > 0.05), "nobody moved after the start order"

    stop_seq = d.say("stop")  # the user's chat line over the bus, to the control agent
    assert d.answer_to(stop_seq) == "stop order sent to all"
    d.run(0.5)
    assert {robot.paused for robot in d.robots.values()} == {True}
    assert all(ack == "stopped" for ack in d.control.acks[max(d.control.acks)].values())
    still, ticks = d.true_poses(), {n: r.ticks for n, r in d.robots.items()}
    d.run(5.0)
    assert moved(still, d.true_poses()) < 1e-6, "a stopped robot moved"
    assert {n: r.ticks for n, r in d.robots.items()} == ticks, "a stopped robot's tree was ticked"
    status = d.answer_to(d.say("status")).splitlines()
    assert len(status) == 3 and all("(stopped)" in line for line in status[:2]) and "m2 explored" in status[2]
    assert status[0].startswith("nao1: ") and " at (" in status[0]

    assert d.answer_to(d.say("resume")) == "resume order sent to all"
    assert d.run(60.0, until=lambda: moved(still, d.true_poses()) > 0.05), "nobody moved after resume"
    assert {robot.paused for robot in d.robots.values()} == {False}

    unknown = d.answer_to(d.say("frobnicate now"))
    assert unknown.startswith("unknown command 'frobnicate'") and "help" in unknown
    assert "usage: map save DIR" in d.answer_to(d.say("map save"))
    assert d.control.command("stop nao9").text.startswith("no robot 'nao9'")
    # lines typed into the agent and lines heard on the bus share one log (what a dashboard shows)
    assert ("user", "control", "stop nao9") in d.control.chat_log and ("user", "control", "frobnicate now") in d.control.chat_log
    assert d.control.chat_log[d.control.chat_log.index(("user", "control", "stop nao9")) + 1][:2] == ("control", "user")
    helptext = d.answer_to(d.say("help"))
    for word in ("start", "stop", "resume", "status", "robots", "map save DIR", "help"):
        assert word in helptext
    assert d.answer_to(d.say("robots")) == "2 robots: nao1, nao2"
    saved = d.answer_to(d.say(f"map save {tmp_path / 'saved'}"))
    assert saved.startswith("wrote ")
    assert load_map_yaml(tmp_path / "saved" / "map.yaml") == d.control.map
    assert (tmp_path / "saved" / "map.png").stat().st_size > 0


def test_a_robot_answers_chat_addressed_to_it_and_stops_alone() -> None:
    d = Deployment()
    d.control.command("start")
    d.run(20.0)
    assert d.robots["nao2"].state != "Initial"
    assert d.answer_to(d.say("stop", recipient="nao2"), sender="nao2") == "stopped"
    assert d.robots["nao2"].paused and not d.robots["nao1"].paused
    assert d.answer_to(d.say("status", recipient="nao2"), sender="nao2").startswith(f"{d.robots['nao2'].state} (stopped)")
    assert "a robot understands: start, stop, resume, status" in d.answer_to(d.say("dance", recipient="nao2"), sender="nao2")
    # lines to "all" that a robot does not understand draw no answer from it (no chatter loops)
    d.say("dance", recipient="all")
    d.run(1.0)
    assert [m for m in d.answers if m.sender in d.robots and "dance" in m.text] == \
        [m for m in d.answers if m.sender == "nao2" and m.text.startswith("unknown order 'dance'")]
    assert d.answer_to(d.say("resume", recipient="nao2"), sender="nao2") == "resumed"


def test_a_robot_that_falls_silent_is_marked_lost_and_back_when_it_speaks_again() -> None:
    d = Deployment()
    d.control.command("start")
    d.run(5.0)
    d.silent.add("nao2")
    d.run(2.5)
    assert d.control.robots["nao2"].lost and not d.control.robots["nao1"].lost
    assert ("control", "nao2 lost: nothing heard for 2 s") in d.heard_by_control
    status = d.control.command("status").text
    assert "nao2: " in status and "LOST: silent for" in status.split("nao2: ")[1].splitlines()[0]
    assert d.control.command("robots").text == "2 robots: nao1, nao2; lost: nao2"
    assert d.control.command("stop").awaiting == {"nao1"}  # no answer is awaited from a lost robot
    d.silent.clear()
    d.run(1.0)
    assert not d.control.robots["nao2"].lost
    assert ("control", "nao2 is back") in d.heard_by_control


def test_a_robot_that_joins_after_the_start_order_gets_it_too() -> None:
    d = Deployment()
    d.net.partition([["nao1", "control", "user"], ["nao2"]])  # nao2's process is not up yet
    d.run(2.0)
    reply = d.control.command("start")
    assert reply.awaiting == {"nao1"}
    d.run(3.0)
    assert d.robots["nao2"].state == "Initial" and not d.robots["nao2"].ctx.start_ordered
    d.net.heal()  # nao2 comes up, still waiting for its start order
    assert d.run(5.0, until=lambda: d.robots["nao2"].ctx.start_ordered), "nao2 never got the start order"
    late = [seq for seq, answers in d.control.acks.items() if "nao2" in answers]
    assert late and late[0] != reply.order_seq and d.control.acks[late[0]]["nao2"] == "started"
    assert d.run(60.0, until=lambda: d.robots["nao2"].state not in ("Initial", "Negotiate"))


def test_a_stopped_robot_in_its_initial_state_is_not_started_behind_the_users_back() -> None:
    d = Deployment()
    d.run(1.0)
    d.control.command("stop")
    d.run(1.0)
    d.control.command("start nao1")  # nao1 only; nao2 stays stopped and waiting
    d.run(5.0)
    assert d.robots["nao1"].ctx.start_ordered and not d.robots["nao2"].ctx.start_ordered
    assert d.robots["nao2"].paused


def test_a_listener_that_joins_late_asks_for_the_whole_tree_and_gets_it_at_once() -> None:
    from bt_nao.comms.tree_status import TreeStatusListener
    from bt_nao.msgs.bt_nao_msgs import tree_status_t

    d = Deployment()
    d.control.command("start")
    d.run(35.0)  # past the first periodic full snapshot: the next one is ~25 s away
    late = Link(d.net.endpoint("late"), "late", clock=lambda: d.world.time)
    trees: dict[str, tree_status_t] = {}
    heard: list[tree_status_t] = []
    TreeStatusListener(late, lambda tree: trees.__setitem__(tree.sender, tree), on_message=heard.append)
    start = d.world.time

    def known() -> bool:
        late.handle(0.0)
        return set(trees) == {"nao1", "nao2"}

    assert d.run(10.0, until=known), f"only {sorted(trees)} after 10 s"
    assert d.world.time - start < 7.0  # a delta (at most status_period away), the request, the full answer
    for name, robot in d.robots.items():
        assert trees[name].num_nodes == len(robot.snapshot().nodes)
        # what the late listener rebuilt is the robot's tree as of that message, structure included
        assert [n.name for n in trees[name].nodes] == [n.name for n in robot.snapshot().nodes]
    assert not [m for m in d.answers if m.text == "snapshot" or "unknown order" in m.text]  # no chatter
