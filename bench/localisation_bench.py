"""Localisation benchmark: how true the map and the pose stay, per estimator and noise level.

Whole simulated explorations (2 coordinated robots, loopback bus) judged by ground truth: for
each room x seed x noise level x estimator one row with finished, coverage, false-free, the pose
error RMS/max of the estimate and of raw odometry (position m, heading deg), the simulated time,
the wall time and the error a walk adds to the estimate along and across it (RMS, cm; the
worse robot's ``per_robot[].walk_error``). The summary gives, per level and estimator, the WORST room (max false-free,
min coverage, max pose RMS), and the ratio of each estimator's wall time to dead reckoning's
(``odometry``) in the same run: ratios, not seconds, since the machines here are shared.

Rooms: the default room, both HouseExpo plans and generated rooms (``dart_sim.generator``,
fixed seeds, every shape it makes). Levels: ``off`` (noise off) and the names of
``dart_sim.noise.NOISE_LEVELS``.

Usage: python bench/localisation_bench.py [--rooms default,house0,house1451,gen:L:0,...]
       [--generated N] [--seeds 0,1,2] [--levels default,nao] [--estimators gyro,mcl,odometry]
       [--max-sim-time S] [--jobs J] [--markdown]
       python bench/localisation_bench.py --cost   (median time of one estimator step)
"""

from __future__ import annotations

import argparse
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "bench")]

from explore_bench import generated, room_file  # noqa: E402  (the named rooms: one table for every benchmark)

from bt_nao.tools.sim_run import SimOptions, run_sim  # noqa: E402


def run_once(job: tuple[str, int, str, str, float]) -> dict:
    room, seed, level, estimator, max_sim_time = job
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.monotonic()
        run = run_sim(SimOptions(room=room_file(room, tmp), robots=2, policy="coordinated", seed=seed,
                                 noise=level != "off", noise_level="default" if level == "off" else level,
                                 estimator=estimator, bus="loopback", quiet=True, max_sim_time=max_sim_time,
                                 out=tmp))
        s = run.stats
        est = [r["pose_error"]["estimate"] for r in s["per_robot"]]
        odo = [r["pose_error"]["odometry"] for r in s["per_robot"]]
        return {
            "room": room, "seed": seed, "level": level, "estimator": estimator, "finished": s["finished"],
            "coverage": s["coverage"], "false_free": s["false_free_rate"], "sim": s["sim_time_s"],
            "rms_m": max(e["rms_m"] for e in est), "max_m": max(e["max_m"] for e in est),
            "rms_deg": max(e["rms_deg"] for e in est), "max_deg": max(e["max_deg"] for e in est),
            "odo_rms_m": max(e["rms_m"] for e in odo), "odo_rms_deg": max(e["rms_deg"] for e in odo),
            # the error a walk adds, along and across it (the worse robot's)
            "walk_along": max(r["walk_error"]["along_rms_m"] for r in s["per_robot"]),
            "walk_across": max(r["walk_error"]["across_rms_m"] for r in s["per_robot"]),
            "wall": time.monotonic() - t0,
        }


