"""The embedded examples: they load, convert to valid NIST XML, and are what they claim to be."""

from __future__ import annotations

import functools
import json

import pytest

from kitpipe.cli import main
from kitpipe.examples import EXAMPLES, example_path
from kitpipe.examples.generate import build_workstation, large_spec, three_designs_spec
from kitpipe.ontology import Workstation, load_goal, load_workstation, order_goal
from kitpipe.ontology.edit import first_robots
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml


@functools.cache
def _example(name: str) -> Workstation:
    """An example's workstation, read once per module (the large one takes seconds to read)."""
    return load_workstation(example_path(name))


@pytest.mark.parametrize("name", EXAMPLES)
def test_example_loads_and_is_valid_nist_xml(name: str) -> None:
    ws = _example(name)
    # validates against kitting.xsd; with several robots, kitpipe OWL only, the first robot alone
    one = first_robots(ws, 1)
    assert (one is ws) == (len(ws.robots) == 1)
    parse_kitting_xml(render_kitting_xml(one.root).encode())
    assert ws.kit_designs and ws.robot_end_effector is not None


def test_default_example_is_nists_workstation(nist_init_xml) -> None:  # type: ignore[no-untyped-def]
    assert load_workstation(example_path()) == load_workstation(nist_init_xml)


def test_three_designs_example_has_vacuum_and_finger_grippers() -> None:
    ws = _example("three_designs")
    assert len(ws.kit_designs) == 3
    classes = {o.cls for o in ws.objects}
    assert "GripperEffector" in classes and "VacuumEffectorSingleCup" in classes
    assert ws == build_workstation(three_designs_spec())


def test_large_example_supplies_at_least_100_kits() -> None:
    ws = _example("large")
    assert ws == build_workstation(large_spec())
    assert len(order_goal(ws, {"kit_design_a2b1c1": 100}).kits) == 100


def test_inspect_json_has_exactly_the_documented_keys(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", str(example_path()), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == [
        "workstation", "length_unit", "angle_unit", "weight_unit", "objects", "counts",
        "kit_designs", "skus", "robots",
    ]  # fmt: skip
    assert data["workstation"] == "kitting_workstation_1"
    assert (data["length_unit"], data["angle_unit"], data["weight_unit"]) == (
        "meter", "degree", "kilogram",
    )  # fmt: skip
    # counted by hand from kittingInstancesInit1.xml: 4 parts, 3 parts trays in 3
    # PartsTrayWithParts, 2 end effectors, 2 holders, ..., 23 solid objects in all
    assert data["objects"] == 23
    assert data["counts"]["Part"] == 4 and data["counts"]["PartsTrayWithParts"] == 3
    assert data["kit_designs"] == {
        "kit_design_a2b1c1": {
            "kit_tray_sku": "stock_keeping_unit_kit_tray",
            "kits_allowed": 1,
            "limited_by": "kit trays",
            "parts": {
                "stock_keeping_unit_part_a": 2,
                "stock_keeping_unit_part_b": 1,
                "stock_keeping_unit_part_c": 1,
            },
        }
    }
    assert len(data["skus"]) == 6
    assert data["robots"] == [
        {
            "name": "robot_1", "point": [0.25, 0.0, 2.0], "end_effector": "tray_gripper",
            "max_speed": 1.0, "max_load": 7.0,
            "work_volume": [{"min": [-1.0, -1.0, 0.0], "max": [1.0, 1.0, 2.0]}],
        }
    ]  # fmt: skip


@pytest.mark.parametrize("name", EXAMPLES)
def test_every_example_has_a_goal_its_supplies_allow(name: str) -> None:
    init = _example(name)
    goal = load_goal(example_path(name, "goal"), init=init)
    assert goal.kits
    for kit in goal.kits:
        design = init.kit_design(kit.design)
        assert len(kit.parts) == len(design.slots)
        assert init.has_object(kit.kit_tray)
