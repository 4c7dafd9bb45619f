"""Messaging benchmark: codec cost, bytes on the wire per square metre explored, and latency.

Three tables, each against a baseline from the same run:

1. Encode/decode cost per message type (LCM + our strict decode) vs JSON of the same content.
2. Map traffic of a scripted three-robot exploration (NAO speed, the source's behaviour cycle:
   walk a segment, survey 4 x 90 degrees) over the deterministic loopback network, with sync:
   bytes per square metre explored and bytes per second per robot, ours vs the source's text
   messages (only their text, no FIPA-ACL/XMPP envelope: the source's real cost is higher).
   Goal: average map traffic < 2 KB/s per robot.
3. Latency of a map update from this process to a second process over UDP multicast (ttl=0),
   at 10 Hz and 100 Hz: p50/p99 and loss; baseline: raw ``lcm`` publish without the Link.
   Goal: p99 < 20 ms.

Usage: .venv/bin/python bench/bus_bench.py [--seconds S] [--markdown]
       .venv/bin/python bench/bus_bench.py --log runs/X/run.lcmlog   (traffic of a recorded run)
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from bt_nao.comms import channels  # noqa: E402
from bt_nao.comms.buses import LcmBus, LoopbackNetwork  # noqa: E402
from bt_nao.comms.codec import update_to_msg  # noqa: E402
from bt_nao.comms.link import Link  # noqa: E402
from bt_nao.comms.sync import MapSync, encode_tile, pack_tiles, publish_update, subscribe_updates  # noqa: E402
from bt_nao.comms.types import decode_strict  # noqa: E402
from bt_nao.geometry import Pose2D  # noqa: E402
from bt_nao.map.cells import Cell  # noqa: E402
from bt_nao.map.grid import TiledMap  # noqa: E402
from bt_nao.map.updates import MapUpdate, UpdateKind  # noqa: E402
from bt_nao.msgs import bt_nao_msgs as m  # noqa: E402

UDP_HEADER = 28  # IPv4 + UDP
TCP_HEADER = 52  # IPv4 + TCP with timestamps
# A representative FIPA-ACL message over XMPP as the source sent one (SPADE-style stanza); only
# the text in {} changes per message. Its size is an estimate of the source's real wire cost.
XMPP_STANZA = (
    '<message to="nao2@team.local/agent" from="nao1@team.local/agent" type="chat" id="a1b2c3d4">'
    '<body>{}</body><thread>0f9e8d7c</thread><x xmlns="jabber:x:fipa"><performative>inform</performative>'
    '<ontology>COORDINATION</ontology><language>fipa-sl</language></x></message>'
)
LCM_HEADER = 8  # udpm short-message header (magic + sequence number)


def _table(title: str, head: list[str], rows: list[list[object]], markdown: bool) -> None:
    print(f"\n{'### ' if markdown else ''}{title}\n")
    if markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
        for row in rows:
            print("| " + " | ".join(str(c) for c in row) + " |")
        return
    widths = [max(len(str(x)) for x in [h, *(r[i] for r in rows)]) for i, h in enumerate(head)]
    print("  ".join(h.ljust(w) for h, w in zip(head, widths, strict=True)))
    for row in rows:
        print("  ".join(str(c).ljust(w) for c, w in zip(row, widths, strict=True)))


# ----- 1. codec -------------------------------------------------------------------------------


def _samples() -> dict[str, object]:
    upd = update_to_msg(MapUpdate(UpdateKind.OBSTACLE, Pose2D(1.2, 3.4, 0.5), Pose2D(0.2, 3.4, 0.5), 0.4, 0.6))
    upd.sender, upd.seq, upd.utime = "nao1", 42, 1_700_000_000_000_000
    nego = m.negotiation_t()
    nego.sender, nego.step, nego.number = "nao1", m.negotiation_t.STEP2, 123456
    pose = m.robot_pose_t()
    pose.sender, pose.state, pose.map_valid = "nao1", "MoveDiscover", True
    tree = m.tree_status_t()
    tree.sender, tree.tick_count = "nao1", 1000
    for i in range(40):
        node = m.tree_node_t()
        node.id, node.parent_id, node.name, node.type, node.status = i, i - 1, f"Node{i}", "Sequence", "RUNNING"
        tree.nodes.append(node)
    tree.num_nodes = len(tree.nodes)
    grid = TiledMap()
    from bt_nao.map.writers import apply

    rng = random.Random(0)
    for _ in range(200):
        p = Pose2D(rng.uniform(0, 1.1), rng.uniform(0, 1.1), rng.uniform(-3, 3))
        apply(grid, MapUpdate(UpdateKind.FREE_SEGMENT, p.ahead(0.3), p))
    tiles = pack_tiles(grid.tile_cells, [encode_tile(k, grid.tile(k)) for k in grid.tile_keys()])[0]
    tiles.sender = "nao1"
    digest = m.map_digest_t()
    digest.sender, digest.tile_cells, digest.num_tiles = "nao1", 120, 70
    digest.tx, digest.ty, digest.digest = list(range(70)), list(range(70)), list(range(70))
    return {"map_update_t": upd, "negotiation_t": nego, "robot_pose_t": pose, "tree_status_t (40 nodes)": tree,
            "map_digest_t (70 tiles)": digest, "map_tiles_t (1 tile)": tiles}


def _as_json(msg) -> object:
    if isinstance(msg, bytes):
        return msg.hex()
    if isinstance(msg, list):
        return [_as_json(x) for x in msg]
    if hasattr(msg, "__slots__"):
        return {k: _as_json(getattr(msg, k)) for k in msg.__slots__}
    return msg


def _per_call(fn, budget: float = 0.2) -> float:
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < budget:
        fn()
        n += 1
    return (time.perf_counter() - start) / n * 1e6


def bench_codec(markdown: bool) -> None:
    rows = []
    for name, msg in _samples().items():
        data = msg.encode()
        text = json.dumps(_as_json(msg))
        enc = _per_call(msg.encode)
        msg_type = type(msg)
        dec = _per_call(lambda d=data, t=msg_type: decode_strict(t, d))
        jenc = _per_call(lambda mm=msg: json.dumps(_as_json(mm)))
        jdec = _per_call(lambda t=text: json.loads(t))
        rows.append([name, len(data), len(text), f"{enc:.1f}", f"{dec:.1f}", f"{jenc:.1f}", f"{jdec:.1f}",
                     f"{len(data) / len(text):.2f}", f"{(enc + dec) / (jenc + jdec):.2f}"])
    _table("Codec cost per message (µs), LCM vs JSON of the same fields",
           ["type", "LCM B", "JSON B", "encode", "strict decode", "JSON enc", "JSON dec", "size ratio", "time ratio"],
           rows, markdown)


# ----- 2. bytes per square metre explored -----------------------------------------------------

SPEED = 0.1  # m/s, a NAO walking
TURN_S = 4.0  # s per 90-degree turn
SEGMENT = 1.0  # m per move-discover


def _robot_script(lane_y: float, rng: random.Random) -> list[tuple[float, MapUpdate]]:
    """(time, update) of one robot sweeping a 10 m x 3 m strip in 1 m segments, surveying after
    each, as the source's lifecycle does; ~30% of segments end at an obstacle."""
    out: list[tuple[float, MapUpdate]] = []
    t = 0.0
    for row in range(10):
        y = lane_y + 0.3 * row
        heading = 0.0 if row % 2 == 0 else math.pi
        for k in range(10):
            x0 = k * SEGMENT if heading == 0 else 10 - k * SEGMENT
            start = Pose2D(x0, y, heading)
            end = start.ahead(SEGMENT)
            t += SEGMENT / SPEED
            if rng.random() < 0.3:
                d = rng.uniform(0.2, 0.8)
                out.append((t, MapUpdate(UpdateKind.OBSTACLE, end, start, d_left=d, d_right=d + 0.05)))
            else:
                out.append((t, MapUpdate(UpdateKind.FREE_SEGMENT, end, start)))
            for q in range(4):  # survey: four looks, one message each
                t += TURN_S
                look = Pose2D(end.x, end.y, heading + q * math.pi / 2)
                kind = UpdateKind.SUSPECTED_OBSTACLE if rng.random() < 0.2 else UpdateKind.SUSPECTED_FREE
                out.append((t, MapUpdate(kind, look)))
    return out


