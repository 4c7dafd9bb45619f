"""The ``bt-nao`` console script.

Subcommands are discovered in ``bt_nao.tools.commands``: a new tool is one new module there.
Exit codes (``interfaces.md`` section 1): 0 success, 2 bad usage or bad input (one line naming
the file, line and field), 1 runtime failure.
"""

from __future__ import annotations

import argparse
import importlib
import logging
import pkgutil
import signal
import sys
import threading

from bt_nao import __version__
from bt_nao.errors import InputError
from bt_nao.tools import commands


class OneLineParser(argparse.ArgumentParser):
    """Bad usage is one line on stderr and exit 2 (interfaces.md section 1), not argparse's
    usage block followed by the message; ``--help`` still shows the usage."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(prog="bt-nao", description="Behaviour trees for a team of mapping robots.")
    parser.add_argument("--version", action="version", version=f"bt-nao {__version__}")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineParser)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def _restore_interrupts() -> None:
    """Let Ctrl-C and SIGTERM reach this command whatever the parent left: an ignored or blocked
    signal survives ``exec``, and Python then never raises KeyboardInterrupt (a command that
    serves until interrupted, e.g. ``sim --web``, would hang; seen when started from a process
    that had SIGINT blocked)."""
    if threading.current_thread() is not threading.main_thread():
        return
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def main(argv: list[str] | None = None) -> int:
    _restore_interrupts()
    parser = build_parser()
    args = parser.parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.WARNING,
        format="%(levelname)s %(name)s: %(message)s",
    )
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except InputError as exc:
        print(f"bt-nao {args.command}: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130
    except Exception as exc:  # a runtime failure: one line, exit 1 (-v shows the traceback)
        logging.getLogger("bt_nao").debug("runtime failure", exc_info=True)
        print(f"bt-nao {args.command}: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
