"""The ``kitpipe`` command: the dispatcher of its subcommands, each handled by its own module.

The command ``NAME`` is the module ``kitpipe.cli.NAME``, which defines ``configure(parser)``
(its arguments) and ``run(args) -> int``; what several commands share is in
``kitpipe.cli.common``. Command modules keep heavy imports inside ``run`` so that ``kitpipe
--help`` stays fast. No stage imports the command line.

Exit codes (``EXIT_*`` in ``kitpipe.cli.common``): 0 ok, 1 no plan / check failed, 2 usage, 3
input or output error, 4 internal error (a defect of kitpipe's).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence
from typing import NoReturn, Protocol, cast

from kitpipe import __version__
from kitpipe.cli.common import EXIT_INPUT, EXIT_INTERNAL, EXIT_USAGE
from kitpipe.errors import KitpipeError, UsageError, one_line
from kitpipe.termination import Terminated, handling_signals

# name -> one-line help; the command's module is kitpipe.cli.<name>
COMMANDS: dict[str, str] = {
    "inspect": "load a workstation file and summarise it",
    "goal": "write the goal state of an order",
    "vary": "workstations for NIST's test methods 1-3: varied poses, new kit varieties",
    "evaluate": "simulate a CRCL program, score it like NIST, count its collisions",
    "view": "the Kitting Viewer in the browser (g: next command; --commands once per robot: "
    "the robots together)",
    "render": "image of the workstation after command N",
    "sequence": "sequence the assembly of a structure for k robots",
    "db": "the pose database: load a workstation, dump it, query a pose, its history",
    "plan": "plan a kitting order or any PDDL with a planner",
    "run": "the main job: goal → plan → CRCL → score",
    "interpret": "a plan from any planner: validate it, then make it a scored CRCL program",
    "trial": "NIST's test methods: many trials in closed loop, faults injected and recovered",
    "planners": "list the planners and what they support",
    "compare": "compare planners on problems",
    "completion": "print a shell completion script (bash, zsh, tcsh)",
}


class CommandModule(Protocol):
    def configure(self, parser: argparse.ArgumentParser) -> None: ...

    def run(self, args: argparse.Namespace) -> int: ...


class _Help(argparse.HelpFormatter):
    """Help that shows each option's default, unless its text already says it."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        text = action.help or ""
        default = action.default
        if (
            "default" in text
            or default is None
            or default is False
            or default == []
            or default is argparse.SUPPRESS
            or action.nargs == 0
            or not action.option_strings
        ):
            return action.help
        return f"{text} (default: {default})"


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose usage errors are one line (the usage is in ``--help``)."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"{self.prog}: error: {one_line(message)} (see {self.prog} -h)\n")


def build_parser() -> argparse.ArgumentParser:
    """The full argument parser, with every subcommand."""
    parser = _Parser(
        prog="kitpipe",
        description="Knowledge-driven robotic kitting: ontology → PDDL → plan → CRCL → score.",
        formatter_class=_Help,
        epilog=(
            "Exit codes: 0 ok, 1 no plan or check failed, 2 usage error, 3 input or output "
            "error, 4 internal error."
        ),
    )
    parser.add_argument("--version", action="version", version=f"kitpipe {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, help_text in COMMANDS.items():
        module = cast(CommandModule, importlib.import_module(f"{__name__}.{name}"))
        command_parser = sub.add_parser(
            name, help=help_text, description=help_text, formatter_class=_Help
        )
        command_parser.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
        )
        module.configure(command_parser)
        command_parser.set_defaults(_module=module)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; return the exit code."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse exits 2 on usage errors, 0 on --help
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    module = cast(CommandModule, args._module)
    try:
        with handling_signals():
            return module.run(args)
    except Terminated as exc:
        print(f"kitpipe {args.command}: stopped by {exc.name}", file=sys.stderr)
        return 128 + exc.signum
    except UsageError as exc:
        if args.debug:
            raise
        print(f"kitpipe {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KitpipeError as exc:
        if args.debug:
            raise
        print(f"kitpipe {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print(f"kitpipe {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader of the output went away (``kitpipe ... | head``)
        _quiet_stdout()
        return 0
    except Exception as exc:  # a defect of kitpipe's: one line all the same
        if args.debug:
            raise
        what = one_line(f"{type(exc).__name__}: {exc}", 300)
        print(
            f"kitpipe {args.command}: internal error: {what} (--debug shows where)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


def _quiet_stdout() -> None:
    """Point standard output at /dev/null, so that flushing it at exit raises nothing."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    os.close(devnull)


def entry() -> None:
    """The console script: run the command line and exit with its code."""
    code = main()
    if "kairos" in sys.modules:
        # Kairos's compiled extension reports "leaked" objects on stderr when the interpreter
        # tears it down; every file is closed and flushed here, so end without the teardown.
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)