def _explore(loss: float, seed: int = 0) -> dict[str, float]:
    t = [0.0]
    net = LoopbackNetwork(seed=seed, loss=loss, delay=0.005, clock=lambda: t[0])
    rng = random.Random(seed)
    names = ["nao1", "nao2", "nao3", "control"]
    links = [Link(net.endpoint(n), n, clock=lambda: t[0]) for n in names]
    maps = [TiledMap() for _ in names]
    syncs = [MapSync(link, grid) for link, grid in zip(links, maps, strict=True)]
    for link, grid in zip(links, maps, strict=True):
        subscribe_updates(link, grid)
    scripts = [_robot_script(3.0 * i, rng) for i in range(3)]
    source_bytes = source_xmpp = 0
    end = max(s[-1][0] for s in scripts) + 5.0
    cursor = [0, 0, 0]
    step = 0.05
    while t[0] < end:
        for i, script in enumerate(scripts):
            while cursor[i] < len(script) and script[cursor[i]][0] <= t[0]:
                update = script[cursor[i]][1]
                publish_update(links[i], maps[i], update)
                source_bytes += len(update.text())
                # XMPP: one stanza per recipient (3 peers), each through the server (2 TCP hops)
                source_xmpp += 3 * 2 * (len(XMPP_STANZA.format(update.text())) + TCP_HEADER)
                cursor[i] += 1
        for sync, link in zip(syncs, links, strict=True):
            sync.poll(t[0])
            link.handle()
        t[0] += step
    explored_m2 = (maps[3].counts()[Cell.O] + maps[3].counts()[Cell.XO]) / 1e4
    robots = links[:3]
    ours_payload = sum(link.totals()["sent_bytes"] for link in robots)
    packets = sum(link.totals()["sent"] for link in robots)
    wire = ours_payload + packets * (UDP_HEADER + LCM_HEADER + len(channels.SYNC_DIGEST) + 1)
    source_packets = sum(len(s) for s in scripts)
    return {
        "seconds": end,
        "explored_m2": explored_m2,
        "ours_Bpm2": ours_payload / explored_m2,
        "ours_wire_Bpm2": wire / explored_m2,
        "ours_Bps_robot": ours_payload / 3 / end,
        "ours_wire_Bps_robot": wire / 3 / end,
        "source_Bpm2": source_bytes / explored_m2,
        "source_wire_Bpm2": (source_bytes + source_packets * UDP_HEADER) / explored_m2,
        "source_xmpp_Bpm2": source_xmpp / explored_m2,
        "converged": float(all(g == maps[3] for g in maps[:3])),
        "map_update_share": sum(link.stats[channels.MAP].sent_bytes for link in robots) / ours_payload,
    }


