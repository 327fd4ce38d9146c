"""The workstations the tests build (tests/workstations.py's FAMILIES: more work tables, parts
of several SKUs in one tray, a 13-part design, ...) are valid ones a user could write: they
pass the ontology's checks and come back the same from NIST's XML (valid against kitting.xsd)
and from kitpipe's OWL. A second work table is an Object of class WorkTable: the workstation's
WorkTable field holds one, as in kitting.xsd."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.ontology import load_workstation, write_workstation
from kitpipe.ontology.validate import check_workstation
from tests.workstations import FAMILIES


@pytest.mark.parametrize("name", sorted(FAMILIES))
@pytest.mark.parametrize("ext", ["xml", "owl"])
def test_each_family_is_valid_and_round_trips(name: str, ext: str, tmp_path: Path) -> None:
    ws = check_workstation(FAMILIES[name][0]())
    path = tmp_path / f"ws.{ext}"
    write_workstation(ws, path)
    back = load_workstation(path)
    assert sorted(o.name for o in back.objects) == sorted(o.name for o in ws.objects)
    for obj in ws.objects:
        assert back.object(obj.name).ref_object == obj.ref_object, obj.name
        assert back.world_pose(obj.name).point == pytest.approx(ws.world_pose(obj.name).point)
    tables = [n.name for n in ws.of_class("WorkTable")]
    assert sorted(n.name for n in back.of_class("WorkTable")) == sorted(tables)
