"""Problem facts from NIST's a2b1c1 example, checked against what its XML files say."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.errors import PddlError
from kitpipe.ontology import Workstation
from kitpipe.ontology.goal import Goal, KitGoal
from kitpipe.ontology.soap import load_soap
from kitpipe.pddl import build_task
from kitpipe.pddl.problem import problem_facts
from tests.conftest import NIST_EXAMPLES

A = "stock_keeping_unit_part_a"


def _facts(ws: Workstation, goal: Goal, variant: str):  # type: ignore[no-untyped-def]
    return problem_facts(ws, goal, load_soap().domain(variant))


def test_initial_state_of_the_nist_example(nist_init: Workstation, nist_goal: Goal) -> None:
    init = set(_facts(nist_init, nist_goal, "classical").init)
    # kittingInstancesInit1.xml: robot_1 holds tray_gripper; part_gripper rests in
    # part_gripper_holder; tray_gripper_holder is empty; kit_tray_1 is in the empty kit tray
    # box; part_a_1 and part_a_2 are in part_a_supply; the work table is clear.
    expected = {
        ("robot-with-end-effector", ("robot_1", "tray_gripper")),
        ("robot-empty", ("robot_1",)),
        ("end-effector-location-holder", ("part_gripper", "part_gripper_holder")),
        ("holder-empty", ("tray_gripper_holder",)),
        ("kit-tray-location-box", ("kit_tray_1", "empty_kit_tray_supply")),
        ("part-location-vessel", ("part_a_1", "part_a_supply")),
        ("part-location-vessel", ("part_a_2", "part_a_supply")),
        ("part-location-vessel", ("part_c_1", "part_c_supply")),
        ("work-table-empty", ("work_table_1",)),
        ("kit-not-created", ("kit_1",)),
        # the SKUs' EndEffectorName elements
        ("end-effector-handles-sku", ("part_gripper", A)),
        ("end-effector-handles-sku", ("tray_gripper", "stock_keeping_unit_kit_tray")),
        ("kit-tray-sku", ("kit_tray_1", "stock_keeping_unit_kit_tray")),
        ("part-sku", ("part_b_1", "stock_keeping_unit_part_b")),
    }
    assert expected <= init
    assert ("holder-empty", ("part_gripper_holder",)) not in init
    assert ("robot-without-end-effector", ("robot_1",)) not in init
    assert len([a for a in init if a[0] == "part-location-vessel"]) == 4


def test_goal_of_the_nist_example(nist_init: Workstation, nist_goal: Goal) -> None:
    goal = set(_facts(nist_init, nist_goal, "classical").goal)
    # kittingInstancesGoal1.xml: kit_1 on kit_tray_1 with the four parts, in the receiver
    assert goal == {
        ("kit-location-box", ("kit_1", "finished_kit_receiver")),
        ("kit-has-kit-tray", ("kit_1", "kit_tray_1")),
        ("part-location-kit", ("part_a_1", "kit_1")),
        ("part-location-kit", ("part_a_2", "kit_1")),
        ("part-location-kit", ("part_b_1", "kit_1")),
        ("part-location-kit", ("part_c_1", "kit_1")),
    }


def test_objects_and_types(nist_init: Workstation, nist_goal: Goal) -> None:
    objects = dict(_facts(nist_init, nist_goal, "classical").objects)
    assert objects["kit_1"] == "Kit"
    assert objects["part_a_supply"] == "PartsVessel"
    assert objects["tray_gripper"] == "EndEffector"  # a VacuumEffectorSingleCup
    # the PartsTray inside a PartsTrayWithParts is not a vessel of its own
    assert "part_a_tray" not in objects
    # only SKUs of kit trays and parts take part in planning
    assert "stock_keeping_unit_kit_box" not in objects


def test_counted_facts(nist_init: Workstation, nist_goal: Goal) -> None:
    facts = _facts(nist_init, nist_goal, "counted")
    init = set(facts.init)
    assert ("vessel-stock", ("part_a_supply", A, "count_2")) in init
    assert ("vessel-stock", ("part_b_supply", "stock_keeping_unit_part_b", "count_1")) in init
    assert {a for a in init if a[0] == "count-next"} == {
        ("count-next", ("count_0", "count_1")),
        ("count-next", ("count_1", "count_2")),
    }
    slot = "part_ref_and_pose_kit_a2b1c1_a_1"
    assert ("kit-slot-source", ("kit_1", slot, "part_a_supply")) in init
    assert ("slot-sku", (slot, A)) in init
    assert ("kit-slot-filled", ("kit_1", slot)) in set(facts.goal)
    assert "part_a_1" not in dict(facts.objects)
    assert facts.counted is not None
    assert ("kit_1", slot, "part_a_1") in facts.counted.wanted


def test_numeric_facts(nist_init: Workstation, nist_goal: Goal) -> None:
    values = {(f, args): v for f, args, v in _facts(nist_init, nist_goal, "numeric").numeric_init}
    assert values[("box-capacity", ("finished_kit_receiver",))] == 12  # <Capacity>12
    assert values[("kits-in-box", ("finished_kit_receiver",))] == 0
    assert values[("parts-in-vessel", ("part_a_supply",))] == 2
    assert values[("kit-capacity", ("kit_1", A))] == 2  # the design's two a parts
    assert values[("kit-quantity", ("kit_1", A))] == 0


def test_unknown_variant(nist_init: Workstation, nist_goal: Goal) -> None:
    # (temporal is a variant now: kitpipe.pddl.temporal)
    with pytest.raises(PddlError, match=r"unknown variant 'hybrid'.*temporal"):
        build_task(nist_init, nist_goal, variant="hybrid")


def test_goal_naming_a_missing_part(nist_init: Workstation, nist_goal: Goal) -> None:
    kit = nist_goal.kits[0]
    bad = KitGoal(kit.kit, kit.design, kit.kit_tray, kit.box, (("slot", "part_z_9"),))
    with pytest.raises(PddlError, match="part_z_9"):
        build_task(nist_init, Goal(nist_goal.state, (bad,)))


def test_a_predicate_without_an_initial_state_rule(
    nist_init: Workstation, nist_goal: Goal, tmp_path: Path
) -> None:
    from kitpipe.ontology.soap import SOAP_PATH

    text = SOAP_PATH.read_text(encoding="utf-8").replace(
        "<soap:hasPredicate_Name>robot-empty<", "<soap:hasPredicate_Name>robot-idle<"
    )
    path = tmp_path / "soap.owl"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(
        PddlError, match="no initial-state rule for the SOAP predicate 'robot-idle'"
    ):
        build_task(nist_init, nist_goal, soap_path=path)


def test_no_notes_for_the_nist_example(nist_init: Workstation, nist_goal: Goal) -> None:
    assert build_task(nist_init, nist_goal).notes == ()


def test_a_robot_that_cannot_change_end_effectors_is_noted(tmp_path: Path) -> None:
    from lxml import etree

    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal

    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    nist = NIST_EXAMPLES
    tree = etree.parse(str(nist / "kittingInstancesInit1.xml"), parser)
    ns = {"k": "urn:kitting"}
    (holder,) = tree.xpath("//k:EndEffectorHolders[k:Name='tray_gripper_holder']", namespaces=ns)
    holder.getparent().remove(holder)
    path = tmp_path / "no_free_holder.xml"
    tree.write(str(path))
    ws = load_workstation(path)
    task = build_task(ws, order_goal(ws, {"kit_design_a2b1c1": 1}))
    assert len(task.notes) == 1
    assert task.notes[0].startswith("robot_1 holds tray_gripper and no EndEffectorHolder is empty")
    assert "stock_keeping_unit_part_a" in task.notes[0]
