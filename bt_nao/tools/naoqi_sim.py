"""What ``bt-nao naoqi-sim`` does: a simulated room whose NAOs answer NAOqi's own protocol.

One ``SimWorld`` with N NAOs; each NAO gets its own libqi session listening on loopback only
(``tcp://127.0.0.1:PORT+i``, one endpoint per robot, as each real NAO is its own NAOqi), with
the services of ``fake_naoqi`` registered on it. The world steps in real time times ``speed``:
simulated time follows ``speed * wall time since start`` (it can only fall behind, with a
warning, when the machine is too slow); an agent rehearsing against it uses the same factor
(``bt-nao run --speed``), so its clock and the simulation's run at the same rate.
"""

from __future__ import annotations

import json
import logging
import math
import threading
import time
from dataclasses import dataclass
from pathlib import Path

from bt_nao.bodies.nao_spec import PROFILES
from bt_nao.bodies.naoqi_session import load_qi, qi_error_text
from bt_nao.errors import InputError
from bt_nao.tools.fake_naoqi import FakeNao
from bt_nao.tools.sim_run import resolve_room_path
from dart_sim.noise import NOISE_LEVELS
from dart_sim.rooms import load_room
from dart_sim.world import ODOMETRY_STARTS, SimConfig, SimWorld

log = logging.getLogger(__name__)

HOST = "127.0.0.1"  # loopback only: the fake never listens on another address
LAG_WARNING = 1.0  # simulated seconds behind schedule before warning once


@dataclass
class NaoqiSimOptions:
    """The flags of ``bt-nao naoqi-sim``."""

    room: str | None = None
    resolution: float = 0.02
    robots: int = 2
    port: int = 9559
    speed: float = 1.0
    seed: int = 0
    noise: bool = True
    noise_level: str = "default"
    sonar_profile: str = "source"
    odometry_start: str = "seeded"
    max_time: float | None = None  # simulated seconds, then the server ends (None: until stopped)
    out: str | None = None  # a JSON file written at the end: the robots' endpoints, start and final poses

    def validate(self) -> None:
        if not 1 <= self.robots <= 8:
            raise InputError(f"--robots: must be 1 to 8, got {self.robots}")
        if self.port != 0 and not 1024 <= self.port <= 65535 - self.robots:
            raise InputError(f"--port: must be 1024 to {65535 - self.robots} (one port per robot from it) "
                             f"or 0 (any free ports), got {self.port}")
        if not (math.isfinite(self.speed) and self.speed > 0):
            raise InputError(f"--speed: must be a positive number, got {self.speed}")
        if self.noise_level not in NOISE_LEVELS:
            raise InputError(f"--noise-level: must be one of {', '.join(NOISE_LEVELS)}, got {self.noise_level!r}")
        if self.sonar_profile not in PROFILES:
            raise InputError(f"--sonar-profile: must be one of {', '.join(PROFILES)}, got {self.sonar_profile!r}")
        if self.odometry_start not in ODOMETRY_STARTS:
            raise InputError(f"--odometry-start: must be one of {', '.join(ODOMETRY_STARTS)}, got {self.odometry_start!r}")
        if self.max_time is not None and not (math.isfinite(self.max_time) and self.max_time > 0):
            raise InputError(f"--max-time: must be a positive number of simulated seconds, got {self.max_time}")
        if self.out is not None and not Path(self.out).parent.is_dir():
            raise InputError(f"--out {self.out}: directory {Path(self.out).parent} does not exist")


class NaoqiSim:
    """The served world. ``endpoints`` maps each robot's name to its URL; ``run`` steps until
    ``stop`` is set or ``max_time``; ``close`` ends every session."""

    def __init__(self, opts: NaoqiSimOptions) -> None:
        opts.validate()
        qi = load_qi()
        self.opts = opts
        room = load_room(resolve_room_path(opts.room), resolution=opts.resolution)
        config = SimConfig(noise=opts.noise, sonar_profile=opts.sonar_profile,
                           odometry_start=opts.odometry_start).with_noise_level(opts.noise_level)
        self.world = SimWorld(room, opts.robots, seed=opts.seed, config=config)
        self.lock = threading.RLock()
        self.fakes = {body.name: FakeNao(body, self.lock) for body in self.world.bodies}
        self.start_poses = {name: self.world.true_pose(name) for name in self.fakes}
        self.endpoints: dict[str, str] = {}
        self._sessions = []
        try:
            for i, (name, fake) in enumerate(self.fakes.items()):
                url = f"tcp://{HOST}:{opts.port + i if opts.port else 0}"
                session = qi.Session()
                try:
                    session.listenStandalone(url)
                except RuntimeError as exc:
                    raise RuntimeError(f"{name}: cannot listen on {url} (port in use?): {qi_error_text(exc)}") from None
                self._sessions.append(session)
                url = next(e for e in session.endpoints() if e.startswith(f"tcp://{HOST}:"))
                for service, obj in fake.services().items():
                    session.registerService(service, obj)
                self.endpoints[name] = url
        except Exception:
            self.close()
            raise
        self.lag_warned = False

    def step(self) -> None:
        """One world step, then the moveTo calls of ended motions complete."""
        with self.lock:
            self.world.step()
            for fake in self.fakes.values():
                fake.settle()

    def run(self, stop: threading.Event | None = None) -> None:
        """Step at ``speed`` times real time until ``stop`` is set or ``max_time`` is reached."""
        stop = stop or threading.Event()
        dt, speed = self.world.config.step, self.opts.speed
        start = time.monotonic()
        while not stop.is_set():
            if self.opts.max_time is not None and self.world.time >= self.opts.max_time:
                return
            due = (time.monotonic() - start) * speed
            if self.world.time + dt <= due:
                self.step()
                if not self.lag_warned and due - self.world.time > LAG_WARNING:
                    self.lag_warned = True
                    log.warning("naoqi-sim: %.1f simulated s behind schedule: the machine cannot keep "
                                "--speed %g; the rehearsal runs slower than asked", due - self.world.time, speed)
            else:
                stop.wait(min(0.05, (self.world.time + dt - due) / speed))

    def summary(self) -> dict:
        """The robots' endpoints, start and final poses in the room and the distance each walked."""
        with self.lock:
            return {
                "room": self.world.room.name,
                "sim_time_s": round(self.world.time, 3),
                "robots": [
                    {"name": name, "url": self.endpoints.get(name, ""),
                     "start_pose": list(self.start_poses[name]),
                     "final_pose": list(self.world.true_pose(name)),
                     "path_length_m": round(self.world.path_length(name), 3)}
                    for name in self.fakes
                ],
            }

    def write_summary(self) -> None:
        if self.opts.out:
            Path(self.opts.out).write_text(json.dumps(self.summary(), indent=2) + "\n")

    def close(self) -> None:
        """End every session; pending moveTo calls complete first (no promise is left unset)."""
        with self.lock:
            for fake in self.fakes.values():
                fake.stop_move()
        for session in self._sessions:
            try:
                session.close()
            except RuntimeError as exc:
                log.debug("naoqi-sim: closing a session: %s", exc)
        self._sessions = []
