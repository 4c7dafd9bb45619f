"""``bt-nao tree``: the behaviour trees' node models, a tree file check and a live view.

- ``bt-nao tree models [--out FILE]``: the Groot2 TreeNodesModel XML of every node type.
- ``bt-nao tree check FILE``: validate a tree file (exit 2 with the file, tree, node and port
  named on the first mistake).
- ``bt-nao tree show FILE [--format ascii|unicode|dot|svg|png] [--out FILE]``: draw a tree file
  (the main tree, SubTrees expanded); svg and png need graphviz's ``dot``.
- ``bt-nao tree watch [--lcm-url URL] [--robot NAME] [--once] [--duration S]``: the live tree
  status from the bus as an ASCII tree (full snapshots and deltas, docs/protocol.md); with
  ``--log FILE`` the tree history of a recorded run instead, step by step (``--step``: wait for
  Enter between steps on a terminal).
"""

from __future__ import annotations

import argparse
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
    show = sub.add_parser("show", help="draw a tree file as text or a graph")
    show.add_argument("file", metavar="FILE")
    show.add_argument("--format", default="ascii", choices=("ascii", "unicode", "dot", "svg", "png"))
    show.add_argument("--out", metavar="FILE", help="write here instead of standard output")
    show.set_defaults(func=run_show)
    watch = sub.add_parser("watch", help="print the live tree status from the bus, or a recorded run's")
    from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL

    watch.add_argument("--lcm-url", default=DEFAULT_LCM_URL, help="LCM URL (default %(default)s)")
    watch.add_argument("--robot", default=None, help="only this robot (default: every robot)")
    watch.add_argument("--once", action="store_true", help="print the first status heard per robot, then exit")
    watch.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    watch.add_argument("--log", metavar="FILE", default=None, help="step through this recorded run's tree history")
    watch.add_argument("--step", action="store_true", help="with --log on a terminal: wait for Enter between steps")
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


def run_show(args: argparse.Namespace) -> int:
    from bt_nao.tools.tree_show import render

    data = render(args.file, args.format)
    if args.out:
        try:
            Path(args.out).write_bytes(data)
        except OSError as exc:
            raise InputError(f"--out {args.out}: cannot write: {exc.strerror or exc}") from None
    elif args.format == "png" and sys.stdout.isatty():
        raise InputError("--format png: not to a terminal; give --out FILE")
    else:
        sys.stdout.buffer.write(data)
        sys.stdout.flush()
    return 0


def run_watch_log(args: argparse.Namespace) -> int:
    from bt_nao.comms.logfile import read_log
    from bt_nao.tools.tree_views import render_status, tree_history

    path = Path(args.log)
    if not path.is_file():
        raise InputError(f"--log {path}: no such log file")
    step = args.step and sys.stdin.isatty() and sys.stdout.isatty()
    count = 0
    for seconds, tree in tree_history(read_log(path), robot=args.robot):
        print(f"t = {seconds:.1f} s", flush=True)
        print(render_status(tree))
        print()
        count += 1
        if args.once:
            break
        if step and input("Enter: next step, q: quit ").strip().lower() == "q":
            break
    if not count:
        print(f"{path}: no tree status{f' of {args.robot}' if args.robot else ''} in this log", file=sys.stderr)
    return 0 if count else 1


def run_watch(args: argparse.Namespace) -> int:
    from bt_nao.comms.lcm_bus import LcmBus
    from bt_nao.comms.link import Link
    from bt_nao.comms.tree_status import TreeStatusListener, tree_pattern
    from bt_nao.tools.tree_views import render_status

    if args.duration is not None and args.duration < 0:
        raise InputError(f"--duration {args.duration}: must be >= 0")
    if args.log:
        return run_watch_log(args)
    try:
        pattern = tree_pattern(args.robot)
    except ValueError as exc:
        raise InputError(f"--robot: {exc}") from None
    link = Link(LcmBus(args.lcm_url), "tree-watch")
    seen: set[str] = set()
    latest: dict[str, str] = {}

    def on_tree(tree) -> None:  # a robot heard for the first time is asked for its whole tree
        latest[tree.sender] = render_status(tree)

    TreeStatusListener(link, on_tree, pattern)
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
