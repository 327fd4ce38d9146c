"""Naming a workstation: an embedded example, a file, or an example's folder."""

from __future__ import annotations

from pathlib import Path

from kitpipe.examples import example_path, resolve_workstation


def test_an_example_folder_names_its_init_file(tmp_path: Path) -> None:
    folder = example_path("three_designs").parent
    assert resolve_workstation(str(folder)) == folder / "init.owl"
    (tmp_path / "init.owl").write_text("x")
    assert resolve_workstation(str(tmp_path)) == tmp_path / "init.owl"


def test_a_folder_without_init_file_is_left_as_given(tmp_path: Path) -> None:
    assert resolve_workstation(str(tmp_path)) == tmp_path


def test_names_and_files() -> None:
    assert resolve_workstation(None) == example_path("a2b1c1")
    assert resolve_workstation("large") == example_path("large")
    assert resolve_workstation("some/file.owl") == Path("some/file.owl")
