"""The four kinds of file load, and XML and OWL round trips through the model lose nothing."""

from __future__ import annotations

from pathlib import Path

import pytest
from lxml import etree

from kitpipe.errors import OntologyError
from kitpipe.ontology import Workstation, load_workstation, read_tree, write_workstation
from kitpipe.ontology.io import detect_format
from kitpipe.ontology.nist_xml import parse_kitting_xml, render_kitting_xml
from kitpipe.ontology.owl_instances import parse_owl_instances, render_owl_instances
from tests.conftest import NIST

NIST_XSD = NIST / "kitting/kitting.xsd"
NIST_FILES = [
    NIST / "examples/kittingInstancesInit1.xml",
    NIST / "examples/kittingInstancesGoal1.xml",
    NIST / "kitting/kittingInstancesInit1.owl",
    NIST / "kitting/kittingInstancesGoal1.owl",
]
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
EXAMPLE_FILES = sorted(
    p for p in EXAMPLES.rglob("*") if p.suffix in (".owl", ".xml") and p.name != "catalog-v001.xml"
)
ALL_FILES = NIST_FILES + EXAMPLE_FILES
IDS = [
    p.name if p.parent.name in ("examples", "kitting") else f"{p.parent.name}/{p.name}"
    for p in ALL_FILES
]


def _nist_schema() -> etree.XMLSchema:
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    return etree.XMLSchema(etree.parse(str(NIST_XSD), parser))


def test_every_kind_of_file_is_found_and_loads(tmp_path: Path) -> None:
    kinds = {detect_format(p.read_bytes()) for p in NIST_FILES}
    assert kinds == {"nist-xml", "nist-owl"}
    ws = load_workstation(NIST_FILES[0])
    owl = tmp_path / "ours.owl"
    write_workstation(ws, owl)
    assert detect_format(owl.read_bytes()) == "owl"
    assert load_workstation(owl) == ws
    assert EXAMPLE_FILES, "the examples folder has workstation files"


@pytest.mark.parametrize("path", ALL_FILES, ids=IDS)
def test_xml_round_trip_is_lossless_and_valid(path: Path) -> None:
    root = read_tree(path)
    if len(root.all("Robot")) > 1:  # kitting.xsd has one robot: refused, said why
        with pytest.raises(OntologyError, match=r"kitting\.xsd allows 1 Robot"):
            render_kitting_xml(root)
        return
    text = render_kitting_xml(root)
    # valid against NIST's own copy of kitting.xsd, not only the packaged one
    parser = etree.XMLParser(resolve_entities=False, no_network=True, load_dtd=False)
    doc = etree.ElementTree(etree.fromstring(text.encode("utf-8"), parser))
    schema = _nist_schema()
    assert schema.validate(doc), schema.error_log
    again = parse_kitting_xml(text.encode("utf-8"))
    assert again == root
    assert render_kitting_xml(again) == text


@pytest.mark.parametrize("path", ALL_FILES, ids=IDS)
def test_owl_round_trip_is_lossless(path: Path) -> None:
    root = read_tree(path)
    text = render_owl_instances(root)
    again = parse_owl_instances(text.encode("utf-8"))
    assert again == root
    assert render_owl_instances(again) == text


def test_nist_xml_keeps_every_lexical_value() -> None:
    """The tree keeps NIST's text as written (``0.499910``, ``true``), not re-formatted numbers."""
    ws = Workstation(read_tree(NIST_FILES[0]))
    point = ws.node("part_gripper_holder_point")
    assert point.fields == (("Name", "part_gripper_holder_point"), ("X", "0.250000"),
                            ("Y", "0.000000"), ("Z", "0.499910"))  # fmt: skip
    assert ws.node("shape_kit_tray").text("HasTop") == "false"


def test_write_workstation_by_extension(tmp_path: Path) -> None:
    ws = load_workstation(NIST_FILES[2])
    for name in ("out.xml", "out.owl"):
        write_workstation(ws, tmp_path / name)
        assert load_workstation(tmp_path / name) == ws


# rdflib takes seconds on the large example; the smaller files exercise the same writer output
SMALL_OWL = [p for p in EXAMPLE_FILES if p.suffix == ".owl" and p.stat().st_size < 1_000_000]


@pytest.mark.parametrize("path", SMALL_OWL, ids=[f"{p.parent.name}/{p.name}" for p in SMALL_OWL])
def test_plain_rdfxml_reader_agrees_with_rdflib(path: Path) -> None:
    """The lxml reader of kitpipe's plain RDF/XML and rdflib's generic reader give one tree."""
    from kitpipe.ontology.owl_instances import _Builder, _read_plain_rdfxml
    from kitpipe.ontology.rdf_adapter import GraphStore, parse_graph
    from kitpipe.ontology.schema import load_schema

    data = path.read_bytes()
    assert _read_plain_rdfxml(data, path) is not None  # the fast path applies to our files
    graph = parse_graph(path, data=data.decode("utf-8"))
    assert _Builder(GraphStore(graph), load_schema(), path).root() == parse_owl_instances(data)


def test_other_rdfxml_is_read_through_rdflib() -> None:
    """RDF/XML written differently (rdflib's pretty-xml: typed node elements) still reads."""
    from rdflib import Graph

    from kitpipe.ontology.owl_instances import _read_plain_rdfxml

    root = read_tree(NIST_FILES[0])
    graph = Graph().parse(data=render_owl_instances(root), format="xml")
    pretty = graph.serialize(format="pretty-xml").encode("utf-8")
    assert _read_plain_rdfxml(pretty, "pretty.owl") is None
    assert parse_owl_instances(pretty) == root


def test_inspect_json_is_the_same_for_every_kind(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """``kitpipe inspect --json`` on NIST's XML, NIST's OWL, and kitpipe's OWL and XML of it."""
    import json

    from kitpipe.cli import main

    ws = load_workstation(NIST_FILES[2])
    write_workstation(ws, tmp_path / "ours.owl")
    write_workstation(ws, tmp_path / "ours.xml")
    paths = [NIST_FILES[0], NIST_FILES[2], tmp_path / "ours.owl", tmp_path / "ours.xml"]
    summaries = []
    for path in paths:
        assert main(["inspect", str(path), "--json"]) == 0
        out, err = capsys.readouterr()
        assert err == ""
        summaries.append(json.loads(out))
    assert all(s == summaries[0] for s in summaries)
    # NIST's a2b1c1 workstation, counted by hand from kittingInstancesInit1.xml
    expected_parts = {"stock_keeping_unit_part_a": 2, "stock_keeping_unit_part_b": 1,
                      "stock_keeping_unit_part_c": 1}  # fmt: skip
    assert summaries[0]["workstation"] == "kitting_workstation_1"
    assert (summaries[0]["length_unit"], summaries[0]["angle_unit"]) == ("meter", "degree")
    assert summaries[0]["weight_unit"] == "kilogram"
    assert summaries[0]["objects"] == 23
    assert summaries[0]["counts"]["Part"] == 4
    assert summaries[0]["counts"]["PartsTrayWithParts"] == 3
    assert summaries[0]["kit_designs"] == {
        "kit_design_a2b1c1": {
            "kit_tray_sku": "stock_keeping_unit_kit_tray",
            "kits_allowed": 1,
            "limited_by": "kit trays",
            "parts": expected_parts,
        }
    }
    assert len(summaries[0]["skus"]) == 6
