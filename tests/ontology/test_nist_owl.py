"""NIST's OWL functional-syntax instance files: the tolerant parser and the 2014 -> 2013 mapping."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.errors import OntologyError
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.nist_owl import (
    ABSTRACT_2014,
    CLASSES_2014,
    CLASSES_NOT_IN_XSD,
    DROPPED_PROPERTIES,
    PROPERTIES_NOT_IN_XSD,
    PROPERTY_MAP,
    Entity,
    Literal,
    parse_functional_syntax,
    parse_nist_owl,
)
from kitpipe.ontology.schema import load_schema
from tests.conftest import NIST

INIT_OWL = NIST / "kitting/kittingInstancesInit1.owl"
GOAL_OWL = NIST / "kitting/kittingInstancesGoal1.owl"
CLASSES_OWL = NIST / "kitting/kittingClasses.owl"
INIT_XML = NIST / "examples/kittingInstancesInit1.xml"
GOAL_XML = NIST / "examples/kittingInstancesGoal1.xml"
DATA = Path(__file__).parent.parent / "data" / "ontology"


def nist_owl_text(path: Path = INIT_OWL) -> str:
    return path.read_text(encoding="utf-8")


def parse(text: str) -> Workstation:
    return Workstation(parse_nist_owl(text, source="test.owl"), source="test.owl")


# ---- the functional syntax --------------------------------------------------------------------


def test_parser_tolerates_comments_and_a_repeated_default_prefix() -> None:
    text = (
        "Prefix(:=<http://a.example/one#>)\n"
        "// a comment line, not OWL\n"
        "Prefix(:=<http://a.example/two#>)\n"
        "Ontology(<http://a.example/onto>\n"
        "Import(<file:kittingClasses.owl>)\n"
        '// "quoted ( text" in a comment\n'
        'DataPropertyAssertion(:p :x "a \\"b\\" (c)"^^<http://www.w3.org/2001/XMLSchema#string>)\n'
        'DataPropertyAssertion(:p :x "hi"@en)\n'
        ")\n"
    )
    doc = parse_functional_syntax(text)
    assert doc.prefixes[""] == "http://a.example/two#"  # the later declaration wins
    assert doc.iri == "http://a.example/onto"
    assert doc.imports == ("file:kittingClasses.owl",)
    first, second = doc.axioms
    assert first.head == "DataPropertyAssertion" and first.line == 7
    prop, subject, value = first.args
    assert isinstance(prop, Entity) and prop.iri == "http://a.example/two#p"
    assert isinstance(subject, Entity) and subject.local == "x"
    assert value == Literal('a "b" (c)', datatype="http://www.w3.org/2001/XMLSchema#string")
    assert second.args[2] == Literal("hi", lang="en")


@pytest.mark.parametrize(
    ("text", "line", "fragment"),
    [
        ("Prefix(:=<http://a#>)\nOntology(<http://o>\nClassAssertion(:A :b)\n", 2, "never closed"),
        ("Prefix(:=<http://a#>)\nOntology(<http://o>\n\nClassAssertion(:A :b))))\n", 4, "expected"),
        ('Prefix(:=<http://a#>)\nOntology(\nDataPropertyAssertion(:p :x "open\n)', 3, "string"),
        ("Prefix(:=<http://a#>)\nOntology(\n\nClassAssertion(q:A :b))\n", 4, "prefix 'q:'"),
        ("Prefix(:=<http://a#>)\n", 1, "no Ontology"),
    ],
)
def test_syntax_errors_give_the_line(text: str, line: int, fragment: str) -> None:
    with pytest.raises(OntologyError) as info:
        parse_functional_syntax(text, source="bad.owl")
    assert info.value.line == line
    assert info.value.path == "bad.owl"
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_nist_class_file_parses_and_every_declared_name_is_in_the_mapping() -> None:
    """The explicit tables cover every class and property of NIST's kittingClasses.owl."""
    doc = parse_functional_syntax(CLASSES_OWL.read_text(encoding="utf-8"))
    declared: dict[str, set[str]] = {}
    for axiom in doc.axioms:
        if axiom.head == "Declaration":
            inner = axiom.args[0]
            assert not isinstance(inner, Literal | Entity)
            entity = inner.args[0]
            assert isinstance(entity, Entity)
            declared.setdefault(inner.head, set()).add(entity.local)
    classes = declared["Class"]
    assert classes == CLASSES_2014 | CLASSES_NOT_IN_XSD | ABSTRACT_2014
    properties = declared["ObjectProperty"] | declared["DataProperty"]
    has = {p for p in properties if p.startswith("has")}
    known = set(PROPERTY_MAP) | DROPPED_PROPERTIES | PROPERTIES_NOT_IN_XSD
    assert has - known == set()
    # every mapped element is a field of the kitting.xsd schema
    schema = load_schema()
    elements = {f.element for c in schema.classes.values() for f in c.fields}
    assert set(PROPERTY_MAP.values()) <= elements
    # each hadBy<Element>_<Class> inverts an existing has<Class>_<Element>
    for prop in properties - has:
        assert prop.startswith("hadBy")
        element, _, cls = prop[len("hadBy") :].partition("_")
        assert f"has{cls}_{element}" in properties


