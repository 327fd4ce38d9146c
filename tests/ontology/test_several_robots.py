"""Several robots in one workstation: the model, the OWL round trip, NIST XML's refusal, the
robots' speed, keeping the first robots, and the two_robots example."""

from __future__ import annotations

import functools
import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.errors import OntologyError
from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, large_spec, two_robots_spec
from kitpipe.ontology import Workstation, load_goal, load_workstation, write_workstation
from kitpipe.ontology.edit import first_robots, set_field
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml
from kitpipe.ontology.owl_instances import parse_owl_instances, render_owl_instances
from kitpipe.ontology.validate import check_workstation
from kitpipe.ontology.workstation import DEFAULT_ROBOT_SPEED_M_S
from kitpipe.viewer.motion import ROBOT_MAX_SPEED


@functools.cache
def _two() -> Workstation:
    return load_workstation(example_path("two_robots"))


def test_one_robot_workstations_are_as_before() -> None:
    ws = load_workstation(example_path())
    assert ws.robots == (ws.robot,)
    info = ws.robot_info("robot_1")
    assert info.end_effector == ws.robot_end_effector == "tray_gripper"
    assert info.pose == ws.world_pose("robot_1") and info.max_load == 7.0
    # no MaximumSpeed in NIST's file: the speed the evaluator moves the robot at
    assert info.max_speed == DEFAULT_ROBOT_SPEED_M_S == ROBOT_MAX_SPEED / 1000.0
    with pytest.raises(OntologyError, match="no such robot"):
        ws.robot_info("tray_gripper")


def test_the_two_robots_example_is_what_it_says() -> None:
    ws = _two()
    assert ws == build_workstation(two_robots_spec())
    assert [r.name for r in ws.robots] == ["robot_1", "robot_2"]
    assert ws.robot.name == "robot_1"  # the robot of every single-robot stage
    one, two = (ws.robot_info(r.name) for r in ws.robots)
    assert (one.end_effector, two.end_effector) == ("tray_gripper", "tray_gripper_2")
    assert one.max_speed == two.max_speed == 1.0
    assert one.pose.point != two.pose.point
    # one changing station, every robot's effectors in it, every SKU handled by both robots
    assert len(ws.of_class("EndEffectorChangingStation")) == 1
    held = {ws.object(e.name).ref_object for e in ws.of_class("EndEffector")}
    assert {"robot_1", "robot_2"} <= held
    assert len(ws.of_class("EndEffectorHolder")) == 4
    for sku in ("stock_keeping_unit_part_a", "stock_keeping_unit_kit_tray"):
        effectors = ws.sku(sku).end_effectors
        assert len(effectors) == 2 and effectors[1] == f"{effectors[0]}_2"
    # both reach every station (shared): its point and the top of its outline
    for obj in ws.objects:
        if obj.ref_object == ws.name and obj.cls != "Robot":
            point = ws.world_pose(obj.name).point
            assert one.reaches(point) and two.reaches(point), obj.name
    goal = load_goal(example_path("two_robots", "goal"), init=ws)
    assert len(goal.kits) == 10


def test_several_robots_round_trip_through_owl(tmp_path: Path) -> None:
    ws = _two()
    text = render_owl_instances(ws.root)
    assert parse_owl_instances(text.encode()) == ws.root
    write_workstation(ws, tmp_path / "two.owl")
    again = load_workstation(tmp_path / "two.owl")
    assert again == ws and [r.name for r in again.robots] == ["robot_1", "robot_2"]
    assert again.robot_info("robot_2") == ws.robot_info("robot_2")


def test_nist_xml_refuses_several_robots_naming_them(tmp_path: Path) -> None:
    out = tmp_path / "two.xml"
    with pytest.raises(OntologyError) as caught:
        write_workstation(_two(), out)
    message = str(caught.value)
    assert "kitting.xsd allows 1 Robot" in message and "(robot_1, robot_2)" in message
    assert "kitpipe OWL (.owl)" in message
    assert not out.exists()


