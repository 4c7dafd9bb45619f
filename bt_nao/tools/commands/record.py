"""``bt-nao record``: write the LCM traffic into an event log (playable by lcm-logplayer)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from bt_nao.comms.lcm_bus import LcmBus
from bt_nao.comms.logfile import LogWriter
from bt_nao.errors import InputError
from bt_nao.tools.options import add_listen_options, check_listen_options
from bt_nao.tools.record import Recorder


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("record", help="record the LCM traffic into an event log", description=__doc__)
    p.add_argument("file", help="the log to write (overwritten)")
    add_listen_options(p)
    p.add_argument("--duration", type=float, default=None, help="seconds to record (default: until SIGINT/SIGTERM)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    check_listen_options(args)
    path = Path(args.file)
    if not path.parent.is_dir():
        raise InputError(f"{path}: directory {path.parent} does not exist")
    bus = LcmBus(args.lcm_url)
    try:
        result = Recorder(bus, LogWriter(path), args.channel).run(args.duration)
    finally:
        bus.close()
    print(f"recorded {result.events} events ({result.bytes} bytes) in {result.seconds:.1f} s to {path}", file=sys.stderr)
    return 0
