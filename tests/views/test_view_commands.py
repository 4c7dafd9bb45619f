"""The view flags on the command line: bad addresses are one-line errors (exit 2); ``bt-nao sim
--web`` keeps the page up after the run until Ctrl-C; ``bt-nao replay --web`` serves the log."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
import urllib.request

import pytest

from bt_nao.errors import InputError
from bt_nao.tools.address import parse_address

CLI = [sys.executable, "-m", "bt_nao.tools.cli"]


def _run(*args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.parametrize("flag", ["--web", "--foxglove"])
@pytest.mark.parametrize("value", ["nonsense", "127.0.0.1:http", "127.0.0.1:70000", "bad host:80"])
def test_bad_view_address_is_a_one_line_error(flag, value, tmp_path):
    done = _run("sim", "--bus", "loopback", "--max-sim-time", "1", "--out", str(tmp_path), flag, value)
    assert done.returncode == 2, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"bt-nao sim: {flag} ") and value in lines[0]
    assert not (tmp_path / "stats.json").exists()  # refused before anything ran


def test_replay_refuses_a_bad_web_address(recorded_run):
    done = _run("replay", str(recorded_run), "--web", "127.0.0.1:-1")
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "--web '127.0.0.1:-1'" in done.stderr


def test_parse_address_defaults_to_loopback():
    assert parse_address("--web", ":8080") == ("127.0.0.1", 8080)
    assert parse_address("--web", "localhost:0") == ("localhost", 0)
    with pytest.raises(InputError, match="--web 'x': expected HOST:PORT"):
        parse_address("--web", "x")


def _wait_for(url: str, deadline: float) -> dict:
    while True:
        try:
            return json.loads(urllib.request.urlopen(url, timeout=1).read())
        except OSError:
            assert time.monotonic() < deadline, f"{url} never answered"
            time.sleep(0.2)


def _leave_sigint(how: str):
    """A parent's SIGINT as it may be left for a child: ignored or blocked (both survive exec)."""
    def prepare() -> None:
        if how == "ignored":
            signal.signal(signal.SIGINT, signal.SIG_IGN)
        elif how == "blocked":
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    return prepare


@pytest.mark.parametrize("parent_left_sigint", ["as is", "ignored", "blocked"])
def test_sim_web_stays_up_after_the_run_until_interrupted(tmp_path, free_port, parent_left_sigint):
    out = tmp_path / "run"
    proc = subprocess.Popen([*CLI, "sim", "--bus", "loopback", "--no-noise", "--max-sim-time", "20", "--quiet",
                             "--out", str(out), "--web", f"127.0.0.1:{free_port}"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=_leave_sigint(parent_left_sigint))
    try:
        deadline = time.monotonic() + 120
        while not (out / "stats.json").exists():
            assert proc.poll() is None and time.monotonic() < deadline, proc.stderr.read() if proc.poll() else "slow"
            time.sleep(0.2)
        state = _wait_for(f"http://127.0.0.1:{free_port}/state", deadline)
        stats = json.loads((out / "stats.json").read_text())
        assert state["ended"] is True and state["tiles"]
        assert state["curve"][-1] == stats["coverage_curve"][-1]  # the run's own coverage curve
        time.sleep(0.5)
        assert proc.poll() is None  # still serving after the run
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.communicate(timeout=10)


def test_control_serves_the_dashboard_beside_its_chat(free_port):
    """``bt-nao control --web``: the terminal's commands and their answers show on the page."""
    import random

    lcm_url = f"udpm://239.255.76.67:{random.SystemRandom().randint(20000, 40000)}?ttl=0"
    proc = subprocess.Popen([*CLI, "control", "--lcm-url", lcm_url, "--name", "ctl", "--listen", "0.2",
                             "--web", f"127.0.0.1:{free_port}"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60
        _wait_for(f"http://127.0.0.1:{free_port}/stats", deadline)
        proc.stdin.write("robots\n")
        proc.stdin.flush()
        while True:
            state = _wait_for(f"http://127.0.0.1:{free_port}/state", deadline)
            if any(line["from"] == "ctl" for line in state["chat"]):
                break
            assert time.monotonic() < deadline, state["chat"]
            time.sleep(0.2)
        assert {"from": "user", "to": "ctl", "text": "robots"} in state["chat"]
        assert any(line == {"from": "ctl", "to": "user", "text": "no robot heard yet"} for line in state["chat"])
        proc.stdin.close()
        assert proc.wait(timeout=30) == 0
    finally:
        if proc.poll() is None:
            os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        for pipe in (proc.stdin, proc.stdout, proc.stderr):
            pipe.close()
