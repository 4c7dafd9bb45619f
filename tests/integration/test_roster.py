"""The control agent's roster on its own: who is lost, who is back, what a pose tells."""

from __future__ import annotations

from bt_nao.agents.roster import Roster
from bt_nao.msgs.bt_nao_msgs import robot_pose_t


def pose(sender: str, battery: float = -1.0, state: str = "Survey", valid: bool = True) -> robot_pose_t:
    msg = robot_pose_t()
    msg.sender, msg.state, msg.battery, msg.map_valid = sender, state, battery, valid
    msg.map_pose.x, msg.map_pose.y, msg.map_pose.theta = 1.0, 2.0, 1.5707963
    return msg


def test_lost_after_the_timeout_exactly_and_back_on_the_next_word() -> None:
    roster = Roster(["nao1", "nao2"], lost_timeout=3.0)
    roster.on_pose(pose("nao1"), 10.0)
    assert roster.check(13.0) == ([], [])  # 3.0 s of silence is not yet more than the timeout
    assert roster.check(13.01) == (["nao1"], [])
    assert roster.check(20.0) == ([], [])  # reported once
    assert not roster.robots["nao2"].lost  # never heard: not lost, "not heard yet"
    assert roster.robots["nao2"].describe(20.0) == "nao2: not heard yet"
    assert "LOST: silent for 10.0 s" in roster.robots["nao1"].describe(20.0)
    roster.heard("nao1", 21.0)
    assert roster.check(21.0) == ([], ["nao1"])
    assert roster.reachable() == ["nao1"]


def test_a_pose_gives_state_pose_and_battery_only_when_known() -> None:
    roster = Roster([])
    roster.on_pose(pose("nao3", battery=-1.0), 1.0)  # joined unannounced; battery unknown
    view = roster.robots["nao3"]
    assert view.battery is None and view.pose == (1.0, 2.0, 1.5707963)
    assert view.describe(1.0) == "nao3: Survey, at (1.00, 2.00) heading 90 deg"
    roster.on_pose(pose("nao3", battery=0.8, valid=False), 2.0)
    assert view.battery == 0.8 and view.pose == (1.0, 2.0, 1.5707963)  # an invalid map pose keeps the last one
    assert view.describe(2.0).endswith("battery 80%")
