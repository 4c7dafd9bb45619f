"""Event logs: ours are read by the official reader and vice versa; cut-off logs replay."""

from __future__ import annotations

import logging
import os
import signal
import subprocess
import time
from pathlib import Path

import lcm
import pytest

from bt_nao.comms import channels
from bt_nao.comms.buses import LcmBus, LoopbackNetwork
from bt_nao.comms.codec import update_to_msg
from bt_nao.comms.link import Link
from bt_nao.comms.logfile import LogWriter, RecordingBus, read_log
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from bt_nao.map.grid import TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.map.writers import apply
from bt_nao.tools.replay import rebuild_map

EVENTS = [("BTNAO_MAP", b"\x01\x02\x03", 1_000), ("BTNAO_CHAT", b"", 2_000), ("X" * 63, bytes(range(256)) * 3, 3_500)]


def _write(path: Path, events=EVENTS) -> None:
    with LogWriter(path) as w:
        for channel, data, utime in events:
            w.write(channel, data, utime)


def test_our_log_is_read_by_the_official_reader(tmp_path):
    path = tmp_path / "ours.lcmlog"
    _write(path)
    log = lcm.EventLog(str(path), "r")
    got = [(e.channel, bytes(e.data), e.timestamp, e.eventnum) for e in log]
    log.close()
    assert got == [(c, d, t, i) for i, (c, d, t) in enumerate(EVENTS)]


def test_official_log_is_read_by_ours(tmp_path):
    path = tmp_path / "theirs.lcmlog"
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for channel, data, utime in EVENTS:
        log.write_event(utime, channel, data)
    log.close()
    assert [(e.channel, e.data, e.timestamp) for e in read_log(path)] == EVENTS


def test_a_cut_off_log_reads_up_to_the_cut_with_a_warning(tmp_path, caplog):
    path = tmp_path / "full.lcmlog"
    _write(path)
    blob = path.read_bytes()
    sizes = [28 + len(c) + len(d) for c, d, _ in EVENTS]
    for cut in range(1, len(blob)):
        whole = sum(1 for k in range(len(sizes)) if sum(sizes[: k + 1]) <= cut)
        cut_path = tmp_path / "cut.lcmlog"
        cut_path.write_bytes(blob[:cut])
        caplog.clear()
        with caplog.at_level(logging.WARNING):
            got = [(e.channel, e.data, e.timestamp) for e in read_log(cut_path)]
        assert got == EVENTS[:whole]
        if cut not in (sizes[0], sizes[0] + sizes[1]):
            assert "truncated" in caplog.text


def test_garbage_between_events_is_skipped(tmp_path, caplog):
    path = tmp_path / "g.lcmlog"
    _write(path)
    blob = path.read_bytes()
    first = 28 + len(EVENTS[0][0]) + len(EVENTS[0][1])
    path.write_bytes(blob[:first] + b"garbage!" + blob[first:])
    with caplog.at_level(logging.WARNING):
        assert [e.channel for e in read_log(path)] == [c for c, _, _ in EVENTS]
    assert "bad event header" in caplog.text


def test_not_a_log_is_an_input_error(tmp_path):
    path = tmp_path / "x.lcmlog"
    path.write_bytes(b"P5 not a log")
    with pytest.raises(InputError, match="x.lcmlog: byte 0"):
        list(read_log(path))
    with pytest.raises(InputError, match="cannot read"):
        list(read_log(tmp_path / "missing.lcmlog"))


def test_the_writer_flushes_within_100_ms(tmp_path):
    path = tmp_path / "f.lcmlog"
    w = LogWriter(path)
    w.write("A", b"1", 1)
    time.sleep(0.11)
    w.write("B", b"2", 2)
    assert [e.channel for e in read_log(path)] == ["A", "B"]  # on disk while still open
    w.close()


def test_recording_bus_records_every_publication(tmp_path, clock):
    net = LoopbackNetwork(clock=clock)
    path = tmp_path / "run.lcmlog"
    writer = LogWriter(path)
    bus = RecordingBus(net.endpoint("a"), writer, clock)
    clock.advance(1.5)
    bus.publish("A", b"x")
    got = []
    bus.subscribe("A", lambda c, d: got.append(d))
    bus.handle()
    writer.close()
    assert got == [b"x"]
    assert [(e.channel, e.data, e.timestamp) for e in read_log(path)] == [("A", b"x", 1_500_000)]


def _native_logger() -> Path:
    """The native lcm-logger of the wheel (its Python command wrapper SIGKILLs it on a signal,
    which would lose the buffered tail, so we run the binary itself)."""
    path = Path(lcm.LCM_BIN_DIR) / "lcm-logger"
    assert path.is_file() and os.access(path, os.X_OK), path
    return path


def test_official_lcm_logger_log_replays_into_the_map(tmp_path, lcm_url):
    path = tmp_path / "logger.lcmlog"
    logger = subprocess.Popen([str(_native_logger()), "-q", "-f", f"--lcm-url={lcm_url}", str(path)])
    try:
        time.sleep(0.5)  # let it subscribe
        link = Link(LcmBus(lcm_url), "nao1")
        expected = TiledMap()
        for i in range(10):
            update = MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.2 * i + 0.3, 0.1 * i, 0.3), Pose2D(0.2 * i, 0.1 * i, 0.3))
            apply(expected, update)
            link.send(channels.MAP, update_to_msg(update))
            time.sleep(0.01)
        time.sleep(0.3)
    finally:
        logger.send_signal(signal.SIGINT)
        assert logger.wait(timeout=10) == 0
    events = list(read_log(path))
    assert [e.channel for e in events] == [channels.MAP] * 10
    grid, summary = rebuild_map(events)
    assert summary.updates == 10 and summary.senders == {"nao1"}
    assert grid == expected
