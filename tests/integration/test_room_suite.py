"""The room suite's fast subset: whole explorations of generated rooms the policies were never
tuned on, the acceptance that counts (``test_explore.py`` runs the default room and the two
HouseExpo plans, the very cases the policy's knobs were chosen on).

Rooms: ``dart_sim.generator`` with fixed seeds, one room per shape the generator has of those the
exploration-suite issue lists (L, U, two rooms joined by a door): seed 0 of the ``L`` and ``U``
kinds, and the first ``multi`` seed that joins just two rooms (5). They were chosen by that rule,
not by their numbers. Two robots, noise off, loopback bus, the coordinated and frontier policies.

The exploration-suite issue's goal is coverage >= 0.98 and false-free <= 0.5 % in every room.
Measured on this code (coverage, false-free rate, simulated time):

    room           coordinated                frontier
    gen-L-0        0.987, 0.14 %,   2079 s    0.898, 0.0 %,     3912 s
    gen-U-0        0.992, 0.10 %,   3459 s    0.806, 0.0005 %,  6753 s
    gen-multi-5    0.987, 0.020 %,  1507 s    0.938, 0.0 %,     5668 s

The coordinated policy is held to the goal since a stopped route is no longer a visit of a
target it did not reach (``NoteTargetReached``; 2026-12-15, fifth session): before, gen-L-0
ended at 0.978. Since the bodies' odometry starts at a seeded pose (issue 14), the negotiation's
winner, and so the map frame the 30 cm grid is aligned to, changes with the room: gen-U-0
frontier ends at 0.454 (nao2 wins there and the frontier policy walls itself into a pocket and
finishes; 0.787 with zero start odometry). The frontier policy is a baseline kept as it was
measured, so it is held to what holds today, the goal stated beside it, and never to a
configuration chosen because it passes.
"""

from __future__ import annotations

import pytest

from bt_nao.tools.sim_run import SimOptions, run_sim
from dart_sim.generator import generate_room, save_room

ROOMS = [("L", 0), ("U", 0), ("multi", 5)]
GOAL_COVERAGE = 0.98  # the exploration-suite issue's goal, per room: the coordinated policy is held to it
MAX_FALSE_FREE = 0.005  # ... and its false-free bound, per room, for every policy
FRONTIER_MIN_COVERAGE = 0.45  # what holds today (worst: gen-U-0, 0.454); not the goal


def explore_generated(tmp_path, kind: str, seed: int, policy: str) -> dict:
    room = generate_room(seed, kind)
    path = tmp_path / f"{room.name}.json"
    save_room(room, path)
    run = run_sim(SimOptions(room=str(path), robots=2, policy=policy, seed=0, noise=False, bus="loopback",
                             quiet=True, out=str(tmp_path / "run")))
    stats = run.stats
    assert stats["room"] == room.name and stats["robots"] == 2 and stats["policy"] == policy
    assert stats["finished"], f"{room.name} {policy}: not finished at {stats['sim_time_s']} s: {stats['per_robot']}"
    assert all(r["final_state"] == "Finish" for r in stats["per_robot"]), stats["per_robot"]
    assert stats["false_free_rate"] <= MAX_FALSE_FREE, stats
    return stats


def test_the_suite_holds_one_room_of_each_shape_and_two_rooms_joined_by_a_door():
    kinds = [kind for kind, _ in ROOMS]
    assert kinds == ["L", "U", "multi"]
    two_rooms = generate_room(5, "multi")
    # two rooms side by side: 12 outline corners (8 of the rooms, 4 of the door's jambs), and
    # the first multi seed that gives that
    assert len(two_rooms.outline) == 12
    assert all(len(generate_room(seed, "multi").outline) > 12 for seed in range(5))


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "seed"), ROOMS, ids=[f"{k}-{s}" for k, s in ROOMS])
def test_coordinated_explores_generated_rooms_to_the_goal(tmp_path, kind, seed):
    stats = explore_generated(tmp_path, kind, seed, "coordinated")
    assert stats["coverage"] >= GOAL_COVERAGE, stats


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "seed"), ROOMS, ids=[f"{k}-{s}" for k, s in ROOMS])
def test_frontier_finishes_generated_rooms_without_false_free(tmp_path, kind, seed):
    stats = explore_generated(tmp_path, kind, seed, "frontier")
    assert stats["coverage"] >= FRONTIER_MIN_COVERAGE, stats