# ---- NIST's Init1 and Goal1 OWL files against their XML counterparts ---------------------------


def _max_pose_difference(a: Workstation, b: Workstation, name: str) -> float:
    pa, pb = a.world_pose(name), b.world_pose(name)
    pairs = ((pa.point, pb.point), (pa.x_axis, pb.x_axis), (pa.z_axis, pb.z_axis))
    return max(abs(x - y) for u, v in pairs for x, y in zip(u, v, strict=True))


@pytest.mark.parametrize(("owl", "xml"), [(INIT_OWL, INIT_XML), (GOAL_OWL, GOAL_XML)])
def test_nist_owl_is_equivalent_to_nist_xml(owl: Path, xml: Path) -> None:
    from_owl = load_workstation(owl)
    from_xml = load_workstation(xml)
    assert from_owl.name == from_xml.name == "kitting_workstation_1"
    assert [o.name for o in from_owl.objects] == [o.name for o in from_xml.objects]
    assert len(from_owl.objects) == (23 if owl == INIT_OWL else 21)
    for obj in from_xml.objects:
        other = from_owl.object(obj.name)
        assert (other.cls, other.sku, other.parent) == (obj.cls, obj.sku, obj.parent), obj.name
        assert _max_pose_difference(from_owl, from_xml, obj.name) < 1e-9, obj.name
    assert from_owl.skus == from_xml.skus
    assert from_owl.kit_designs == from_xml.kit_designs
    assert (from_owl.length_unit, from_owl.angle_unit, from_owl.weight_unit) == (
        "meter",
        "degree",
        "kilogram",
    )
    # shapes and effector data come through too
    for name in ("work_table_1", "part_gripper_holder", "changing_station_base"):
        assert from_owl.shape_of(name) == from_xml.shape_of(name)
    assert from_owl.node("part_gripper") == from_xml.node("part_gripper")


def test_init1_differences_from_the_xml_are_exactly_the_documented_ones() -> None:
    """NIST's OWL puts parts on the tray, the kit tray on the box's holder (docs/ontology.md)."""
    from_owl = load_workstation(INIT_OWL)
    from_xml = load_workstation(INIT_XML)
    differing = {
        o.name: (from_owl.object(o.name).ref_object, o.ref_object)
        for o in from_xml.objects
        if from_owl.object(o.name).ref_object != o.ref_object
    }
    assert differing == {
        "kit_tray_1": ("empty_kit_tray_supply", "empty_kit_tray_box"),
        "part_a_1": ("part_a_tray", "part_a_supply"),
        "part_a_2": ("part_a_tray", "part_a_supply"),
        "part_b_1": ("part_b_tray", "part_b_supply"),
        "part_c_1": ("part_c_tray", "part_c_supply"),
    }


