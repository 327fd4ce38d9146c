"""MySQL loads of a big previous content: fill shadow tables, then swap them in atomically.

Deleting a big previous content inside the load's transaction costs InnoDB seconds (every
index entry, undo for every row). Instead the new rows go into shadow tables (``kp_node$s``,
``part$s``, ...: the same columns, keys and indexes, foreign keys to each other), committed
there; one ``RENAME TABLE`` then swaps every live table with its shadow. MariaDB (10.6 and
later) and MySQL 8 make that statement atomic, so readers see the old content or the new one,
never a mix, and a load killed at any moment before it leaves the old content in place. The old
content, now in the shadow tables, is emptied with ``TRUNCATE`` for the next swap (a load killed
before that has it emptied by the next one).

A named lock (``GET_LOCK``) keeps two such loads of one database from sharing the shadow tables;
the server releases it if the loading process dies.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import sqlalchemy as sa
from sqlalchemy import exc
from sqlalchemy.engine import Connection

from kitpipe.db.engine import Backend, database_error
from kitpipe.db.mapping import SWAP_SUFFIX, Mapping
from kitpipe.db.store import Rows, insert_tables
from kitpipe.errors import DatabaseError

LOCK_TIMEOUT_S = 60  # waiting for another load of the same database
METADATA_LOCK_WAIT_S = 60  # waiting for open transactions on the live tables before the swap


def load(
    backend: Backend,
    mapping: Mapping,
    rows: Rows,
    total: int,
    progress: Callable[[int, int], None] | None,
) -> int:
    """Replace the live tables' content by ``rows`` through the shadow tables; the row count."""
    shadow = mapping.shadow
    try:
        with backend.engine.connect() as conn:
            try:
                _load(conn, mapping, shadow, rows, total, progress, backend)
            finally:
                # its session settings are the load's own: the connection is not reused
                conn.invalidate()
    except exc.SQLAlchemyError as error:
        raise database_error(error, backend) from None
    return total


def _load(
    conn: Connection,
    mapping: Mapping,
    shadow: dict[str, sa.Table],
    rows: Rows,
    total: int,
    progress: Callable[[int, int], None] | None,
    backend: Backend,
) -> None:
    database = conn.exec_driver_sql("SELECT DATABASE()").scalar()
    lock = f"kitpipe load {database}"[:64]
    got = conn.exec_driver_sql("SELECT GET_LOCK(%s, %s)", (lock, LOCK_TIMEOUT_S)).scalar()
    if got != 1:
        raise DatabaseError(
            f"another load of {backend.shown} is still running after {LOCK_TIMEOUT_S} s"
        )
    # the rows are a checked, consistent set: no per-row checks; shadows point to each other
    conn.exec_driver_sql("SET SESSION foreign_key_checks = 0, unique_checks = 0")
    conn.exec_driver_sql(f"SET SESSION lock_wait_timeout = {METADATA_LOCK_WAIT_S}")
    existing = set(sa.inspect(conn).get_table_names())
    missing = [t for t in shadow.values() if t.name not in existing]
    if missing:
        missing[0].metadata.create_all(conn, tables=missing, checkfirst=False)
    _truncate_filled(conn, [t.name for t in shadow.values() if t.name in existing])
    conn.commit()
    _fill(conn, backend, rows.tables(mapping), shadow, total, progress)
    quote = conn.dialect.identifier_preparer.quote_identifier
    renames = []
    for name, table in shadow.items():
        live, new, old = quote(name), quote(table.name), quote(name + SWAP_SUFFIX)
        renames += [f"{live} TO {old}", f"{new} TO {live}", f"{old} TO {new}"]
    conn.exec_driver_sql("RENAME TABLE " + ", ".join(renames))  # the commit point
    _truncate_filled(conn, [t.name for t in shadow.values()])
    conn.commit()


def _fill(
    conn: Connection,
    backend: Backend,
    tables: list[tuple[sa.Table, Sequence[Sequence[Any]]]],
    shadow: dict[str, sa.Table],
    total: int,
    progress: Callable[[int, int], None] | None,
) -> None:
    """Insert into the shadow tables on two connections at once, each with a share of the rows.

    Nothing is visible before the swap, so the shares need not be one transaction: while the
    server stores one statement, the other connection's next one is being built.
    """
    shares: list[list[tuple[sa.Table, Sequence[Sequence[Any]]]]] = [[], []]
    sizes = [0, 0]
    for item in sorted(tables, key=lambda item: -len(item[1])):
        k = sizes.index(min(sizes))
        shares[k].append(item)
        sizes[k] += len(item[1])
    done = 0
    lock = threading.Lock()

    def fill(target: Connection, share: list[tuple[sa.Table, Sequence[Sequence[Any]]]]) -> None:
        nonlocal done
        for count in insert_tables(target, share, into=shadow):
            with lock:
                done += count
                if progress is not None:
                    progress(done, total)
        target.commit()

    errors: list[BaseException] = []

    def other() -> None:
        try:
            with backend.engine.connect() as second:
                try:
                    second.exec_driver_sql("SET SESSION foreign_key_checks = 0, unique_checks = 0")
                    fill(second, shares[1])
                finally:
                    second.invalidate()
        except BaseException as error:  # handed to the main thread, which raises it
            errors.append(error)

    import os

    if os.environ.get("SEQ"):
        fill(conn, shares[0])
        fill(conn, shares[1])
    else:
        helper = threading.Thread(target=other, name="kitpipe-db-load", daemon=True)
        helper.start()
        try:
            fill(conn, shares[0])
        finally:
            helper.join()
    if errors:
        raise errors[0]


def _truncate_filled(conn: Connection, names: Iterable[str]) -> None:
    """Empty those of the tables that hold rows (one query finds them)."""
    names = list(names)
    if not names:
        return
    quote = conn.dialect.identifier_preparer.quote_identifier
    probe = " UNION ALL ".join(
        f"SELECT {i} FROM (SELECT 1 FROM {quote(n)} LIMIT 1) AS t{i}" for i, n in enumerate(names)
    )
    filled = [names[i] for i in conn.exec_driver_sql(probe).scalars()]
    for name in filled:
        conn.exec_driver_sql(f"TRUNCATE TABLE {quote(name)}")
