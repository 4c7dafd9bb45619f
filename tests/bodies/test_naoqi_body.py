"""The NAOqi body against the fake NAOqi of ``naoqi-sim``, in one process but through libqi on
loopback: what the body reads and commands must be what the simulated NAO behind it does."""

from __future__ import annotations

import math
import socket
import threading
import time

import pytest
import qi

from bt_nao.bodies.nao_spec import nao_spec
from bt_nao.bodies.naoqi import NaoqiBody
from bt_nao.bodies.naoqi_keys import BATTERY, FALLEN
from bt_nao.bodies.naoqi_session import NaoqiError, NaoqiSession, check_url
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D, wrap_angle
from bt_nao.tools.naoqi_sim import NaoqiSim, NaoqiSimOptions

SPEED = 20.0
TINY = "tests/behaviours/rooms/tiny.json"


class Served:
    """A naoqi-sim world stepping in a thread, and one started body on robot nao1."""

    def __init__(self, robots: int = 1, noise: bool = False) -> None:
        self.sim = NaoqiSim(NaoqiSimOptions(room=TINY, robots=robots, port=0, speed=SPEED, noise=noise,
                                            odometry_start="zero"))
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self.sim.run, args=(self.stop,), daemon=True)
        self.thread.start()
        self.fake = self.sim.fakes["nao1"]
        self.url = self.sim.endpoints["nao1"]
        self.body = NaoqiBody("nao1", NaoqiSession(self.url), nao_spec("source"), clock=lambda: time.time() * SPEED)
        self.body.start()

    def until(self, condition, timeout: float = 10.0) -> bool:
        """Refresh the body (as the agent's loop does) until ``condition()``."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.body.refresh()
            if condition():
                return True
            time.sleep(0.005)
        return False

    def true_pose(self) -> Pose2D:
        with self.sim.lock:
            return self.sim.world.true_pose("nao1")

    def close(self) -> None:
        self.body.close()
        self.stop.set()
        self.thread.join(5)
        self.sim.close()


@pytest.fixture
def served():
    s = Served()
    yield s
    s.close()


def test_start_stiffens_stands_inits_the_walk_and_subscribes_the_sonar(served):
    assert served.fake.calls[:2] == ["wakeUp", "moveInit"]
    assert served.fake.awake and served.fake.posture == "StandInit"
    assert served.fake.sonar_subscribers == {"bt_nao"}
    served.body.close()
    assert not served.fake.awake and served.fake.calls[-1] in ("rest", "stopMove")
    assert "rest" in served.fake.calls and served.fake.sonar_subscribers == set()


def test_walk_is_asynchronous_and_its_odometry_is_the_bodys(served):
    start = served.true_pose()
    served.body.walk(0.3)
    assert not served.body.motion_done()  # returned at once, the motion runs
    assert served.until(served.body.motion_done)
    moved = start.inverse() * served.true_pose()
    assert moved.x == pytest.approx(0.3, abs=1e-6) and abs(moved.y) < 1e-6
    assert served.body.odometry() == pytest.approx(tuple(served.fake.body.odometry()), abs=1e-6)
    assert served.body.odometry().x == pytest.approx(0.3, abs=1e-5)  # zero odometry start
    assert not served.body.bumped()
    assert served.fake.calls[-1] == "moveTo 0.3 0 0"


def test_turn_moves_the_gyro_and_its_heading(served):
    heading = served.body.yaw_angle()
    rates = []
    served.body.turn(math.pi / 2)
    assert served.until(lambda: rates.append(served.body.yaw_rate()) or served.body.motion_done())
    assert max(rates) == pytest.approx(0.5, abs=0.05)  # the NAO's turn rate, seen by the gyro key
    assert wrap_angle(served.body.yaw_angle() - heading) == pytest.approx(math.pi / 2, abs=1e-3)
    assert served.true_pose().theta == pytest.approx(math.pi / 2, abs=1e-6)
    assert served.until(lambda: abs(served.body.yaw_rate()) < 1e-9)  # standing again


def test_battery_is_the_charge_almemory_reports(served):
    assert served.until(lambda: served.body.battery() == pytest.approx(1.0))
    served.fake.memory[BATTERY] = 0.42
    assert served.until(lambda: served.body.battery() == pytest.approx(0.42))
    served.fake.memory[BATTERY] = -1.0  # no reading: unknown, not a negative charge
    assert served.until(lambda: served.body.battery() is None)


def test_sonar_reading_is_the_simulated_nao_s(served):
    served.until(lambda: False, timeout=0.3)
    reading, truth = served.body.sonar(), served.fake.body.sonar()
    assert reading.echoes == truth.echoes and reading.presence == truth.presence
    assert reading.echoes["left"] and not reading.presence["left"]  # the walls of a 2 m room are in range
    stamp = reading.stamp
    served.until(lambda: served.body.sonar().stamp > stamp, timeout=1.0)
    assert served.body.sonar().stamp - stamp >= 0.1 - 1e-6  # a new reading at most every 0.1 s


def test_a_bump_stops_the_walk_and_sets_bumped(served):
    served.body.walk(3.0)  # the wall is 1 m ahead
    assert served.until(served.body.motion_done, timeout=20.0)
    assert served.body.bumped()
    assert served.fake.body.motion_done()
    assert 0.7 < served.true_pose().x < 1.86  # stopped at the wall, not through it
    served.body.turn(math.pi)  # the next command clears the flag
    assert not served.body.bumped()


def test_stop_stops_the_robot_at_once(served):
    served.body.walk(0.8)
    served.until(lambda: served.true_pose().x > 1.05)
    served.body.stop()
    assert served.body.motion_done()
    time.sleep(0.1)
    with served.sim.lock:
        assert served.fake.body.motion_done()
        x = served.true_pose().x
    time.sleep(0.2)
    assert served.true_pose().x == x < 1.5  # it does not walk on
    assert served.fake.calls[-1] == "stopMove"


def test_a_fall_stops_the_motion_and_refuses_commands_until_the_robot_stands(served):
    other = qi.Session()
    other.connect(served.url)
    memory, posture = other.service("ALMemory"), other.service("ALRobotPosture")
    served.body.walk(0.8)
    served.until(lambda: served.true_pose().x > 1.05)
    memory.insertData(FALLEN, 1.0)  # the fake has no fall manager: only the body can stop it
    assert served.until(lambda: served.body.fallen and served.body.motion_done(), timeout=2.0)
    time.sleep(0.1)
    x = served.true_pose().x
    assert x < 1.5 and served.fake.body.motion_done()
    served.body.walk(0.5)
    assert served.body.motion_done()  # refused
    time.sleep(0.2)
    assert served.true_pose().x == x
    assert posture.goToPosture("StandInit", 0.5)  # stood up (the fake clears robotHasFallen)
    assert served.until(lambda: not served.body.fallen)
    served.body.walk(0.2)
    assert served.until(served.body.motion_done)
    assert served.true_pose().x == pytest.approx(x + 0.2, abs=1e-6)
    other.close()


def test_the_link_drops_the_motion_is_held_and_the_robot_is_stopped_first_on_reconnection(served):
    served.body.walk(0.8)
    served.until(lambda: served.true_pose().x > 1.05)
    port = int(served.url.rsplit(":", 1)[1])
    session = served.sim._sessions[0]
    session.close()  # the robot's NAOqi goes away (the simulated robot walks on)
    assert served.until(lambda: not served.body.link_up, timeout=3.0)
    assert not served.body.motion_done()  # held: not done while the robot cannot be reached
    calls = len(served.fake.calls)
    back = qi.Session()
    back.listenStandalone(f"tcp://127.0.0.1:{port}")
    for name, obj in served.fake.services().items():
        back.registerService(name, obj)
    served.sim._sessions[0] = back
    assert served.until(lambda: served.body.link_up and served.body.motion_done(), timeout=10.0)
    assert served.fake.calls[calls] == "stopMove"  # the first thing after reconnecting
    assert served.fake.sonar_subscribers == {"bt_nao"}
    served.body.turn(0.5)
    assert served.until(served.body.motion_done)
    assert served.true_pose().theta == pytest.approx(0.5, abs=1e-6)


def _closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_unreachable_robot_names_the_url():
    url = f"tcp://127.0.0.1:{_closed_port()}"
    with pytest.raises(NaoqiError, match=f"NAOqi at {url}: unreachable"):
        NaoqiSession(url).open(timeout=2.0)


def test_missing_service_names_the_service_and_the_url():
    server = qi.Session()
    server.listenStandalone("tcp://127.0.0.1:0")
    url = server.endpoints()[0]

    class Motion:
        def stopMove(self) -> None:  # noqa: N802
            pass

    server.registerService("ALMotion", Motion())
    server.registerService("ALMemory", Motion())
    try:
        with pytest.raises(NaoqiError, match=f"NAOqi at {url}: service ALSonar missing"):
            NaoqiSession(url).open(timeout=2.0)
    finally:
        server.close()


@pytest.mark.parametrize("url", ["http://127.0.0.1:9559", "tcp://127.0.0.1", "tcp://127.0.0.1:0", "127.0.0.1:9559",
                                 "tcp://127.0.0.1:99999", ""])
def test_bad_url_is_input_error_naming_it(url):
    with pytest.raises(InputError, match="--url"):
        check_url(url)


def test_naoqi_29_url_needs_user_and_token_and_is_accepted_with_them():
    with pytest.raises(InputError, match="--token"):
        check_url("tcps://127.0.0.1:9503")
    with pytest.raises(InputError, match="--user"):
        check_url("tcps://127.0.0.1:9503", token="secret")
    assert check_url("tcps://127.0.0.1:9503", "nao", "secret") == "tcps://127.0.0.1:9503"
    url = f"tcps://127.0.0.1:{_closed_port()}"
    with pytest.raises(NaoqiError, match=f"NAOqi at {url}: unreachable"):
        NaoqiSession(url, "nao", "secret").open(timeout=2.0)


def test_a_stop_order_on_the_bus_stops_the_naoqi_robot_at_once(served):
    """The chat's ``stop`` as the robot agent receives it (a control_t on BTNAO_CONTROL)."""
    from bt_nao.agents.robot import AgentConfig, RobotAgent
    from bt_nao.comms import channels
    from bt_nao.comms.link import Link
    from bt_nao.comms.loopback import LoopbackNetwork
    from bt_nao.localisation import LocalisationConfig
    from bt_nao.msgs.bt_nao_msgs import control_t

    network = LoopbackNetwork()
    agent = RobotAgent(served.body, Link(network.endpoint("nao1"), "nao1", clock=served.body.now),
                       AgentConfig(name="nao1", localisation=LocalisationConfig.exact_sensors()))
    control = Link(network.endpoint("control"), "control")
    served.body.walk(0.8)  # as a leaf would have
    served.until(lambda: served.true_pose().x > 1.05)
    msg = control_t()
    msg.command, msg.recipient = "stop", "all"
    control.send(channels.CONTROL, msg)
    served.body.refresh()
    agent.tick()  # the next tick handles the order
    assert agent.paused and served.body.motion_done()
    time.sleep(0.1)
    x = served.true_pose().x
    time.sleep(0.2)
    assert served.true_pose().x == x < 1.5 and served.fake.calls[-1] == "stopMove"


