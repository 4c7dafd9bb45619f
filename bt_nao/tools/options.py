"""Command-line options shared by the tools that listen to the bus."""

from __future__ import annotations

import argparse
import re

from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL
from bt_nao.errors import InputError


def add_listen_options(p: argparse.ArgumentParser) -> None:
    """``--lcm-url`` and ``--channel REGEX``."""
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, help="LCM URL (default %(default)s)")
    p.add_argument("--channel", default=".*", help="channel regex (default: all)")


def check_listen_options(args: argparse.Namespace) -> None:
    """InputError when ``--channel`` is not a regex or ``--duration`` is negative."""
    try:
        re.compile(args.channel)
    except re.error as exc:
        raise InputError(f"--channel {args.channel!r}: not a regex: {exc}") from None
    if getattr(args, "duration", None) is not None and args.duration < 0:
        raise InputError(f"--duration {args.duration}: must be >= 0")
