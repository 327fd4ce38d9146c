"""``kitpipe planners``: list every planner, whether it can run here (why not), what it takes."""

from __future__ import annotations

import argparse

from kitpipe.cli.common import EXIT_OK, print_json


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--available", action="store_true", help="list only the planners that can run here"
    )
    parser.add_argument("--json", action="store_true", help="print the list as JSON")


def run(args: argparse.Namespace) -> int:
    from kitpipe.pipeline.registry import planners

    specs = [s for s in planners() if s.available or not args.available]
    if args.json:
        print_json([s.to_json() for s in specs])
        return EXIT_OK
    width = max((len(s.name) for s in specs), default=10)
    for spec in specs:
        if spec.available:
            what = ", ".join(spec.tags) or "checks each problem itself"
            if spec.domain:
                what += f"; {spec.domain} problems only"
            source = "; ".join(p for p in (spec.origin, spec.version) if p)
            line = f"{spec.name:<{width}}  available  {what}  [{spec.variant} PDDL; {source}]"
        else:
            line = f"{spec.name:<{width}}  missing    {spec.reason}  [{spec.origin}]"
        print(line)
    return EXIT_OK
