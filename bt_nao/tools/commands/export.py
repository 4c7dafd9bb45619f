"""``bt-nao export``: a recorded run in another format (today MCAP, for Foxglove and Lichtblick)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("export", help="write a recorded run as MCAP (Foxglove, Lichtblick)", description=__doc__)
    p.add_argument("file", help="an LCM event log (run.lcmlog, or one from bt-nao record)")
    p.add_argument("--mcap", required=True, metavar="OUT.mcap", help="the MCAP file to write (replaced if it exists)")
    p.add_argument("--map-period", type=float, default=2.0, metavar="S",
                   help="log seconds between whole-map messages on /map (default %(default)s)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bt_nao.tools.mcap_export import export_mcap

    summary = export_mcap(Path(args.file), Path(args.mcap), map_period=args.map_period)
    counts = ", ".join(f"{k} {v}" for k, v in summary.published.items())
    print(f"{args.mcap}: {summary.events} events over {summary.duration_s:.1f} s -> {counts}", file=sys.stderr)
    return 0
