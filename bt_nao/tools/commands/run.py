"""``bt-nao run``: one robot agent in its own process (a real NAO, a naoqi-sim NAO, or its own
simulated robot)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading

from bt_nao.comms.lcm_bus import DEFAULT_LCM_URL
from bt_nao.tools.commands.sim import DEFAULT_ESTIMATOR, ESTIMATORS

TOKEN_ENV = "BTNAO_NAOQI_TOKEN"


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("run", help="run one robot agent in this process (see docs/nao.md)",
                       description="One robot agent: the same tree, body and bus as bt-nao sim, one process per robot.")
    p.add_argument("--name", required=True, help="this robot's name on the bus (e.g. nao1)")
    p.add_argument("--body", required=True, choices=("naoqi", "sim"),
                   help="naoqi: a NAO through NAOqi at --url; sim: a simulated robot in its own world (--room)")
    p.add_argument("--url", default=None, metavar="URL",
                   help="the robot's NAOqi: tcp://IP:9559 (NAOqi 2.1-2.8) or tcps://IP:9503 (2.9, with --user/--token)")
    p.add_argument("--user", default="nao", help="NAOqi 2.9 user (tcps:// only; default %(default)s)")
    p.add_argument("--token", default=None,
                   help=f"NAOqi 2.9 token (the robot's password; tcps:// only; default: ${TOKEN_ENV})")
    p.add_argument("--lcm-url", default=DEFAULT_LCM_URL, metavar="URL", help="the team's LCM URL (default %(default)s)")
    p.add_argument("--team", default=None, metavar="NAMES", help="every robot's name, comma-separated (default: this one)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="agent seconds per wall second: 1 on a real robot, naoqi-sim's --speed in a rehearsal")
    p.add_argument("--policy", default="coordinated", choices=("seed", "frontier", "coordinated"))
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--estimator", default=DEFAULT_ESTIMATOR, choices=ESTIMATORS)
    p.add_argument("--sonar-profile", default="source", choices=("source", "v5", "v6"),
                   help="the sonars' range limits: v5 / v6 for a real NAO V5 / V6, as naoqi-sim's for a rehearsal")
    p.add_argument("--exact-sensors", action="store_true",
                   help="model the odometry and gyro as exact (against naoqi-sim --no-noise only)")
    p.add_argument("--room", default=None, metavar="FILE", help="--body sim: the room (default dart_sim/rooms/default.json)")
    p.add_argument("--noise", action=argparse.BooleanOptionalAction, default=True, help="--body sim: sensor noise")
    p.add_argument("--max-time", type=float, default=None, metavar="S", help="agent seconds, then give up (exit 1)")
    p.add_argument("--stay", action="store_true", help="keep running after Finish (default: end after a short settle)")
    p.add_argument("--checkpoint", default=None, metavar="FILE",
                   help="keep the pose estimate in FILE every second, and resume it when this robot's agent is "
                        "restarted and welcomed back into the same map frame (default: not kept)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bt_nao.tools.agent_run import RunOptions, run_agent

    opts = RunOptions(
        name=args.name, body=args.body, url=args.url, user=args.user if args.url else None,
        token=args.token or os.environ.get(TOKEN_ENV), lcm_url=args.lcm_url,
        team=[t.strip() for t in args.team.split(",") if t.strip()] if args.team else [],
        speed=args.speed, policy=args.policy, seed=args.seed, estimator=args.estimator,
        sonar_profile=args.sonar_profile, exact_sensors=args.exact_sensors, room=args.room, noise=args.noise,
        max_time=args.max_time, stay=args.stay, checkpoint=args.checkpoint,
    )
    opts.validate()
    stop = threading.Event()
    handler = lambda *_: stop.set()  # noqa: E731
    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    try:
        result = run_agent(opts, stop)
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
    print(f"{result.name}: {result.reason}, state {result.state}, {result.ticks} ticks, "
          f"{result.agent_time:.1f} agent s", file=sys.stderr)
    code = 1 if result.reason == "max-time" else 0
    if opts.body == "naoqi":  # the robot is at rest; libqi can abort in the interpreter's finalisation
        from bt_nao.bodies.naoqi_session import exit_process

        exit_process(code)
    return code
