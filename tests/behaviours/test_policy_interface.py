"""The policies behind their one declared interface: every policy implements every hook of
``Policy``; names, lifecycle states and tuning each have one source; what a pick hands on
travels on ports (real SimBody, noise off)."""

from __future__ import annotations

import inspect
import math
from dataclasses import fields
from pathlib import Path

import pytest
from bt_helpers import context, get_key, load, run, set_key, tree_file, world
from py_trees.common import Status
from test_subtrees_sim import Recorder

from bt_nao.agents.robot import LIFECYCLE_STATES, AgentConfig
from bt_nao.behaviours.loader import lifecycle_states
from bt_nao.behaviours.policy import Pick, Policy
from bt_nao.behaviours.tuning import PublishRates, Tuning
from bt_nao.errors import InputError
from bt_nao.geometry import Pose2D
from bt_nao.map import apply
from bt_nao.map.updates import MapUpdate, UpdateKind
from bt_nao.policies import DEFAULT_POLICY, POLICIES, POLICY_NAMES, make_policy
from bt_nao.tools import sim_run
from bt_nao.tools.cli import build_parser

HOOKS = [name for name, value in vars(Policy).items() if inspect.isfunction(value) and not name.startswith("_")]
ATTRIBUTES = [name for name in Policy.__annotations__]


def test_the_protocol_names_the_hooks_and_attributes_the_leaves_use() -> None:
    assert sorted(HOOKS + [a for a in ATTRIBUTES if a != "name"]) == sorted(
        ["skip_survey", "survey_plan", "survey_update", "side_marks", "moving_marks", "choose_direction", "pick_target", "claim",
         "release", "stop_distance", "obstacle_gaps", "obstacle_reach", "walk_on_known_free", "passable", "stop_at",
         "avoids_stopped_steps"])
    # every hook is asked by some leaf, through ctx.policy: none is declared and never used
    leaves = "".join(p.read_text() for p in Path("bt_nao/behaviours").glob("*.py"))
    for hook in HOOKS + ["passable", "stop_at", "avoids_stopped_steps"]:
        assert f"policy.{hook}" in leaves, hook


@pytest.mark.parametrize("name", POLICY_NAMES)
def test_every_policy_implements_every_hook_with_the_protocols_signature(name: str) -> None:
    policy = make_policy(name)
    assert policy.name == name
    for attr in ATTRIBUTES:
        assert hasattr(policy, attr), (name, attr)
    for hook in HOOKS:
        want = list(inspect.signature(getattr(Policy, hook)).parameters)[1:]
        got = list(inspect.signature(getattr(policy, hook)).parameters)
        assert got == want, (name, hook)


def test_policy_names_and_the_default_have_one_source() -> None:
    sim = build_parser()._subparsers._group_actions[0].choices["sim"]
    action = next(a for a in sim._actions if a.dest == "policy")
    assert tuple(action.choices) == POLICY_NAMES == tuple(POLICIES)
    assert action.default == DEFAULT_POLICY == sim_run.SimOptions().policy == AgentConfig("nao1").policy
    assert sim_run.POLICIES is POLICY_NAMES
    with pytest.raises(InputError, match="--policy: must be one of seed, frontier, coordinated"):
        sim_run.SimOptions(policy="greedy").validate()


def test_lifecycle_states_are_read_from_the_tree_file(tmp_path) -> None:
    # the list the agent once wrote out by hand, now read from trees/explore.xml
    assert LIFECYCLE_STATES == ("Initial", "Negotiate", "CorrectFrame", "MoveDiscover", "Obstacle", "Survey",  # noqa: SIM300
                                "ChooseDirection", "SpiralSearch", "Route", "FollowRoute", "Finish")
    # a tree file with one more BehaviorTree has one more state: nothing mirrors the XML by hand
    extra = tree_file(tmp_path, '<BehaviorTree ID="Dance"><TurnBy name="Spin" angle="1.0"/></BehaviorTree>', "Explore")
    assert lifecycle_states(extra) == (*LIFECYCLE_STATES, "Dance")


