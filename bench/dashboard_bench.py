"""What the dashboard costs: bytes pushed to a browser and the bus-to-screen delay, 2-robot run.

Run: ``.venv/bin/python bench/dashboard_bench.py [--sim-seconds S] [--speed X]``. Two robots
explore the default room (noise off, loopback bus) for S simulated seconds, once per variant:

- ``no dashboard``: the baseline, ``bt-nao sim`` alone, as fast as possible;
- ``dashboard, no page``: the same with ``--web`` serving and nobody watching;
- ``dashboard + Chromium``: the same with Debian's headless Chromium showing the page;
- ``paced, + Chromium``: ``--speed X`` (a person watching), with the page.

Each variant runs ``--repeat`` times (the machine is shared; the fastest run counts, the page's
delays of every run are pooled). Each row gives the wall time and its ratio to the baseline,
the time the dashboard's ``update()`` took on the simulation's thread (``serve ms``), the bytes pushed to the page (server-
sent events, counted by the server) per wall second and per simulated second, the number of
events the hub made and of map pushes the page timed, and the delay from a map packet reaching the control agent's bus to its tiles on screen
(measured in the page: ``Date.now()`` after the frame that drew them, minus the server's
``t_bus``; one clock, one host), p50 and p95.
"""

from __future__ import annotations

import argparse
import json
import socket
import statistics
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

from bt_nao.tools.sim_run import SimOptions, run_sim

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--no-sandbox", "--disable-background-networking", "--disable-component-update", "--disable-sync"]


def _port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pct(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(q * len(ordered)))] if ordered else float("nan")


def one_run(sim_seconds: float, web: bool, page: bool, speed: float | None, out: Path) -> dict:
    port = _port()
    opts = SimOptions(robots=2, bus="loopback", noise=False, max_sim_time=sim_seconds, speed=speed, quiet=True,
                      out=str(out), web=f"127.0.0.1:{port}" if web else None)
    if not page:
        run = run_sim(opts)
        pushed = run.views.views[0].hub.bytes_pushed if web else 0
        events = run.views.views[0].hub.seq if web else 0
        cost = run.views.views[0].cost_s if web else 0.0
        run.views.close()
        return {"wall": run.stats["wall_time_s"], "sim": run.stats["sim_time_s"], "bytes": pushed,
                "events": events, "lat": [], "cost": cost}
    from playwright.sync_api import sync_playwright

    result: dict = {}
    runner = threading.Thread(target=lambda: result.setdefault("run", run_sim(opts)))
    with tempfile.TemporaryDirectory() as profile, sync_playwright() as pw:
        browser = pw.chromium.launch_persistent_context(profile, executable_path=CHROMIUM, headless=True,
                                                        args=CHROMIUM_ARGS, viewport={"width": 1400, "height": 1000})
        runner.start()
        url = f"http://127.0.0.1:{port}/"
        while True:
            try:
                urllib.request.urlopen(url + "stats", timeout=1)
                break
            except OSError:
                time.sleep(0.05)
        tab = browser.new_page()
        tab.goto(url)
        runner.join()
        tab.wait_for_timeout(500)
        latencies = tab.evaluate("window.__dash.latencies")
        stats = json.loads(urllib.request.urlopen(url + "stats").read())
        browser.close()
    run = result["run"]
    cost = run.views.views[0].cost_s
    run.views.close()
    return {"wall": run.stats["wall_time_s"], "sim": run.stats["sim_time_s"], "bytes": stats["bytes_pushed"],
            "events": stats["seq"], "lat": latencies, "cost": cost}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim-seconds", type=float, default=300.0)
    parser.add_argument("--speed", type=float, default=20.0)
    parser.add_argument("--repeat", type=int, default=3, help="runs per variant; the fastest counts (shared machine)")
    args = parser.parse_args()
    variants = [("no dashboard", False, False, None), ("dashboard, no page", True, False, None),
                ("dashboard + Chromium", True, True, None), (f"paced x{args.speed:g}, + Chromium", True, True, args.speed)]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        one_run(20.0, False, False, None, Path(tmp) / "warm-up")  # imports, DART and caches, untimed
        for k, (name, web, page, speed) in enumerate(variants):
            runs = [one_run(args.sim_seconds, web, page, speed, Path(tmp) / f"{k}-{n}") for n in range(args.repeat)]
            best = min(runs, key=lambda r: r["wall"])
            best["lat"] = [v for r in runs for v in r["lat"]]  # every page's delays count
            rows.append((name, best))
    base = rows[0][1]["wall"]
    print(f"2 robots, default room, noise off, loopback, {args.sim_seconds:g} simulated s")
    print(f"{'variant':<26} {'wall s':>7} {'x base':>7} {'serve ms':>9} {'kB/s wall':>10} {'B/sim s':>8} {'events':>7} "
          f"{'map':>5} {'p50 ms':>7} {'p95 ms':>7}")
    for name, r in rows:
        lat = r["lat"]
        p50 = f"{statistics.median(lat):.0f}" if lat else "-"
        p95 = f"{_pct(lat, 0.95):.0f}" if lat else "-"
        print(f"{name:<26} {r['wall']:>7.2f} {r['wall'] / base:>7.2f} {1000 * r['cost']:>9.0f} "
              f"{r['bytes'] / r['wall'] / 1000:>10.1f} "
              f"{r['bytes'] / r['sim']:>8.0f} {r['events']:>7} {len(lat):>5} {p50:>7} {p95:>7}")


if __name__ == "__main__":
    main()
