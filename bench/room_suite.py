"""The room suite: every policy change judged on rooms nobody tuned for, beside a recorded baseline.

Rooms (``SUITE``): the default room, every public plan of ``dart_sim/datasets/rooms`` (both
HouseExpo plans, the three DungeonMaps images) and 32 generated rooms, 8 fixed seeds of each shape
``dart_sim.generator`` makes (rect, L, U, multi). Loopback bus, seed 0, noise off unless
``--noise`` names a level. Each run is one row of ``explore_bench.explore_once``.

Per policy, team size and noise it prints coverage, false-free, T90/T98, path, overlap and wall
time as min / median / max over the rooms, now and in the baseline (the same rooms of the
baseline file, ``--baseline``), names the worst rooms, the goals of the exploration-suite issue
(every room coverage >= 0.98 and false-free <= 0.5 %; median T98 ratio of 2 robots to 1 <= 0.6),
and every room's figures beside the baseline's. A T90/T98 never reached counts as longer than any
reached one (shown ``-``). ``--json`` writes every row: a file written this way is a baseline;
``--report FILE`` prints the tables of such a file without running anything.

Usage: python bench/room_suite.py [--rooms default,gen:L:0,...] [--quick] [--policies coordinated]
       [--robots 2,1] [--noise off] [--seed 0] [--policy-tuning F=V,...] [--max-sim-time S] [-j 2] [--json OUT]
       [--baseline FILE|none] [--markdown]
       python bench/room_suite.py --report RUN.json [--baseline FILE|none] [--markdown]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "bench")]

from explore_bench import ROOMS, Job, explore_once, generated, generated_room  # noqa: E402

SUITE = list(ROOMS) + generated(32)
# The fast subset: the default room and the rooms of tests/integration/test_room_suite.py.
QUICK = ["default", "gen:L:0", "gen:U:0", "gen:multi:5"]
BASELINES = REPO / "bench" / "baselines"
GOAL_COVERAGE, GOAL_FALSE_FREE, GOAL_TEAM_RATIO = 0.98, 0.005, 0.6
# (row key, column title, format); times may be None (never reached)
METRICS = [("coverage", "coverage", "{:.3f}"), ("false_free", "false-free %", "{:.3%}"),
           ("t90", "T90 s", "{:.0f}"), ("t98", "T98 s", "{:.0f}"), ("path", "path m", "{:.0f}"),
           ("overlap", "overlap", "{:.2f}"), ("wall", "wall s", "{:.0f}")]
KEY = ("room", "policy", "n", "seed", "noise")


def fmt(metric: str, value: float | None) -> str:
    if value is None or (isinstance(value, float) and math.isinf(value)):
        return "-"
    return next(f for k, _, f in METRICS if k == metric).format(value).replace("%", "")


def spread(rows: list[dict], metric: str) -> tuple[float | None, float | None, float | None]:
    """(min, median, max) of ``metric`` over ``rows``; a time never reached counts as infinite."""
    values = sorted(math.inf if r[metric] is None else r[metric] for r in rows)
    if not values:
        return None, None, None
    return values[0], statistics.median(values), values[-1]


def key(row: dict) -> tuple:
    return tuple(row[k] for k in KEY)


def latest_baseline() -> Path | None:
    files = sorted(BASELINES.glob("suite_*.json"))
    return files[-1] if files else None


def load_baseline(path: Path) -> dict[tuple, dict]:
    """The rows of a suite JSON, by (room, policy, n, seed, noise); ValueError naming the file."""
    try:
        data = json.loads(path.read_text())
        return {key(r): r for r in data["rows"]}
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise ValueError(f"{path}: not a room-suite JSON ({exc})") from None


def table(head: list[str], body: list[list[str]], markdown: bool) -> str:
    if markdown:
        return "\n".join(["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
                         + ["| " + " | ".join(r) + " |" for r in body])
    widths = [max(len(x) for x in col) for col in zip(head, *body, strict=True)]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in [head, *body])


def summary(rows: list[dict], base: dict[tuple, dict], markdown: bool) -> str:
    """Min / median / max per group and metric, now and (same rooms) in the baseline."""
    groups = sorted({(r["policy"], r["n"], r["noise"]) for r in rows})
    out = []
    for policy, n, noise in groups:
        now = [r for r in rows if (r["policy"], r["n"], r["noise"]) == (policy, n, noise)]
        then = [base[key(r)] for r in now if key(r) in base]
        body = []
        for metric, title, _ in METRICS:
            line = [title, *(fmt(metric, v) for v in spread(now, metric))]
            line += [fmt(metric, v) for v in spread(then, metric)] if then else ["", "", ""]
            body.append(line)
        out.append(f"\n{policy}, {n} robot(s), noise {noise}: {len(now)} rooms, "
                   f"{sum(r['finished'] for r in now)} finished; baseline has {len(then)} of them")
        out.append(table(["", "min", "median", "max", "base min", "base median", "base max"], body, markdown))
        out.append(worst(now))
        out.append(goals(now, rows))
    return "\n".join(out)


def worst(rows: list[dict], k: int = 3) -> str:
    """The worst rooms by coverage, false-free and T98."""
    def names(sel: list[dict], metric: str) -> str:
        return ", ".join(f"{r['room']} {fmt(metric, r[metric])}" for r in sel[:k])

    t98 = sorted(rows, key=lambda r: -math.inf if r["t98"] is None else -r["t98"])
    return (f"worst coverage: {names(sorted(rows, key=lambda r: r['coverage']), 'coverage')}\n"
            f"worst false-free %: {names(sorted(rows, key=lambda r: -r['false_free']), 'false_free')}\n"
            f"longest T98: {names(t98, 't98')}\n"
            f"not finished: {', '.join(r['room'] for r in rows if not r['finished']) or 'none'}")


def goals(group: list[dict], rows: list[dict]) -> str:
    """The issue's per-room goals over ``group`` and, for 2 robots, the T98 ratio to 1 robot."""
    cov = sum(r["coverage"] >= GOAL_COVERAGE for r in group)
    ff = sum(r["false_free"] <= GOAL_FALSE_FREE for r in group)
    line = (f"goals: coverage >= {GOAL_COVERAGE} in {cov} of {len(group)} rooms, "
            f"false-free <= {GOAL_FALSE_FREE:.1%} in {ff} of {len(group)}")
    solo = {(r["room"], r["policy"], r["seed"], r["noise"]): r for r in rows if r["n"] == 1}
    ratios = [r["t98"] / s["t98"] for r in group if r["n"] == 2
              and (s := solo.get((r["room"], r["policy"], r["seed"], r["noise"])))
              and r["t98"] and s["t98"]]
    if ratios:
        med = statistics.median(ratios)
        line += (f"; T98 of 2 robots / 1 robot: median {med:.2f} over the {len(ratios)} rooms both reached "
                 f"(goal <= {GOAL_TEAM_RATIO}: {'ok' if med <= GOAL_TEAM_RATIO else 'MISSED'})")
    return line


