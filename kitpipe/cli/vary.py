"""``kitpipe vary WORKSTATION [--method 1|2|3] --seed S --out FILE``: NIST's test methods 1 to 3
(NISTIR 7942) as generators of workstations.

Method 1 ("varied poses", the default): every station of the workstation (each object
standing directly on it, the robot excepted) is turned about its vertical axis and moved,
everything in it with it; with ``--turn-parts`` the parts turn in their trays too; with
``--robots N`` copies of the first robot are added, each with its own changing station and
end effectors (``kitpipe.examples.robots``). Method 2
("new variety of basic kit"): a new part SKU, its parts tray, a new kit design using it, a box
for its kits and the supplies for ``--kits`` of them. Method 3 ("basic kit, multiple
varieties"): new varieties beside the designs of ``--order`` (drawn without one), with the
supplies and box room for the whole order. The same seed gives the same workstation.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from typing import TYPE_CHECKING

from kitpipe.cli.common import EXIT_OK, print_json

if TYPE_CHECKING:
    from kitpipe.ontology.workstation import Workstation

#: the options of method 1 alone
METHOD_1 = ("turn", "shift", "turn_parts", "fixed", "robots")


def configure(parser: argparse.ArgumentParser) -> None:
    from kitpipe.examples.vary import TURNS

    parser.add_argument(
        "workstation",
        nargs="?",
        help="workstation file or embedded example name (default: the a2b1c1 example)",
    )
    parser.add_argument(
        "--method",
        type=int,
        choices=(1, 2, 3),
        default=1,
        help="NIST's test method: 1 varied poses (default), 2 a new kit variety, 3 several kit "
        "varieties in one order",
    )
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument(
        "--turn",
        choices=TURNS,
        help="method 1: how stations turn about the vertical: any angle, quarter or half "
        "turns, or none (default any)",
    )
    parser.add_argument(
        "--shift",
        type=float,
        metavar="M",
        help="method 1: each station moves by up to M meters along X and along Y (default 0.3)",
    )
    parser.add_argument(
        "--turn-parts",
        choices=TURNS,
        help="method 1: how the parts turn in their parts trays (default none)",
    )
    parser.add_argument(
        "--fixed",
        action="append",
        default=[],
        metavar="NAME",
        help="method 1: a station left where it is (repeatable)",
    )
    parser.add_argument(
        "--robots",
        type=int,
        metavar="N",
        help="method 1: then give the workstation N robots: copies of its first robot, each "
        "with a copy of the first changing station and of its end effectors, placed clear of "
        "the stations and of the other robots, reaching its own effectors (several robots: "
        "written as kitpipe OWL only, --out FILE.owl)",
    )
    parser.add_argument(
        "--kits",
        type=int,
        metavar="N",
        help="method 2: supplies and box room for N kits of the new design (default 1)",
    )
    parser.add_argument(
        "--order",
        action="append",
        metavar="DESIGN=N",
        help="method 3: N kits of an existing DESIGN in the order (repeatable; default: one or "
        "two designs the workstation can build, drawn)",
    )
    parser.add_argument(
        "--new",
        type=int,
        metavar="N",
        help="method 3: N new kit varieties in the order (default: one or two, drawn)",
    )
    parser.add_argument(
        "--out",
        help="write the workstation here (.xml: NIST XML, .owl: kitpipe OWL); "
        "default: NIST XML on standard output",
    )
    parser.add_argument(
        "--json",
        action="store_true",
        help="print what was turned and moved (method 1), or the order and what was added (2, 3)",
    )


def run(args: argparse.Namespace) -> int:
    from kitpipe.errors import UsageError
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation

    for option, method in (("kits", 2), ("order", 3), ("new", 3)):
        if getattr(args, option) is not None and args.method != method:
            raise UsageError(f"--{option} is an option of --method {method}")
    if args.method != 1:
        given = [o for o in METHOD_1 if getattr(args, o) not in (None, [])]
        if given:
            raise UsageError(f"--{given[0].replace('_', '-')} is an option of --method 1")
    ws = load_workstation(resolve_workstation(args.workstation))
    if args.method == 1:
        return _method_1(args, ws)
    return _methods_2_3(args, ws)


def _write(args: argparse.Namespace, ws: Workstation) -> None:
    from kitpipe.ontology import write_workstation
    from kitpipe.ontology.nist_xml import render_kitting_xml

    if args.out:
        write_workstation(ws, args.out)
    elif not args.json:
        print(render_kitting_xml(ws.root, schema=ws.schema), end="")


def _method_1(args: argparse.Namespace, ws: Workstation) -> int:
    from kitpipe.errors import UsageError
    from kitpipe.examples.robots import AddedRobot, add_robots
    from kitpipe.examples.vary import Turn, Variation, vary_workstation

    turn: Turn = args.turn or "any"
    shift = args.shift if args.shift is not None else 0.3
    turn_parts: Turn = args.turn_parts or "none"
    if not math.isfinite(shift) or shift < 0:
        raise UsageError(f"--shift must be a distance of 0 or more (got {shift})")
    variation = Variation(
        seed=args.seed, turn=turn, shift_m=shift, turn_parts=turn_parts, fixed=tuple(args.fixed)
    )
    varied = vary_workstation(ws, variation)
    added: tuple[AddedRobot, ...] = ()
    if args.robots is not None:
        more = add_robots(varied.workstation, args.robots, seed=args.seed)
        varied = dataclasses.replace(varied, workstation=more.workstation)
        added = more.added
    unit = varied.workstation.length_unit
    if args.json:
        if args.out:
            _write(args, varied.workstation)
        print_json(
            {
                "workstation": varied.workstation.name,
                "method": 1,
                "seed": args.seed,
                "file": args.out,
                "length_unit": unit,
                "stations": [
                    {"name": m.name, "turn_deg": math.degrees(m.angle), "dx": m.dx, "dy": m.dy}
                    for m in varied.stations
                ],
                "parts": [
                    {"name": m.name, "turn_deg": math.degrees(m.angle)} for m in varied.parts
                ],
                "robots": [
                    {
                        "name": r.name,
                        "changing_station": r.station,
                        "x": r.x,
                        "y": r.y,
                        "end_effectors": list(r.end_effectors),
                    }
                    for r in added
                ],
            }
        )
        return EXIT_OK
    _write(args, varied.workstation)
    if args.out:
        for m in varied.stations:
            print(
                f"{m.name}: turned {math.degrees(m.angle):.1f} deg, "
                f"moved ({m.dx:.3f}, {m.dy:.3f}) {unit}"
            )
        if varied.parts:
            print(f"{len(varied.parts)} parts turned in their trays")
        for r in added:
            print(
                f"{r.name} added, above its changing station {r.station} at "
                f"({r.x:.3f}, {r.y:.3f}) {unit}: {', '.join(r.end_effectors)}"
            )
        print(f"varied workstation written to {args.out}")
    return EXIT_OK


def _methods_2_3(args: argparse.Namespace, ws: Workstation) -> int:
    from kitpipe.examples.varieties import new_variety, several_varieties
    from kitpipe.ontology.goal import parse_order

    if args.method == 2:
        variety = new_variety(ws, args.seed, kits=args.kits if args.kits is not None else 1)
        made, order = variety.workstation, {variety.design: variety.kits}
        added = variety.added
    else:
        given = parse_order(args.order) if args.order else None
        made, order = several_varieties(ws, args.seed, order=given, new=args.new)
        added = _added(ws, made)
    new_designs = [d for d in order if d not in ws.kit_designs]
    orders = " ".join(f"--order {d}={n}" for d, n in order.items())
    _write(args, made)
    if args.json:
        print_json(
            {
                "workstation": made.name,
                "method": args.method,
                "seed": args.seed,
                "file": args.out,
                "order": order,
                "new_designs": new_designs,
                "added": list(added),
            }
        )
    elif args.out:
        for design in new_designs:
            slots = made.kit_design(design).part_counts()
            parts = ", ".join(f"{n} {sku}" for sku, n in slots.items())
            print(f"new kit design {design}: {parts}")
        print(f"{len(added)} things added; workstation written to {args.out}")
        print(f"kitpipe run {args.out} {orders}")
    return EXIT_OK


def _added(before: Workstation, after: Workstation) -> tuple[str, ...]:
    """The SKUs, kit designs and objects of ``after`` that ``before`` lacks, by name."""

    def named(ws: Workstation) -> list[str]:
        return [*ws.skus, *ws.kit_designs, *(o.name for o in ws.objects)]

    known = set(named(before))
    return tuple(n for n in named(after) if n not in known)
