"""kitpipe OWL files are checked against the ontology's occurrences and datatypes."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.examples import example_path

SKU_LINE = '<kit:hasPart_SkuName rdf:resource="#stock_keeping_unit_part_c"/>'
X_LINE = 'rdf:datatype="http://www.w3.org/2001/XMLSchema#decimal">7.500000</kit:hasPoint_X>'
UNIT_LINE = ">meter</kit:hasKittingWorkstation_LengthUnit>"


def _edited(tmp_path: Path, old: str, new: str) -> Path:
    text = example_path().read_text(encoding="utf-8")
    assert text.count(old) == 1
    path = tmp_path / "edited.owl"
    path.write_text(text.replace(old, new), encoding="utf-8")
    return path


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        (SKU_LINE, "", "part_c_1: Part needs hasPart_SkuName (SkuName)"),
        (X_LINE, X_LINE.replace("7.500000", "seven"), "part_c_supply_point: hasPoint_X is 'seven'"),
        (UNIT_LINE, ">furlong</kit:hasKittingWorkstation_LengthUnit>", "one of meter, millimeter"),
        (SKU_LINE, SKU_LINE + SKU_LINE.replace("_c", "_b"), "hasPart_SkuName 2 times, at most 1"),
    ],
)
def test_structure_errors_name_the_individual(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], old: str, new: str, expected: str
) -> None:
    path = _edited(tmp_path, old, new)
    assert main(["inspect", str(path)]) == 3
    err = capsys.readouterr().err
    assert expected in err
    assert err.count("\n") == 1 and "Traceback" not in err
