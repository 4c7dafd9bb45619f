"""A deployment rehearsed without robots: ``bt-nao naoqi-sim`` stands two simulated NAOs behind
NAOqi's own protocol, two ``bt-nao run --body naoqi`` processes drive them through libqi on
loopback, and they talk over real LCM (udpm, ttl=0, a port of the test's own). The start order
comes through the chat; the room must be explored to Finish and the map gathered from the bus
(``bt-nao record``'s log, replayed) must cover it. Every process the test starts is killed on
the way out, pass or fail.

The control agent is ``bt-nao control``, a process of its own: the user's ``start`` goes to its
standard input once every robot is heard, and at the end ``map save DIR``; its saved map must
cover the room. The test also listens with a ``ControlAgent`` of its own (``observer``) to see
when the robots are up and started.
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
from bt_nao.map.io import load_map_yaml
from bt_nao.msgs.bt_nao_msgs import chat_t, negotiation_t
from bt_nao.tools.replay import rebuild_map
from bt_nao.tools.sim_run import resolve_room_path
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room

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
        control = Proc(["control", "--lcm-url", lcm_url, "--team", ",".join(TEAM), "--listen", "60"],
                       tmp_path, "control", keep_stdin=True)
        procs.append(control)
        user = Link(LcmBus(lcm_url), "user")
        observer = ControlAgent(Link(LcmBus(lcm_url), "observer", clock=agent_clock), list(TEAM),
                                ControlConfig(name="observer", auto_start=False))
        try:
            _wait_recording(user, log_path)
            runs = [Proc(["run", "--name", name, "--body", "naoqi", "--url", urls[name], "--lcm-url", lcm_url,
                          "--team", ",".join(TEAM), "--speed", str(SPEED), "--exact-sensors", "--max-time", "1500"],
                         tmp_path, name) for name in TEAM]
            procs.extend(runs)
            _start_through_chat(control, observer, runs)
            deadline = wall_start + WALL_LIMIT
            while any(r.popen.poll() is None for r in runs) and time.monotonic() < deadline:
                observer.tick(agent_clock())
                time.sleep(0.02)
            saved = finish_and_save(runs, control, tmp_path / "control_map")
        finally:
            observer.link.close()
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
    control_map = load_map_yaml(saved / "map.yaml")
    control_coverage = truth.coverage(control_map, starts[winner], start_xy)
    assert control_coverage >= 0.95, f"bt-nao control's saved map covers {control_coverage:.3f}"
    assert wall < WALL_LIMIT + 10
    print(f"rehearsal: wall {wall:.1f} s, simulated {summary['sim_time_s']:.1f} s, coverage {coverage:.4f} "
          f"(bt-nao control {control_coverage:.4f}), paths {[r['path_length_m'] for r in summary['robots']]}, "
          f"winner {winner}")


def finish_and_save(runs: list[Proc], control: Proc, saved: Path) -> Path:
    """Every robot process ended at Finish with exit 0; then ``bt-nao control`` saves its map to
    ``saved`` and ends (its standard input closed)."""
    for run in runs:
        assert run.popen.poll() is not None, f"{run.name} still running at the deadline:\n{run.stderr()}"
        assert run.popen.returncode == 0, f"{run.name} exit {run.popen.returncode}:\n{run.stderr()}"
        assert "finished, state Finish" in run.stderr(), run.stderr()
    time.sleep(2.0)  # a last round of map sync for the control agent
    control.write(f"map save {saved}\n")
    control.close_stdin()
    assert control.popen.wait(timeout=30) == 0, control.stderr()
    return saved


def _wait_recording(user: Link, log_path: Path, timeout: float = 30.0) -> None:
    """Until the recorder writes: probe chat lines (to nobody) until the log grows."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        say(user, "probe", recipient="nobody")
        time.sleep(0.2)
        if log_path.exists() and log_path.stat().st_size > 0:
            return
    raise AssertionError("bt-nao record wrote nothing")


def _start_through_chat(control: Proc, observer: ControlAgent, runs: list[Proc], timeout: float = 60.0) -> None:
    """Once the observer hears every robot, the user types ``start`` into ``bt-nao control``
    (once); until every robot has left Initial."""
    end = time.monotonic() + timeout
    said = False
    while time.monotonic() < end:
        observer.tick(agent_clock())
        for proc in [*runs, control]:
            assert proc.popen.poll() is None, f"{proc.name} ended early:\n{proc.stderr()}"
        views = observer.robots.values()
        if observer.robots_up() and all(v.state and v.state != "Initial" for v in views):
            return
        if observer.robots_up() and not said:
            control.write("start\n")
            said = True
        time.sleep(0.02)
    raise AssertionError(f"robots not started in {timeout} s: {[(v.name, v.state) for v in views]}")
