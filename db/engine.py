"""Opening databases by URL, and turning SQLAlchemy's and the drivers' errors into DatabaseError.

Backends: a SQLite file (``sqlite:///path``, the default ``sqlite:///kitpipe.db``), SQLite in
memory (``sqlite://``), and MySQL/MariaDB (``mysql+pymysql://user:password@host:port/db``).
A plain path without ``://`` is taken as a SQLite file. Passwords never appear in a message:
every URL shown is masked and every error text is scrubbed of the password.
"""

from __future__ import annotations

import contextlib
import re
import time
import weakref
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

import sqlalchemy as sa
from sqlalchemy import event, exc
from sqlalchemy.engine import URL, Connection, Engine
from sqlalchemy.pool import StaticPool

from kitpipe.errors import DatabaseError

DEFAULT_URL = "sqlite:///kitpipe.db"
SQLITE_BUSY_TIMEOUT_S = 30.0
MYSQL_CONNECT_TIMEOUT_S = 5
RETRIES = 8  # deadlocks and lock wait timeouts are retried this often

T = TypeVar("T")

_PASSWORD_IN_URL = re.compile(r"(?P<head>://[^/:@]*:)(?P<pw>[^@/]*)(?P<at>@)")


class ConflictError(DatabaseError):
    """An update was refused because another writer changed the object first."""


def mask_url(text: str) -> str:
    """The URL (or any text containing URLs) with every password replaced by ``***``."""
    return _PASSWORD_IN_URL.sub(lambda m: f"{m['head']}***{m['at']}", text)


@dataclass(frozen=True)
class Backend:
    """An opened database: its engine, its dialect name and how it is shown to users."""

    engine: Engine
    dialect: str  # "sqlite" | "mysql"
    shown: str  # the URL with the password masked
    password: str | None = field(repr=False)
    memory: bool = False

    def scrub(self, text: str) -> str:
        """The text with the password (if any) removed."""
        text = mask_url(text)
        if self.password:
            text = text.replace(self.password, "***")
        return text


def parse_url(text: str) -> URL:
    """The SQLAlchemy URL of a ``--db`` argument (a bare path means a SQLite file)."""
    if not text.strip():
        raise DatabaseError(
            "empty database URL (expected sqlite:///FILE, a file path, sqlite:// for memory, "
            "or mysql+pymysql://user:password@host/db)"
        )
    if "://" not in text:
        text = "sqlite:///" + text
    try:
        url = sa.engine.make_url(text)
    except (exc.ArgumentError, ValueError):
        raise DatabaseError(f"not a database URL: {mask_url(text)}") from None
    return url


def open_backend(text: str = DEFAULT_URL) -> Backend:
    """Create the engine of a database URL (no connection is made yet)."""
    url = parse_url(text)
    shown = url.render_as_string(hide_password=True)
    backend_name = url.get_backend_name()
    driver = url.get_driver_name()
    if backend_name == "sqlite":
        database = url.database or ""
        memory = database in ("", ":memory:")
        if memory:
            engine = sa.create_engine(
                "sqlite://",
                poolclass=StaticPool,
                connect_args={"check_same_thread": False},
            )
        else:
            engine = sa.create_engine(url, connect_args={"timeout": SQLITE_BUSY_TIMEOUT_S})
        _sqlite_transactions(engine, wal=not memory)
        return Backend(engine, "sqlite", shown, None, memory)
    if backend_name in ("mysql", "mariadb"):
        if driver != "pymysql":
            raise DatabaseError(
                f"unsupported MySQL driver {driver!r} in {shown} (use mysql+pymysql://...)"
            )
        engine = sa.create_engine(
            url,
            pool_pre_ping=True,
            connect_args={"connect_timeout": MYSQL_CONNECT_TIMEOUT_S, "charset": "utf8mb4"},
        )
        return Backend(engine, "mysql", shown, url.password, False)
    raise DatabaseError(
        f"unsupported database {backend_name!r} in {shown} "
        "(use sqlite:///FILE, sqlite:// or mysql+pymysql://user:password@host:port/db)"
    )