def per_room(rows: list[dict], base: dict[tuple, dict], markdown: bool) -> str:
    """Every run now, each figure beside the baseline's (``now (base)``; digest ``=`` when the
    run decided exactly what the baseline's did)."""
    body = []
    for r in rows:
        b = base.get(key(r))

        def cell(metric: str, r=r, b=b) -> str:
            now = fmt(metric, r[metric])
            return now if b is None else f"{now} ({fmt(metric, b[metric])})"

        same = "" if b is None else ("=" if b.get("digest") == r["digest"] else "differs")
        body.append([r["room"], r["policy"], str(r["n"]), r["noise"], "yes" if r["finished"] else "NO",
                     *(cell(m) for m, _, _ in METRICS), same])
    return table(["room", "policy", "N", "noise", "finished", *(t for _, t, _ in METRICS), "vs base"], body, markdown)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rooms", help=f"comma-separated room names (default: the {len(SUITE)} of the suite)")
    ap.add_argument("--quick", action="store_true", help=f"only {', '.join(QUICK)}")
    ap.add_argument("--policies", default="coordinated")
    ap.add_argument("--robots", default="2,1")
    ap.add_argument("--noise", default="off", help="off, or comma-separated levels of dart_sim.noise")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policy-tuning", default="", metavar="FIELD=VALUE,...",
                    help="override fields of the policies' tuning, e.g. moving_reach=1.5 (compared with the baseline's defaults)")
    ap.add_argument("--max-sim-time", type=float, default=7200.0)
    ap.add_argument("-j", "--jobs", type=int, default=2, help="runs in parallel processes")
    ap.add_argument("--json", type=Path, help="write every row here (a baseline for later runs)")
    ap.add_argument("--baseline", default="latest", help="a suite JSON, 'latest' in bench/baselines, or 'none'")
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--report", type=Path, help="print the tables of this suite JSON instead of running")
    args = ap.parse_args(argv)
    rooms = QUICK if args.quick else (args.rooms.split(",") if args.rooms else SUITE)
    try:
        for room in rooms:
            generated_room(room)
        path = latest_baseline() if args.baseline == "latest" else None if args.baseline == "none" else Path(args.baseline)
        base = load_baseline(path) if path else {}
    except ValueError as exc:
        print(f"room_suite: {exc}", file=sys.stderr)
        return 2
    if args.report:
        try:
            rows = list(load_baseline(args.report).values())
        except ValueError as exc:
            print(f"room_suite: {exc}", file=sys.stderr)
            return 2
        print(f"{len(rows)} runs from {args.report}; baseline: {path or 'none'}")
        print(summary(rows, base, args.markdown))
        print()
        print(per_room(rows, base, args.markdown))
        return 0
    jobs = [Job(room, policy, int(n), args.seed, args.max_sim_time, noise, args.policy_tuning)
            for noise in args.noise.split(",")
            for policy in args.policies.split(",") for n in args.robots.split(",") for room in rooms]
    print(f"{len(jobs)} runs, {args.jobs} at a time; baseline: {path or 'none'}", flush=True)
    t0 = time.monotonic()
    rows = []
    with ProcessPoolExecutor(max(1, args.jobs)) as pool:
        for row in pool.map(explore_once, jobs):
            rows.append(row)
            print(f"  {row['room']:<14} {row['policy']:<11} N={row['n']} {row['noise']:<7} "
                  f"coverage {row['coverage']:.3f} false-free {row['false_free']:.3%} T98 {fmt('t98', row['t98'])} "
                  f"wall {row['wall']:.0f} s", flush=True)
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        meta = {"date": time.strftime("%Y-%m-%d", time.gmtime()), "rooms": rooms, "seed": args.seed,
                "max_sim_time": args.max_sim_time, "jobs": args.jobs, "wall_s": round(time.monotonic() - t0, 1)}
        args.json.write_text(json.dumps({"meta": meta, "rows": rows}, indent=1) + "\n")
    print(summary(rows, base, args.markdown))
    print()
    print(per_room(rows, base, args.markdown))
    return 0


if __name__ == "__main__":
    sys.exit(main())
