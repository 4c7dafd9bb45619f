"""The room suite's tool (``bench/room_suite.py``): it holds every generated shape and every
public plan, a run's JSON is a baseline a later run is set beside (same run, same digest), and
a bad room name or baseline file is one clear line, not a traceback."""

from __future__ import annotations

import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "bench"))

import room_suite  # noqa: E402

from dart_sim.generator import KINDS  # noqa: E402
from dart_sim.rooms import PACKAGED_SHARED  # noqa: E402


def test_the_suite_holds_thirty_generated_rooms_of_every_shape_and_every_public_plan() -> None:
    gen = [r for r in room_suite.SUITE if r.startswith("gen:")]
    assert len(gen) >= 30 and len(set(gen)) == len(gen)
    assert {r.split(":")[1] for r in gen} == set(KINDS)
    plans = {Path(p).name for name, p in room_suite.ROOMS.items() if p is not None}
    public = {p.name for p in (PACKAGED_SHARED / "rooms").rglob("*") if p.suffix in (".json", ".png")}
    assert public <= plans and "default" in room_suite.SUITE
    assert set(room_suite.QUICK) <= set(room_suite.SUITE)


def test_a_run_written_as_json_is_the_baseline_of_the_next(tmp_path, capsys) -> None:
    out = tmp_path / "suite.json"
    args = ["--rooms", "gen:rect:0", "--robots", "1", "--max-sim-time", "40", "-j", "1"]
    assert room_suite.main([*args, "--baseline", "none", "--json", str(out)]) == 0
    rows = json.loads(out.read_text())["rows"]
    assert [(r["room"], r["policy"], r["n"], r["noise"]) for r in rows] == [("gen:rect:0", "coordinated", 1, "off")]
    assert 0.0 < rows[0]["coverage"] < 1.0 and rows[0]["t98"] is None  # 40 s: some ground, not all
    capsys.readouterr()
    assert room_suite.main([*args, "--baseline", str(out)]) == 0
    table = capsys.readouterr().out
    line = table.strip().splitlines()[-1]  # the per-room table's one row
    assert line.rstrip().endswith("=")  # the same run made the same map the same way
    cov = f"{rows[0]['coverage']:.3f}"
    assert f"{cov} ({cov})" in line


def test_bad_names_and_files_are_one_line_errors(tmp_path, capsys) -> None:
    assert room_suite.main(["--rooms", "gen:hexagon:1", "--baseline", "none"]) == 2
    err = capsys.readouterr().err
    assert "room 'gen:hexagon:1'" in err and len(err.strip().splitlines()) == 1
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    assert room_suite.main(["--report", str(bad), "--baseline", "none"]) == 2
    assert f"{bad}: not a room-suite JSON" in capsys.readouterr().err
