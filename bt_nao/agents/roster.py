"""What the control agent knows of each robot, from what it heard, and who fell silent.

Pure bookkeeping on a clock the caller passes in (simulated seconds in ``bt-nao sim``, wall
seconds in a process of its own): no bus here, so the lost/back rule is testable on its own. A
robot is *lost* once nothing was heard from it for ``lost_timeout`` seconds and *back* as soon
as it speaks again; a robot the team names but never heard is neither (``heard`` is False).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from bt_nao.msgs.bt_nao_msgs import robot_pose_t, tree_status_t


@dataclass
class RobotView:
    """One robot as heard: lifecycle state, map pose, battery, stopped or not, last tree."""

    name: str
    last_heard: float = -math.inf
    state: str = ""
    pose: tuple[float, float, float] | None = None  # map frame, once the robot has one
    battery: float | None = None  # 0 to 1, None where the body does not know it
    stopped: bool = False
    lost: bool = False
    tree_ticks: int = 0
    tree: tree_status_t | None = None  # the whole tree as last reconstructed (full form)

    @property
    def heard(self) -> bool:
        return self.last_heard > -math.inf

    def describe(self, now: float) -> str:
        """One status line: ``nao1: MoveDiscover at (1.20, 0.35) heading 90 deg, battery 80%``."""
        if not self.heard:
            return f"{self.name}: not heard yet"
        parts = [self.state or "state unknown"]
        if self.stopped:
            parts[0] += " (stopped)"
        if self.pose is not None:
            x, y, theta = self.pose
            parts.append(f"at ({x:.2f}, {y:.2f}) heading {math.degrees(theta):.0f} deg")
        else:
            parts.append("map frame not fixed yet")
        if self.battery is not None:
            parts.append(f"battery {self.battery:.0%}")
        if self.lost:
            parts.append(f"LOST: silent for {now - self.last_heard:.1f} s")
        return f"{self.name}: " + ", ".join(parts)


@dataclass
class Roster:
    """Every robot's view; ``heard(name, now)`` on anything from it, ``check(now)`` for the
    robots that just went lost or came back."""

    team: list[str] = field(default_factory=list)
    lost_timeout: float = 3.0

    def __post_init__(self) -> None:
        self.robots: dict[str, RobotView] = {name: RobotView(name) for name in self.team}

    def view(self, name: str) -> RobotView:
        """The view of ``name``, created for a robot we were not told of (it joined)."""
        if name not in self.robots:
            self.robots[name] = RobotView(name)
        return self.robots[name]

    def heard(self, name: str, now: float) -> RobotView:
        view = self.view(name)
        view.last_heard = max(view.last_heard, now)
        return view

    def on_pose(self, msg: robot_pose_t, now: float) -> None:
        view = self.heard(msg.sender, now)
        view.state = msg.state
        view.stopped = msg.stopped
        view.battery = float(msg.battery) if msg.battery >= 0 else None
        if msg.map_valid:
            view.pose = (msg.map_pose.x, msg.map_pose.y, msg.map_pose.theta)

    def check(self, now: float) -> tuple[list[str], list[str]]:
        """(robots lost since the last check, robots back since the last check)."""
        lost, back = [], []
        for view in self.robots.values():
            silent = view.heard and now - view.last_heard > self.lost_timeout
            if silent and not view.lost:
                view.lost = True
                lost.append(view.name)
            elif not silent and view.lost:
                view.lost = False
                back.append(view.name)
        return lost, back

    def reachable(self, names: list[str] | None = None) -> list[str]:
        """The robots among ``names`` (default: all) that are heard and not lost."""
        views = self.robots.values() if names is None else [self.robots[n] for n in names if n in self.robots]
        return sorted(v.name for v in views if v.heard and not v.lost)
