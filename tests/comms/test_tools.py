"""bt-nao spy, record and replay, run as the user runs them."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np

from bt_nao.comms import channels
from bt_nao.comms.codec import update_to_msg
from bt_nao.comms.logfile import LogWriter, read_log
from bt_nao.comms.sync import encode_tile, pack_tiles
from bt_nao.geometry import Pose2D
from bt_nao.map.grid import TiledMap
from bt_nao.map.io import load_map_yaml
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.map.writers import apply
from bt_nao.tools.cli import main

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


def test_spy_once_json_against_a_publisher_process(lcm_url, publisher):
    proc = publisher(lcm_url, 500, 50.0)  # 10 s of traffic at most: killed when the spy is done
    out = subprocess.run(
        [*BT_NAO, "spy", "--once", "--json", "--duration", "1", "--lcm-url", lcm_url],
        capture_output=True, text=True, timeout=30, check=True,
    ).stdout
    rows = {r["channel"]: r for r in json.loads(out)["channels"]}
    row = rows[channels.MAP]
    assert row["type"] == "map_update_t"
    assert 20 <= row["count"] <= 60 and row["undecodable"] == 0
    assert 20 <= row["rate_hz"] <= 60 and row["bandwidth_bps"] > 1000
    assert row["last"].startswith("pub: FREE from (")
    proc.kill()


def test_record_stops_cleanly_on_sigterm(lcm_url, publisher, tmp_path):
    path = tmp_path / "rec.lcmlog"
    rec = subprocess.Popen([*BT_NAO, "record", str(path), "--lcm-url", lcm_url], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 20
    while not path.exists() and time.monotonic() < deadline:  # the log is opened just before subscribing
        time.sleep(0.05)
    time.sleep(0.3)
    pub = publisher(lcm_url, 20, 100.0)
    pub.wait(timeout=20)
    time.sleep(0.2)
    on_disk = list(read_log(path))  # flushed while still recording
    rec.send_signal(signal.SIGTERM)
    _, err = rec.communicate(timeout=10)
    assert rec.returncode == 0, err
    assert "recorded 20 events" in err
    events = list(read_log(path))
    assert len(on_disk) == 20 and [e.data for e in events] == [e.data for e in on_disk]


def _log_with_updates_and_tiles(path, cut: int | None = None) -> TiledMap:
    """A log whose map comes half from updates and half from sync tiles; returns the map it holds."""
    expected = TiledMap()
    tiles_only = TiledMap()
    with LogWriter(path) as w:
        for i in range(8):
            update = MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.4 * i + 0.4, 0, 0), Pose2D(0.4 * i, 0, 0))
            apply(expected, update)
            msg = update_to_msg(update)
            msg.sender = "nao1"
            w.write(channels.MAP, msg.encode(), i * 100_000)
        obstacle = MapUpdate(UpdateKind.OBSTACLE, Pose2D(0, 3, 1.57), Pose2D(0, 2, 1.57), d_left=0.4, d_right=0.5)
        apply(tiles_only, obstacle)
        apply(expected, obstacle)
        tiles = [encode_tile(k, tiles_only.tile(k)) for k in tiles_only.tile_keys()]
        for msg in pack_tiles(tiles_only.tile_cells, tiles):
            msg.sender = "nao2"
            w.write(channels.SYNC_TILES, msg.encode(), 900_000)
        w.write(channels.CHAT, b"not even a message", 950_000)
    if cut is not None:
        blob = path.read_bytes()
        path.write_bytes(blob[:cut])
    return expected


def test_replay_rebuilds_the_map_without_a_network(tmp_path, capsys):
    log = tmp_path / "run.lcmlog"
    expected = _log_with_updates_and_tiles(log)
    assert main(["replay", str(log), "--map-out", str(tmp_path / "out")]) == 0
    for name in ("map.png", "map.yaml", "map.pgm"):
        assert (tmp_path / "out" / name).is_file()
    assert load_map_yaml(tmp_path / "out" / "map.yaml") == expected
    assert "8 map updates" in capsys.readouterr().err


def test_replay_of_a_cut_off_log_keeps_what_came_before_the_cut(tmp_path, caplog):
    log = tmp_path / "cut.lcmlog"
    _log_with_updates_and_tiles(log)
    first_event = 28 + len(channels.MAP) + len(update_to_msg(MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(), Pose2D())).encode()) + 4
    size = log.stat().st_size
    expected = TiledMap()
    for i in range(3):
        apply(expected, MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(0.4 * i + 0.4, 0, 0), Pose2D(0.4 * i, 0, 0)))
    _log_with_updates_and_tiles(log, cut=3 * first_event + 10)
    assert log.stat().st_size < size
    assert main(["replay", str(log), "--map-out", str(tmp_path / "out")]) == 0
    assert "truncated" in caplog.text
    assert load_map_yaml(tmp_path / "out" / "map.yaml") == expected


def test_replay_publishes_the_log_onto_the_bus(tmp_path, lcm_url):
    from bt_nao.comms.buses import LcmBus

    log = tmp_path / "run.lcmlog"
    _log_with_updates_and_tiles(log)
    bus = LcmBus(lcm_url)
    got: list[str] = []
    bus.subscribe(".*", lambda c, d: got.append(c))
    proc = subprocess.Popen([*BT_NAO, "replay", str(log), "--publish", "--speed", "10", "--lcm-url", lcm_url])
    deadline = time.monotonic() + 20
    while len(got) < 10 and time.monotonic() < deadline:
        bus.handle(0.05)
    assert proc.wait(timeout=20) == 0
    assert got[:8] == [channels.MAP] * 8 and got[-1] == channels.CHAT


def test_bad_input_exits_2(tmp_path, capsys):
    bad = tmp_path / "bad.lcmlog"
    bad.write_bytes(b"nope")
    assert main(["replay", str(bad)]) == 2
    assert main(["replay", str(tmp_path / "missing.lcmlog")]) == 2
    assert main(["spy", "--channel", "(", "--once"]) == 2
    assert main(["record", str(tmp_path / "no" / "dir.lcmlog"), "--duration", "0"]) == 2
    err = capsys.readouterr().err
    assert "bad.lcmlog: byte 0" in err and "missing.lcmlog" in err and "not a regex" in err


def test_tile_arrays_are_uint8_cells():
    grid = TiledMap()
    apply(grid, MapUpdate(UpdateKind.FREE_POSITION, Pose2D()))
    key = grid.tile_keys()[0]
    assert grid.tile(key).dtype == np.uint8  # what encode_tile and decode_tile assume


def test_spy_table_rows_rates_and_signed_envelopes():
    from bt_nao.comms import signing
    from bt_nao.tools.spy import SpyTable

    table = SpyTable(window=2.0, start=0.0)
    msg = update_to_msg(MapUpdate(UpdateKind.FREE_POSITION, Pose2D(1, 2, 0)))
    msg.sender = "nao1"
    data = msg.encode()
    for i in range(10):
        table.on_packet(channels.MAP, data, 0.1 * i)
    sealed = signing.seal(b"k" * 16, channels.CHAT, data, "nao1", 1)
    table.on_packet(channels.CHAT, sealed, 1.0)
    table.on_packet(channels.CLAIM, b"\x00" * 12, 1.0)
    rows = {r["channel"]: r for r in table.snapshot(1.0)}
    assert rows[channels.MAP]["type"] == "map_update_t" and rows[channels.MAP]["count"] == 10
    assert rows[channels.MAP]["rate_hz"] == 10.0 and rows[channels.MAP]["bandwidth_bps"] == 10 * len(data)
    assert rows[channels.MAP]["last"] == "nao1: FREE position (1.00,2.00,0)"
    assert rows[channels.CHAT]["type"] == "signed:map_update_t"
    assert rows[channels.CLAIM]["undecodable"] == 1 and rows[channels.CLAIM]["type"].startswith("unknown")
    text = table.render(1.0)
    assert text.splitlines()[0].startswith("channel") and "FREE position" in text
    # later, the old packets leave the rate window
    assert {r["channel"]: r for r in table.snapshot(5.0)}[channels.MAP]["rate_hz"] == 0.0