def test_a_parts_tray_with_parts_gets_a_parts_tray_with_parts_around_it() -> None:
    ws = load_workstation(INIT_OWL)
    supply = ws.node("part_a_supply")
    assert supply.cls == "PartsTrayWithParts"
    assert [n.name for n in supply.all("Part") if not isinstance(n, str)] == [
        "part_a_1",
        "part_a_2",
    ]
    # the supply takes the tray's place (NIST: tray at 5.5, 1, 0 in the workstation) ...
    location = supply.child("PrimaryLocation")
    assert location is not None and location.name == "part_a_supply_pose"
    assert location.text("RefObject") == "kitting_workstation_1"
    assert ws.world_pose("part_a_supply").point == (5.5, 1.0, 0.0)
    # ... and the tray sits at the supply's origin
    assert ws.object("part_a_tray").ref_object == "part_a_supply"
    assert ws.world_pose("part_a_tray").point == (5.5, 1.0, 0.0)
    # parts stay where NIST's file puts them: 0.159, 0.1, 0.0001 on part_a_tray
    point = ws.world_pose("part_a_1").point
    assert point == pytest.approx((5.659, 1.1, 0.0001), abs=1e-12)


def test_empty_parts_trays_stay_plain_parts_trays() -> None:
    ws = load_workstation(GOAL_OWL)
    assert ws.object("part_a_tray").cls == "PartsTray"
    assert ws.object("part_a_tray").parent == "kitting_workstation_1"  # a workstation Object
    assert "part_a_supply" not in {o.name for o in ws.objects}


def test_inverse_had_by_properties_are_read() -> None:
    text = nist_owl_text().replace(
        "(:hasEndEffectorHolder_EndEffector :part_gripper_holder :part_gripper)",
        "(:hadByEndEffector_EndEffectorHolder :part_gripper :part_gripper_holder)",
    )
    assert "hadByEndEffector_EndEffectorHolder" in text
    ws = parse(text)
    assert ws.object("part_gripper").parent == "part_gripper_holder"
    assert ws == load_workstation(INIT_OWL)


# ---- errors -----------------------------------------------------------------------------------


def _line_of(text: str, fragment: str) -> int:
    return text[: text.index(fragment)].count("\n") + 1


@pytest.mark.parametrize(
    ("old", "new", "name", "message"),
    [
        (
            "ClassAssertion(:KitTray :kit_tray_1)",
            "ClassAssertion(:KitTrai :kit_tray_1)",
            "kit_tray_1",
            "unknown class 'KitTrai'",
        ),
        (
            "ClassAssertion(:BoxyShape :shape_part_a)",
            "ClassAssertion(:CylindricalShape :shape_part_a)",
            "shape_part_a",
            "no kitting.xsd counterpart",
        ),
        (
            'DataPropertyAssertion(:hasPart_SerialNumber :part_b_1 "b1"^^xsd:NMTOKEN)',
            'DataPropertyAssertion(:hasPart_SerialNumbr :part_b_1 "b1"^^xsd:NMTOKEN)',
            "part_b_1",
            "unknown property 'hasPart_SerialNumbr'",
        ),
        (
            'DataPropertyAssertion(:hasPart_SerialNumber :part_b_1 "b1"^^xsd:NMTOKEN)',
            'DataPropertyAssertion(:hasKitTray_SerialNumber :part_b_1 "b1"^^xsd:NMTOKEN)',
            "part_b_1",
            "does not apply to a Part",
        ),
        (
            '(:hasPartsVessel_PartQuantity :part_a_tray "2"^^xsd:nonNegativeInteger)',
            '(:hasPartsVessel_PartQuantity :part_a_tray "3"^^xsd:nonNegativeInteger)',
            "part_a_tray",
            "PartQuantity is 3 but the tray holds 2 parts",
        ),
        (
            "ObjectPropertyAssertion(:hasPartsVessel_Part :part_b_tray :part_b_1)",
            "ObjectPropertyAssertion(:hasPartsVessel_Part :part_b_tray :part_a_1)",
            "part_a_1",
            "contained in both part_a_tray and part_b_tray",
        ),
    ],
)
def test_mapping_errors_name_the_individual_and_line(
    old: str, new: str, name: str, message: str
) -> None:
    text = nist_owl_text()
    assert old in text
    bad = text.replace(old, new, 1)
    with pytest.raises(OntologyError) as info:
        parse_nist_owl(bad, source="bad.owl")
    error = info.value
    assert error.name == name
    assert message in str(error)
    assert error.path == "bad.owl"
    assert error.line is not None and 1 <= error.line <= bad.count("\n") + 1
    if message.startswith(("unknown", "does not", "no kitting")):
        assert error.line == _line_of(bad, new)
    assert "\n" not in str(error)


