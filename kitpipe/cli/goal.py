"""``kitpipe goal WORKSTATION --order DESIGN=N``: write the goal state of an order."""

from __future__ import annotations

import argparse

from kitpipe.cli.common import EXIT_OK, print_json


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "workstation",
        nargs="?",
        help="workstation file or embedded example name (default: the a2b1c1 example)",
    )
    parser.add_argument(
        "--order",
        action="append",
        required=True,
        metavar="DESIGN=N",
        help="N more finished kits of kit design DESIGN (repeatable)",
    )
    parser.add_argument(
        "--out",
        help="write the goal state here (.xml: NIST XML, .owl: kitpipe OWL); default stdout",
    )
    parser.add_argument("--json", action="store_true", help="print the chosen kits as JSON")


def run(args: argparse.Namespace) -> int:
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation, order_goal, parse_order, write_workstation
    from kitpipe.ontology.nist_xml import render_kitting_xml

    ws = load_workstation(resolve_workstation(args.workstation))
    goal = order_goal(ws, parse_order(args.order))
    if args.out:
        write_workstation(goal.state, args.out)
    kits = [
        {
            "kit": k.kit,
            "design": k.design,
            "kit_tray": k.kit_tray,
            "box": k.box,
            "parts": {slot: part for slot, part in k.parts},
        }
        for k in goal.kits
    ]
    if args.json:
        print_json({"workstation": ws.name, "goal_file": args.out, "kits": kits})
    elif args.out:
        for k in goal.kits:
            parts = ", ".join(p for _, p in k.parts)
            print(f"{k.kit}: {k.design} on {k.kit_tray} with {parts}, into {k.box}")
        print(f"goal state written to {args.out}")
    else:
        print(render_kitting_xml(goal.state.root, schema=ws.schema), end="")
    return EXIT_OK
