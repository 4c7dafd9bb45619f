"""The crash scenarios of issue 13 with real processes over real LCM (udpm, ttl=0): the
rehearsal's deployment (``bt-nao naoqi-sim`` with two fake NAOs, two ``bt-nao run --body
naoqi``, ``bt-nao record``, ``bt-nao control`` fed through its standard input), with two
crashes mid-run:

1. nao2's ``bt-nao run`` process is killed with SIGKILL and started again with the same
   arguments. The fake NAO keeps its pose and odometry; the new agent starts with an empty map,
   is welcomed by nao1 (a WELCOME naming the same winner, no second negotiation: no STEP2, no
   READY naming another winner), gets the start order again from the control agent (it is back
   in Initial) and catches up the map through sync.
2. ``bt-nao control`` is killed with SIGKILL and started again; the new one rebuilds the map
   from the robots through map sync.

The team must finish, and the restarted control agent's saved map must equal, cell for cell,
the map the robots published (rebuilt from the recorded log), and cover the room.
"""

from __future__ import annotations

import json
import signal
import time
from pathlib import Path

import pytest
from processes import Proc, processes
from test_naoqi_rehearsal import (
    SPEED,
    TEAM,
    _start_through_chat,
    _wait_recording,
    agent_clock,
    finish_and_save,
)

from bt_nao.agents.checkpoint import PoseCheckpoint
from bt_nao.agents.control import ControlAgent, ControlConfig
from bt_nao.comms import channels
from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import read_log
from bt_nao.geometry import Pose2D
from bt_nao.map.io import load_map_yaml
from bt_nao.msgs.bt_nao_msgs import negotiation_t
from bt_nao.tools.replay import rebuild_map
from bt_nao.tools.sim_run import resolve_room_path
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room

REPO = Path(__file__).resolve().parents[2]
ROOM = REPO / "tests" / "behaviours" / "rooms" / "tiny.json"
WALL_LIMIT = 180.0  # s: the whole run, crashes included
CRASH_AFTER = 60.0  # simulated s of exploring (both robots past CorrectFrame) before nao2 is killed
CONTROL_CRASH_AFTER = 40.0  # simulated s after nao2 is back exploring before bt-nao control is killed
SETTLED = ("Initial", "Negotiate", "CorrectFrame")


def _run(name: str, url: str, lcm_url: str, log_dir: Path, tag: str) -> Proc:
    return Proc(["run", "--name", name, "--body", "naoqi", "--url", url, "--lcm-url", lcm_url,
                 "--team", ",".join(TEAM), "--speed", str(SPEED), "--exact-sensors", "--max-time", "1500",
                 "--checkpoint", str(log_dir / f"{name}.pose.json")], log_dir, tag)


def _control(lcm_url: str, log_dir: Path, tag: str) -> Proc:
    return Proc(["control", "--lcm-url", lcm_url, "--team", ",".join(TEAM), "--listen", "60"],
                log_dir, tag, keep_stdin=True)


def _exploring(observer: ControlAgent, name: str) -> bool:
    view = observer.robots[name]
    return bool(view.state) and view.state not in SETTLED and not view.lost


