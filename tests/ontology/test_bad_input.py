"""Bad workstation files: ``kitpipe inspect`` exits 3 with one clear line on stderr, no traceback.

Most cases are the small valid ``minimal.xml`` fixture (or NIST's and kitpipe's own files) with
one deliberate change, made here so that each test shows exactly what is wrong.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from kitpipe.cli import main
from tests.conftest import NIST_EXAMPLES, NIST_KITTING

DATA = Path(__file__).parent.parent / "data" / "ontology"
MINIMAL = DATA / "minimal.xml"
NIST_GOAL_XML = NIST_EXAMPLES / "kittingInstancesGoal1.xml"
NIST_INIT_OWL = NIST_KITTING / "kittingInstancesInit1.owl"


def inspect(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(["inspect", str(path)])
    out, err = capsys.readouterr()
    return code, out, err


def changed(source: Path, old: str, new: str, tmp_path: Path, *, regex: bool = False) -> Path:
    text = source.read_text(encoding="utf-8")
    if regex:
        bad, n = re.subn(old, new, text, count=1)
        assert n == 1, old
    else:
        assert old in text, old
        bad = text.replace(old, new, 1)
    path = tmp_path / f"bad{source.suffix}"
    path.write_text(bad, encoding="utf-8")
    return path


def line_of(path: Path, fragment: str) -> int:
    text = path.read_text(encoding="utf-8")
    return text[: text.index(fragment)].count("\n") + 1


def assert_one_line_error(code: int, out: str, err: str, *fragments: str) -> None:
    assert code == 3
    assert out == ""
    assert err.count("\n") == 1 and err.startswith("kitpipe inspect: error: "), err
    assert "Traceback" not in err
    for fragment in fragments:
        assert fragment in err, (fragment, err)


def test_the_minimal_fixture_is_valid(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = inspect(MINIMAL, capsys)
    assert (code, err) == (0, "")
    assert "9 solid objects" in out


def test_malformed_xml_gives_file_line_and_column(capsys: pytest.CaptureFixture[str]) -> None:
    path = DATA / "malformed.xml"
    code, out, err = inspect(path, capsys)
    assert_one_line_error(code, out, err, f"{path}:14:30: malformed XML", "mismatch")


def test_schema_violation_gives_element_path_and_rule(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = changed(MINIMAL, "      <SerialNumber>a1</SerialNumber>\n", "", tmp_path)
    code, out, err = inspect(path, capsys)
    assert_one_line_error(
        code,
        out,
        err,
        "not valid against kitting.xsd at /KittingWorkstation/Object/Part:",
        "Missing child element(s). Expected is ( SerialNumber )",
    )
    bad_number = changed(MINIMAL, "<X>0.159000</X>", "<X>abc</X>", tmp_path)
    code, out, err = inspect(bad_number, capsys)
    assert_one_line_error(
        code,
        out,
        err,
        f"{bad_number}:{line_of(bad_number, '<X>abc')}:",
        "at /KittingWorkstation/Object/Part/PrimaryLocation/Point/X:",
        "'abc' is not a valid value of the atomic type 'xs:decimal'",
    )


@pytest.mark.parametrize(
    ("old", "new", "fragments"),
    [
        (
            "<RefObject>part_a_supply</RefObject>\n        <Point>\n          <Name>part_a_1_",
            "<RefObject>part_a_nowhere</RefObject>\n        <Point>\n          <Name>part_a_1_",
            ("part_a_1_pose: RefObject names 'part_a_nowhere', which is not in the workstation",),
        ),
        (
            "<SkuName>sku_part_a</SkuName>\n      <SerialNumber>a1",
            "<SkuName>sku_part_z</SkuName>\n      <SerialNumber>a1",
            ("part_a_1: SkuName names 'sku_part_z', which is not in the workstation",),
        ),
        (
            "<SkuName>sku_part_a</SkuName>\n      <SerialNumber>a1",
            "<SkuName>part_gripper</SkuName>\n      <SerialNumber>a1",
            ("part_a_1: SkuName names 'part_gripper', a VacuumEffectorSingleCup",),
        ),
        (
            "<Name>part_a_supply_pose</Name>\n      <RefObject>ws</RefObject>",
            "<Name>part_a_supply_pose</Name>\n      <RefObject>part_a_1</RefObject>",
            ("RefObject chain has a cycle:", "part_a_supply -> part_a_1 -> part_a_supply"),
        ),
        (
            r"(<Name>part_a_1_x_axis</Name>\s*<I>1.000000</I>\s*<J>)0.000000",
            r"\g<1>1.000000",
            ("part_a_1: its pose part_a_1_pose has X and Z axes that are not orthogonal",),
        ),
    ],
    ids=["dangling-refobject", "dangling-skuname", "skuname-wrong-class", "cycle", "orthogonal"],
)
def test_inconsistent_workstation_names_the_object(
    old: str,
    new: str,
    fragments: tuple[str, ...],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    path = changed(MINIMAL, old, new, tmp_path, regex=old.startswith("("))
    code, out, err = inspect(path, capsys)
    assert_one_line_error(code, out, err, str(path), *fragments)


def test_dangling_design_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = changed(
        NIST_GOAL_XML,
        "<DesignName>kit_design_a2b1c1</DesignName>",
        "<DesignName>kit_design_zzz</DesignName>",
        tmp_path,
    )
    code, out, err = inspect(path, capsys)
    assert_one_line_error(
        code, out, err, "kit_1: DesignName names 'kit_design_zzz', which is not in the workstation"
    )


@pytest.mark.parametrize(
    ("name", "fragment", "individual"),
    [
        (
            "unknown_class.owl",
            "ClassAssertion(:FlyingCarpet",
            "carpet_1: unknown class 'FlyingCarpet'",
        ),
        ("unknown_property.owl", ":hasRobot_Colour", "robot_1: unknown property 'hasRobot_Colour'"),
    ],
)
def test_nist_owl_unknown_class_or_property(
    name: str, fragment: str, individual: str, capsys: pytest.CaptureFixture[str]
) -> None:
    path = DATA / name
    code, out, err = inspect(path, capsys)
    assert_one_line_error(code, out, err, f"{path}:{line_of(path, fragment)}: {individual}")


def test_nist_owl_dangling_reference(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = changed(
        NIST_INIT_OWL,
        "(:hasKitDesign_KitTraySku :kit_design_a2b1c1 :stock_keeping_unit_kit_tray)",
        "(:hasKitDesign_KitTraySku :kit_design_a2b1c1 :stock_keeping_unit_kit_trey)",
        tmp_path,
    )
    code, out, err = inspect(path, capsys)
    assert_one_line_error(
        code, out, err, "kit_design_a2b1c1: KitTraySkuName names 'stock_keeping_unit_kit_trey'"
    )


@pytest.fixture
def our_owl(tmp_path: Path) -> Path:
    """NIST's Init1 workstation written as kitpipe OWL."""
    assert main(["inspect", str(NIST_INIT_OWL)]) == 0
    from kitpipe.ontology import load_workstation, write_workstation

    path = tmp_path / "ours.owl"
    write_workstation(load_workstation(NIST_INIT_OWL), path)
    return path


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        ('kitting.owl#Part"/>', 'kitting.owl#Partt"/>', "part_a_1: unknown class 'Partt'"),
        (
            "kit:hasPart_SerialNumber",
            "kit:hasPart_SerialNo",
            "part_a_1: property 'hasPart_SerialNo' is not a property of Part",
        ),
        ("</owl:NamedIndividual>", "</owl:NamedIndividua>", "not readable as OWL"),
    ],
    ids=["class", "property", "malformed"],
)
def test_our_owl_unknown_class_or_property(
    old: str,
    new: str,
    fragment: str,
    our_owl: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    capsys.readouterr()
    text = our_owl.read_text(encoding="utf-8")
    path = tmp_path / "bad.owl"
    path.write_text(text.replace(old, new, 2 if "hasPart_" in old else 1), encoding="utf-8")
    code, out, err = inspect(path, capsys)
    assert_one_line_error(code, out, err, str(path), fragment)


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = inspect(tmp_path / "nothing.xml", capsys)
    assert_one_line_error(code, out, err, "nothing.xml: cannot read")