def _sqlite_transactions(engine: Engine, *, wal: bool) -> None:
    """Let SQLAlchemy, not the sqlite3 module, begin transactions; writers BEGIN IMMEDIATE."""

    @event.listens_for(engine, "connect")
    def on_connect(dbapi_connection: Any, _record: Any) -> None:
        dbapi_connection.isolation_level = None
        cursor = dbapi_connection.cursor()
        cursor.execute("PRAGMA foreign_keys=ON")
        if wal:
            cursor.execute("PRAGMA journal_mode=WAL")
            cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    @event.listens_for(engine, "checkin")
    def on_checkin(dbapi_connection: Any, _record: Any) -> None:
        # only when a bulk load turned them off: setting the pragma expires every prepared
        # statement of the connection (each would be compiled again by the next transaction)
        if dbapi_connection.execute("PRAGMA foreign_keys").fetchone()[0] != 1:
            dbapi_connection.execute("PRAGMA foreign_keys=ON")

    @event.listens_for(engine, "begin")
    def on_begin(conn: Connection) -> None:
        options = conn.get_execution_options()
        if options.get("isolation_level") == "AUTOCOMMIT":
            return
        if options.get("kitpipe_bulk"):
            # a whole load replaces every row: no per-row foreign key checks (on again at checkin)
            conn.exec_driver_sql("PRAGMA foreign_keys=OFF")
        # on the driver's connection as it is (a statement run by SQLAlchemy costs as much
        # again as the whole transaction of a small plan action); its errors become
        # SQLAlchemy's, as from any statement
        sql = "BEGIN IMMEDIATE" if options.get("kitpipe_write") else "BEGIN"
        driver = conn.connection.driver_connection
        error_class = conn.dialect.loaded_dbapi.Error
        try:
            driver.execute(sql)  # type: ignore[union-attr]
        except error_class as error:
            raise exc.DBAPIError.instance(
                sql, (), error, error_class, dialect=conn.dialect
            ) from error


def _is_retryable(error: exc.DBAPIError, dialect: str) -> bool:
    code = _mysql_code(error)
    if dialect == "mysql":
        # deadlock, lock wait timeout, a table swapped in by a load after the snapshot was taken
        return code in (1213, 1205, 1412)
    return False


def _mysql_code(error: exc.DBAPIError) -> int | None:
    args: tuple[Any, ...] = tuple(getattr(error.orig, "args", ()))
    return args[0] if args and isinstance(args[0], int) else None


def describe(error: exc.SQLAlchemyError, backend: Backend) -> str:
    """One line saying what went wrong, without SQL, parameters or password."""
    if isinstance(error, exc.DBAPIError):
        code = _mysql_code(error)
        args: tuple[Any, ...] = tuple(getattr(error.orig, "args", ()))
        detail = str(args[1]) if code is not None and len(args) > 1 else str(error.orig)
        detail = backend.scrub(detail)
        if code in (2003, 2005, 2006, 2013):
            return f"cannot reach the database server of {backend.shown}: {detail}"
        if code == 1045:
            return f"access denied to {backend.shown} (wrong user name or password)"
        if code == 1049:
            return f"the database of {backend.shown} does not exist: {detail}"
        if code == 1044:
            return f"the user of {backend.shown} may not use that database: {detail}"
        if backend.dialect == "sqlite":
            if "unable to open database file" in detail:
                return f"cannot open the SQLite file of {backend.shown}"
            if "file is not a database" in detail:
                return f"{backend.shown} is not a SQLite database"
        detail = detail.splitlines()[0] if detail else type(error.orig).__name__
        return f"database error on {backend.shown}: {detail}"
    first = (str(error).splitlines() or [type(error).__name__])[0]
    return f"database error on {backend.shown}: {backend.scrub(first)}"


