"""``kitpipe db load|dump|pose|history``: the pose database from the command line.

``--db URL`` selects the database; the default is ``sqlite:///kitpipe.db`` in the current folder.
"""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from kitpipe.cli.common import EXIT_OK, print_json

if TYPE_CHECKING:
    from kitpipe.db import PoseDatabase
    from kitpipe.ontology.pose import Pose

DB_HELP = (
    "database URL: sqlite:///FILE (default sqlite:///kitpipe.db in the current folder), "
    "sqlite:// (memory), mysql+pymysql://user:password@host:port/db, or a SQLite file path"
)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.epilog = (
        "--db default: sqlite:///kitpipe.db (a file kitpipe.db in the current folder). "
        "Passwords in URLs are never shown."
    )
    sub = parser.add_subparsers(dest="db_command", metavar="SUBCOMMAND", required=True)
    load = sub.add_parser("load", help="load a workstation file into the database (replacing it)")
    load.add_argument("workstation", help="NIST kitting XML, kitpipe OWL or NIST OWL file")
    load.add_argument("--db", default=None, help=DB_HELP)
    load.add_argument("--json", action="store_true", help="print the result as JSON")
    dump = sub.add_parser("dump", help="write the database's workstation (.xml NIST, .owl OWL)")
    dump.add_argument("--db", default=None, help=DB_HELP)
    dump.add_argument(
        "--out", default=None, help="output file (.xml or .owl); default: XML on stdout"
    )
    pose = sub.add_parser("pose", help="an object's pose, relative and in the workstation frame")
    pose.add_argument("name", help="name of the solid object")
    pose.add_argument("--db", default=None, help=DB_HELP)
    pose.add_argument("--json", action="store_true", help="print the pose as JSON (meters)")
    history = sub.add_parser(
        "history",
        help="the changes of objects' locations since the load, each with its plan action",
        description=(
            "Every change of an object's location since the workstation was loaded, in order: "
            "the plan action (the step's number in the plan, from 1), the time (UTC), the kind "
            "of update (move, create_kit, remove_parts_tray), the object, and its old and new "
            "reference object and pose (meters)."
        ),
    )
    history.add_argument("--object", default=None, metavar="NAME", help="only this object's")
    history.add_argument(
        "--action", type=int, default=None, metavar="N", help="only the changes of plan step N"
    )
    history.add_argument("--db", default=None, help=DB_HELP)
    history.add_argument(
        "--json", action="store_true", help="print the changes as JSON (meters, times ISO 8601)"
    )


def pose_json(
    name: str, ref: str | None, pose: Pose | None, world: Pose, meters_per_unit: float
) -> dict[str, Any]:
    """The ``kitpipe db pose --json`` object; lengths in meters."""

    def point(p: tuple[float, float, float]) -> list[float]:
        return [c * meters_per_unit for c in p]

    return {
        "name": name,
        "ref_object": ref,
        "point": point(pose.point) if pose is not None else None,
        "x_axis": list(pose.x_axis) if pose is not None else None,
        "z_axis": list(pose.z_axis) if pose is not None else None,
        "world": {
            "point": point(world.point),
            "x_axis": list(world.x_axis),
            "z_axis": list(world.z_axis),
        },
    }


def _history_line(data: dict[str, Any]) -> str:
    def where(location: dict[str, Any] | None, missing: str) -> str:
        if location is None:
            return missing
        if location["point"] is None:
            return f"{location['ref_object']} (no pose)"
        return f"{location['ref_object']} {_vec(location['point'])}"

    action = "-" if data["action"] is None else str(data["action"])
    return (
        f"{action:>6}  {data['at']}  {data['kind']:<17}  {data['object']}: "
        f"{where(data['old'], '(new)')} -> {where(data['new'], '(removed)')}"
    )


def run(args: argparse.Namespace) -> int:
    from kitpipe.db import DEFAULT_URL, LENGTH_TO_METERS, PoseDatabase
    from kitpipe.db.engine import sqlite_path
    from kitpipe.errors import DatabaseError

    url = DEFAULT_URL if args.db is None else args.db
    with PoseDatabase(url) as db:
        path = sqlite_path(db.backend)
        if args.db_command != "load" and path is not None and not path.exists():
            raise DatabaseError(
                f"no database file {path} (run: kitpipe db load WORKSTATION --db {db.url})"
            )
        if args.db_command == "load":
            from kitpipe.examples import resolve_workstation
            from kitpipe.ontology import load_workstation

            ws = load_workstation(resolve_workstation(args.workstation))
            rows = db.load(ws)
            if args.json:
                print_json(
                    {"workstation": ws.name, "objects": len(ws.objects), "rows": rows, "db": db.url}
                )
            else:
                print(f"loaded {ws.name} ({len(ws.objects)} objects, {rows} rows) into {db.url}")
            return EXIT_OK
        if args.db_command == "dump":
            from kitpipe.ontology import write_workstation
            from kitpipe.ontology.nist_xml import render_kitting_xml

            ws = db.workstation()
            if args.out is None:
                sys.stdout.write(render_kitting_xml(ws.root, schema=ws.schema))
            else:
                write_workstation(ws, args.out)
            return EXIT_OK
        if args.db_command == "history":
            return _history(db, args)
        with db.view() as view:
            found = view.object_pose(args.name)
            unit = view.length_unit
        if unit not in LENGTH_TO_METERS:
            raise DatabaseError(f"unknown length unit {unit!r}", name=args.name)
        data = pose_json(
            found.name, found.ref_object, found.pose, found.world, LENGTH_TO_METERS[unit]
        )
        if args.json:
            print_json(data)
            return EXIT_OK
        print(f"{found.name} ({found.cls}) relative to {found.ref_object}, in meters:")
        if data["point"] is not None:
            print("  " + _frame(data))
        else:
            print(f"  no pose ({found.location_cls})")
        print("world: " + _frame(data["world"]))
        return EXIT_OK


def _frame(data: dict[str, Any]) -> str:
    return "  ".join(f"{key} {_vec(data[key])}" for key in ("point", "x_axis", "z_axis"))


def _vec(v: list[float]) -> str:
    return "(" + ", ".join(f"{c:.6g}" for c in v) + ")"


def _history(db: PoseDatabase, args: argparse.Namespace) -> int:
    from kitpipe.db import LENGTH_TO_METERS
    from kitpipe.db.history import change_json
    from kitpipe.errors import DatabaseError

    changes = db.history(name=args.object, action=args.action)
    with db.view() as view:
        unit = view.length_unit
        workstation = view.workstation
    if unit not in LENGTH_TO_METERS:
        raise DatabaseError(f"unknown length unit {unit!r}", name=workstation)
    rows = [change_json(c, LENGTH_TO_METERS[unit]) for c in changes]
    if args.json:
        print_json({"workstation": workstation, "changes": rows})
        return EXIT_OK
    if not rows:
        which = "" if args.object is None else f" of {args.object}"
        which += "" if args.action is None else f" in plan action {args.action}"
        print(f"no changes{which} in {db.url} since the load")
        return EXIT_OK
    print(f"{'action':>6}  {'time (UTC)':<27}  {'kind':<17}  object: from -> to (meters)")
    for data in rows:
        print(_history_line(data))
    return EXIT_OK