def step_cost(estimators: list[str], steps: int = 2000) -> None:
    """Median time of one ``step`` with a fresh sonar reading, per estimator, in a 4 m x 3 m
    walled map (synthetic echoes), and its ratio to dead reckoning's measured the same way."""
    import math

    import numpy as np

    from bt_nao.bodies.base import SonarReading
    from bt_nao.geometry import Pose2D
    from bt_nao.localisation import LocalisationConfig, Sensed, make_estimator
    from bt_nao.map import Cell, TiledMap
    from dart_sim.sonar import PROFILES, sonar_specs

    specs = sonar_specs(PROFILES["source"])
    m = TiledMap()
    for x0, y0, x1, y1 in ((-1, -1, 3, -1), (3, -1, 3, 2), (3, 2, -1, 2), (-1, 2, -1, -1)):
        n = int(max(abs(x1 - x0), abs(y1 - y0)) * 100) + 1
        m.raise_cells(np.floor(np.linspace(x0, x1, n) * 100).astype(int),
                      np.floor(np.linspace(y0, y1, n) * 100).astype(int), Cell.H)
    rng = np.random.default_rng(0)
    medians = {}
    for name in ["odometry", *[e for e in estimators if e != "odometry"]]:
        est = make_estimator(name, specs, LocalisationConfig(calibration_time=0.0, min_travel=0.0, min_rotation=0.0))
        odom = Pose2D(0.5, 0.5, 0.0)
        est.reset(odom, Sensed(0.0, odom, False, 0.0))
        times = []
        for k in range(steps):
            odom = odom * Pose2D(0.01, 0.0, 0.02 * math.sin(k / 50))
            reading = SonarReading(k * 0.1, {s.name: (round(float(rng.uniform(0.3, 1.8)), 2),) for s in specs},
                                   {s.name: False for s in specs})
            t0 = time.perf_counter()
            est.step(Sensed(k * 0.1, odom, True, odom.theta, reading), m)
            times.append(time.perf_counter() - t0)
        medians[name] = statistics.median(times)
    print("estimator step cost (a fresh sonar reading every step):")
    for name, t in medians.items():
        print(f"  {name:<9} median {t * 1e6:8.1f} us   ratio to odometry {t / medians['odometry']:8.1f}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rooms", default="default,house0,house1451")
    ap.add_argument("--generated", type=int, default=10, help="generated rooms added to --rooms")
    ap.add_argument("--seeds", default="0,1,2")
    ap.add_argument("--levels", default="default,nao")
    ap.add_argument("--estimators", default="gyro,odometry")
    ap.add_argument("--max-sim-time", type=float, default=7200.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--markdown", action="store_true")
    ap.add_argument("--cost", action="store_true", help="only the per-step cost of each estimator")
    args = ap.parse_args(argv)
    if args.cost:
        step_cost(args.estimators.split(",") + ["mcl"])
        return 0
    rooms = [r for r in args.rooms.split(",") if r] + generated(args.generated)
    jobs = [(room, int(seed), level, est, args.max_sim_time) for level in args.levels.split(",")
            for room in rooms for seed in args.seeds.split(",") for est in args.estimators.split(",")]
    with ProcessPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(run_once, jobs))
    sep = " | " if args.markdown else "  "
    head = ["room", "seed", "level", "estimator", "fin", "coverage", "false-free", "rms m", "max m",
            "rms deg", "max deg", "odo rms m", "odo rms deg", "sim s", "wall s", "walk along cm", "walk across cm"]
    print(sep.join(head))
    if args.markdown:
        print("|".join("---" for _ in head))
    for r in rows:
        print(sep.join([r["room"], str(r["seed"]), r["level"], r["estimator"], "yes" if r["finished"] else "NO",
                        f"{r['coverage']:.3f}", f"{r['false_free']:.2%}", f"{r['rms_m']:.3f}", f"{r['max_m']:.3f}",
                        f"{r['rms_deg']:.2f}", f"{r['max_deg']:.2f}", f"{r['odo_rms_m']:.3f}",
                        f"{r['odo_rms_deg']:.2f}", f"{r['sim']:.0f}", f"{r['wall']:.1f}",
                        f"{100 * r['walk_along']:.1f}", f"{100 * r['walk_across']:.1f}"]))
    print()
    print("worst room per level and estimator (pose errors: the worse robot of each run):")
    walls = {}
    for level in args.levels.split(","):
        for est in args.estimators.split(","):
            sel = [r for r in rows if r["level"] == level and r["estimator"] == est]
            if not sel:
                continue
            walls[(level, est)] = statistics.median(r["wall"] for r in sel)
            worst_ff = max(sel, key=lambda r: r["false_free"])
            worst_cov = min(sel, key=lambda r: r["coverage"])
            print(f"  {level:<8} {est:<9} runs {len(sel):>3}  finished {sum(r['finished'] for r in sel):>3}"
                  f"  max false-free {worst_ff['false_free']:.2%} ({worst_ff['room']} s{worst_ff['seed']})"
                  f"  min coverage {worst_cov['coverage']:.3f} ({worst_cov['room']} s{worst_cov['seed']})"
                  f"  max rms {max(r['rms_m'] for r in sel):.3f} m {max(r['rms_deg'] for r in sel):.2f} deg"
                  f"  median wall {walls[(level, est)]:.1f} s")
    for (level, est), wall in walls.items():
        base = walls.get((level, "odometry"))
        if base and est != "odometry":
            print(f"  wall-time ratio {level} {est}/odometry: {wall / base:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
