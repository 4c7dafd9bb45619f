"""``bt-nao sim``: the main job, a simulated exploration (interfaces.md section 1)."""

from __future__ import annotations

import argparse

from bt_nao.policies import DEFAULT_POLICY, POLICY_NAMES

# bt_nao.localisation.ESTIMATORS and DEFAULT_ESTIMATOR, spelt out so the parser is built without
# importing numpy (tests/localisation/test_estimators.py keeps them equal)
ESTIMATORS = ("walls", "gyro", "mcl", "odometry")
DEFAULT_ESTIMATOR = "walls"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sim", help="run a simulated team exploration of a room")
    p.add_argument("--room", metavar="FILE", default=None, help="room file (default dart_sim/rooms/default.json)")
    p.add_argument("--resolution", type=float, default=0.02, metavar="M", help="metres per pixel, PNG rooms only")
    p.add_argument("--robots", type=int, default=2, metavar="N", help="number of simulated NAOs (1 to 8)")
    p.add_argument("--policy", default=DEFAULT_POLICY, choices=POLICY_NAMES)
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--noise", action=argparse.BooleanOptionalAction, default=True,
                   help="sonar, odometry and gyro noise (--no-noise: all off, whatever the level)")
    p.add_argument("--noise-level", default="default", metavar="NAME",
                   help="which noise when it is on (default: today's figures; the levels and their "
                        "figures: docs/simulation.md, dart_sim/noise.py)")
    p.add_argument("--bus", default="lcm", choices=("lcm", "loopback"))
    p.add_argument("--lcm-url", default="udpm://239.255.76.67:7667?ttl=0", metavar="URL")
    p.add_argument("--max-sim-time", type=float, default=7200.0, metavar="S")
    p.add_argument("--speed", type=float, default=None, metavar="X", help="simulated seconds per wall second")
    p.add_argument("--sonar-backend", default="numpy", choices=("numpy", "dart"),
                   help="how the sonars are raycast: numpy (exact, fast: walls and boxes by a slab "
                        "test, other robots by a batched test on their DART shapes) or DART's detector")
    p.add_argument("--estimator", default=DEFAULT_ESTIMATOR, choices=ESTIMATORS,
                   help="pose estimator: walls (heading from the calibrated gyro corrected by the walls "
                        "walked past, distance from odometry with its scale learnt from walls walked toward), "
                        "gyro (heading from the calibrated gyro, distance from odometry), mcl (Monte Carlo "
                        "localisation against the map, experimental) or odometry (dead reckoning); "
                        f"default {DEFAULT_ESTIMATOR} (docs/localisation.md)")
    p.add_argument("--policy-tuning", action="append", default=[], metavar="FIELD=VALUE",
                   help="override a field of the policy's tuning (repeatable), e.g. moving_reach=1.5 "
                        "(the fields: bt_nao/policies/<policy>.py)")
    p.add_argument("--odometry-start", default="seeded", choices=("seeded", "zero"),
                   help="each body's odometry at its start: seeded (a pose drawn from --seed, as a NAO that "
                        "walked since its walk engine started) or exactly zero")
    p.add_argument("--web", default=None, metavar="HOST:PORT",
                   help="serve the live dashboard (docs/dashboard.md); it stays up after the run until Ctrl-C")
    p.add_argument("--foxglove", default=None, metavar="HOST:PORT",
                   help="serve the run to Foxglove or Lichtblick (subprotocol foxglove.sdk.v1; docs/dashboard.md)")
    p.add_argument("--out", default=None, metavar="DIR", help="output folder (default runs/<UTC timestamp>)")
    p.add_argument("--quiet", action="store_true", help="no progress bar, only the final summary")
    p.set_defaults(func=run)


def parse_assignments(items: list[str], flag: str) -> dict[str, str]:
    """``["a=1", "b=2"]`` as ``{"a": "1", "b": "2"}``; InputError naming ``flag`` for an item
    without ``=`` (the values are checked by the tuning they override)."""
    from bt_nao.errors import InputError

    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise InputError(f"{flag}: expected FIELD=VALUE, got {item!r}")
        out[key.strip()] = value.strip()
    return out


def run(args: argparse.Namespace) -> int:
    from bt_nao.tools.sim_run import SimOptions, run_sim, summary_table

    opts = SimOptions(
        room=args.room,
        resolution=args.resolution,
        robots=args.robots,
        policy=args.policy,
        seed=args.seed,
        noise=args.noise,
        noise_level=args.noise_level,
        bus=args.bus,
        lcm_url=args.lcm_url,
        max_sim_time=args.max_sim_time,
        speed=args.speed,
        out=args.out,
        quiet=args.quiet,
        sonar_backend=args.sonar_backend,
        estimator=args.estimator,
        odometry_start=args.odometry_start,
        policy_tuning=parse_assignments(args.policy_tuning, "--policy-tuning"),
        web=args.web,
        foxglove=args.foxglove,
    )
    result = run_sim(opts)
    print(summary_table(result.stats))
    print(f"outputs in {result.out_dir}", flush=True)
    try:
        result.views.wait()
    finally:
        result.views.close()
    return 0
