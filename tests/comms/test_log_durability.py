"""Log durability: a recorder killed with SIGKILL mid-run leaves a log that replays up to the
last flushed event, and a log cut at any byte replays exactly the events before the cut."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

from hypothesis import given, settings
from hypothesis import strategies as st

from bt_nao.comms import channels
from bt_nao.comms.codec import msg_to_update, update_to_msg
from bt_nao.comms.logfile import LogWriter, read_log
from bt_nao.comms.types import decode_strict
from bt_nao.geometry import Pose2D
from bt_nao.map.grid import TiledMap
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.map.writers import apply
from bt_nao.msgs.bt_nao_msgs import map_update_t
from bt_nao.tools.replay import rebuild_map

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


def test_a_recorder_killed_mid_run_leaves_a_log_that_replays_to_the_last_flush(lcm_url, publisher, tmp_path):
    path = tmp_path / "killed.lcmlog"
    rec = subprocess.Popen([*BT_NAO, "record", str(path), "--lcm-url", lcm_url], stderr=subprocess.PIPE)
    deadline = time.monotonic() + 20
    while not path.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)
    pub = publisher(lcm_url, 400, 100.0)  # 4 s of map updates; the recorder dies in the middle
    seen: list = []
    deadline = time.monotonic() + 30
    while len(seen) < 50 and time.monotonic() < deadline:  # the file grows while it records
        time.sleep(0.02)
        seen = list(read_log(path))
    rec.send_signal(signal.SIGKILL)
    rec.wait(timeout=10)
    pub.wait(timeout=30)
    events = list(read_log(path))  # no exception: the file ends at a whole event or is cut inside one
    assert 50 <= len(seen) <= len(events) < 400  # everything flushed before the kill, nothing after
    assert [e.data for e in events[:len(seen)]] == [e.data for e in seen]
    xs = [decode_strict(map_update_t, e.data).pose.x for e in events]
    assert xs == [0.1 * i + 0.5 for i in range(len(xs))]  # a gapless prefix, each event whole
    replayed, summary = rebuild_map(events)
    expected = TiledMap()
    for e in events:
        apply(expected, msg_to_update(decode_strict(map_update_t, e.data)))
    assert replayed == expected and summary.updates == len(events)


def _log(path, n: int) -> list[tuple[str, bytes]]:
    """A log of ``n`` map updates, every other one on a pose channel; its (channel, data)."""
    datas = []
    with LogWriter(path) as writer:
        for i in range(n):
            msg = update_to_msg(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.2 * i + 0.2, 0, 0), Pose2D(0.2 * i, 0, 0)))
            msg.sender, msg.seq = "nao1", i + 1
            channel = channels.MAP if i % 2 else channels.pose_channel("nao1")
            writer.write(channel, msg.encode(), i * 1000)
            datas.append((channel, msg.encode()))
    return datas


def test_a_log_cut_at_any_byte_replays_up_to_the_cut(tmp_path):
    whole = tmp_path / "whole.lcmlog"
    datas = _log(whole, 6)
    blob = whole.read_bytes()
    ends = _event_ends(blob)
    cut_file = tmp_path / "cut.lcmlog"
    for cut in range(1, len(blob) + 1):  # every byte
        cut_file.write_bytes(blob[:cut])
        events = list(read_log(cut_file))
        whole_events = sum(1 for end in ends if end <= cut)
        assert [(e.channel, e.data) for e in events] == datas[:whole_events], cut


def _event_ends(blob: bytes) -> list[int]:
    import struct

    ends, pos = [], 0
    while pos < len(blob):
        _, _, _, chan_len, data_len = struct.unpack_from(">IqqII", blob, pos)
        pos += 28 + chan_len + data_len
        ends.append(pos)
    return ends


@settings(max_examples=30, deadline=None)
@given(n=st.integers(1, 40), cut_fraction=st.floats(0.0, 1.0))
def test_a_cut_log_replays_the_map_of_its_whole_events(tmp_path_factory, n, cut_fraction):
    path = tmp_path_factory.mktemp("cut") / "run.lcmlog"
    datas = _log(path, n)
    blob = path.read_bytes()
    cut = max(1, int(len(blob) * cut_fraction))
    path.write_bytes(blob[:cut])
    whole = sum(1 for end in _event_ends(blob) if end <= cut)
    replayed = rebuild_map(list(read_log(path)))[0]
    expected = TiledMap()
    for channel, data in datas[:whole]:
        if channel == channels.MAP:  # what a replay rebuilds the map from
            apply(expected, msg_to_update(decode_strict(map_update_t, data)))
    assert replayed == expected
