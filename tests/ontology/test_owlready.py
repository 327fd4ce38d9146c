"""kitpipe's OWL files open in owlready2, with the kitting.owl import resolved locally."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import owlready2
import pytest

from kitpipe.ontology import Workstation, load_workstation, write_workstation
from kitpipe.ontology.schema import KITTING_NS, default_ontology_path, load_schema
from tests.conftest import NIST_KITTING

NIST_INIT = NIST_KITTING / "kittingInstancesInit1.owl"
EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
EXAMPLE_OWL = sorted(EXAMPLES.rglob("*.owl"))


MARKER = "local copy of kitting.owl"


@pytest.fixture
def local_dir(tmp_path: Path) -> Iterator[Path]:
    """A folder with a marked copy of kitting.owl, searched by owlready2 for imports."""
    text = default_ontology_path().read_text(encoding="utf-8")
    about = f'<rdf:Description rdf:about="{KITTING_NS.rstrip("#")}">'
    assert about in text
    marked = text.replace(about, f"{about}\n    <rdfs:comment>{MARKER}</rdfs:comment>", 1)
    (tmp_path / "kitting.owl").write_text(marked, encoding="utf-8")
    owlready2.onto_path.insert(0, str(tmp_path))
    try:
        yield tmp_path
    finally:
        owlready2.onto_path.remove(str(tmp_path))


def _open(path: Path) -> owlready2.Ontology:
    world = owlready2.World()
    # only_local: the import must be resolved from onto_path, never from the network
    return world.get_ontology(path.resolve().as_uri()).load(only_local=True)


def _check(onto: owlready2.Ontology, ws: Workstation) -> None:
    imported = [o.base_iri for o in onto.imported_ontologies]
    assert imported == [KITTING_NS]
    kitting = onto.imported_ontologies[0]
    assert MARKER in kitting.metadata.comment  # read from the local folder
    assert {c.name for c in kitting.classes()} == set(load_schema().classes)
    names = {n.name for n in ws.root.walk() if n.name is not None}
    assert {i.name for i in onto.individuals()} == names
    for obj in ws.objects[:50]:
        individual = onto.search_one(iri=f"*#{obj.name}")
        assert individual is not None, obj.name
        assert kitting[obj.cls] in individual.is_a


def test_nist_workstation_written_as_owl_opens_in_owlready2(local_dir: Path) -> None:
    ws = load_workstation(NIST_INIT)
    path = local_dir / "init.owl"
    write_workstation(ws, path)
    onto = _open(path)
    _check(onto, ws)
    # values come through typed: NIST's part_a_1 point is (0.159, 0.1, 0.0001) on its tray
    point = onto.search_one(iri="*#part_a_1_point")
    kitting = onto.imported_ontologies[0]
    assert float(kitting.hasPoint_X[point][0]) == pytest.approx(0.159)
    assert float(kitting.hasPoint_Y[point][0]) == pytest.approx(0.1)
    sku = onto.search_one(iri="*#stock_keeping_unit_part_a")
    assert [e.name for e in kitting.hasStockKeepingUnit_EndEffectorName[sku]] == ["part_gripper"]


@pytest.mark.parametrize(
    "path", EXAMPLE_OWL, ids=[f"{p.parent.name}/{p.name}" for p in EXAMPLE_OWL]
)
def test_example_files_open_in_owlready2(local_dir: Path, path: Path) -> None:
    copy = local_dir / path.name
    shutil.copy(path, copy)
    _check(_open(copy), load_workstation(path))
