"""The workstation files the database tests run on: NIST's XML examples and examples/."""

from __future__ import annotations

from pathlib import Path

from kitpipe.errors import OntologyError
from kitpipe.ontology import Workstation, load_workstation
from tests.conftest import NIST_EXAMPLES, ROOT

EXAMPLES = ROOT / "examples"


def workstation_files() -> list[Path]:
    """NIST's XML examples and every file in examples/ that load_workstation accepts."""
    files = sorted(NIST_EXAMPLES.glob("kittingInstances*.xml"))
    files += sorted(p for p in EXAMPLES.rglob("*") if p.suffix in (".xml", ".owl") and p.is_file())
    return files


_loaded: dict[Path, Workstation | None] = {}


def loaded(path: Path) -> Workstation | None:
    """The workstation of a file (cached), None if load_workstation does not accept it."""
    if path not in _loaded:
        try:
            _loaded[path] = load_workstation(path)
        except OntologyError:
            _loaded[path] = None
    return _loaded[path]
