"""``bt-nao replay FILE --web``: the log played into a listening control agent, with pause and
seek from the page, checked over plain HTTP and server-sent events."""

from __future__ import annotations

import base64
import zlib

import numpy as np

from bt_nao.comms.logfile import read_log
from bt_nao.map import TiledMap
from bt_nao.tools.live_views import open_views
from bt_nao.tools.log_feed import LogFeed
from bt_nao.tools.replay import rebuild_map


def page_map(state: dict) -> TiledMap:
    """The map a page draws from a full state: every tile merged at its key."""
    grid = TiledMap(state["tile_cells"])
    side = state["tile_cells"]
    for tile in state["tiles"]:
        cells = np.frombuffer(zlib.decompress(base64.b64decode(tile["d"])), dtype=np.uint8).reshape(side, side)
        grid.merge_tile(tuple(tile["k"]), cells)
    return grid


def test_replay_pause_seek_and_resync(recorded_run, sse, http_post):
    events = list(read_log(recorded_run))
    feed = LogFeed(events)
    views = open_views(feed.agent, web="127.0.0.1:0", playback=feed)
    feed.on_rebuild = views.rebind
    url = views.views[0].url
    try:
        page = sse(url)
        _, first = page.next("full")
        assert first["playback"] == {"duration": feed.duration, "paused": False}
        feed.advance_to(feed.duration)
        views.update(force=True)
        end_state = None
        while end_state is None or end_state.get("now") != feed.duration:
            _, end_state = page.next("delta")
        # at the end of the log the page holds the log's whole map (rebuilt independently)
        assert page_map(views.views[0].hub.full()) == rebuild_map(events)[0]
        assert any(line["text"] == "hello from the recorded run" for line in views.views[0].hub.full()["chat"])
        # seek back: a new agent, and every page takes the full state again, at the new time
        t = round(feed.duration / 4, 1)
        assert http_post(url + "playback", {"action": "seek", "t": t}) == 202
        views.update(force=True)
        _, resync = page.next("full")
        assert resync["now"] == t
        early = [e for e in events if (e.timestamp - events[0].timestamp) / 1e6 <= t]
        assert page_map(resync) == rebuild_map(early)[0] != rebuild_map(events)[0]
        # pause: time stands still until play
        assert http_post(url + "playback", {"action": "pause"}) == 202
        views.update(force=True)
        assert feed.paused and feed.advance(5.0) == 0 and feed.position == t
        assert http_post(url + "playback", {"action": "play"}) == 202
        views.update(force=True)
        assert not feed.paused and feed.advance(1.0) > 0
        # a replay shows what was said; it takes no chat, and bad commands get a clear refusal
        assert http_post(url + "chat", {"text": "status"}) == 409
        assert http_post(url + "playback", {"action": "rewind"}) == 400
        assert http_post(url + "playback", {"action": "seek"}) == 400
        assert http_post(url + "playback", {"action": "pause"}, origin="http://evil.example") == 403
    finally:
        views.close()