def test_naoqi_sim_keeps_to_its_speed_factor():
    """Simulated time follows speed x wall time: never ahead of it (the agents' clock, ``bt-nao
    run --speed``, is exactly that), behind it only as far as the machine is slow."""
    from bt_nao.tools.agent_run import scaled_wall_clock

    sim = NaoqiSim(NaoqiSimOptions(room=TINY, robots=1, port=0, speed=4.0, noise=False))
    stop = threading.Event()
    thread = threading.Thread(target=sim.run, args=(stop,), daemon=True)
    clock = scaled_wall_clock(4.0)
    start, agent_start = time.monotonic(), clock()
    thread.start()
    samples = []
    try:
        for _ in range(10):
            time.sleep(0.1)
            with sim.lock:
                samples.append((sim.world.time, (time.monotonic() - start) * 4.0, clock() - agent_start))
    finally:
        stop.set()
        thread.join(5)
        sim.close()
    for sim_time, due, agent in samples:
        assert sim_time <= due + 1e-6  # never ahead of schedule
        assert agent == pytest.approx(due, abs=0.05)  # the agents' clock is the schedule
    assert samples[-1][0] >= 0.5 * samples[-1][1]  # and it keeps up, give or take a busy machine


def _replace_service(sim: NaoqiSim, name: str, obj: object) -> None:
    session = sim._sessions[0]
    session.unregisterService(next(s["serviceId"] for s in session.services() if s["name"] == name))
    session.registerService(name, obj)


