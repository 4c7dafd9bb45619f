"""``bt-nao naoqi-sim``: fake NAOqi services backed by the simulation, on loopback."""

from __future__ import annotations

import argparse
import signal
import sys
import threading


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("naoqi-sim", help="serve simulated NAOs over NAOqi's protocol (libqi), on loopback",
                       description="Each simulated NAO answers at tcp://127.0.0.1:PORT+i with ALMotion, ALMemory, "
                                   "ALSonar and ALRobotPosture, for bt-nao run --body naoqi (see docs/nao.md).")
    p.add_argument("--room", metavar="FILE", default=None, help="room file (default dart_sim/rooms/default.json)")
    p.add_argument("--resolution", type=float, default=0.02, metavar="M", help="metres per pixel, PNG rooms only")
    p.add_argument("--robots", type=int, default=2, metavar="N", help="number of simulated NAOs (1 to 8)")
    p.add_argument("--port", type=int, default=9559, metavar="P", help="the first robot's port; robot i listens on P+i (0: any free ports, printed)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="simulated seconds per wall second (give the agents the same: bt-nao run --speed X)")
    p.add_argument("--seed", type=int, default=0, metavar="S")
    p.add_argument("--noise", action=argparse.BooleanOptionalAction, default=True, help="sonar, odometry and gyro noise")
    p.add_argument("--noise-level", default="default", metavar="NAME", help="which noise when it is on")
    p.add_argument("--sonar-profile", default="source", choices=("source", "v5", "v6"),
                   help="the simulated sonars' range limits (give the agents the same)")
    p.add_argument("--odometry-start", default="seeded", choices=("seeded", "zero"))
    p.add_argument("--max-time", type=float, default=None, metavar="S",
                   help="simulated seconds, then stop (default: until interrupted)")
    p.add_argument("--out", default=None, metavar="FILE",
                   help="write the robots' endpoints, start and final poses (room frame) here as JSON at the end")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from bt_nao.bodies.naoqi_session import exit_process
    from bt_nao.tools.naoqi_sim import NaoqiSim, NaoqiSimOptions

    opts = NaoqiSimOptions(room=args.room, resolution=args.resolution, robots=args.robots, port=args.port,
                           speed=args.speed, seed=args.seed, noise=args.noise, noise_level=args.noise_level,
                           sonar_profile=args.sonar_profile, odometry_start=args.odometry_start,
                           max_time=args.max_time, out=args.out)
    opts.validate()
    stop = threading.Event()
    handler = lambda *_: stop.set()  # noqa: E731
    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGTERM, signal.SIGINT)}
    sim = NaoqiSim(opts)
    try:
        for name, url in sim.endpoints.items():
            print(f"{name} {url}")
        print(f"ready: {len(sim.endpoints)} NAOs in room {sim.world.room.name} at speed {opts.speed:g}", flush=True)
        sim.run(stop)
        sim.write_summary()
        print(f"naoqi-sim: stopped at simulated {sim.world.time:.1f} s", file=sys.stderr)
    finally:
        sim.close()
        for sig, old in previous.items():
            signal.signal(sig, old)
    exit_process(0)  # libqi can abort in the interpreter's finalisation: everything is done, end now
    return 0
