"""``bt-nao control`` as a user scripts it, against a ``bt-nao sim`` in another process: real
processes, real LCM over UDP multicast (ttl=0, a port of the test's own)."""

from __future__ import annotations

import re
import subprocess
import sys
import time

import pytest

from bt_nao.agents.robot import LIFECYCLE_STATES
from bt_nao.comms import channels
from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.comms.link import Link
from bt_nao.msgs.bt_nao_msgs import robot_pose_t

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


def wait_for_robots(url: str, names: set[str], timeout: float) -> None:
    """Block until a pose of every robot in ``names`` was heard on ``url``."""
    heard: set[str] = set()
    link = Link(LcmBus(url), "test-listener")
    link.subscribe(channels.POSE_ALL, robot_pose_t, lambda _c, msg: heard.add(msg.sender))
    end = time.monotonic() + timeout
    try:
        while heard < names and time.monotonic() < end:
            link.handle(0.1)
    finally:
        link.close()
    assert heard >= names, f"only heard {sorted(heard)}"


@pytest.fixture
def running_sim(tmp_path, lcm_url):
    """A short, paced ``bt-nao sim`` over LCM, killed at teardown if still running."""
    proc = subprocess.Popen([*BT_NAO, "sim", "--no-noise", "--quiet", "--lcm-url", lcm_url, "--speed", "10",
                             "--max-sim-time", "300", "--out", str(tmp_path / "run")],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        wait_for_robots(lcm_url, {"nao1", "nao2"}, timeout=90)
        yield proc
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate()


def test_echo_status_into_bt_nao_control_against_a_running_sim(running_sim, lcm_url):
    started = time.monotonic()
    done = subprocess.run([*BT_NAO, "control", "--lcm-url", lcm_url, "--name", "console", "--team", "nao1,nao2",
                           "--listen", "20"],
                          input="status\n# a comment\n\nstop nao1\nresume nao1\nrobots\n",
                          capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert time.monotonic() - started < 30, "the console did not exit after the last answer"
    lines = done.stdout.splitlines()
    assert lines[0] == "> status"
    states = "|".join(LIFECYCLE_STATES)
    for robot in ("nao1", "nao2"):
        assert any(re.match(rf"(console: | +){robot}: ({states})\b", line) for line in lines), (robot, lines)
    # an order goes to the sim's robots in the other process, and they acknowledge it
    assert "console: stop order sent to nao1" in lines and "nao1: stopped" in lines
    assert "nao1: resumed" in lines
    assert lines.index("nao1: stopped") < lines.index("> resume nao1") < lines.index("nao1: resumed")
    assert "console: 2 robots: nao1, nao2" in lines
    assert running_sim.poll() is None or running_sim.returncode == 0


def test_tree_watch_against_a_running_sim_gets_the_whole_tree_soon(running_sim, lcm_url):
    """Deltas over UDP between processes: the watch shows the robot's whole tree within 2 s (it
    asks the robot for it; a periodic full snapshot may also fall in that window)."""
    import functools

    from bt_nao.behaviours.loader import build_tree, default_tree_path, read_xml
    from bt_nao.behaviours.registry import LEAVES

    registry = {tag: functools.partial(cls, ctx=None) for tag, cls in LEAVES.items()}
    nodes = len(list(build_tree(read_xml(default_tree_path()), registry, "/watch_test").iterate()))
    done = subprocess.run([*BT_NAO, "tree", "watch", "--lcm-url", lcm_url, "--robot", "nao1", "--once",
                           "--duration", "2"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert lines[0].startswith("nao1  tick ") and lines[1].startswith("  [*] Explore (Sequence)")
    assert len(lines) == 1 + nodes and "nao2  tick" not in done.stdout


def test_a_team_robot_never_heard_is_listed_and_the_wait_is_bounded(lcm_url):
    started = time.monotonic()
    done = subprocess.run([*BT_NAO, "control", "--lcm-url", lcm_url, "--team", "ghost", "--listen", "1", "--name", "c"],
                          input="status\nstart\n", capture_output=True, text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    assert time.monotonic() - started < 20
    assert done.stdout.splitlines()[:3] == ["> status", "c: ghost: not heard yet", "   map: 0.0 m2 explored"]
    assert "c: start order sent to all" in done.stdout  # no robot heard, so no answer awaited


def test_control_views_and_bad_flags_are_one_line_usage_errors(lcm_url):
    for args, needle in ((["--web", "127.0.0.1:web"], "--web"), (["--foxglove", "no-port"], "--foxglove"),
                         (["--wait", "-1"], "--wait"), (["--team", ","], "--team")):
        done = subprocess.run([*BT_NAO, "control", "--lcm-url", lcm_url, *args],
                              input="", capture_output=True, text=True, timeout=60)
        assert done.returncode == 2, (args, done.stderr)
        assert len(done.stderr.strip().splitlines()) == 1 and needle in done.stderr


class Terminal:
    """The leader side of a pseudo-terminal: everything shown so far, and ``expect`` to wait for
    text that appears after the previous match."""

    def __init__(self, fd: int) -> None:
        self.fd, self.shown, self.pos = fd, b"", 0

    def read_for(self, seconds: float) -> bytes:
        """Read what appears within ``seconds``; returns it (also kept in ``shown``)."""
        import os
        import select

        got = b""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0 and select.select([self.fd], [], [], left)[0]:
            try:
                chunk = os.read(self.fd, 4096)
            except OSError:  # the terminal closed with the process
                break
            if not chunk:
                break
            got += chunk
        self.shown += got
        return got

    def expect(self, needle: bytes, timeout: float = 30.0) -> bytes:
        """Wait until ``needle`` appears after the previous match; returns the text up to it."""
        end = time.monotonic() + timeout
        while (found := self.shown.find(needle, self.pos)) < 0:
            left = end - time.monotonic()
            assert left > 0, f"{needle!r} never appeared; the terminal showed {self.shown[self.pos:][-600:]!r}"
            self.read_for(min(left, 0.2))
        text, self.pos = self.shown[self.pos:found + len(needle)], found + len(needle)
        return text


def test_the_terminal_chat_has_a_prompt_history_and_prints_lines_as_they_arrive(tmp_path, lcm_url):
    import os
    import pty

    from bt_nao.msgs.bt_nao_msgs import chat_t

    leader, follower = pty.openpty()
    env = dict(os.environ, HOME=str(tmp_path), TERM="xterm")
    proc = subprocess.Popen([*BT_NAO, "control", "--lcm-url", lcm_url, "--name", "console", "--listen", "0"],
                            stdin=follower, stdout=follower, stderr=follower, env=env, start_new_session=True)
    os.close(follower)
    try:
        term = Terminal(leader)
        term.expect(b"bt-nao> ")
        os.write(leader, b"help\r")
        answer = term.expect(b"bt-nao> ")  # the whole answer, then the prompt once
        assert b"map save DIR" in answer and b"this list" in answer and answer.count(b"bt-nao> ") == 1
        os.write(leader, b"\x1b[A\r")  # up arrow: the last line again, from readline's history
        assert b"map save DIR" in term.expect(b"this list")
        term.expect(b"bt-nao> ")
        # a line from the team arrives while the prompt waits: printed at once
        link = Link(LcmBus(lcm_url), "tester")
        msg = chat_t()
        msg.recipient, msg.text = "all", "hello from the team"
        deadline = time.monotonic() + 15
        while b"tester: hello from the team" not in term.shown[term.pos:] and time.monotonic() < deadline:
            link.send(channels.CHAT, msg)  # again until heard: UDP may drop a packet
            term.read_for(0.5)
        link.close()
        term.expect(b"tester: hello from the team", timeout=1)
        os.write(leader, b"quit\r")
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
        os.close(leader)
    assert "help" in (tmp_path / ".bt_nao_history").read_text().splitlines()  # kept for the next session