def test_a_robot_that_cannot_stand_is_left_at_rest_with_a_clear_error():
    sim = NaoqiSim(NaoqiSimOptions(room=TINY, robots=1, port=0, speed=4.0, noise=False))
    fake, url = sim.fakes["nao1"], sim.endpoints["nao1"]

    class Lying:
        def goToPosture(self, name: str, speed: float) -> bool:  # noqa: N802
            return False

    try:
        _replace_service(sim, "ALRobotPosture", Lying())
        body = NaoqiBody("nao1", NaoqiSession(url), clock=time.time)
        with pytest.raises(NaoqiError, match=f"NAOqi at {url}: ALRobotPosture.goToPosture failed: "
                                             "the robot did not reach StandInit"):
            body.start()
        assert fake.calls[0] == "wakeUp" and fake.calls[-1] in ("rest", "stopMove") and "rest" in fake.calls
        assert not fake.awake  # left at rest
    finally:
        sim.close()


def test_a_slow_robot_never_blocks_a_tick():
    """ALMemory answers after 0.3 s: every refresh still returns at once, and the reading
    arrives when the robot answers."""
    sim = NaoqiSim(NaoqiSimOptions(room=TINY, robots=1, port=0, speed=4.0, noise=False))
    fake = sim.fakes["nao1"]
    memory = fake.services()["ALMemory"]

    class SlowMemory:
        def getListData(self, keys: list[str]) -> list[object]:  # noqa: N802
            time.sleep(0.3)
            return memory.getListData(keys)

        def getDataList(self, name_filter: str) -> list[str]:  # noqa: N802
            return memory.getDataList(name_filter)

        def insertData(self, key: str, value: object) -> None:  # noqa: N802
            memory.insertData(key, value)

    try:
        _replace_service(sim, "ALMemory", SlowMemory())
        body = NaoqiBody("nao1", NaoqiSession(sim.endpoints["nao1"]), clock=time.time)
        body.start()  # blocking, before the ticks: 0.3 s
        applied, longest = body._applied, 0.0
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            t0 = time.perf_counter()
            body.refresh()
            longest = max(longest, time.perf_counter() - t0)
            time.sleep(0.01)
        assert longest < 0.05  # no refresh waited for the robot
        assert 1 <= body._applied - applied <= 4  # about one read per 0.3 s came back meanwhile
        body.close()
    finally:
        sim.close()


def test_a_fall_pauses_the_agents_tree(served):
    """``bt-nao run``'s loop: the body has stopped the motion; the tree waits for a new start."""
    from bt_nao.agents.robot import AgentConfig, RobotAgent
    from bt_nao.comms.link import Link
    from bt_nao.comms.loopback import LoopbackNetwork
    from bt_nao.localisation import LocalisationConfig
    from bt_nao.tools.agent_run import RunOptions, _loop

    agent = RobotAgent(served.body, Link(LoopbackNetwork().endpoint("nao1"), "nao1", clock=served.body.now),
                       AgentConfig(name="nao1", localisation=LocalisationConfig.exact_sensors()))
    other = qi.Session()
    other.connect(served.url)
    other.service("ALMemory").insertData(FALLEN, 1.0)
    opts = RunOptions(name="nao1", url=served.url, speed=SPEED, max_time=4.0)
    result = _loop(agent, served.body, served.body.refresh, opts, threading.Event())
    other.close()
    assert result.reason == "max-time" and result.agent_time >= 4.0
    assert served.body.fallen and agent.paused