def test_each_tuning_holds_its_own_numbers() -> None:
    leaves = {f.name for f in fields(Tuning)}
    rates = {f.name for f in fields(PublishRates)}
    assert rates == {"pose_period", "status_period", "status_min_interval", "status_full_period",
                     "walls_period"} and not leaves & rates
    for name in POLICY_NAMES:
        own = {f.name for f in fields(make_policy(name).tuning)}
        assert not own & leaves and not own & rates, name
    assert make_policy("coordinated").tuning.stop_distance == 0.20
    assert make_policy("seed").tuning.stop_distance == make_policy("frontier").tuning.stop_distance == 0.30
    assert not hasattr(make_policy("seed").tuning, "claim_ttl")


def test_policy_tuning_is_overridden_by_name_with_one_line_errors() -> None:
    assert make_policy("coordinated", {"claim_ttl": "5"}).tuning.claim_ttl == 5.0
    assert make_policy("frontier", {"block": 4}).tuning.block == 4
    with pytest.raises(InputError, match="policy seed: unknown tuning field 'claim_ttl'"):
        make_policy("seed", {"claim_ttl": 5})
    with pytest.raises(InputError, match="tuning.distance_weight: must be >= 0"):
        make_policy("coordinated", {"distance_weight": -1})
    with pytest.raises(InputError, match="policy frontier: min_frontier: expected a number"):
        make_policy("frontier", {"min_frontier": "wide"})
    with pytest.raises(InputError, match="agent config 'nao1'.*unknown tuning field 'bogus'"):
        AgentConfig("nao1", policy_tuning={"bogus": 1})


def test_a_pick_reaches_the_claim_and_the_route_on_ports_not_on_the_context(tmp_path) -> None:
    # A robot walled into its own cell by obstacle marks (each neighbour 93 % free, one 2 cm
    # obstacle strip): the coordinated pick opens those cells, and only a route that is handed
    # them leaves the cell. The claim carries the pick's utility.
    w = world("tiny", poses=[Pose2D(0.9, 0.9, 0.0)])
    ctx = context(w, policy="coordinated")
    ctx.outbox = Recorder()
    apply(ctx.map, MapUpdate(UpdateKind.FREE_POSITION, Pose2D(0.9, 0.9, 0.0), width=0.3, length=0.3))
    for theta in (0.0, math.pi / 2, math.pi, -math.pi / 2):
        apply(ctx.map, MapUpdate(UpdateKind.OBSTACLE, Pose2D(0.9, 0.9, theta), d_left=0.43, d_right=0.43,
                                 width=0.3, length=0.3, reach=0.02))
    pick = make_policy("coordinated").pick_target(ctx)
    assert isinstance(pick, Pick) and pick.opened
    path = tree_file(tmp_path, '<BehaviorTree ID="PickAndPlan"><Sequence name="PickAndPlan">'
                     '<SubTree ID="SpiralSearch" name="SpiralSearch" target="{target}" opened="{opened}"/>'
                     '<SubTree ID="Route" name="Route" target="{target}" opened="{opened}" moves="{moves}" '
                     'route_target="{route_target}"/></Sequence></BehaviorTree>', "PickAndPlan")
    tree = load(ctx, "PickAndPlan", path)
    assert run(tree, w) is Status.SUCCESS
    assert get_key(tree, "target") == pick.cell and get_key(tree, "opened") == pick.opened
    assert get_key(tree, "moves")
    assert ctx.outbox.claims[0][0] == pick.cell and ctx.outbox.claims[0][2] == pytest.approx(pick.utility)
    assert not hasattr(ctx, "opened") and not hasattr(ctx.policy, "last_utility")
    # without the opened cells the same route is impossible: the port is what let it through
    plain = tree_file(tmp_path, '<BehaviorTree ID="PlanOnly"><PlanRoute name="PlanOnly" target="{target}" '
                      'moves="{moves}" route_target="{route_target}"/></BehaviorTree>', "PlanOnly")
    lone = load(ctx, "PlanOnly", plain)
    set_key(lone, "target", pick.cell)
    assert run(lone, w) is Status.FAILURE
