"""Fault scenarios on the deterministic loopback bus (bt_nao.tools.fault_run), a few seeds each
in a 2 m x 2 m room with real DART bodies and the real agents; the bench
(bench/reliability_bench.py) runs every scenario over 10 seeds in the default room.

In this room a clean run (no fault, noise off) covers 0.978 of the floor: the figure the
threshold below keeps to within a percent. Every run must finish, and every copy of the map
(each live robot's and the control agent's) must end identical, cell for cell."""

from __future__ import annotations

import logging
from pathlib import Path

import pytest

from bt_nao.tools.fault_run import Event, FaultResult, Scenario, divergent_cells, run_scenario

TINY = Path(__file__).parent.parent / "behaviours" / "rooms" / "tiny.json"
KEY = b"reliability-test-team-key"
MIN_COVERAGE = 0.965  # the tiny room's clean run: 0.978


@pytest.fixture(autouse=True)
def _quiet_links():
    """The attacked runs log thousands of (rate-limited) warnings; keep the test output short."""
    logging.getLogger("bt_nao.comms.link").setLevel(logging.ERROR)
    yield
    logging.getLogger("bt_nao.comms.link").setLevel(logging.NOTSET)


def check(result: FaultResult, coverage: float = MIN_COVERAGE) -> None:
    assert result.finished, result
    assert result.converged, result
    assert result.divergent_cells == 0, result
    assert len(result.maps) >= 2
    assert result.coverage >= coverage, result


@pytest.mark.parametrize(("faults", "seed"), [
    ({"loss": 0.3}, 3),
    ({"loss": 0.1, "duplicate": 0.2, "reorder": 0.2, "delay": 0.05}, 4),
])
def test_lossy_duplicating_reordering_network(faults, seed):
    result = run_scenario(Scenario("faults", TINY, **faults), seed)
    check(result)
    assert result.lost > 0
    if "duplicate" in faults:
        assert result.duplicated > 0 and result.reordered > 0


def test_faults_at_default_noise():
    result = run_scenario(Scenario("noisy", TINY, noise=True, loss=0.1, duplicate=0.1, reorder=0.1, delay=0.02), 5)
    check(result, coverage=0.9)


def test_partition_heals_and_the_copies_converge():
    split = Event(40.0, "partition", groups=(("nao1", "control"), ("nao2",)))
    result = run_scenario(Scenario("partition", TINY, events=(split, Event(140.0, "heal"))), 1)
    check(result)
    assert result.partitioned > 1000  # both sides kept talking (and exploring) while split


def test_a_crashed_robot_rejoins_without_negotiating_again():
    events = (Event(100.0, "crash", "nao2"), Event(110.0, "restart", "nao2"))
    result = run_scenario(Scenario("crash", TINY, loss=0.1, events=events), 2)
    check(result)
    (frame1, _, _), (frame2, adopted2, state2) = result.lives["nao2"]
    assert adopted2 == result.winner  # the second life was told the result (WELCOME) ...
    assert frame2 is not None and frame2 == frame1  # ... and took the very same map frame
    assert state2 == "Finish"


def test_a_robot_lost_for_good_leaves_its_claim_to_the_others():
    result = run_scenario(Scenario("kill", TINY, events=(Event(100.0, "kill", "nao2"),)), 1)
    check(result, coverage=0.95)  # the dead body stands in the room, a little floor hidden under it
    assert set(result.maps) == {"nao1", "control"}
    target, still_held = result.orphaned["nao2"]
    assert target is not None  # it had a claim when it died ...
    assert not still_held  # ... which lapsed, so nao1 was free to take the cell


@pytest.mark.parametrize("scenario", [
    Scenario("control_late", TINY, control_late=True, events=(Event(120.0, "control_up"),)),
    Scenario("control_restart", TINY, loss=0.1, events=(Event(60.0, "control_down"), Event(100.0, "control_up"))),
], ids=lambda s: s.name)
def test_the_control_agent_rebuilds_the_whole_map(scenario):
    check(run_scenario(scenario, 1))


def test_garbage_without_a_key_is_counted_and_ignored():
    clean = run_scenario(Scenario("clean", TINY), 6)
    attacked = run_scenario(Scenario("garbage", TINY, attack_rate=5.0, events=(Event(1.0, "attack", "garbage"),)), 6)
    check(attacked)
    assert attacked.attack_packets > 10_000
    assert attacked.undecodable > attacked.attack_packets  # each heard by several agents
    assert divergent_cells(attacked.maps["control"], clean.maps["control"]) == 0


@pytest.mark.slow
def test_with_a_key_every_forgery_replay_and_alteration_is_rejected():
    clean = run_scenario(Scenario("keyed", TINY, key=KEY), 7)
    attacked = run_scenario(Scenario("forged", TINY, key=KEY, attack_rate=5.0, events=(Event(1.0, "attack", "forge"),)), 7)
    check(attacked)
    assert clean.rejected == 0
    assert attacked.rejected > 0.5 * attacked.attack_packets
    assert attacked.finish_time == clean.finish_time
    for name, clean_map in clean.maps.items():
        assert divergent_cells(attacked.maps[name], clean_map) == 0, name
