"""``bt-nao spy``: a live table of the LCM traffic, one row per channel (no Java needed)."""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import time

from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.tools.options import add_listen_options, check_listen_options
from bt_nao.tools.spy import SpyTable


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("spy", help="live table of the LCM traffic", description=__doc__)
    add_listen_options(p)
    p.add_argument("--once", action="store_true", help="listen --duration seconds, print one snapshot, exit")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.add_argument("--duration", type=float, default=None, help="seconds to listen (default: 1 with --once, else until Ctrl-C)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_listen_options(args)
    duration = args.duration if args.duration is not None else (1.0 if args.once else None)
    bus = LcmBus(args.lcm_url)
    start = time.monotonic()
    table = SpyTable(start=start)
    bus.subscribe(args.channel, lambda channel, data: table.on_packet(channel, data, time.monotonic()))
    deadline = None if duration is None else start + duration
    next_draw = start
    try:
        while deadline is None or time.monotonic() < deadline:
            left = 0.1 if deadline is None else max(0.0, min(0.1, deadline - time.monotonic()))
            bus.handle(left)
            if not args.once and time.monotonic() >= next_draw:
                _draw(table, args.json)
                next_draw = time.monotonic() + 0.5
    except KeyboardInterrupt:
        pass
    finally:
        bus.close()
    if args.once:
        _print(table, args.json)
    return 0


def _print(table: SpyTable, as_json: bool) -> None:
    now = time.monotonic()
    if as_json:
        print(json.dumps({"channels": table.snapshot(now)}, indent=1))
    else:
        print(table.render(now, shutil.get_terminal_size((120, 24)).columns))


def _draw(table: SpyTable, as_json: bool) -> None:
    if as_json:  # a stream: one JSON document per line
        print(json.dumps({"channels": table.snapshot(time.monotonic())}), flush=True)
        return
    if sys.stdout.isatty():
        sys.stdout.write("\x1b[H\x1b[2J")  # home + clear: redraw in place
    _print(table, False)
    sys.stdout.flush()
