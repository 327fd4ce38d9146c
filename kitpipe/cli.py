"""The ``kitpipe`` command: one subcommand per stage, each handled by its own module.

Each command module defines ``configure(parser)`` (its arguments) and ``run(args) -> int``.
Command modules keep heavy imports inside ``run`` so that ``kitpipe --help`` stays fast.

Exit codes: 0 ok, 1 no plan / check failed, 2 usage, 3 input or output error, 4 internal error
(a defect of kitpipe's).
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from collections.abc import Sequence
from typing import Any, NoReturn, Protocol, cast

from kitpipe import __version__
from kitpipe.errors import KitpipeError, UsageError, one_line
from kitpipe.termination import Terminated, handling_signals

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_INTERNAL = 4  # a defect of kitpipe's, not of its input

# name -> (module defining configure/run, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "inspect": ("kitpipe.ontology.commands", "load a workstation file and summarise it"),
    "goal": ("kitpipe.ontology.goal_commands", "write the goal state of an order"),
    "vary": (
        "kitpipe.examples.vary_commands",
        "workstations for NIST's test methods 1-3: varied poses, new kit varieties",
    ),
    "evaluate": ("kitpipe.viewer.commands", "simulate a CRCL program and score it like NIST"),
    "view": ("kitpipe.viewer.view_command", "the Kitting Viewer in the browser (g: next command)"),
    "render": ("kitpipe.viewer.render_command", "image of the workstation after command N"),
    "sequence": ("kitpipe.assembly.commands", "sequence the assembly of a structure for k robots"),
    "db": (
        "kitpipe.db.commands",
        "the pose database: load a workstation, dump it, query a pose, its history",
    ),
    "plan": ("kitpipe.pipeline.plan_commands", "plan a kitting order or any PDDL with a planner"),
    "run": ("kitpipe.pipeline.run_commands", "the main job: goal → plan → CRCL → score"),
    "interpret": (
        "kitpipe.pipeline.interpret_commands",
        "a plan from any planner: validate it, then make it a scored CRCL program",
    ),
    "trial": (
        "kitpipe.pipeline.trial_commands",
        "NIST's test methods: many trials in closed loop, faults injected and recovered",
    ),
    "planners": ("kitpipe.pipeline.planners_commands", "list the planners and what they support"),
    "compare": ("kitpipe.pipeline.compare_commands", "compare planners on problems"),
    "completion": ("kitpipe.completion", "print a shell completion script (bash, zsh, tcsh)"),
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
    for name, (module_name, help_text) in COMMANDS.items():
        module = cast(CommandModule, importlib.import_module(module_name))
        command_parser = sub.add_parser(
            name, help=help_text, description=help_text, formatter_class=_Help
        )
        command_parser.add_argument(
            "--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS
        )
        module.configure(command_parser)
        command_parser.set_defaults(_module=module)
    return parser


def print_json(data: Any) -> None:
    """Print data as JSON on standard output (the format of every ``--json`` option)."""
    json.dump(data, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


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


if __name__ == "__main__":
    entry()
