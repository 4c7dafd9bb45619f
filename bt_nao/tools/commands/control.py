"""``bt-nao control``: the control agent as its own process, with the user's chat on the terminal.

It joins the team on the bus (robots of ``bt-nao run`` or of a ``bt-nao sim`` on the same LCM
URL), holds the global map and answers the chat (``bt_nao.agents.chat``: ``start``, ``stop``,
``resume``, ``status``, ``robots``, ``map save DIR``, ``help``). On a terminal it is a prompt with
history; from a pipe it reads one command a line and exits after the last answer
(``echo status | bt-nao control``). ``--web`` / ``--foxglove`` serve the dashboard / the
Foxglove bridge beside it (``open_views``).
"""

from __future__ import annotations

import argparse
import os
import sys

from bt_nao.errors import InputError


def register(sub: argparse._SubParsersAction) -> None:
    from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL

    p = sub.add_parser("control", help="the control agent with the user's chat on the terminal",
                       description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, metavar="URL", help="LCM URL (default %(default)s)")
    p.add_argument("--web", default=None, metavar="HOST:PORT", help="also serve the live dashboard")
    p.add_argument("--foxglove", default=None, metavar="HOST:PORT", help="also serve the Foxglove bridge")
    p.add_argument("--name", default=None, help="this agent's name on the bus (default control-<pid>, "
                   "distinct from the control agent inside a bt-nao sim)")
    p.add_argument("--lost-after", type=float, default=3.0, metavar="S",
                   help="mark a robot lost after this many seconds of silence (default 3)")
    p.add_argument("--team", default=None, metavar="NAME,...",
                   help="the robots expected: before the first command, listen until each one is heard "
                        "(at most --listen seconds); status lists them even while silent")
    p.add_argument("--listen", type=float, default=1.5, metavar="S",
                   help="listen this long before the first command, to hear the robots (default 1.5; "
                        "with --team: at most this long)")
    p.add_argument("--wait", type=float, default=3.0, metavar="S",
                   help="from a pipe: wait at most this long for the robots' answers to an order (default 3)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bt_nao.agents.control import ControlAgent, ControlConfig
    from bt_nao.comms.lcm_bus import LcmBus, MulticastUnavailable
    from bt_nao.comms.link import Link
    from bt_nao.tools.console import Console
    from bt_nao.tools.live_views import check_view_flags, open_views

    for flag, value in (("--lost-after", args.lost_after), ("--listen", args.listen), ("--wait", args.wait)):
        if not value >= 0:
            raise InputError(f"{flag} {value}: must be >= 0")
    check_view_flags(args.web, args.foxglove)
    name = args.name or f"control-{os.getpid()}"
    team = [t.strip() for t in args.team.split(",") if t.strip()] if args.team else []
    if args.team is not None and not team:
        raise InputError(f"--team {args.team!r}: expected robot names separated by commas")
    try:
        bus = LcmBus(args.lcm_url)
    except MulticastUnavailable as exc:
        print(f"bt-nao control: {exc}", file=sys.stderr)
        return 1
    link = Link(bus, name)
    views = None
    try:
        agent = ControlAgent(link, team, ControlConfig(name=name, auto_start=False, lost_timeout=args.lost_after))
        views = open_views(agent, args.web, args.foxglove)
        console = Console(agent, views=views)
        heard = (lambda: all(v.heard for v in agent.robots.values())) if team else None
        if sys.stdin.isatty() and sys.stdout.isatty():
            return console.interactive(args.listen, args.wait, ready=heard)
        return console.script(sys.stdin, args.listen, args.wait, ready=heard)
    finally:
        if views is not None:
            views.close()
        link.close()
