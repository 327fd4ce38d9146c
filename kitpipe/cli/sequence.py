"""``kitpipe sequence``: order the placement of a structure's pieces for one or several robots."""

from __future__ import annotations

import argparse

from kitpipe.cli.common import EXIT_FAILED, EXIT_OK, integer, print_json, real
from kitpipe.status import Status

ALGORITHM_CHOICES = ("ihs", "backtracking", "astar", "optimal", "distance")


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "file",
        metavar="FILE",
        help="structure (.struct), SALBP precedence graph (.IN2, .alb) or TSPLIB .sop",
    )
    parser.add_argument(
        "--robots",
        "-k",
        type=integer,
        default=2,
        metavar="K",
        help="robots working in parallel (default 2)",
    )
    parser.add_argument(
        "--algorithm",
        "-a",
        choices=ALGORITHM_CHOICES,
        default="optimal",
        help="sequencing algorithm (default optimal)",
    )
    parser.add_argument(
        "--time-limit",
        type=real,
        default=10.0,
        metavar="S",
        help="time limit in seconds (default 10)",
    )
    parser.add_argument(
        "--bound",
        type=integer,
        default=None,
        metavar="C",
        help="IHS: fixed depth bound (default adaptive)",
    )
    parser.add_argument(
        "--design",
        metavar="NAME",
        default=None,
        help="FILE is a workstation (NIST XML or OWL): sequence the slots of this kit design",
    )
    parser.add_argument(
        "--kit-tray",
        metavar="NAME",
        default=None,
        help="with --design: the kit tray, for workstation positions and parts-tray storage",
    )
    parser.add_argument(
        "--pddl",
        metavar="DIR",
        default=None,
        help="also write DIR/domain.pddl and DIR/<structure>.pddl (windows domain if K > 1)",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    from kitpipe.assembly.formats import load_structure
    from kitpipe.assembly.solve import sequence
    from kitpipe.errors import UsageError

    if args.robots < 1:
        raise UsageError(f"--robots must be at least 1, not {args.robots}")
    if args.time_limit < 0:
        raise UsageError(f"--time-limit must not be negative, not {args.time_limit}")
    if args.bound is not None and args.bound < 1:
        raise UsageError(f"--bound must be at least 1, not {args.bound}")
    if args.kit_tray is not None and args.design is None:
        raise UsageError("--kit-tray goes with --design")
    if args.design is not None:
        from kitpipe.assembly.kits import kit_structure
        from kitpipe.examples import resolve_workstation
        from kitpipe.ontology import load_workstation

        ws = load_workstation(resolve_workstation(args.file))
        structure = kit_structure(ws, args.design, kit_tray=args.kit_tray)
    else:
        structure = load_structure(args.file)
    if args.pddl is not None:
        from kitpipe.assembly.pddl import write_structure_pddl

        write_structure_pddl(structure, args.pddl, robots=args.robots)
    result = sequence(
        structure,
        algorithm=args.algorithm,
        robots=args.robots,
        time_limit_s=args.time_limit,
        bound=args.bound,
    )
    if args.json:
        print_json(result.to_json())
    else:
        proof = "optimal" if result.optimal else f"lower bound {result.lower_bound:g}"
        pieces = len(structure.pieces)
        print(f"{structure.name}: {pieces} pieces, {result.algorithm}, {result.robots} robot(s)")
        if result.status == Status.TIMEOUT:
            print(f"no sequence found within {args.time_limit:g} s")
            return EXIT_FAILED
        late = " (time limit reached)" if result.limit_reached else ""
        if result.cost is not None:  # distance: the bound and the proof are about the travel
            print(f"travel cost {result.cost:g} ({proof}); {result.time_s:.3f} s{late}")
            print(f"{result.num_windows} windows")
        else:
            print(f"{result.num_windows} windows ({proof}); {result.time_s:.3f} s{late}")
        for t, window in enumerate(result.windows, start=1):
            print(f"  {t:>4}: {' '.join(str(p) for p in window)}")
    return EXIT_OK if result.status.has_plan else EXIT_FAILED