@pytest.mark.slow
def test_killed_robot_and_control_processes_restart_and_the_maps_agree(tmp_path, lcm_url):
    log_path, sim_out = tmp_path / "run.lcmlog", tmp_path / "naoqi_sim.json"
    wall_start = time.monotonic()
    deadline = wall_start + WALL_LIMIT
    with processes() as procs:
        sim = Proc(["naoqi-sim", "--room", str(ROOM), "--robots", "2", "--port", "0", "--speed", str(SPEED),
                    "--no-noise", "--out", str(sim_out)], tmp_path, "naoqi-sim")
        procs.append(sim)
        urls = {name: sim.wait_line(name + " ", 60).split()[1] for name in TEAM}
        sim.wait_line("ready", 30)

        recorder = Proc(["record", str(log_path), "--lcm-url", lcm_url], tmp_path, "record")
        procs.append(recorder)
        control = _control(lcm_url, tmp_path, "control")
        procs.append(control)
        user = Link(LcmBus(lcm_url), "user")
        observer = ControlAgent(Link(LcmBus(lcm_url), "observer", clock=agent_clock), list(TEAM),
                                ControlConfig(name="observer", auto_start=False))

        def tick_until(done, what: str, alive: list[Proc]) -> None:
            while not done():
                assert time.monotonic() < deadline, f"{what}: not in {WALL_LIMIT} s: " + ", ".join(
                    f"{v.name} {v.state}" for v in observer.robots.values())
                for proc in alive:
                    assert proc.popen.poll() is None, f"{proc.name} ended early:\n{proc.stderr()}"
                observer.tick(agent_clock())
                time.sleep(0.02)

        try:
            _wait_recording(user, log_path)
            runs = {name: _run(name, urls[name], lcm_url, tmp_path, name) for name in TEAM}
            procs.extend(runs.values())
            _start_through_chat(control, observer, list(runs.values()))

            # 1. nao2's process killed mid-run and started again
            tick_until(lambda: all(_exploring(observer, n) for n in TEAM), "both robots exploring",
                       [*runs.values(), control])
            since = agent_clock()
            tick_until(lambda: agent_clock() - since >= CRASH_AFTER, "exploring a while", [*runs.values(), control])
            runs["nao2"].popen.send_signal(signal.SIGKILL)
            runs["nao2"].popen.wait(10)
            killed_at = time.time()
            tick_until(lambda: observer.robots["nao2"].lost, "nao2 seen lost", [runs["nao1"], control])
            runs["nao2"] = _run("nao2", urls["nao2"], lcm_url, tmp_path, "nao2-restarted")
            procs.append(runs["nao2"])
            # bt-nao control gives it the start order again (it is back in Initial); it rejoins
            tick_until(lambda: _exploring(observer, "nao2"), "nao2 back exploring", [*runs.values(), control])

            # 2. bt-nao control killed mid-run and started again
            since = agent_clock()
            tick_until(lambda: agent_clock() - since >= CONTROL_CRASH_AFTER, "nao2 exploring a while",
                       [*runs.values(), control])
            control.popen.send_signal(signal.SIGKILL)
            control.popen.wait(10)
            control = _control(lcm_url, tmp_path, "control-restarted")
            procs.append(control)

            while any(r.popen.poll() is None for r in runs.values()) and time.monotonic() < deadline:
                assert control.popen.poll() is None, f"restarted control ended early:\n{control.stderr()}"
                observer.tick(agent_clock())
                time.sleep(0.02)
            saved = finish_and_save(list(runs.values()), control, tmp_path / "control_map")
        finally:
            observer.link.close()
            user.close()
        assert recorder.terminate() == 0, recorder.stderr()
        assert sim.terminate() == 0, sim.stderr()
    wall = time.monotonic() - wall_start

    summary = json.loads(sim_out.read_text())
    starts = {r["name"]: Pose2D(*r["start_pose"]) for r in summary["robots"]}
    events = list(read_log(log_path))
    winner, rejoin = _negotiation(events, killed_at)
    # the restarted nao2 (a new INIT_NEGO nonce) was welcomed by nao1 into the same frame: the
    # winner unchanged and its first life's INIT_NEGO odometry given back; no second negotiation
    first, again = rejoin["init"]["nao2"][0], rejoin["init_after"]["nao2"]
    assert again and again[0][0] != first[0], rejoin
    to_nao2 = [w for w in rejoin["welcomes"] if w[0] == "nao1" and w[1] in {n for n, _ in again}]
    assert to_nao2, f"no WELCOME from nao1 answered the restarted nao2: {rejoin}"
    assert all(w[2] == winner and w[3] == pytest.approx(first[1]) for w in to_nao2), rejoin
    assert all(w[2] == winner for w in rejoin["welcomes"]), rejoin
    assert not rejoin["step2"], rejoin
    assert set(rejoin["ready"]) <= {winner}, rejoin
    # both of nao2's lives kept their pose in its checkpoint file, in that one frame
    kept = PoseCheckpoint(tmp_path / "nao2.pose.json").load()
    assert kept is not None and kept.same_frame(winner, Pose2D(*first[1])), kept

    robots_map, used = rebuild_map(events)  # what the robots published: the team's knowledge
    assert used.senders >= set(TEAM)
    control_map = load_map_yaml(saved / "map.yaml")
    truth = GroundTruth(load_room(resolve_room_path(str(ROOM))))
    start_xy = (starts["nao1"].x, starts["nao1"].y)
    coverage = truth.coverage(control_map, starts[winner], start_xy)
    assert control_map == robots_map, "the restarted bt-nao control's map differs from the robots'"
    assert coverage >= 0.95, f"the restarted bt-nao control's saved map covers {coverage:.3f}"
    assert truth.false_free_rate(control_map, starts[winner]) < 0.01
    print(f"process crash: wall {wall:.1f} s, simulated {summary['sim_time_s']:.1f} s, coverage {coverage:.4f}, "
          f"maps equal, winner {winner}, WELCOMEs {[(w[0], w[2]) for w in rejoin['welcomes']]}")


def _negotiation(events, after: float) -> tuple[str, dict]:
    """The winner of the first negotiation (its first READY), and the negotiation messages:
    ``init`` (sender -> [(nonce, odometry)]) before ``after`` (epoch s), and after it
    ``init_after`` likewise, ``welcomes`` [(sender, nonce answered, winner, odometry)], ``step2``
    senders and ``ready`` winners."""
    winner = ""
    rejoin: dict = {"init": {}, "init_after": {}, "welcomes": [], "step2": [], "ready": []}
    for event in events:
        if event.channel != channels.NEGO:
            continue
        msg = negotiation_t.decode(event.data)
        odom = (msg.odom_pose.x, msg.odom_pose.y, msg.odom_pose.theta)
        late = event.timestamp / 1e6 >= after
        if not winner and msg.step == negotiation_t.READY and msg.winner:
            winner = msg.winner
        if msg.step == negotiation_t.INIT_NEGO:
            rejoin["init_after" if late else "init"].setdefault(msg.sender, []).append((msg.number, odom))
        elif late and msg.step == negotiation_t.WELCOME:
            rejoin["welcomes"].append((msg.sender, msg.number, msg.winner, odom))
        elif late and msg.step == negotiation_t.STEP2:
            rejoin["step2"].append(msg.sender)
        elif late and msg.step == negotiation_t.READY:
            rejoin["ready"].append(msg.winner)
    assert winner, "no READY message in the log"
    return winner, rejoin