def test_an_incomplete_workstation_is_refused_against_kitting_xsd() -> None:
    """Without its WorkTable the mapped tree violates kitting.xsd: the error says where and why."""
    text = nist_owl_text()
    start = text.index("// start WorkTable work_table_1")
    end = text.index("// end BoxyShape", text.index("// start BoxyShape shape_work_table"))
    bad = text[:start] + text[end:]
    with pytest.raises(OntologyError) as info:
        parse_nist_owl(bad, source="bad.owl")
    text_of_error = str(info.value)
    assert "kitting.xsd" in text_of_error
    assert "WorkTable" in text_of_error
    assert info.value.name == "kitting_workstation_1"


def test_small_fixture_files_fail_with_their_line() -> None:
    unknown_class = DATA / "unknown_class.owl"
    with pytest.raises(OntologyError) as info:
        load_workstation(unknown_class)
    assert info.value.line == _line_of(unknown_class.read_text(), "ClassAssertion(:FlyingCarpet")
    assert info.value.name == "carpet_1"
    unknown_property = DATA / "unknown_property.owl"
    with pytest.raises(OntologyError) as info:
        load_workstation(unknown_property)
    assert info.value.line == _line_of(unknown_property.read_text(), ":hasRobot_Colour")
    assert info.value.name == "robot_1"


def test_a_bad_value_is_reported_at_its_assertion() -> None:
    text = nist_owl_text()
    old = 'DataPropertyAssertion(:hasPoint_X :part_a_1_point "0.159000"^^xsd:decimal)'
    new = 'DataPropertyAssertion(:hasPoint_X :part_a_1_point "abc"^^xsd:decimal)'
    assert old in text
    bad = text.replace(old, new)
    with pytest.raises(OntologyError) as info:
        parse_nist_owl(bad, source="bad.owl")
    assert info.value.line == _line_of(bad, new)
    assert info.value.name == "part_a_1_point"
    assert "'abc' is not a valid value of the atomic type 'xs:decimal'" in str(info.value)
    assert "/KittingWorkstation/Object[3]/Part[1]/PrimaryLocation/Point/X" in str(info.value)


def test_a_containment_cycle_is_refused() -> None:
    """Two work tables each on the other: neither is reachable from the workstation."""
    text = nist_owl_text()
    anchor = "ClassAssertion(:WorkTable :work_table_1)"
    assert anchor in text
    bad = text.replace(
        anchor,
        anchor + "\nClassAssertion(:WorkTable :work_table_2)\n"
        "ObjectPropertyAssertion(:hasWorkTable_ObjectOnTable :work_table_2 :work_table_1)\n"
        "ObjectPropertyAssertion(:hasWorkTable_ObjectOnTable :work_table_1 :work_table_2)",
    )
    with pytest.raises(OntologyError) as info:
        parse_nist_owl(bad, source="bad.owl")
    assert "contained in a cycle" in str(info.value)
    assert info.value.name in ("work_table_1", "work_table_2")


def test_a_kitting_xsd_name_property_must_agree_with_the_iri() -> None:
    text = nist_owl_text()
    anchor = "ClassAssertion(:Robot :robot_1)"
    same = text.replace(
        anchor, anchor + '\nDataPropertyAssertion(:hasSolidObject_Name :robot_1 "robot_1")'
    )
    assert parse(same) == load_workstation(INIT_OWL)
    other = text.replace(
        anchor, anchor + '\nDataPropertyAssertion(:hasSolidObject_Name :robot_1 "robot_9")'
    )
    with pytest.raises(OntologyError, match="differs from the individual's name"):
        parse_nist_owl(other, source="bad.owl")
