"""The throwaway MariaDB server: found from the installed binaries, or a clear failure."""

from __future__ import annotations

import pytest

from kitpipe.errors import DatabaseError
from tests.db import mariadb_server as servers


def test_missing_binaries_name_the_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(servers, "SEARCH", ())
    monkeypatch.setenv("PATH", "")
    with pytest.raises(DatabaseError, match="install Debian's mariadb-server"):
        servers.binaries()


def test_the_server_listens_on_loopback_only(mariadb_server: servers.Server) -> None:
    import pymysql

    conn = pymysql.connect(
        host="127.0.0.1",
        port=mariadb_server.port,
        user=mariadb_server.user,
        password=mariadb_server.password,
    )
    try:
        with conn.cursor() as cursor:
            cursor.execute("SELECT @@bind_address, @@port")
            assert cursor.fetchone() == ("127.0.0.1", mariadb_server.port)
    finally:
        conn.close()
    assert mariadb_server.password not in repr(mariadb_server)
