"""The fault options of ``kitpipe run --closed-loop`` and ``kitpipe trial``: --faults,
--fault-count, --fault and --seed, and the fault model they ask for."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from kitpipe.args import integer
from kitpipe.errors import UsageError
from kitpipe.pipeline.faults import FAULT_KINDS, FaultModel, parse_fault, parse_kinds


def add_fault_options(
    parser: Any, *, count_default: int, seed_help: str = "the faults' seed (default 0)"
) -> None:
    """--faults KINDS, --fault-count N, --fault KIND:OBJECT:ACTION and --seed S."""
    parser.add_argument(
        "--faults",
        metavar="KINDS",
        type=_argument(parse_kinds),
        help=f"faults drawn at random among these kinds (comma list: {', '.join(FAULT_KINDS)})",
    )
    parser.add_argument(
        "--fault-count",
        type=integer,
        default=count_default,
        metavar="N",
        help=f"how many faults of --faults' kinds a run gets (default {count_default})",
    )
    parser.add_argument(
        "--fault",
        action="append",
        type=_argument(parse_fault),
        metavar="KIND:OBJECT:ACTION",
        help="one fault exactly: its kind, its object (empty: the action's own) and the index "
        "of the action carried out (1 the first; actions.txt numbers them); repeatable",
    )
    parser.add_argument("--seed", type=integer, default=0, metavar="S", help=seed_help)


def _argument(parse: Callable[[str], Any]) -> Callable[[str], Any]:
    """``parse`` as an argparse type: its UsageError a usage error of the option."""
    import argparse

    def parsed(text: str) -> Any:
        try:
            return parse(text)
        except UsageError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parsed


def fault_model(args: Any, *, seed_offset: int = 0) -> FaultModel:
    """The faults the command line asks for."""
    if not 0 <= args.fault_count <= 1000:
        raise UsageError(f"--fault-count is 0 to 1000, not {args.fault_count}")
    return FaultModel(
        kinds=args.faults or (),
        count=args.fault_count if args.faults else 0,
        seed=args.seed + seed_offset,
        named=tuple(args.fault or ()),
    )