def test_the_first_robots_alone() -> None:
    ws = _two()
    assert first_robots(ws, 2) is ws and first_robots(ws, 5) is ws
    one = check_workstation(first_robots(ws, 1))
    assert [r.name for r in one.robots] == ["robot_1"]
    assert not one.has_object("robot_2") and not one.has_object("tray_gripper_2")
    assert "tray_gripper_2" not in one.sku("stock_keeping_unit_kit_tray").end_effectors
    assert one.has_object("part_gripper_2")  # in a holder of the shared station: stays
    parse_kitting_xml(render_kitting_xml(one.root).encode())  # now valid NIST XML
    with pytest.raises(OntologyError, match="at least one robot"):
        first_robots(ws, 0)


def _with_speed(speed: str) -> Workstation:
    ws = build_workstation(large_spec(kits=2))
    node = set_field(ws.node("robot_1"), "MaximumSpeed", speed, ws.schema)
    root = ws.root.with_fields(tuple((k, node if k == "Robot" else v) for k, v in ws.root.fields))
    return check_workstation(Workstation(root, schema=ws.schema))


def test_a_robot_s_speed_is_kept_in_owl_and_refused_in_nist_xml(tmp_path: Path) -> None:
    fast = _with_speed("1.500000")
    assert fast.robot_info("robot_1").max_speed == 1.5
    write_workstation(fast, tmp_path / "fast.owl")
    assert load_workstation(tmp_path / "fast.owl").robot_info("robot_1").max_speed == 1.5
    with pytest.raises(OntologyError, match=r"MaximumSpeed 1\.500000 is kitpipe's own property"):
        write_workstation(fast, tmp_path / "fast.xml")
    # the Kitting Viewer's own speed says nothing more than a NIST file: left out of it
    usual = _with_speed("1.000000")
    write_workstation(usual, tmp_path / "usual.xml")
    plain = build_workstation(large_spec(kits=2))
    assert load_workstation(tmp_path / "usual.xml") == plain
    # the default is in the workstation's length unit
    mm = Workstation(set_field(plain.root, "LengthUnit", "millimeter", plain.schema))
    assert mm.robot_info("robot_1").max_speed == 1000.0


def test_the_speed_must_be_a_positive_number(tmp_path: Path) -> None:
    text = render_owl_instances(_with_speed("1.000000").root).replace(
        ">1.000000</kit:hasRobot_MaximumSpeed>", ">-2</kit:hasRobot_MaximumSpeed>"
    )
    (tmp_path / "bad.owl").write_text(text)
    with pytest.raises(OntologyError, match="hasRobot_MaximumSpeed is '-2'"):
        load_workstation(tmp_path / "bad.owl")


def test_inspect_shows_every_robot(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["inspect", "two_robots", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert [r["name"] for r in data["robots"]] == ["robot_1", "robot_2"]
    assert data["robots"][1]["end_effector"] == "tray_gripper_2"
    assert main(["inspect", "two_robots"]) == 0
    out = capsys.readouterr().out
    assert "robot robot_1 at (1.3, 1, 1.2) meter, holding tray_gripper," in out
    assert "robot robot_2 at" in out and "holding tray_gripper_2" in out


def test_kitpipe_run_on_two_robots_plans_and_scores_with_the_first(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    goal = str(example_path("two_robots", "goal"))
    assert main(["run", "two_robots", "--goal", goal, "--out", str(out)]) == 0
    assert "10 kit(s) to build, robot_1 alone of 2 robots" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    assert report["status"] == "ok" and report["score"] == 100.0
    assert report["objects_located_correctly"] == 70 and report["total_errors"] == 0
    program = (out / "program.crcl").read_text()
    assert "robot_2" not in program and "tray_gripper_2" not in (out / "plan.txt").read_text()
    assert load_workstation(out / "goal.xml").robots == (load_workstation(out / "goal.xml").robot,)
