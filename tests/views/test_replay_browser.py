"""The replay's pause and seek controls on the page, in headless Chromium."""

from __future__ import annotations

import threading
import time
import urllib.request

from bt_nao.comms.logfile import read_log
from bt_nao.tools.commands.replay import watch


def test_pause_and_seek_from_the_page(recorded_run, browser, artifacts, free_port):
    stop = threading.Event()
    events = list(read_log(recorded_run))
    player = threading.Thread(target=watch, args=(events, f"127.0.0.1:{free_port}", None, 4.0),
                              kwargs={"stop": stop}, daemon=True)
    player.start()
    url = f"http://127.0.0.1:{free_port}/"
    deadline = time.monotonic() + 20
    while True:
        try:
            urllib.request.urlopen(url + "stats", timeout=1)
            break
        except OSError:
            assert time.monotonic() < deadline, "the replay's dashboard never came up"
            time.sleep(0.1)
    try:
        page = browser.new_page()
        page.goto(url)
        page.wait_for_selector("#playback:not([hidden])", timeout=10000)
        page.wait_for_function("window.__dash.tilesDrawn > 0", timeout=10000)
        page.wait_for_function("parseFloat(document.getElementById('clock').textContent.slice(4)) > 3", timeout=10000)
        page.click("#play-pause")
        page.wait_for_function("document.getElementById('play-pause').textContent === 'play'", timeout=10000)
        paused_at = page.inner_text("#clock")
        page.wait_for_timeout(800)
        assert page.inner_text("#clock") == paused_at  # paused: log time stands still
        page.eval_on_selector("#seek", "e => { e.value = 2; e.dispatchEvent(new Event('change')); }")
        page.wait_for_function("window.__dash.fulls >= 2", timeout=10000)  # seeking back resynchronises
        page.wait_for_function("document.getElementById('clock').textContent === 't = 2.0 s'", timeout=10000)
        page.click("#play-pause")  # play again: time moves on from the new position
        page.wait_for_function("document.getElementById('clock').textContent !== 't = 2.0 s'", timeout=10000)
        page.screenshot(path=str(artifacts / "replay.png"), full_page=True)
    finally:
        stop.set()
        player.join(timeout=10)
    assert not player.is_alive()