def bench_traffic(markdown: bool) -> dict[str, float]:
    rows = []
    result = {}
    for loss in (0.0, 0.1, 0.3):
        r = _explore(loss)
        result = result or r
        rows.append([f"{loss:.0%}", f"{r['explored_m2']:.1f}", f"{r['source_Bpm2']:.0f}", f"{r['ours_Bpm2']:.0f}",
                     f"{r['ours_Bpm2'] / r['source_Bpm2']:.2f}", f"{r['ours_wire_Bpm2'] / r['source_wire_Bpm2']:.2f}",
                     f"{r['source_xmpp_Bpm2']:.0f}", f"{r['ours_wire_Bpm2'] / r['source_xmpp_Bpm2']:.2f}",
                     f"{r['ours_Bps_robot']:.0f}", f"{r['ours_wire_Bps_robot']:.0f}", f"{r['map_update_share']:.0%}",
                     "yes" if r["converged"] else "NO"])
    _table("Map traffic of a scripted 3-robot exploration (10 m x 9 m, NAO speed, sync period 1 s)",
           ["loss", "explored m²", "source text B/m²", "ours B/m²", "ratio", "ratio on the wire (UDP)",
            "source XMPP B/m² (est.)", "ours wire / XMPP",
            "ours B/s/robot", "on the wire B/s/robot", "map_update share", "converged"], rows, markdown)
    return result


# ----- 3. latency over UDP multicast ----------------------------------------------------------

RECEIVER = r"""
import json, sys, time
from bt_nao.comms.buses import LcmBus
from bt_nao.comms.link import Link
from bt_nao.msgs.bt_nao_msgs import map_update_t
url, raw = sys.argv[1], sys.argv[2] == "raw"
bus = LcmBus(url)
lat, seqs = [], []
def on_link(channel, msg):
    lat.append(time.time() * 1e6 - msg.utime); seqs.append(msg.seq)
def on_raw(channel, data):
    msg = map_update_t.decode(data); lat.append(time.time() * 1e6 - msg.utime); seqs.append(msg.seq)
if raw:
    bus.subscribe("BTNAO_MAP", on_raw)
else:
    Link(bus, "rx").subscribe("BTNAO_MAP", map_update_t, on_link)
print("ready", flush=True)
last = time.monotonic()
while time.monotonic() - last < 1.0:
    if bus.handle(0.05):
        last = time.monotonic()
print(json.dumps({"lat": lat, "seqs": seqs}), flush=True)
"""


