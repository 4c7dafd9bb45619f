"""The live views of a control agent (the dashboard, the Foxglove bridge), opened together.

``bt-nao sim``, ``bt-nao replay`` and ``bt-nao control`` each hold one ``LiveViews``: they call
``update()`` after every tick of the control agent, ``finish()`` when the run is over (the views
stay up, showing the final state, with the chat closed), ``wait()`` to keep them up until
Ctrl-C, then ``close()``.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Protocol

from bt_nao.agents.control import ControlAgent
from bt_nao.tools.address import parse_address
from bt_nao.tools.web.server import Playback


class View(Protocol):
    url: str

    def update(self, force: bool = False) -> None: ...
    def finish(self) -> None: ...
    def rebind(self, agent: ControlAgent) -> None: ...
    def close(self) -> None: ...


class LiveViews:
    """Zero or more views updated together (see the module docstring)."""

    def __init__(self, views: list[View]) -> None:
        self.views = views

    def __bool__(self) -> bool:
        return bool(self.views)

    def update(self, force: bool = False) -> None:
        for view in self.views:
            view.update(force)

    def finish(self) -> None:
        for view in self.views:
            view.finish()

    def rebind(self, agent: ControlAgent) -> None:
        """Every view shows ``agent`` from now on (a replay seeked backwards)."""
        for view in self.views:
            view.rebind(agent)

    def wait(self, tick: Callable[[], None] | None = None, period: float = 0.05) -> None:
        """Keep the views up (calling ``tick()`` every ``period`` s) until Ctrl-C."""
        if not self.views:
            return
        print("views still up: " + ", ".join(v.url for v in self.views) + " (Ctrl-C to stop)", file=sys.stderr)
        try:
            while True:
                if tick is not None:
                    tick()
                time.sleep(period)
        except KeyboardInterrupt:
            pass

    def close(self) -> None:
        for view in self.views:
            view.close()


def check_view_flags(web: str | None, foxglove: str | None) -> None:
    """InputError (one line naming the flag) for a malformed ``--web`` or ``--foxglove``."""
    if web is not None:
        parse_address("--web", web)
    if foxglove is not None:
        parse_address("--foxglove", foxglove)


def open_views(agent: ControlAgent, web: str | None = None, foxglove: str | None = None,
               curve: list[list[float]] | None = None,
               playback: Playback | None = None) -> LiveViews:
    """Start the views asked for by ``--web HOST:PORT`` / ``--foxglove HOST:PORT`` and print
    where each one listens."""
    views: list[View] = []
    try:
        if web is not None:
            from bt_nao.tools.web import serve_dashboard

            views.append(serve_dashboard(agent, *parse_address("--web", web), curve=curve, playback=playback))
            print(f"dashboard: {views[-1].url}", file=sys.stderr)
        if foxglove is not None:
            from bt_nao.tools.foxglove_bridge import serve_foxglove

            views.append(serve_foxglove(agent, *parse_address("--foxglove", foxglove), playback=playback))
            print(f"foxglove bridge: {views[-1].url}", file=sys.stderr)
    except BaseException:
        for view in views:
            view.close()
        raise
    return LiveViews(views)