def database_error(error: exc.SQLAlchemyError, backend: Backend) -> DatabaseError:
    return DatabaseError(mask_url(describe(error, backend)))


@contextmanager
def connection(backend: Backend) -> Iterator[Connection]:
    """A connection for reading; errors become DatabaseError."""
    try:
        with backend.engine.connect() as conn:
            yield conn
    except exc.SQLAlchemyError as error:
        raise database_error(error, backend) from None


def in_transaction(
    backend: Backend, work: Callable[[Connection], T], *, write: bool = True, bulk: bool = False
) -> T:
    """Run ``work`` in one transaction (retried on deadlock); commit, or roll back on any error."""
    for attempt in range(RETRIES + 1):
        try:
            with backend.engine.connect() as conn:
                if write and backend.dialect == "mysql":
                    # writers lock what they read; no gap locks, fewer deadlocks
                    conn = conn.execution_options(isolation_level="READ COMMITTED")
                elif write:
                    conn = conn.execution_options(kitpipe_write=True, kitpipe_bulk=bulk)
                with conn.begin():
                    return work(conn)
        except exc.DBAPIError as error:
            if attempt < RETRIES and _is_retryable(error, backend.dialect):
                time.sleep(0.01 * (attempt + 1))
                continue
            raise database_error(error, backend) from None
        except exc.SQLAlchemyError as error:
            raise database_error(error, backend) from None
    raise AssertionError("unreachable")  # pragma: no cover


class HeldConnection:
    """One connection kept for a series of write transactions (a plan's actions, one each).

    ``run(work)`` is ``in_transaction(backend, work)`` without a pool checkout, a check-in and
    a new ``Connection`` per transaction: each call is still its own transaction (begun, then
    committed, or rolled back on any error, deadlocks retried). After an error the connection
    is given back and the next call takes a fresh one. ``close()`` gives it back; so does the
    garbage collector when the holder goes, and ``PoseDatabase.close``.
    """

    def __init__(self, backend: Backend) -> None:
        self.backend = backend
        self._held: list[Connection] = []  # (shared with the finalizer, which holds no self)
        self._finalizer = weakref.finalize(self, _close_held, self._held)

    def _connection(self) -> Connection:
        if not self._held:
            conn = self.backend.engine.connect()
            if self.backend.dialect == "mysql":
                # writers lock what they read; no gap locks, fewer deadlocks
                conn = conn.execution_options(isolation_level="READ COMMITTED")
            else:
                conn = conn.execution_options(kitpipe_write=True, kitpipe_bulk=False)
            self._held.append(conn)
        return self._held[0]

    def run(self, work: Callable[[Connection], T]) -> T:
        """Run ``work`` in one transaction on the held connection; commit, or roll back."""
        for attempt in range(RETRIES + 1):
            try:
                conn = self._connection()
                try:
                    with conn.begin():
                        return work(conn)
                except BaseException:
                    self.close()  # a fresh connection for the next transaction
                    raise
            except exc.DBAPIError as error:
                if attempt < RETRIES and _is_retryable(error, self.backend.dialect):
                    time.sleep(0.01 * (attempt + 1))
                    continue
                raise database_error(error, self.backend) from None
            except exc.SQLAlchemyError as error:
                raise database_error(error, self.backend) from None
        raise AssertionError("unreachable")  # pragma: no cover

    def close(self) -> None:
        """Give the connection back to the pool (a later ``run`` takes another)."""
        _close_held(self._held)


def _close_held(held: list[Connection]) -> None:
    while held:
        conn = held.pop()
        with contextlib.suppress(exc.SQLAlchemyError):  # a broken one is dropped all the same
            conn.close()


def sqlite_path(backend: Backend) -> Path | None:
    """The file of a SQLite file database, else None."""
    if backend.dialect != "sqlite" or backend.memory:
        return None
    return Path(backend.engine.url.database or "")
