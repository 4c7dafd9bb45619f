"""A deployment rehearsed without robots: ``bt-nao naoqi-sim`` stands two simulated NAOs behind
NAOqi's own protocol, two ``bt-nao run --body naoqi`` processes drive them through libqi on
loopback, and they talk over real LCM (udpm, ttl=0, a port of the test's own). The start order
comes through the chat; the room must be explored to Finish and the map gathered from the bus
(``bt-nao record``'s log, replayed) must cover it. Every process the test starts is killed on
the way out, pass or fail.

The control agent: until ``bt-nao control`` exists on this branch, ``CONTROL = "stand-in"``: the
project's ``ControlAgent`` runs in the test process under the name ``control``, and the user's
chat line ``start`` reaches it over LCM as a ``chat_t``; it answers with the ``control_t`` start
order, and its own global map must cover the room too. ``CONTROL = "process"`` runs
``echo start | bt-nao control`` instead (the test's agent then only watches, as ``observer``).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest
from processes import Proc, processes

from bt_nao.agents.control import ControlAgent, ControlConfig
from bt_nao.comms import channels
from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import read_log
from bt_nao.geometry import Pose2D
from bt_nao.msgs.bt_nao_msgs import chat_t, negotiation_t
from bt_nao.tools.replay import rebuild_map
from bt_nao.tools.sim_run import resolve_room_path
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room

CONTROL = "stand-in"  # with bt-nao control on this branch: CONTROL = "process"
REPO = Path(__file__).resolve().parents[2]
ROOM = REPO / "tests" / "behaviours" / "rooms" / "tiny.json"
SPEED = 5.0  # simulated seconds per wall second, in naoqi-sim and in both agents
TEAM = ["nao1", "nao2"]
WALL_LIMIT = 170.0  # s: the whole exploration (about 450 simulated s, 90 s wall) must end within this


def agent_clock() -> float:
    return time.time() * SPEED  # the agents' clock (bt-nao run --speed)


def say(link: Link, text: str, recipient: str = "control") -> None:
    """A user's chat line, as a chat client sends it."""
    msg = chat_t()
    msg.recipient, msg.text = recipient, text
    link.send(channels.CHAT, msg)


def winner_in(events) -> str:
    """The negotiated winner, from the READY messages in a log."""
    for event in events:
        if event.channel == channels.NEGO:
            msg = negotiation_t.decode(event.data)
            if msg.step == negotiation_t.READY and msg.winner:
                return msg.winner
    raise AssertionError("no READY message in the log")


