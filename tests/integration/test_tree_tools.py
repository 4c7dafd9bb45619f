"""``bt-nao tree show`` of every shipped tree file in every format, and ``bt-nao tree watch --log``
stepping through a recorded run."""

from __future__ import annotations

import functools
import io
import re
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from PIL import Image

from bt_nao.behaviours.loader import build_tree, read_xml
from bt_nao.behaviours.registry import LEAVES
from bt_nao.comms import channels
from bt_nao.comms.logfile import read_log
from bt_nao.tools.sim_run import SimOptions, run_sim

REPO = Path(__file__).resolve().parents[2]
TREE_FILES = sorted((REPO / "trees").glob("*.xml"))
BT_NAO = [sys.executable, "-m", "bt_nao.tools.cli"]


def built_nodes(path: Path) -> int:
    """The reference: how many nodes py_trees builds from the file (what a robot runs)."""
    registry = {tag: functools.partial(cls, ctx=None) for tag, cls in LEAVES.items()}
    return len(list(build_tree(read_xml(path), registry, "/show_test", str(path)).iterate()))


def show(path: Path, fmt: str) -> bytes:
    done = subprocess.run([*BT_NAO, "tree", "show", str(path), "--format", fmt], capture_output=True, timeout=120)
    assert done.returncode == 0, done.stderr.decode()
    return done.stdout


def test_there_are_tree_files() -> None:
    assert TREE_FILES


@pytest.mark.parametrize("path", TREE_FILES, ids=lambda p: p.name)
def test_tree_show_renders_every_tree_file_in_every_format(path: Path) -> None:
    nodes = built_nodes(path)
    leaf_tags = {e.tag for e in ET.parse(path).iter() if e.tag in LEAVES}
    ascii_text = show(path, "ascii").decode()
    assert ascii_text.isascii() and len(ascii_text.splitlines()) == nodes
    assert all(tag in ascii_text for tag in leaf_tags)
    unicode_text = show(path, "unicode").decode()
    assert "├── " in unicode_text and "└── " in unicode_text and len(unicode_text.splitlines()) == nodes
    # children sit one level (4 characters) under their parent in both
    assert re.search(r"^\+-- .*\n\|   [+`]-- ", ascii_text, re.M)
    dot = show(path, "dot").decode()
    assert dot.startswith("digraph") and len(re.findall(r"^  n\d+ \[label=", dot, re.M)) == nodes
    assert len(re.findall(r"^  n\d+ -> n\d+;", dot, re.M)) == nodes - 1
    svg = ET.fromstring(show(path, "svg"))
    assert svg.tag.endswith("svg")
    assert len([g for g in svg.iter() if g.get("class") == "node"]) == nodes
    png = show(path, "png")
    image = Image.open(io.BytesIO(png))
    assert image.format == "PNG" and image.size[0] > 500


def test_tree_show_of_a_bad_file_is_one_line_naming_it(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text('<root BTCPP_format="4" main_tree_to_execute="T"><BehaviorTree ID="T"><Nope/></BehaviorTree></root>')
    done = subprocess.run([*BT_NAO, "tree", "show", str(bad)], capture_output=True, text=True, timeout=60)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "bad.xml" in done.stderr and "Nope" in done.stderr


def test_tree_watch_log_steps_through_a_recorded_runs_tree_history(tmp_path) -> None:
    run = run_sim(SimOptions(bus="loopback", noise=False, quiet=True, max_sim_time=60.0, out=str(tmp_path / "run")))
    log = run.out_dir / "run.lcmlog"
    events = [e for e in read_log(log) if e.channel == channels.tree_channel("nao1")]
    assert len(events) >= 5
    done = subprocess.run([*BT_NAO, "tree", "watch", "--log", str(log), "--robot", "nao1"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    steps = done.stdout.split("t = ")[1:]
    assert len(steps) == len(events)  # the robot's first message is a full snapshot: every one is a step
    times = [float(step.split(" s\n")[0]) for step in steps]
    assert times == sorted(times) and times[-1] <= 60.0 + 1
    nodes = built_nodes(REPO / "trees" / "explore.xml")
    for step in steps:
        lines = step.splitlines()
        assert lines[1].startswith("nao1  tick ") and sum(1 for line in lines if "] " in line) == nodes
        assert "nao2  tick" not in step
    running = [next((m.group(1) for m in re.finditer(r"\[\*\] (\w+)\.\1 ", step)), None) for step in steps]
    seen = [state for k, state in enumerate(running) if state and state not in running[:k]]
    # the lifecycle as the XML orders it: the first walk, then the first survey
    assert "MoveDiscover" in seen and "Survey" in seen and seen.index("MoveDiscover") < seen.index("Survey"), seen
