"""The tutorial docs/adding-a-kit-type.md, performed: a new kit type by editing files only."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kitpipe.errors import GoalError
from kitpipe.examples import example_path
from kitpipe.ontology import load_workstation, order_goal
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml

DOC = Path(__file__).resolve().parents[2] / "docs" / "adding-a-kit-type.md"


def _tutorial_blocks() -> list[str]:
    return re.findall(r"```xml\n(.*?)```", DOC.read_text(encoding="utf-8"), flags=re.S)


def _edited_station(tmp_path: Path) -> Path:
    header, individuals = _tutorial_blocks()
    text = example_path().read_text(encoding="utf-8")
    anchor = '<owl:NamedIndividual rdf:about="#kitting_workstation_1">\n'
    assert anchor in text
    start = text.index(anchor) + len(anchor)
    start = text.index("\n", start) + 1  # after its rdf:type line
    text = text[:start] + header + text[start:]
    text = text.replace("</rdf:RDF>", individuals + "</rdf:RDF>")
    path = tmp_path / "my_station.owl"
    path.write_text(text, encoding="utf-8")
    return path


def test_new_kit_type_by_editing_files_only(tmp_path: Path) -> None:
    ws = load_workstation(_edited_station(tmp_path))
    design = ws.kit_design("kit_design_a1d2")
    assert design.part_counts() == {"stock_keeping_unit_part_a": 1, "stock_keeping_unit_part_d": 2}
    assert ws.shape_of("part_d_1").height == pytest.approx(0.1)
    assert ws.end_effectors_for_sku("stock_keeping_unit_part_d") == ("part_gripper",)
    # part_d_2 sits at x = -0.1 in the tray at (5.5, 2.0, 0)
    assert ws.world_pose("part_d_2").point == pytest.approx((5.4, 2.0, 0.0001))

    goal = order_goal(ws, {"kit_design_a1d2": 1})
    (kit,) = goal.kits
    assert kit.box == "finished_kit_receiver_a1d2"
    assert sorted(p for _, p in kit.parts) == ["part_a_1", "part_d_1", "part_d_2"]
    # the goal state is a valid NIST file, and the emptied part D tray remains on its own
    parse_kitting_xml(render_kitting_xml(goal.state.root).encode())
    assert goal.state.object("part_d_tray").cls == "PartsTray"
    assert not goal.state.has_object("part_d_supply")


def test_second_kit_of_the_new_type_is_refused_with_the_reason(tmp_path: Path) -> None:
    ws = load_workstation(_edited_station(tmp_path))
    with pytest.raises(GoalError) as info:
        order_goal(ws, {"kit_design_a1d2": 2})
    message = str(info.value)
    assert "stock_keeping_unit_part_d short by 2 (need 4, have 2)" in message
    assert "no kit tray left" in message
