"""The dashboard in a real headless Chromium while a simulated run goes on.

A two-robot run (paced with --speed so it lasts long enough to watch) serves the dashboard; the
browser loads the page, sees map tiles and both trees appear and change, sends ``status``
through the chat box and reads the control agent's answer, and measures how long a map change
takes from the bus to the screen. A screenshot is left in the artifacts folder.
"""

from __future__ import annotations

import base64
import json
import threading
import time
import urllib.request
import zlib

from bt_nao.map.cells import COLOURS, Cell
from bt_nao.tools.sim_run import SimOptions, run_sim


def expected_pixels(data: str, side: int) -> list[int]:
    """The RGB bytes a tile must show, row 0 at the top (largest y), column 0 at the smallest x."""
    cells = zlib.decompress(base64.b64decode(data))
    out: list[int] = []
    for row in range(side):
        iy = side - 1 - row
        for ix in range(side):
            out.extend(COLOURS[Cell(cells[ix * side + iy])])
    return out


def _percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))]


def test_dashboard_in_chromium(tmp_path, browser, artifacts, free_port):
    port = free_port
    opts = SimOptions(robots=2, bus="loopback", noise=False, max_sim_time=400.0, speed=25.0,
                      out=str(tmp_path / "run"), quiet=True, web=f"127.0.0.1:{port}")
    result: dict = {}
    runner = threading.Thread(target=lambda: result.setdefault("run", run_sim(opts)), daemon=True)
    runner.start()
    url = f"http://127.0.0.1:{port}/"
    deadline = time.monotonic() + 30
    while True:  # the server is up once run_sim has built the world
        try:
            urllib.request.urlopen(url + "stats", timeout=1).read()
            break
        except OSError:
            assert time.monotonic() < deadline, "the dashboard never came up"
            time.sleep(0.1)
    try:
        page = browser.new_page()
        errors: list[str] = []
        page.on("pageerror", lambda exc: errors.append(str(exc)))
        page.goto(url)
        page.wait_for_function("window.__dash && window.__dash.tilesDrawn > 0", timeout=20000)
        page.wait_for_selector('.tree[data-robot="nao1"] li', timeout=20000)
        page.wait_for_selector('.tree[data-robot="nao2"] li', timeout=20000)
        first_tiles = page.evaluate("window.__dash.tilesDrawn")
        first_tree = page.inner_text('.tree[data-robot="nao1"]')
        # the map and the trees change while the robots explore
        page.wait_for_function(f"window.__dash.tilesDrawn > {first_tiles} + 5", timeout=20000)
        page.wait_for_function(
            """t => document.querySelector('.tree[data-robot="nao1"]').innerText !== t""",
            arg=first_tree, timeout=20000)
        assert page.locator(".tree .st-RUNNING").count() > 0
        assert page.locator(".tree .lifecycle").count() > 0  # the current lifecycle subtree is marked
        # zoom, follow a robot, fit
        scale = page.evaluate("window.__dash.view().scale")
        page.click("#zoom-in")
        assert page.evaluate("window.__dash.view().scale") > scale
        page.select_option("#follow", "nao2")
        page.wait_for_function("""() => { const v = window.__dash.view(), p = window.__dash.robot("nao2").pose;
                                          return Math.abs(v.cx - p[0]) < 1e-9 && Math.abs(v.cy - p[1]) < 1e-9; }""",
                               timeout=5000)
        page.click("#fit")
        assert page.evaluate("window.__dash.view().follow") == "" and page.evaluate("window.__dash.view().auto")
        # chat: the user's line goes to the control agent over the bus; its answer comes back
        page.fill("#chat-input", "status")
        page.click("#chat-form button")
        page.wait_for_selector("#chat-log .line.from-web", timeout=10000)
        answer = page.wait_for_selector("#chat-log .line.from-control", timeout=10000).inner_text()
        assert "control → web:" in answer and "nao1" in answer and "nao2" in answer
        # a page that reloads (or reconnects) gets the whole state again: map, trees and chat
        page.reload()
        page.wait_for_function("window.__dash && window.__dash.fulls === 1 && window.__dash.tilesDrawn > 0",
                               timeout=20000)
        page.wait_for_selector('.tree[data-robot="nao2"] li', timeout=20000)
        assert "control → web:" in page.inner_text("#chat-log")
        page.screenshot(path=str(artifacts / "dashboard.png"), full_page=True)
        runner.join(timeout=120)
        latencies = page.evaluate("window.__dash.latencies")
        server_lags = page.evaluate("window.__dash.serverLags")
        stats = json.loads(urllib.request.urlopen(url + "stats").read())
        assert not errors, errors
        # once the run is over the page holds exactly the server's tiles, each drawn cell in the
        # source's colour and the right way up (checked against an independent decoding)
        state = json.loads(urllib.request.urlopen(url + "state").read())
        keys = sorted(",".join(map(str, t["k"])) for t in state["tiles"])
        page.wait_for_function("k => JSON.stringify(window.__dash.tileKeys()) === JSON.stringify(k)",
                               arg=keys, timeout=10000)
        for tile in state["tiles"][:3]:
            drawn = page.evaluate("k => window.__dash.tilePixels(k)", ",".join(map(str, tile["k"])))
            assert drawn == expected_pixels(tile["d"], state["tile_cells"])
    finally:
        runner.join(timeout=120)
    run = result["run"]
    try:
        assert run.stats["sim_time_s"] > 0
        assert len(latencies) >= 10, latencies
        p50, p95 = _percentile(latencies, 0.5), _percentile(latencies, 0.95)
        rate = stats["bytes_pushed"] / max(1e-9, run.stats["wall_time_s"])
        print(f"\nbus-to-screen latency over {len(latencies)} map pushes: p50 {p50:.0f} ms  p95 {p95:.0f} ms;"
              f" (of which bus to push p95 {_percentile(server_lags, 0.95):.0f} ms);"
              f" pushed {stats['bytes_pushed']} bytes ({rate / 1000:.1f} kB/s)")
        # the goal is 200 ms at p95 (bench/dashboard_bench.py reports it); twice that here, so a
        # loaded test machine does not fail a page that works
        assert p95 < 400, f"p95 bus-to-screen latency {p95:.0f} ms (goal 200 ms)"
        assert (artifacts / "dashboard.png").stat().st_size > 10000
    finally:
        run.views.close()
