"""Loading trees: the shipped file is valid and readable; bad trees give one clear InputError."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from bt_nao.behaviours.loader import check_file, default_tree_path, read_xml
from bt_nao.behaviours.registry import LEAVES
from bt_nao.errors import InputError
from bt_nao.tools.cli import main

LIFECYCLE = ["Explore", "Negotiate", "CorrectFrame", "MoveDiscover", "Obstacle", "Survey",
             "ChooseDirection", "SpiralSearch", "Route", "FollowRoute", "Finish"]


def test_shipped_tree_has_one_tree_per_lifecycle_state() -> None:
    ids = check_file(default_tree_path())
    assert ids[0] == "Explore"
    assert sorted(ids) == sorted(LIFECYCLE)


def test_every_leaf_type_is_used_by_the_shipped_tree() -> None:
    tags = {e.tag for e in read_xml(default_tree_path()).iter()}
    assert set(LEAVES) <= tags


def write(tmp_path: Path, body: str, main_tree: str = "A", fmt: str = "4") -> Path:
    path = tmp_path / "t.xml"
    path.write_text(f'<root BTCPP_format="{fmt}" main_tree_to_execute="{main_tree}">{body}</root>')
    return path


GOOD_LEAF = '<TurnBy name="t" angle="1.0"/>'

BAD_TREES = [
    # (body, main tree, words the message must contain)
    (f"<BehaviorTree ID='A'><Sequence name='s'>{GOOD_LEAF}", "A", ["line 1", "malformed XML"]),
    (f"<BehaviorTree ID='B'>{GOOD_LEAF}</BehaviorTree>", "A", ["main_tree_to_execute 'A'"]),
    ("<BehaviorTree ID='A'><Walk name='w'/></BehaviorTree>", "A", ["tree 'A'", "<Walk", "unknown node type"]),
    ("<BehaviorTree ID='A'><TurnBy name='t' angel='1'/></BehaviorTree>", "A", ["<TurnBy name='t'>", "'angel'", "angle"]),
    ("<BehaviorTree ID='A'><TurnBy name='t'/></BehaviorTree>", "A", ["<TurnBy name='t'>", "required input port 'angle'"]),
    ("<BehaviorTree ID='A'><TurnBy name='t' angle='left'/></BehaviorTree>", "A", ["port 'angle'", "'left' is not a float"]),
    ("<BehaviorTree ID='A'><TurnBy name='t' angle='{a'/></BehaviorTree>", "A", ["malformed key"]),
    ("<BehaviorTree ID='A'><Sequence name='s'><NextMove name='n' moves='{x}'/><TurnBy name='t' angle='{x}'/>"
     "</Sequence></BehaviorTree>", "A", ["<TurnBy name='t'>", "{x} as float", "NextMove 'n'", "list"]),
    ("<BehaviorTree ID='A'><WalkDiscover name='w' blocked='true'/></BehaviorTree>", "A", ["output port 'blocked'", "{key}"]),
    ("<BehaviorTree ID='A'><MarkWalkedFree name='m' walked_from='0' walked_to='{b}'/></BehaviorTree>", "A",
     ["port 'walked_from'", "Pose2D", "cannot take the constant"]),
    (f"<BehaviorTree ID='A'><Inverter name='i'>{GOOD_LEAF}{GOOD_LEAF}</Inverter></BehaviorTree>", "A",
     ["decorator <Inverter>", "exactly one child", "found 2"]),
    (f"<BehaviorTree ID='A'><Repeat name='r'>{GOOD_LEAF}</Repeat></BehaviorTree>", "A", ["required attribute 'num_success'"]),
    (f"<BehaviorTree ID='A'><Repeat name='r' num_success='often'>{GOOD_LEAF}</Repeat></BehaviorTree>", "A",
     ["'num_success' must be int"]),
    ("<BehaviorTree ID='A'><SubTree ID='Missing' name='m'/></BehaviorTree>", "A", ["SubTree ID 'Missing'"]),
    ("<BehaviorTree ID='A'><SubTree ID='B' name='b'/></BehaviorTree><BehaviorTree ID='B'><SubTree ID='A' name='a'/>"
     "</BehaviorTree>", "A", ["SubTree recursion", "A -> B -> A"]),
    (f"<BehaviorTree ID='A'><Sequence name='s'/></BehaviorTree><BehaviorTree ID='B'>{GOOD_LEAF}</BehaviorTree>", "A",
     ["<Sequence name='s'>", "at least one child"]),
    (f"<BehaviorTree ID='A'>{GOOD_LEAF}{GOOD_LEAF}</BehaviorTree>", "A", ["exactly one root node"]),
    (f"<BehaviorTree ID='A'><Sequence name='s' memory='maybe'>{GOOD_LEAF}</Sequence></BehaviorTree>", "A",
     ["memory must be true or false"]),
    ("<BehaviorTree ID='A'><SubTree ID='B' name='b' nope='{x}'/></BehaviorTree>"
     f"<BehaviorTree ID='B'>{GOOD_LEAF}</BehaviorTree>", "A", ["SubTree 'B' has no port 'nope'"]),
]


@pytest.mark.parametrize(("body", "main_tree", "words"), BAD_TREES)
def test_bad_trees_give_clear_errors(tmp_path: Path, body: str, main_tree: str, words: list[str]) -> None:
    path = write(tmp_path, body, main_tree)
    with pytest.raises(InputError) as info:
        check_file(path)
    message = str(info.value)
    assert message.startswith(str(path))
    for word in words:
        assert word in message, message


def test_wrong_format_version_is_refused(tmp_path: Path) -> None:
    with pytest.raises(InputError, match='BTCPP_format must be "4"'):
        check_file(write(tmp_path, f"<BehaviorTree ID='A'>{GOOD_LEAF}</BehaviorTree>", fmt="3"))


def test_missing_file_is_an_input_error(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read"):
        check_file(tmp_path / "nothing.xml")


def test_unnamed_nodes_get_readable_names(tmp_path: Path) -> None:
    path = write(tmp_path, "<BehaviorTree ID='A'><Sequence><TurnBy angle='1'/><TurnBy angle='2'/>"
                 "<SubTree ID='B'/></Sequence></BehaviorTree>"
                 "<BehaviorTree ID='B'><IsPathBlocked blocked='{b}'/></BehaviorTree>")
    root = read_xml(path)
    names = [e.get("name") for e in root.iter() if e.tag not in ("root", "BehaviorTree")]
    assert names == ["Sequence", "TurnBy_1", "TurnBy_2", "B", "IsPathBlocked"]
    check_file(path)  # and it builds


def test_cli_check_exit_codes(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tree", "check", str(default_tree_path())]) == 0
    assert "OK" in capsys.readouterr().out
    bad = write(tmp_path, "<BehaviorTree ID='A'><TurnBy name='t'/></BehaviorTree>")
    assert main(["tree", "check", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "required input port 'angle'" in err and len(err.strip().splitlines()) == 1


def test_models_export_lists_every_node_with_its_ports(tmp_path: Path) -> None:
    out = tmp_path / "models.xml"
    assert main(["tree", "models", "--out", str(out)]) == 0
    model = ET.parse(out).getroot().find("TreeNodesModel")
    assert model is not None
    exported = {node.get("ID"): node for node in model}
    assert set(exported) == set(LEAVES)
    for tag, cls in LEAVES.items():
        node = exported[tag]
        assert node.tag in ("Action", "Condition")
        ins = {p.get("name"): p.get("type") for p in node.findall("input_port")}
        outs = {p.get("name"): p.get("type") for p in node.findall("output_port")}
        assert ins == {k: v.data_type.__name__ for k, v in cls.input_ports().items()}
        assert outs == {k: v.data_type.__name__ for k, v in cls.output_ports().items()}
    assert exported["IsPathBlocked"].tag == "Condition"
    assert exported["WalkDiscover"].find("output_port[@name='walked_to']").get("type") == "Pose2D"
