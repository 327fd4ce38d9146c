"""Backends for the database tests: every test taking ``db_url`` runs on SQLite and on MariaDB.

The MariaDB server is a throwaway one started from the installed binaries (Debian's
``mariadb-server``): private data directory, a free port on 127.0.0.1, removed at the end of the
session. Missing binaries fail the tests; they are never skipped.
"""

from __future__ import annotations

import itertools
from collections.abc import Generator, Iterator
from pathlib import Path
from typing import Any

import pytest
from db_files import NIST_EXAMPLES

from kitpipe.errors import DatabaseError
from kitpipe.ontology import Workstation, load_workstation

BACKENDS = ("sqlite", "mariadb")
_counter = itertools.count()


@pytest.fixture(scope="session")
def mariadb_server() -> Iterator[object]:
    from tests.db.mariadb_server import memory_folder, throwaway_mariadb

    try:  # its files in memory if there is room: DDL is what takes MariaDB's time in tests
        context = throwaway_mariadb(parent=memory_folder())
        server = context.__enter__()
    except DatabaseError as exc:
        pytest.fail(f"cannot start the throwaway MariaDB server: {exc}", pytrace=False)
    try:
        yield server
    finally:
        context.__exit__(None, None, None)


_pool: list[str] = []  # MariaDB databases holding the empty tables of the packaged ontology


def make_url(backend: str, request: pytest.FixtureRequest, tmp_path: Path) -> Generator[str]:
    """A database with no workstation in it (MariaDB ones are reused: DDL is slow there)."""
    if backend == "sqlite":
        yield f"sqlite:///{tmp_path / 'kitpipe.db'}"
        return
    server = request.getfixturevalue("mariadb_server")
    if _pool:
        name = _pool.pop()
        url = server.url(name)
    else:
        name = f"kp_test_{next(_counter)}"
        url = server.create_database(name)
    try:
        yield url
    finally:
        _give_back(server, name, url)


def _give_back(server: Any, name: str, url: str) -> None:
    """Keep the database for the next test if it has our tables (emptied); else drop it."""
    from kitpipe.db import PoseDatabase

    with PoseDatabase(url) as db:
        try:
            db.clear()
            _pool.append(name)
            return
        except DatabaseError:
            pass
    server.drop_database(name)


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A fresh empty database on each backend."""
    yield from make_url(request.param, request, tmp_path)


@pytest.fixture
def mariadb_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A fresh empty MariaDB database, for what only MySQL does (the table swap of big loads)."""
    yield from make_url("mariadb", request, tmp_path)


@pytest.fixture(scope="module", params=BACKENDS)
def read_only_url(
    request: pytest.FixtureRequest,
    tmp_path_factory: pytest.TempPathFactory,
    nist_init: Workstation,
) -> Iterator[str]:
    """A database holding Init1, shared by a module's tests that only read (checked after)."""
    from kitpipe.db import PoseDatabase

    urls = make_url(request.param, request, tmp_path_factory.mktemp("read_only"))
    url = next(urls)
    with PoseDatabase(url) as db:
        db.load(nist_init)
    yield url
    with PoseDatabase(url) as db:
        assert db.workstation() == nist_init, "a read-only test changed the shared database"
    urls.close()  # gives the MariaDB database back


@pytest.fixture(params=BACKENDS)
def backend(request: pytest.FixtureRequest) -> str:
    return str(request.param)


@pytest.fixture(scope="session")
def nist_init() -> Workstation:
    return load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")


@pytest.fixture(scope="session")
def nist_goal() -> Workstation:
    return load_workstation(NIST_EXAMPLES / "kittingInstancesGoal1.xml")
