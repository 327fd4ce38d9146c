"""Goals from orders and from goal files."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.errors import GoalError, UsageError
from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, large_spec, three_designs_spec
from kitpipe.ontology import load_goal, load_workstation, order_goal, parse_order
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml
from kitpipe.ontology.validate import check_workstation


def test_order_of_one_kit_reaches_nists_goal_file(nist_init_xml: Path, nist_goal_xml: Path) -> None:
    init = load_workstation(nist_init_xml)
    ours = order_goal(init, {"kit_design_a2b1c1": 1}).state
    nist = load_workstation(nist_goal_xml)
    assert {o.name: (o.cls, o.ref_object) for o in ours.objects} == {
        o.name: (o.cls, o.ref_object) for o in nist.objects
    }
    for obj in nist.objects:
        # NIST's goal puts part a_2 at z = 0 where its design slot says 0.0001: 0.1 mm apart
        assert ours.world_pose(obj.name).point == pytest.approx(
            nist.world_pose(obj.name).point, abs=1.5e-4
        )


def test_goal_file_gives_the_kits_it_adds(nist_init_xml: Path, nist_goal_xml: Path) -> None:
    init = load_workstation(nist_init_xml)
    goal = load_goal(nist_goal_xml, init=init)
    (kit,) = goal.kits
    assert (kit.kit, kit.kit_tray, kit.box) == ("kit_1", "kit_tray_1", "finished_kit_receiver")
    assert dict(kit.parts) == {
        "part_ref_and_pose_kit_a2b1c1_a_1": "part_a_1",
        "part_ref_and_pose_kit_a2b1c1_a_2": "part_a_2",
        "part_ref_and_pose_kit_a2b1c1_b_1": "part_b_1",
        "part_ref_and_pose_kit_a2b1c1_c_1": "part_c_1",
    }


def test_short_supplies_are_refused_with_each_reason(nist_init_xml: Path) -> None:
    init = load_workstation(nist_init_xml)
    with pytest.raises(GoalError) as info:
        order_goal(init, {"kit_design_a2b1c1": 2})
    text = str(info.value)
    assert "no kit tray left: stock_keeping_unit_kit_tray short by 1 (need 2, have 1)" in text
    assert "stock_keeping_unit_part_a short by 2 (need 4, have 2)" in text
    assert "stock_keeping_unit_part_b short by 1 (need 2, have 1)" in text


def test_box_capacity_is_checked() -> None:
    ws = build_workstation(large_spec(kits=120))  # twenty boxes of 6
    with pytest.raises(GoalError, match="room for 120 more kits, not 121"):
        order_goal(ws, {"kit_design_a2b1c1": 121})


def test_large_order_spreads_over_boxes_and_stays_valid() -> None:
    ws = build_workstation(large_spec(kits=120))
    goal = order_goal(ws, {"kit_design_a2b1c1": 100})
    assert len(goal.kits) == 100
    boxes = {k.box for k in goal.kits}
    assert len(boxes) == 17  # 16 full boxes of 6 and 4 kits in the 17th
    used = [p for k in goal.kits for _, p in k.parts] + [k.kit_tray for k in goal.kits]
    assert len(used) == len(set(used)) == 500
    check_workstation(goal.state)
    parse_kitting_xml(render_kitting_xml(goal.state.root).encode())


def test_designs_of_one_order_share_parts() -> None:
    ws = build_workstation(three_designs_spec())
    goal = order_goal(ws, {"kit_design_a2b1": 2, "kit_design_a1peg1gear1": 2})
    a_parts = [p for k in goal.kits for _, p in k.parts if p.startswith("part_a_")]
    assert len(a_parts) == len(set(a_parts)) == 6
    with pytest.raises(GoalError, match="stock_keeping_unit_part_a short by 1"):
        order_goal(ws, {"kit_design_a2b1": 2, "kit_design_a1peg1gear1": 3})


def test_several_kits_in_one_box_do_not_overlap() -> None:
    ws = build_workstation(three_designs_spec())
    goal = order_goal(ws, {"kit_design_a2b1": 2})
    a, b = (goal.state.world_pose(k.kit).point for k in goal.kits)
    assert a != b


def test_unknown_design_and_bad_order_syntax() -> None:
    init = load_workstation(example_path())
    with pytest.raises(GoalError, match="unknown kit design 'kit_design_x'"):
        order_goal(init, {"kit_design_x": 1})
    with pytest.raises(UsageError, match="is not DESIGN=N"):
        parse_order(["kit_design_a2b1c1:2"])
    assert parse_order(["a=1", "a=2", "b=3"]) == {"a": 3, "b": 3}


def test_goal_command_writes_a_valid_goal(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "goal.xml"
    assert main(["goal", "--order", "kit_design_a2b1c1=1", "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["kits"][0]["kit_tray"] == "kit_tray_1"
    assert load_workstation(out).has_object("kit_1")
    assert main(["goal", "--order", "kit_design_a2b1c1=5"]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "short by" in err and "Traceback" not in err


def test_stacked_kit_trays_are_taken_from_the_top() -> None:
    ws = build_workstation(large_spec(kits=12))  # 10 trays per box, 6 per layer: 6 + 4, 2
    goal = order_goal(ws, {"kit_design_a2b1c1": 5})
    heights = [ws.world_pose(k.kit_tray).point[2] for k in goal.kits]
    top = max(ws.world_pose(t.name).point[2] for t in ws.of_class("KitTray"))
    assert heights[:4] == pytest.approx([top] * 4)
    assert heights[4] < top
