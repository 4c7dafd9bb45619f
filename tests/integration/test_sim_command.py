"""``bt-nao sim`` as a user runs it: a real process, real LCM over UDP multicast (ttl=0)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from bt_nao.map import load_map_yaml

BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


def bt_nao(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*BT_NAO, *args], capture_output=True, text=True, timeout=timeout)


@pytest.mark.slow
def test_sim_over_lcm_writes_every_output_and_replays_to_the_same_map(tmp_path, lcm_url):
    """All real parts: UDP multicast between the agents, every sonar ray cast by DART."""
    out = tmp_path / "run"
    done = bt_nao("sim", "--no-noise", "--quiet", "--lcm-url", lcm_url, "--sonar-backend", "dart", "--out", str(out))
    assert done.returncode == 0, done.stderr
    stats = json.loads((out / "stats.json").read_text())
    for key in ("room", "robots", "policy", "seed", "finished", "map_frame", "sim_time_s", "wall_time_s",
                "coverage", "coverage_curve", "per_robot", "messages"):
        assert key in stats, key
    assert stats["robots"] == 2 and stats["policy"] == "coordinated" and stats["room"] == "default"
    assert stats["bus"] == "lcm" and stats["messages"]["count"] > 0
    assert stats["finished"] and stats["coverage"] >= 0.98
    # The recorded run, replayed without a network, rebuilds the control agent's map exactly.
    replayed = tmp_path / "replayed"
    done = bt_nao("replay", str(out / "run.lcmlog"), "--map-out", str(replayed))
    assert done.returncode == 0, done.stderr
    assert load_map_yaml(replayed / "map.yaml") == load_map_yaml(out / "map.yaml")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--robots", "9"], "--robots"),
        (["--policy", "greedy"], "--policy"),
        (["--room", "no/such/room.json"], "no/such/room.json"),
        (["--odometry-start", "random"], "--odometry-start"),
        (["--policy-tuning", "moving_reach"], "--policy-tuning"),
        (["--policy-tuning", "no_such_field=1"], "no_such_field"),
        (["--policy-tuning", "moving_reach=far"], "moving_reach"),
    ],
)
def test_bad_usage_exits_2_with_one_line(tmp_path, args, needle):
    done = bt_nao("sim", "--quiet", "--out", str(tmp_path / "x"), *args, timeout=60)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, lines
    assert needle in lines[0]


def test_malformed_room_names_the_field(tmp_path):
    room = tmp_path / "bad.json"
    room.write_text(json.dumps({"outline": [[0, 0], [4, 0], [4, 4], [0, 4]],
                                "boxes": [{"center": [1, 1], "size": [-0.5, 0.5]}]}))
    done = bt_nao("sim", "--quiet", "--room", str(room), "--out", str(tmp_path / "x"), timeout=60)
    assert done.returncode == 2
    assert "boxes[0].size" in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1


def test_policy_tuning_reaches_the_robots_and_stats_json(tmp_path):
    out = tmp_path / "run"
    done = bt_nao("sim", "--no-noise", "--quiet", "--bus", "loopback", "--max-sim-time", "200", "--out", str(out),
                  "--policy-tuning", "moving_reach=1.5", timeout=120)
    assert done.returncode == 0, done.stderr
    stats = json.loads((out / "stats.json").read_text())
    assert stats["policy_tuning"] == {"moving_reach": "1.5"}
    # the override reached the robots: the runs are deterministic, so without it the two maps
    # would be the same; with it the coordinated policy also marks on the move
    plain = tmp_path / "plain"
    done = bt_nao("sim", "--no-noise", "--quiet", "--bus", "loopback", "--max-sim-time", "200", "--out", str(plain),
                  timeout=120)
    assert done.returncode == 0, done.stderr
    assert json.loads((plain / "stats.json").read_text())["policy_tuning"] == {}
    assert load_map_yaml(plain / "map.yaml") != load_map_yaml(out / "map.yaml")
