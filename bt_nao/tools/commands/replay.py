"""``bt-nao replay``: rebuild the final global map from an LCM log (no network needed) and/or
play the log back onto the bus."""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from pathlib import Path

from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL, LcmBus
from bt_nao.comms.logfile import read_log
from bt_nao.comms.signing import load_key
from bt_nao.errors import InputError
from bt_nao.map.io import save_outputs
from bt_nao.tools.live_views import check_view_flags, open_views
from bt_nao.tools.log_feed import LogFeed
from bt_nao.tools.replay import play, rebuild_map


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("replay", help="rebuild the map from a log, or play it onto the bus", description=__doc__)
    p.add_argument("file", help="an LCM event log (run.lcmlog, or one from bt-nao record / lcm-logger)")
    p.add_argument("--map-out", metavar="DIR", help="write DIR/map.png, map.yaml and map.pgm")
    p.add_argument("--publish", action="store_true", help="play the log onto the bus")
    p.add_argument("--speed", type=float, default=1.0, help="playback speed factor, 0 = as fast as possible (default 1)")
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, help="LCM URL for --publish (default %(default)s)")
    p.add_argument("--key-file", help="team key: count only validly signed messages")
    p.add_argument("--web", metavar="HOST:PORT", help="show the log on the dashboard, with pause and seek (docs/dashboard.md)")
    p.add_argument("--foxglove", metavar="HOST:PORT", help="serve the log to Foxglove or Lichtblick (docs/dashboard.md)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not (args.speed >= 0) or math.isnan(args.speed):
        raise InputError(f"--speed {args.speed}: must be >= 0")
    path = Path(args.file)
    if not path.is_file():
        raise InputError(f"{path}: no such log file")
    check_view_flags(args.web, args.foxglove)
    key = load_key(args.key_file, env={}) if args.key_file else None
    events = list(read_log(path))
    grid, summary = rebuild_map(events, key)
    print(
        f"{path}: {summary.events} events, {summary.updates} map updates, {summary.tiles} tiles, "
        f"{summary.skipped} skipped, senders {sorted(summary.senders)}",
        file=sys.stderr,
    )
    if args.map_out:
        out = Path(args.map_out)
        save_outputs(grid, out)
        print(f"wrote {out / 'map.png'}, {out / 'map.yaml'}, {out / 'map.pgm'}", file=sys.stderr)
    if args.publish:
        bus = LcmBus(args.lcm_url)
        try:
            count = play(events, bus, args.speed)
        finally:
            bus.close()
        print(f"published {count} events", file=sys.stderr)
    if args.web or args.foxglove:
        watch(events, args.web, args.foxglove, args.speed)
    return 0


def watch(events: list, web: str | None, foxglove: str | None, speed: float, step: float = 0.02,
          stop: threading.Event | None = None) -> None:
    """Play the log into the views at ``speed`` (0: as fast as possible) until Ctrl-C (or
    ``stop`` is set); the dashboard's pause and seek steer it, and the views stay up at the end
    of the log."""
    feed = LogFeed(events)
    views = open_views(feed.agent, web, foxglove, playback=feed)
    feed.on_rebuild = views.rebind
    try:
        last = time.monotonic()
        while stop is None or not stop.is_set():
            now = time.monotonic()
            feed.advance(feed.duration if speed == 0 else (now - last) * speed)
            last = now
            views.update()
            time.sleep(step)
    except KeyboardInterrupt:
        pass
    finally:
        views.close()
