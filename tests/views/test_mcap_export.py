"""``bt-nao export FILE.lcmlog --mcap OUT.mcap``, read back with the ``mcap`` package."""

from __future__ import annotations

import json
import subprocess
import sys

from mcap.reader import make_reader

from bt_nao.comms.logfile import read_log
from bt_nao.tools.replay import rebuild_map


def _export(log, out, *extra) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "bt_nao.tools.cli", "export", str(log), "--mcap", str(out), *extra],
                          capture_output=True, text=True, timeout=300)


def test_export_writes_the_bridge_channels(recorded_run, tmp_path, grid_reference):
    out = tmp_path / "run.mcap"
    done = _export(recorded_run, out)
    assert done.returncode == 0, done.stderr
    with out.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        topics = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        assert topics["/map"] == "foxglove.Grid"
        assert topics["/tf"] == "foxglove.FrameTransforms"
        assert topics["/chat"] == "foxglove.Log"
        assert topics["/robots/nao1/path"] == "foxglove.PosesInFrame"
        assert topics["/robots/nao2/tree"] == "bt_nao.TreeStatus"
        messages: dict[str, list] = {}
        for _schema, channel, message in reader.iter_messages():
            messages.setdefault(channel.topic, []).append(message)
    # the last map is the log's final map, cell for cell (rebuilt independently by the replay)
    final, _ = rebuild_map(read_log(recorded_run))
    assert grid_reference(final) in messages["/map"][-1].data
    assert len(messages["/map"]) >= 5  # it grew over the run
    # times are the log's: the first and last messages lie within the log's span
    stamps = [e.timestamp * 1000 for e in read_log(recorded_run)]
    assert min(m.log_time for ms in messages.values() for m in ms) >= stamps[0]
    assert max(m.log_time for ms in messages.values() for m in ms) <= stamps[-1]
    tree = json.loads(messages["/robots/nao1/tree"][-1].data)
    assert tree["robot"] == "nao1" and tree["nodes"] and tree["state"]
    assert any(b"hello from the recorded run" in m.data for m in messages["/chat"])


def test_export_of_a_missing_log_is_a_one_line_error(tmp_path):
    done = _export(tmp_path / "nope.lcmlog", tmp_path / "x.mcap")
    assert done.returncode == 2
    assert done.stderr.strip().count("\n") == 0 and "nope.lcmlog: no such log file" in done.stderr


def test_export_of_a_file_that_is_no_log_is_a_one_line_error(tmp_path):
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(b"this is not an lcm log at all" * 10)
    done = _export(bad, tmp_path / "x.mcap")
    assert done.returncode == 2, done.stderr
    assert done.stderr.strip().count("\n") == 0 and "bad.lcmlog" in done.stderr