@pytest.mark.slow
def test_two_naoqi_agents_explore_a_room_through_fake_naoqi(tmp_path, lcm_url):
    log_path, sim_out = tmp_path / "run.lcmlog", tmp_path / "naoqi_sim.json"
    wall_start = time.monotonic()
    with processes() as procs:
        sim = Proc(["naoqi-sim", "--room", str(ROOM), "--robots", "2", "--port", "0", "--speed", str(SPEED),
                    "--no-noise", "--out", str(sim_out)], tmp_path, "naoqi-sim")
        procs.append(sim)
        urls = {name: sim.wait_line(name + " ", 60).split()[1] for name in TEAM}
        sim.wait_line("ready", 30)
        assert all(url.startswith("tcp://127.0.0.1:") for url in urls.values())

        recorder = Proc(["record", str(log_path), "--lcm-url", lcm_url], tmp_path, "record")
        procs.append(recorder)
        user = Link(LcmBus(lcm_url), "user")
        name = "control" if CONTROL == "stand-in" else "observer"
        control = ControlAgent(Link(LcmBus(lcm_url), name, clock=agent_clock), list(TEAM),
                               ControlConfig(name=name, auto_start=False))
        try:
            _wait_recording(user, log_path)
            runs = [Proc(["run", "--name", name, "--body", "naoqi", "--url", urls[name], "--lcm-url", lcm_url,
                          "--team", ",".join(TEAM), "--speed", str(SPEED), "--exact-sensors", "--max-time", "1500"],
                         tmp_path, name) for name in TEAM]
            procs.extend(runs)
            _start_through_chat(user, control, runs, lambda: procs.append(
                Proc(["control", "--lcm-url", lcm_url], tmp_path, "control", stdin="start\n")))
            deadline = wall_start + WALL_LIMIT
            while any(r.popen.poll() is None for r in runs) and time.monotonic() < deadline:
                control.tick(agent_clock())
                time.sleep(0.02)
            for run in runs:
                assert run.popen.poll() is not None, f"{run.name} still running after {WALL_LIMIT} s:\n{run.stderr()}"
                assert run.popen.returncode == 0, f"{run.name} exit {run.popen.returncode}:\n{run.stderr()}"
                assert "finished, state Finish" in run.stderr(), run.stderr()
            for _ in range(50):  # a last second of sync traffic for the control agent
                control.tick(agent_clock())
                time.sleep(0.02)
        finally:
            control.link.close()
            user.close()
        assert recorder.terminate() == 0, recorder.stderr()
        assert sim.terminate() == 0, sim.stderr()
    wall = time.monotonic() - wall_start

    summary = json.loads(sim_out.read_text())
    starts = {r["name"]: Pose2D(*r["start_pose"]) for r in summary["robots"]}
    assert all(r["path_length_m"] > 1.0 for r in summary["robots"]), summary  # both robots really walked
    events = list(read_log(log_path))
    winner = winner_in(events)
    truth = GroundTruth(load_room(resolve_room_path(str(ROOM))))
    start_xy = (starts["nao1"].x, starts["nao1"].y)
    gathered, used = rebuild_map(events)
    assert used.senders >= set(TEAM)
    coverage = truth.coverage(gathered, starts[winner], start_xy)
    assert coverage >= 0.95, f"map gathered from the bus covers {coverage:.3f}"
    assert truth.false_free_rate(gathered, starts[winner]) < 0.01
    control_coverage = truth.coverage(control.map, starts[winner], start_xy)
    assert control_coverage >= 0.95  # the stand-in's, or the observer's: a control agent's map
    assert wall < WALL_LIMIT + 10
    print(f"rehearsal: wall {wall:.1f} s, simulated {summary['sim_time_s']:.1f} s, coverage {coverage:.4f} "
          f"({name} {control_coverage:.4f}), paths {[r['path_length_m'] for r in summary['robots']]}, "
          f"winner {winner}")


def _wait_recording(user: Link, log_path: Path, timeout: float = 30.0) -> None:
    """Until the recorder writes: probe chat lines (to nobody) until the log grows."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        say(user, "probe", recipient="nobody")
        time.sleep(0.2)
        if log_path.exists() and log_path.stat().st_size > 0:
            return
    raise AssertionError("bt-nao record wrote nothing")


def _start_through_chat(user: Link, control: ControlAgent, runs: list[Proc], start_control, timeout: float = 60.0) -> None:
    """Once every robot is heard, the user types ``start`` in the chat: to the stand-in over
    LCM (again every 2 s until every robot has left Initial: a chat line may be lost), or on
    ``bt-nao control``'s standard input (``start_control``, once)."""
    end = time.monotonic() + timeout
    said = -1e9
    while time.monotonic() < end:
        control.tick(agent_clock())
        for run in runs:
            assert run.popen.poll() is None, f"{run.name} ended early:\n{run.stderr()}"
        views = control.robots.values()
        if control.robots_up() and all(v.state and v.state != "Initial" for v in views):
            return
        if control.robots_up() and time.monotonic() - said > 2.0:
            if CONTROL == "stand-in":
                say(user, "start")
            elif said < 0:
                start_control()
            said = time.monotonic()
        time.sleep(0.02)
    raise AssertionError(f"robots not started in {timeout} s: {[(v.name, v.state) for v in views]}")
