"""``kitpipe db load|dump|pose`` end to end, and the errors users see."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from kitpipe.cli import main
from kitpipe.ontology import Workstation, load_workstation, write_workstation
from tests.conftest import NIST_EXAMPLES

INIT = NIST_EXAMPLES / "kittingInstancesInit1.xml"


def test_load_pose_dump(db_url: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["db", "load", str(INIT), "--db", db_url]) == 0
    capsys.readouterr()
    assert main(["db", "pose", "part_a_1", "--db", db_url, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data) == ["name", "ref_object", "point", "x_axis", "z_axis", "world"]
    assert data["name"] == "part_a_1" and data["ref_object"] == "part_a_supply"
    assert data["point"] == pytest.approx([0.159, 0.1, 0.0001])
    assert data["x_axis"] == [1.0, 0.0, 0.0] and data["z_axis"] == [0.0, 0.0, 1.0]
    assert list(data["world"]) == ["point", "x_axis", "z_axis"]
    assert data["world"]["point"] == pytest.approx([5.659, 1.1, 0.0001])
    for suffix in (".xml", ".owl"):
        out = tmp_path / f"dump{suffix}"
        assert main(["db", "dump", "--db", db_url, "--out", str(out)]) == 0
        assert load_workstation(out).root == load_workstation(INIT).root


def test_pose_json_is_in_meters(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ws = load_workstation(INIT)
    fields = tuple((e, "millimeter" if e == "LengthUnit" else v) for e, v in ws.root.fields)
    mm = tmp_path / "mm.xml"
    write_workstation(Workstation(ws.root.with_fields(fields)), mm)
    url = f"sqlite:///{tmp_path / 'mm.db'}"
    assert main(["db", "load", str(mm), "--db", url]) == 0
    capsys.readouterr()
    assert main(["db", "pose", "part_a_1", "--db", url, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["point"] == pytest.approx([0.000159, 0.0001, 0.0000001])
    assert data["world"]["point"] == pytest.approx([0.005659, 0.0011, 0.0000001])


def test_default_database_is_kitpipe_db_here(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["db", "load", str(INIT)]) == 0
    assert (tmp_path / "kitpipe.db").is_file()
    assert main(["db", "pose", "kit_tray_1"]) == 0


def test_dump_to_stdout_is_nist_xml(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    url = f"sqlite:///{tmp_path / 'k.db'}"
    assert main(["db", "load", str(INIT), "--db", url]) == 0
    capsys.readouterr()
    assert main(["db", "dump", "--db", url]) == 0
    out = capsys.readouterr().out
    assert out.startswith("<?xml") and "urn:kitting" in out


def test_unknown_object_is_an_input_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"sqlite:///{tmp_path / 'k.db'}"
    main(["db", "load", str(INIT), "--db", url])
    capsys.readouterr()
    assert main(["db", "pose", "nothing_here", "--db", url]) == 3
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "nothing_here" in err and "Traceback" not in err


def test_a_missing_database_file_is_not_created(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    url = f"sqlite:///{tmp_path / 'none.db'}"
    assert main(["db", "pose", "part_a_1", "--db", url]) == 3
    assert main(["db", "dump", "--db", url]) == 3
    assert "kitpipe db load" in capsys.readouterr().err
    assert not (tmp_path / "none.db").exists()
    assert main(["db", "load", str(INIT), "--db", "sqlite:////no/such/folder/k.db"]) == 3
    assert "cannot open the SQLite file" in capsys.readouterr().err


def _one_line_without(password: str, capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert password not in err
    assert "Traceback" not in err
    return err


def test_wrong_credentials(
    backend: str, request: pytest.FixtureRequest, capsys: pytest.CaptureFixture[str]
) -> None:
    if backend == "sqlite":  # a SQLite URL has no credentials: a file that is not a database
        assert main(["db", "pose", "x", "--db", f"sqlite:///{INIT}"]) == 3
        assert "not a SQLite database" in _one_line_without("\x00", capsys)
        return
    server = request.getfixturevalue("mariadb_server")
    url = server.create_database("kp_wrong_password")
    try:
        wrong = url.replace(server.password, "Wr0ngSecret")
        assert main(["db", "pose", "x", "--db", wrong]) == 3
        err = _one_line_without("Wr0ngSecret", capsys)
        assert "access denied" in err and server.password not in err
        assert main(["db", "load", str(INIT), "--db", wrong]) == 3
        _one_line_without("Wr0ngSecret", capsys)
        from kitpipe.db import PoseDatabase

        with PoseDatabase(url) as db:  # nothing shown of a database carries its password
            shown = db.url + repr(db.backend) + repr(db.backend.engine) + str(db.backend.engine.url)
            assert server.password not in shown
    finally:
        server.drop_database("kp_wrong_password")


def test_unreachable_server(capsys: pytest.CaptureFixture[str]) -> None:
    from tests.db.mariadb_server import free_port

    url = f"mysql+pymysql://kitpipe:S3cretPass@127.0.0.1:{free_port()}/kitpipe"
    assert main(["db", "pose", "x", "--db", url]) == 3
    err = _one_line_without("S3cretPass", capsys)
    assert "cannot reach the database server" in err and "kitpipe:***@127.0.0.1" in err


@pytest.mark.parametrize(
    "url, message",
    [
        ("postgresql://u:S3cretPass@localhost/db", "unsupported database"),
        ("mysql+mysqldb://u:S3cretPass@localhost/db", "unsupported MySQL driver"),
        ("mysql+pymysql://u:S3cretPass@localhost:notaport/db", "not a database URL"),
        ("sqlite:////no/such/folder/k.db", "no database file /no/such/folder/k.db"),
    ],
)
def test_wrong_urls(url: str, message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["db", "pose", "x", "--db", url]) == 3
    assert message in _one_line_without("S3cretPass", capsys)


def _moved(url: str) -> None:
    """Two plan actions and a change outside a plan, through the API."""
    from kitpipe.db import PoseDatabase
    from kitpipe.ontology import Pose

    with PoseDatabase(url) as db:
        db.move("part_a_1", "part_gripper", Pose((0.0, 0.0, -0.02)), action=7)
        db.move("part_a_1", "kit_tray_1", Pose((0.1, 0.05, 0.0)), action=8)
        db.move("robot_1", "kitting_workstation_1", Pose((1.0, 2.0, 0.5)))


def test_history(db_url: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["db", "load", str(INIT), "--db", db_url]) == 0
    capsys.readouterr()
    assert main(["db", "history", "--db", db_url]) == 0
    assert capsys.readouterr().out.startswith("no changes in ")
    _moved(db_url)
    assert main(["db", "history", "--db", db_url, "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["workstation"] == "kitting_workstation_1"
    changes = data["changes"]
    assert [(c["action"], c["object"], c["kind"]) for c in changes] == [
        (7, "part_a_1", "move"),
        (8, "part_a_1", "move"),
        (None, "robot_1", "move"),
    ]
    first = changes[0]
    assert list(first) == ["id", "action", "at", "kind", "object", "old", "new", "version"]
    assert first["old"]["ref_object"] == "part_a_supply"
    assert first["old"]["point"] == pytest.approx([0.159, 0.1, 0.0001])
    assert first["new"] == {
        "ref_object": "part_gripper",
        "point": [0.0, 0.0, -0.02],
        "x_axis": [1.0, 0.0, 0.0],
        "z_axis": [0.0, 0.0, 1.0],
    }
    assert first["version"] == 1 and changes[1]["version"] == 2
    assert changes[1]["old"] == first["new"]
    assert first["at"].endswith("Z") and len(first["at"]) == len("2025-01-01T00:00:00.000000Z")
    # one object's, one action's
    assert main(["db", "history", "--db", db_url, "--object", "robot_1", "--json"]) == 0
    assert [c["object"] for c in json.loads(capsys.readouterr().out)["changes"]] == ["robot_1"]
    assert main(["db", "history", "--db", db_url, "--action", "8", "--json"]) == 0
    assert [c["action"] for c in json.loads(capsys.readouterr().out)["changes"]] == [8]
    assert main(["db", "history", "--db", db_url, "--action", "9"]) == 0
    assert capsys.readouterr().out.startswith("no changes in plan action 9 in ")
    # as text: a header, then a line per change
    assert main(["db", "history", "--db", db_url]) == 0
    header, *lines = capsys.readouterr().out.splitlines()
    assert header.split()[:2] == ["action", "time"]
    assert len(lines) == 3
    assert lines[0].split()[0] == "7" and lines[2].split()[0] == "-"
    assert "part_a_1: part_a_supply (0.159, 0.1, 0.0001) -> part_gripper (0, 0, -0.02)" in lines[0]


def test_history_is_in_meters(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    ws = load_workstation(INIT)
    fields = tuple((e, "millimeter" if e == "LengthUnit" else v) for e, v in ws.root.fields)
    mm = tmp_path / "mm.xml"
    write_workstation(Workstation(ws.root.with_fields(fields)), mm)
    url = f"sqlite:///{tmp_path / 'mm.db'}"
    assert main(["db", "load", str(mm), "--db", url]) == 0
    _moved(url)
    capsys.readouterr()
    assert main(["db", "history", "--db", url, "--json"]) == 0
    first = json.loads(capsys.readouterr().out)["changes"][0]
    assert first["old"]["point"] == pytest.approx([0.000159, 0.0001, 0.0000001])
    assert first["new"]["point"] == pytest.approx([0.0, 0.0, -0.00002])
    assert first["new"]["z_axis"] == [0.0, 0.0, 1.0]  # axes have no unit
