"""A throwaway MariaDB server for tests and benchmarks, started from the installed binaries.

It runs with a private data directory (``mariadb-install-db``), listens on a free port of
127.0.0.1 only, and is stopped and removed when the context ends. Debian's ``mariadb-server``
package provides the binaries; nothing of the system's own server is used or started.
"""

from __future__ import annotations

import os
import secrets
import shutil
import signal
import socket
import subprocess
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from kitpipe.errors import DatabaseError

SERVER_NAMES = ("mariadbd", "mysqld")
INSTALL_NAMES = ("mariadb-install-db", "mysql_install_db")
SEARCH = ("/usr/sbin", "/usr/bin", "/usr/local/sbin", "/usr/local/bin", "/usr/libexec")
START_TIMEOUT_S = 30.0


def _find(names: tuple[str, ...]) -> str | None:
    path = os.environ.get("PATH", "") + os.pathsep + os.pathsep.join(SEARCH)
    for name in names:
        found = shutil.which(name, path=path)
        if found:
            return found
    return None


def binaries() -> tuple[str, str]:
    """The server and install-db programs; DatabaseError naming the package if missing."""
    server, install = _find(SERVER_NAMES), _find(INSTALL_NAMES)
    if server is None or install is None:
        missing = ", ".join(
            n for n, f in (("mariadbd", server), ("mariadb-install-db", install)) if f is None
        )
        raise DatabaseError(
            f"MariaDB server binaries not found ({missing}); install Debian's mariadb-server "
            "package (apt-get install mariadb-server)"
        )
    return server, install


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class Server:
    """A running throwaway server: admin access by socket, a user with a password by TCP."""

    port: int
    socket: str
    user: str
    password: str = field(repr=False)
    datadir: str = ""

    def url(self, database: str) -> str:
        return f"mysql+pymysql://{self.user}:{self.password}@127.0.0.1:{self.port}/{database}"

    def admin(self, sql: str) -> None:
        """Run a statement as root over the private socket."""
        import pymysql

        conn = pymysql.connect(unix_socket=self.socket, user="root", password="", autocommit=True)
        try:
            with conn.cursor() as cursor:
                cursor.execute(sql)
        finally:
            conn.close()

    def create_database(self, name: str) -> str:
        """A new empty database the user may use; its URL."""
        self.admin(f"CREATE DATABASE `{name}` CHARACTER SET utf8mb4 COLLATE utf8mb4_bin")
        self.admin(f"GRANT ALL ON `{name}`.* TO '{self.user}'@'127.0.0.1'")
        return self.url(name)

    def drop_database(self, name: str) -> None:
        self.admin(f"DROP DATABASE IF EXISTS `{name}`")


def memory_folder(free_bytes: int = 1 << 30) -> str | None:
    """A folder in memory (``/dev/shm``) with that much room, for a faster throwaway server."""
    folder = "/dev/shm"
    try:
        if os.path.isdir(folder) and shutil.disk_usage(folder).free >= free_bytes:
            return folder
    except OSError:
        return None
    return None


@contextmanager
def throwaway_mariadb(*, user: str = "kitpipe", parent: str | None = None) -> Iterator[Server]:
    """Start a private MariaDB server; stop it and delete its files afterwards.

    Its files go into a new folder in ``parent`` (default: the system's temporary folder;
    tests pass ``memory_folder()``, where DDL and the server's start need no disk writes).
    """
    server_bin, install_bin = binaries()
    base = tempfile.mkdtemp(prefix="kitpipe-mariadb-", dir=parent)
    datadir = os.path.join(base, "data")
    sock = os.path.join(base, "mysqld.sock")
    log = os.path.join(base, "server.log")
    as_root = ["--user=root"] if os.geteuid() == 0 else []
    process: subprocess.Popen[bytes] | None = None
    try:
        result = subprocess.run(
            [
                install_bin,
                "--no-defaults",
                f"--datadir={datadir}",
                "--auth-root-authentication-method=normal",
                "--skip-test-db",
                "--skip-name-resolve",
                *as_root,
            ],
            capture_output=True,
            timeout=120,
        )
        if result.returncode != 0:
            tail = (
                (result.stderr or result.stdout).decode(errors="replace").strip().splitlines()[-3:]
            )
            raise DatabaseError(f"mariadb-install-db failed: {' | '.join(tail)}")
        port = free_port()
        process = subprocess.Popen(
            [
                server_bin,
                "--no-defaults",
                f"--datadir={datadir}",
                f"--socket={sock}",
                f"--port={port}",
                "--bind-address=127.0.0.1",
                f"--pid-file={base}/mysqld.pid",
                f"--log-error={log}",
                "--skip-name-resolve",
                "--skip-log-bin",
                "--innodb-buffer-pool-size=128M",
                "--innodb-log-file-size=64M",
                "--innodb-flush-log-at-trx-commit=2",
                "--innodb-file-per-table=0",
                "--innodb-doublewrite=0",
                "--max-connections=200",
                *as_root,
            ],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            start_new_session=True,
        )
        _wait_ready(sock, process, log)
        password = secrets.token_hex(12)
        server = Server(port, sock, user, password, datadir)
        server.admin(f"CREATE USER '{user}'@'127.0.0.1' IDENTIFIED BY '{password}'")
        yield server
    finally:
        if process is not None:
            process.send_signal(signal.SIGTERM)
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
        shutil.rmtree(base, ignore_errors=True)


def _wait_ready(sock: str, process: subprocess.Popen[bytes], log: str) -> None:
    import pymysql

    deadline = time.monotonic() + START_TIMEOUT_S
    while time.monotonic() < deadline:
        if process.poll() is not None:
            text = Path(log).read_text(errors="replace") if Path(log).exists() else ""
            tail = " | ".join(text.strip().splitlines()[-3:])
            raise DatabaseError(f"the MariaDB server stopped at start: {tail}")
        try:
            pymysql.connect(unix_socket=sock, user="root", password="", connect_timeout=1).close()
            return
        except pymysql.err.OperationalError:
            time.sleep(0.05)
    raise DatabaseError(f"the MariaDB server did not start within {START_TIMEOUT_S:.0f} s")
