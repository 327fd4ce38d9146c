"""``kitpipe inspect FILE``: load any kind of workstation file and summarise it; with
``--reason``, also check it with an OWL reasoner (HermiT)."""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from kitpipe.cli.common import EXIT_FAILED, EXIT_OK, print_json

if TYPE_CHECKING:
    from kitpipe.ontology.workstation import Workstation


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        help="NIST kitting XML, kitpipe OWL or NIST OWL functional syntax, or an example name; "
        "with --reason also an ontology without a workstation (kitting.owl, an edited copy)",
    )
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    parser.add_argument(
        "--reason",
        action="store_true",
        help="also check the file with the OWL reasoner HermiT (bundled with owlready2; needs "
        "Java): consistent, and every class satisfiable, or why not; exit code 1 if not. "
        "Imports are read from the catalog-v001.xml beside the file, or kitpipe's kitting.owl. "
        "A NIST file is checked as kitpipe writes its workstation in OWL",
    )


def summary(ws: Workstation) -> dict[str, Any]:
    """The JSON summary of a workstation (the format of ``kitpipe inspect --json``)."""
    from kitpipe.ontology.goal import kits_allowed

    allowed = kits_allowed(ws)
    return {
        "workstation": ws.name,
        "length_unit": ws.length_unit,
        "angle_unit": ws.angle_unit,
        "weight_unit": ws.weight_unit,
        "objects": len(ws.objects),
        "counts": ws.class_counts(),
        "kit_designs": {
            d.name: {
                "kit_tray_sku": d.kit_tray_sku,
                "parts": d.part_counts(),
                "kits_allowed": allowed[d.name][0],
                "limited_by": allowed[d.name][1],
            }
            for d in ws.kit_designs.values()
        },
        "skus": list(ws.skus),
        "robots": [_robot(ws, robot.name) for robot in ws.robots],
    }


def _robot(ws: Workstation, name: str) -> dict[str, Any]:
    info = ws.robot_info(name)
    return {
        "name": name,
        "point": list(info.pose.point),
        "end_effector": info.end_effector,
        "max_speed": info.max_speed,
        "max_load": info.max_load,
        "work_volume": [{"min": list(b.minimum), "max": list(b.maximum)} for b in info.work_volume],
    }


def run(args: argparse.Namespace) -> int:
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation

    path = str(resolve_workstation(args.file))
    if not args.reason:
        ws = load_workstation(path)
        _print_summary(args, ws)
        return EXIT_OK
    from kitpipe.ontology.reasoner import declares_workstation, file_kind, reason

    station = None  # an ontology such as kitting.owl has none
    if file_kind(path) != "owl" or declares_workstation(path):
        station = load_workstation(path)  # kitpipe's own checks first
    report = reason(path, workstation=station)
    if args.json:
        head = summary(station) if station is not None else {"file": path}
        print_json({**head, "reasoner": report.to_json()})
    else:
        if station is not None:
            _print_summary(args, station)
        else:
            print(f"ontology {path} (no workstation)")
        print("\n".join(report.lines()))
    return EXIT_OK if report.ok else EXIT_FAILED


def _print_summary(args: argparse.Namespace, ws: Workstation) -> None:
    data = summary(ws)
    if args.json:
        print_json(data)
        return
    print(f"workstation {data['workstation']} ({ws.source})")
    print(f"  units: length {ws.length_unit}, angle {ws.angle_unit}, weight {ws.weight_unit}")
    print(f"  {data['objects']} solid objects:")
    for cls, n in data["counts"].items():
        print(f"    {n:6d} {cls}")
    print(f"  {len(data['skus'])} SKUs: {', '.join(data['skus'])}")
    unit = ws.length_unit
    for robot in data["robots"]:
        x, y, z = robot["point"]
        print(
            f"  robot {robot['name']} at ({x:g}, {y:g}, {z:g}) {unit}, holding "
            f"{robot['end_effector'] or 'no end effector'}, at most {robot['max_speed']:g} "
            f"{unit}/s, {len(robot['work_volume'])} work volume(s)"
        )
    for name, design in data["kit_designs"].items():
        parts = ", ".join(f"{n} x {sku}" for sku, n in design["parts"].items())
        print(f"  kit design {name}: tray {design['kit_tray_sku']}; {parts}")
        n = design["kits_allowed"]
        print(
            f"    the supplies allow {n} kit{'' if n == 1 else 's'} of it "
            f"(limited by {design['limited_by']})"
        )
