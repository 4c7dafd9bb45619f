"""The progress bar of ``bt-nao sim``: redrawn in place on a terminal, a line per update elsewhere."""

from __future__ import annotations

import io
import os
import pty
import subprocess
import sys

from bt_nao.tools.progress import Progress

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]
SHORT_RUN = ["sim", "--bus", "loopback", "--no-noise", "--max-sim-time", "60"]


class FakeTerminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_on_a_terminal_the_bar_is_one_line_redrawn_in_place() -> None:
    term = FakeTerminal()
    bar = Progress(True, term, min_interval=0.0)
    bar.show(10.0, 0.25, "nao1:Survey nao2:MoveDiscover")
    bar.show(20.0, 0.5, "nao1:Finish")
    bar.close()
    text = term.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    frames = text.rstrip("\n").split("\r")[1:]
    assert len(frames) == 2
    assert "coverage  50.0%" in frames[1] and "sim    20.0 s" in frames[1]
    assert len(frames[1]) >= len(frames[0])  # the shorter state list is padded over the longer one


def test_off_a_terminal_every_update_is_its_own_line() -> None:
    log = io.StringIO()
    bar = Progress(True, log, min_interval=0.0)
    for k in range(3):
        bar.show(10.0 * k, 0.1 * k, f"nao1:step{k}")
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and len(lines) == 3
    assert lines[2].startswith("[######") and lines[2].endswith("nao1:step2")


def test_quiet_shows_nothing() -> None:
    log = FakeTerminal()
    bar = Progress(False, log, min_interval=0.0)
    bar.show(1.0, 0.1, "x")
    bar.close()
    assert log.getvalue() == ""


def test_bt_nao_sim_piped_prints_lines_and_on_a_pty_redraws(tmp_path) -> None:
    piped = subprocess.run([*BT_NAO, *SHORT_RUN, "--out", str(tmp_path / "a")], capture_output=True, text=True,
                           timeout=300)
    assert piped.returncode == 0, piped.stderr
    bars = [line for line in piped.stderr.splitlines() if "coverage" in line]
    assert len(bars) >= 2 and "\r" not in piped.stderr
    # a real pseudo-terminal as standard error
    leader, follower = pty.openpty()
    proc = subprocess.Popen([*BT_NAO, *SHORT_RUN, "--out", str(tmp_path / "b")], stdout=subprocess.DEVNULL,
                            stderr=follower)
    os.close(follower)
    chunks = []
    while True:
        try:
            data = os.read(leader, 4096)
        except OSError:  # the terminal closed with the process
            break
        if not data:
            break
        chunks.append(data)
    os.close(leader)
    assert proc.wait(timeout=300) == 0
    text = b"".join(chunks).decode(errors="replace")
    assert text.count("\r[") >= 2  # redrawn in place...
    assert text.count("\n") <= 2  # ...on one line, ended once (the tty may turn \n into \r\n)
