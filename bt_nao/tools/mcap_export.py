"""``bt-nao export FILE.lcmlog --mcap OUT.mcap``: a recorded run as an MCAP file.

The log is played (as fast as possible) into a listening control agent (``log_feed``) and the
agent's state is logged with the Foxglove bridge's own publisher (``foxglove_channels``) to an
MCAP sink, so the file holds the same topics as a live ``--foxglove`` session, stamped with the
log's times: it opens in Foxglove and Lichtblick. ``map_period`` (log seconds) bounds how often
the whole map is written; the poses, paths, trees and chat follow every change.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import foxglove

from bt_nao.comms.logfile import read_log
from bt_nao.errors import InputError
from bt_nao.tools.foxglove_channels import FoxglovePublisher
from bt_nao.tools.log_feed import LogFeed
from bt_nao.tools.web.source import ControlSource


@dataclass
class ExportSummary:
    events: int
    duration_s: float
    published: dict[str, int]


def export_mcap(log_path: Path, out_path: Path, map_period: float = 2.0, step: float = 0.1) -> ExportSummary:
    """Write ``out_path`` from the LCM log ``log_path`` (see the module docstring); every
    ``step`` log seconds the agent's changes are logged."""
    if not log_path.is_file():
        raise InputError(f"{log_path}: no such log file")
    if not map_period > 0 or not step > 0:
        raise InputError(f"--map-period {map_period}: must be positive")
    try:
        events = list(read_log(log_path))
    except ValueError as exc:
        raise InputError(f"{log_path}: not an LCM log: {exc}") from None
    feed = LogFeed(events)
    context = foxglove.Context()
    publisher = FoxglovePublisher(context, map_period=map_period, pose_period=step)
    source = ControlSource(feed.agent)
    with foxglove.open_mcap(out_path, allow_overwrite=True, context=context) as _writer:
        t = 0.0
        while True:
            feed.advance_to(t)
            wall_ns = (feed.t0 + int(round(t * 1e6))) * 1000  # the log's own clock (µs) in ns
            publisher.publish(source, now=t, stamp=wall_ns / 1e9, log_time=wall_ns, force=feed.done)
            if feed.done:
                break
            t += step
    return ExportSummary(len(events), feed.duration, dict(publisher.published))
