"""``bt-nao tree``: the behaviour trees' node models, a tree file check and a live view.

- ``bt-nao tree models [--out FILE]``: the Groot2 TreeNodesModel XML of every node type.
- ``bt-nao tree check FILE``: validate a tree file (exit 2 with the file, tree, node and port
  named on the first mistake).
- ``bt-nao tree watch [--lcm-url URL] [--robot NAME] [--once] [--duration S]``: the live tree
  status from the bus as an ASCII tree.
"""

from __future__ import annotations

import argparse
import re
import sys
import time
from pathlib import Path

from bt_nao.errors import InputError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser("tree", help="behaviour-tree models, checks and live view", description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="tree_command", metavar="ACTION")
    models = sub.add_parser("models", help="write the Groot2 TreeNodesModel XML of our node types")
    models.add_argument("--out", metavar="FILE", help="write here instead of standard output")
    models.set_defaults(func=run_models)
    check = sub.add_parser("check", help="validate a tree file")
    check.add_argument("file", metavar="FILE")
    check.set_defaults(func=run_check)
    watch = sub.add_parser("watch", help="print the live tree status from the bus")
    from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL

    watch.add_argument("--lcm-url", default=DEFAULT_LCM_URL, help="LCM URL (default %(default)s)")
    watch.add_argument("--robot", default=None, help="only this robot (default: every robot)")
    watch.add_argument("--once", action="store_true", help="print the first status heard per robot, then exit")
    watch.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    watch.set_defaults(func=run_watch)
    p.set_defaults(func=lambda args: (p.print_help(), 2)[1])


def run_models(args: argparse.Namespace) -> int:
    from bt_nao.tools.tree_views import models_xml

    text = models_xml()
    if args.out:
        try:
            Path(args.out).write_text(text, encoding="utf-8")
        except OSError as exc:
            raise InputError(f"--out {args.out}: cannot write: {exc.strerror or exc}") from None
    else:
        sys.stdout.write(text)
    return 0


def run_check(args: argparse.Namespace) -> int:
    from bt_nao.behaviours.loader import check_file

    ids = check_file(args.file)
    print(f"{args.file}: OK, main tree '{ids[0]}', {len(ids)} trees: {', '.join(ids)}")
    return 0


def run_watch(args: argparse.Namespace) -> int:
    from bt_nao.comms import channels
    from bt_nao.comms.lcm_bus import LcmBus
    from bt_nao.comms.link import Link
    from bt_nao.msgs.bt_nao_msgs import tree_status_t
    from bt_nao.tools.tree_views import render_status

    if args.duration is not None and args.duration < 0:
        raise InputError(f"--duration {args.duration}: must be >= 0")
    pattern = channels.tree_channel(args.robot) if args.robot else channels.TREE_ALL
    link = Link(LcmBus(args.lcm_url), "tree-watch")
    seen: set[str] = set()
    latest: dict[str, str] = {}

    def on_status(channel: str, msg: tree_status_t) -> None:
        latest[msg.sender] = render_status(msg)

    link.subscribe(re.escape(pattern) if args.robot else pattern, tree_status_t, on_status)
    deadline = None if args.duration is None else time.monotonic() + args.duration
    try:
        while deadline is None or time.monotonic() < deadline:
            link.handle(0.1)
            for robot, text in sorted(latest.items()):
                print(text, flush=True)
                print()
                seen.add(robot)
            latest.clear()
            if args.once and seen:
                break
    except KeyboardInterrupt:
        pass
    finally:
        link.close()
    return 0 if seen or not args.once else 1