def _latency(rate: float, seconds: float, raw: bool) -> dict[str, float]:
    import random as _r

    url = f"udpm://239.255.76.67:{_r.SystemRandom().randint(20000, 40000)}?ttl=0"
    proc = subprocess.Popen([sys.executable, "-c", RECEIVER, url, "raw" if raw else "link"],
                            stdout=subprocess.PIPE, text=True, cwd=REPO)
    assert proc.stdout.readline().strip() == "ready"
    bus = LcmBus(url)
    link = Link(bus, "tx")
    count = int(rate * seconds)
    start = time.perf_counter()
    update = MapUpdate(UpdateKind.FREE_SEGMENT, Pose2D(1, 0, 0), Pose2D(0, 0, 0))
    for i in range(count):
        msg = update_to_msg(update)
        if raw:
            msg.sender, msg.seq, msg.utime = "tx", i + 1, int(time.time() * 1e6)
            bus.publish(channels.MAP, msg.encode())
        else:
            link.send(channels.MAP, msg)
        wait = start + (i + 1) / rate - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
    out, _ = proc.communicate(timeout=30)
    data = json.loads(out.strip().splitlines()[-1])
    lat = sorted(x / 1000 for x in data["lat"])
    if not lat:
        return {"p50": math.nan, "p99": math.nan, "loss": 1.0, "n": count}
    return {"p50": statistics.median(lat), "p99": lat[min(len(lat) - 1, int(0.99 * len(lat)))],
            "loss": 1 - len(set(data["seqs"])) / count, "n": count}


def bench_latency(seconds: float, markdown: bool) -> dict[float, dict[str, float]]:
    rows, result = [], {}
    for rate in (10.0, 100.0):
        base = _latency(rate, seconds, raw=True)
        ours = _latency(rate, seconds, raw=False)
        result[rate] = ours
        rows.append([f"{rate:.0f} Hz", ours["n"], f"{base['p50']:.3f}", f"{base['p99']:.3f}", f"{ours['p50']:.3f}",
                     f"{ours['p99']:.3f}", f"{ours['p99'] / base['p99']:.2f}", f"{base['loss']:.1%}", f"{ours['loss']:.1%}"])
    _table(f"Latency of a map update to a second process over udpm (ms, {seconds:.0f} s per row)",
           ["rate", "messages", "raw lcm p50", "raw lcm p99", "Link p50", "Link p99", "p99 ratio",
            "raw loss", "Link loss"], rows, markdown)
    return result


MAP_CHANNELS = (channels.MAP, channels.SYNC_DIGEST, channels.SYNC_TILES)


def bench_log(path: Path, markdown: bool) -> None:
    """Per-channel traffic of a recorded run (e.g. a bt-nao sim run.lcmlog), and its map traffic
    per robot and per square metre explored (the map rebuilt from the log, O + XO cells)."""
    from collections import Counter

    from bt_nao.comms.logfile import read_log
    from bt_nao.comms.types import type_of
    from bt_nao.tools.replay import rebuild_map

    events = list(read_log(path))
    if not events:
        print(f"{path}: empty log")
        return
    span = max((events[-1].timestamp - events[0].timestamp) / 1e6, 1e-9)
    count, size, senders = Counter(), Counter(), set()
    for e in events:
        count[e.channel] += 1
        size[e.channel] += len(e.data)
        msg_type = type_of(e.data)
        if e.channel == channels.MAP and msg_type is not None:
            senders.add(decode_strict(msg_type, e.data).sender)
    rows = [[c, count[c], size[c], f"{count[c] / span:.2f}", f"{size[c] / span:.0f}"] for c, _ in size.most_common()]
    _table(f"Traffic of {path.name} ({span:.0f} s of log time)", ["channel", "messages", "bytes", "msg/s", "B/s"],
           rows, markdown)
    grid, _ = rebuild_map(events)
    counts = grid.counts()
    explored = (counts[Cell.O] + counts[Cell.XO]) / 1e4
    map_bytes = sum(size[c] for c in MAP_CHANNELS)
    robots = max(len(senders), 1)
    print(f"\nmap traffic: {map_bytes} B = {map_bytes / span / robots:.0f} B/s per robot ({robots} robots; "
          f"digests of the control agent included), {map_bytes / max(explored, 1e-9):.0f} B per m² explored "
          f"({explored:.1f} m²); all channels: {sum(size.values()) / span / robots:.0f} B/s per robot")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=5.0, help="seconds per latency row (default 5)")
    parser.add_argument("--markdown", action="store_true")
    parser.add_argument("--log", type=Path, help="only analyse the traffic of this recorded run (e.g. run.lcmlog)")
    args = parser.parse_args()
    if args.log:
        bench_log(args.log, args.markdown)
        return 0
    bench_codec(args.markdown)
    traffic = bench_traffic(args.markdown)
    latency = bench_latency(args.seconds, args.markdown)
    print("\nGoals:")
    ok1 = traffic["ours_wire_Bps_robot"] < 2048
    print(f"  map traffic per robot {traffic['ours_wire_Bps_robot']:.0f} B/s on the wire (goal < 2048): {'met' if ok1 else 'MISSED'}")
    worst = max(r["p99"] for r in latency.values())
    print(f"  p99 latency {worst:.2f} ms (goal < 20 ms): {'met' if worst < 20 else 'MISSED'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
