"""``bt-nao run`` and ``bt-nao naoqi-sim`` as a user runs them: real processes; bad input is
one line and exit 2, an unreachable robot one line naming its URL and exit 1."""

from __future__ import annotations

import socket
import subprocess
import time

import pytest
from processes import BT_NAO, Proc, processes

from bt_nao.agents.control import ControlAgent
from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.comms.link import Link
from dart_sim.ground_truth import GroundTruth
from dart_sim.rooms import load_room

TINY = "tests/behaviours/rooms/tiny.json"


def bt_nao(*args: str, timeout: float = 60) -> subprocess.CompletedProcess:
    return subprocess.run([*BT_NAO, *args], capture_output=True, text=True, timeout=timeout)


def one_line(done: subprocess.CompletedProcess) -> str:
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    return lines[0]


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--name", "nao1", "--body", "naoqi"], "--url"),
        (["--name", "nao1", "--body", "naoqi", "--url", "http://127.0.0.1:9559"], "--url"),
        (["--name", "nao1", "--body", "naoqi", "--url", "tcps://127.0.0.1:9503"], "--token"),
        (["--name", "nao1", "--body", "sim", "--url", "tcp://127.0.0.1:9559"], "--url"),
        (["--name", "nao1", "--body", "sim", "--team", "nao2,nao3"], "--team"),
        (["--name", "nao1", "--body", "sim", "--speed", "0"], "--speed"),
        (["--name", "nao1", "--body", "wheels"], "--body"),
    ],
)
def test_run_bad_usage_exits_2_with_one_line(args, needle):
    done = bt_nao("run", *args)
    assert done.returncode == 2
    assert needle in one_line(done)


@pytest.mark.parametrize("scheme", ["tcp", "tcps"])
def test_run_against_an_unreachable_robot_exits_1_naming_the_url(scheme, lcm_url):
    url = f"{scheme}://127.0.0.1:{closed_port()}"
    done = bt_nao("run", "--name", "nao1", "--body", "naoqi", "--url", url, "--token", "secret", "--lcm-url", lcm_url)
    assert done.returncode == 1
    line = one_line(done)
    assert f"NAOqi at {url}: unreachable" in line  # tcps: the user/token arguments were accepted


def test_run_with_a_checkpoint_in_no_directory_exits_2_naming_it(lcm_url):
    done = bt_nao("run", "--name", "nao1", "--body", "sim", "--checkpoint", "no/such/dir/nao1.pose.json",
                  "--lcm-url", lcm_url)
    assert done.returncode == 2
    assert "--checkpoint no/such/dir/nao1.pose.json" in one_line(done)


@pytest.mark.parametrize(("args", "needle"), [(["--robots", "9"], "--robots"), (["--port", "80"], "--port"),
                                              (["--speed", "-1"], "--speed"), (["--room", "no/such.json"], "no/such.json")])
def test_naoqi_sim_bad_usage_exits_2_with_one_line(args, needle):
    done = bt_nao("naoqi-sim", *args)
    assert done.returncode == 2
    assert needle in one_line(done)


def test_naoqi_sim_on_a_port_in_use_exits_1_naming_it():
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        done = bt_nao("naoqi-sim", "--robots", "1", "--port", str(port), "--room", TINY)
    assert done.returncode == 1
    assert f"tcp://127.0.0.1:{port}" in one_line(done)


def test_run_with_its_own_simulated_body_explores_and_ends(tmp_path, lcm_url):
    """``--body sim``: one agent process hosting its own world; a control agent (this process)
    starts it over real LCM once it hears the robot; the robot finishes and the process ends 0."""
    control = ControlAgent(Link(LcmBus(lcm_url), "control"), ["solo"])
    with processes() as procs:
        run = Proc(["run", "--name", "solo", "--body", "sim", "--room", TINY, "--no-noise", "--speed", "200",
                    "--lcm-url", lcm_url, "--max-time", "3000"], tmp_path, "solo")
        procs.append(run)
        end = time.monotonic() + 120
        while run.popen.poll() is None and time.monotonic() < end:
            control.tick(time.monotonic())
            time.sleep(0.01)
        control.link.close()
        assert run.popen.poll() == 0, run.stderr()
    assert control.started
    assert "solo: finished, state Finish" in run.stderr()
    room = load_room(TINY)
    start = room.start_poses(1)[0]  # the lone robot is the map's origin
    assert GroundTruth(room).coverage(control.map, start, (start.x, start.y)) >= 0.95


def test_naoqi_sim_serves_one_endpoint_per_robot_from_the_port_and_ends_on_sigterm(tmp_path):
    import json

    import qi

    port = closed_port()
    out = tmp_path / "sim.json"
    with processes() as procs:
        sim = Proc(["naoqi-sim", "--robots", "2", "--port", str(port), "--room", TINY, "--out", str(out)],
                   tmp_path, "naoqi-sim")
        procs.append(sim)
        assert sim.wait_line("nao1 ", 60) == f"nao1 tcp://127.0.0.1:{port}"
        assert sim.wait_line("nao2 ", 5) == f"nao2 tcp://127.0.0.1:{port + 1}"
        sim.wait_line("ready", 5)
        session = qi.Session()
        session.connect(f"tcp://127.0.0.1:{port + 1}")
        names = {s["name"] for s in session.services()}
        assert {"ALMotion", "ALMemory", "ALSonar", "ALRobotPosture"} <= names
        position = session.service("ALMotion").getRobotPosition(True)
        session.close()
        assert len(position) == 3
        assert sim.terminate() == 0, sim.stderr()
    summary = json.loads(out.read_text())
    assert [r["name"] for r in summary["robots"]] == ["nao1", "nao2"]
    assert summary["robots"][1]["url"] == f"tcp://127.0.0.1:{port + 1}"
    # the room's back-to-back start: 0.30 m apart, facing away from each other
    a, b = (summary["robots"][i]["start_pose"] for i in range(2))
    assert abs(((a[0] - b[0]) ** 2 + (a[1] - b[1]) ** 2) ** 0.5 - 0.30) < 1e-9
