"""What the commands of ``kitpipe`` share: exit codes, JSON output, checked numbers, and the
options and steps that several commands take alike.

Numbers: ``real`` takes a finite number (``nan``, ``inf`` and numbers written in more than 40
characters are refused); ``integer`` an integer of at most 9 digits. Each refusal is one line
that names what was expected (argparse adds the option's name).

``--planner NAME`` is repeatable, or a comma list, in every command: ``--planner lpg --planner
kairos`` and ``--planner lpg,kairos`` name the same two planners. ``run``, ``plan`` and
``trial`` use one planner and say so when given more; ``compare`` runs every planner named.

Every import of a stage is inside a function, so that building the parser stays fast.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from typing import IO, TYPE_CHECKING, Any

from kitpipe.errors import UsageError, one_line
from kitpipe.status import JobStatus

if TYPE_CHECKING:
    from kitpipe.crcl.model import Command
    from kitpipe.ontology import Workstation
    from kitpipe.pipeline.faults import FaultModel
    from kitpipe.pipeline.run import RunReport
    from kitpipe.viewer.playback import JointPlayback, Playback

#: why --compat refuses several robots' programs
COMPAT_ONE_ROBOT = "--compat evaluates one program: the 2013 program has one robot"

EXIT_OK = 0
EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_INPUT = 3
EXIT_INTERNAL = 4  # a defect of kitpipe's, not of its input


def print_json(data: Any) -> None:
    """Print data as JSON on standard output (the format of every ``--json`` option)."""
    json.dump(data, sys.stdout, indent=2, sort_keys=False)
    sys.stdout.write("\n")


MAX_NUMBER_TEXT = 40
MAX_INTEGER_DIGITS = 9


def _shown(text: str) -> str:
    return repr(one_line(text, 60))


def real(text: str) -> float:
    """A finite float."""
    if len(text) > MAX_NUMBER_TEXT:
        raise argparse.ArgumentTypeError(
            f"expected a number, got {len(text):,} characters ({_shown(text)})"
        )
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {_shown(text)}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {_shown(text)}")
    return value


def integer(text: str) -> int:
    """An integer of at most MAX_INTEGER_DIGITS digits (with an optional sign)."""
    digits = text.strip().lstrip("+-")
    if not digits.isascii() or not digits.isdigit():
        raise argparse.ArgumentTypeError(f"expected an integer, got {_shown(text)}")
    if len(digits) > MAX_INTEGER_DIGITS:
        raise argparse.ArgumentTypeError(
            f"expected an integer of at most {MAX_INTEGER_DIGITS} digits, got {len(digits):,}"
        )
    return int(text)


PLANNER_HELP = "planner name (see `kitpipe planners`); repeatable, or a comma list"


def add_planner_option(parser: argparse.ArgumentParser, *, uses: str) -> None:
    """``--planner`` on a command's parser; ``uses`` says what the command does with it and
    its default."""
    parser.add_argument(
        "--planner", action="append", metavar="NAME", help=f"{PLANNER_HELP}; {uses}"
    )


def planner_names(values: list[str] | None) -> list[str]:
    """The planners named by every ``--planner`` given, in order, each once."""
    names: list[str] = []
    for value in values or ():
        for name in value.split(","):
            name = name.strip()
            if not name:
                raise UsageError(f"--planner {value!r} names an empty planner")
            if name not in names:
                names.append(name)
    return names


def one_planner(values: list[str] | None, *, default: str, command: str) -> str:
    """The one planner of a command that plans with one (``run``, ``plan``)."""
    names = planner_names(values)
    if len(names) > 1:
        raise UsageError(
            f"{command} uses one planner, got {len(names)} ({', '.join(names)}); to run them "
            f"all on the same problem: kitpipe compare --planner {','.join(names)}"
        )
    return names[0] if names else default


def add_fault_options(
    parser: argparse.ArgumentParser,
    *,
    count_default: int,
    seed_help: str = "the faults' seed (default 0)",
) -> None:
    """--faults KINDS, --fault-count N, --fault KIND:OBJECT:ACTION and --seed S: the faults of
    ``kitpipe run --closed-loop`` and ``kitpipe trial``."""
    from kitpipe.pipeline.faults import FAULT_KINDS, parse_fault, parse_kinds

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

    def parsed(text: str) -> Any:
        try:
            return parse(text)
        except UsageError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    return parsed


def fault_model(args: argparse.Namespace, *, seed_offset: int = 0) -> FaultModel:
    """The faults the command line asks for."""
    from kitpipe.pipeline.faults import FaultModel

    if not 0 <= args.fault_count <= 1000:
        raise UsageError(f"--fault-count is 0 to 1000, not {args.fault_count}")
    return FaultModel(
        kinds=args.faults or (),
        count=args.fault_count if args.faults else 0,
        seed=args.seed + seed_offset,
        named=tuple(args.fault or ()),
    )


def add_evaluation_arguments(parser: argparse.ArgumentParser, *, several: bool = False) -> None:
    """The inputs and options of ``kitpipe evaluate``, ``view`` and ``render`` (NIST's -c -i -g -s
    -e -t); ``several``: ``--commands`` may be given once per robot."""
    if several:
        parser.add_argument(
            "--commands",
            required=True,
            action="append",
            metavar="[ROBOT=]FILE",
            help="CRCL program: NIST text CRCL or CRCL XML (detected); once per robot for "
            "several robots' programs together on one timeline (the n-th for the "
            "workstation's n-th robot, or the robot named)",
        )
    else:
        parser.add_argument(
            "--commands",
            required=True,
            metavar="FILE",
            help="CRCL program: NIST text CRCL or CRCL XML (detected)",
        )
    parser.add_argument(
        "--init",
        required=True,
        metavar="FILE",
        help="initial workstation state (or an example name)",
    )
    parser.add_argument(
        "--goal", required=True, metavar="FILE", help="goal workstation state (or an example name)"
    )
    parser.add_argument(
        "--scoring", metavar="FILE", help="scoring file (scoreKitting.xsd); default: NIST's"
    )
    parser.add_argument(
        "--interchangeable",
        action="store_true",
        help="parts of one SKU and kits of one design may swap goal positions",
    )
    parser.add_argument(
        "--tolerance-mm",
        type=real,
        default=0.2,
        metavar="X",
        help="location tolerance in millimeters (default 0.2)",
    )
    parser.add_argument(
        "--compat",
        choices=["kittingviewer-2013"],
        help="reproduce the 2013 program where it departs from its documentation "
        "(no collision check)",
    )
    parser.add_argument(
        "--timing",
        choices=["nist", "trapezoid"],
        default="nist",
        help="execution time model (default: NIST's constant speed)",
    )


def load_playback(args: argparse.Namespace) -> Playback:
    """The playback of the arguments' inputs (errors exactly as ``kitpipe evaluate`` gives)."""
    from kitpipe.errors import UsageError
    from kitpipe.examples import resolve_workstation
    from kitpipe.viewer.playback import Playback, load_inputs

    if args.tolerance_mm < 0:
        raise UsageError(f"--tolerance-mm must not be negative (got {args.tolerance_mm})")
    inputs = load_inputs(
        args.commands,
        resolve_workstation(args.init),
        resolve_workstation(args.goal, "goal"),
        args.scoring,
        interchangeable=args.interchangeable,
        tolerance_mm=args.tolerance_mm,
        compat=args.compat == "kittingviewer-2013",
        timing=args.timing,
    )
    return Playback(inputs)


def robot_programs(specs: list[str], init: Workstation) -> list[tuple[str, str]]:
    """(robot, file) of each ``--commands [ROBOT=]FILE``: the robot named, else the n-th
    robot of the workstation for the n-th program."""
    robots = [r.name for r in init.robots]
    out: list[tuple[str, str]] = []
    for n, spec in enumerate(specs):
        robot, sep, path = spec.partition("=")
        if not sep:
            if n >= len(robots):
                raise UsageError(
                    f"{len(specs)} programs for a workstation of {len(robots)} robot(s) "
                    f"({', '.join(robots)})"
                )
            robot, path = robots[n], spec
        elif robot not in robots:
            raise UsageError(f"{robot} is not a robot of the workstation ({', '.join(robots)})")
        if robot in (r for r, _ in out):
            raise UsageError(f"two programs for {robot}")
        out.append((robot, path))
    return out


def several_programs(specs: list[str], init: Workstation) -> bool:
    """Whether ``--commands`` gives several robots' programs: more than one, or one for a
    robot it names (``ROBOT=FILE``)."""
    robots = {r.name for r in init.robots}
    return len(specs) > 1 or specs[0].partition("=")[0] in robots


def load_robot_programs(
    pairs: list[tuple[str, str]],
) -> list[tuple[str, tuple[Command, ...]]]:
    """Each robot's program read (robot, file), as ``robot_programs`` gives them."""
    from kitpipe.crcl import load_program

    return [(robot, load_program(path).commands) for robot, path in pairs]


def load_view_playback(args: argparse.Namespace) -> Playback | JointPlayback:
    """The playback of ``kitpipe view``'s inputs: one program's (``load_playback``), or
    several robots' on one timeline (a ``JointPlayback``, as ``kitpipe evaluate`` evaluates
    them together), refused as ``kitpipe evaluate`` refuses them."""
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation
    from kitpipe.viewer.playback import JointPlayback
    from kitpipe.viewer.scoring import DEFAULT_SCORING, load_scoring

    specs: list[str] = args.commands
    if len(specs) == 1 and "=" not in specs[0]:  # one program: as ever
        return load_playback(argparse.Namespace(**{**vars(args), "commands": specs[0]}))
    if args.tolerance_mm < 0:
        raise UsageError(f"--tolerance-mm must not be negative (got {args.tolerance_mm})")
    scoring = load_scoring(args.scoring) if args.scoring else DEFAULT_SCORING
    init = load_workstation(resolve_workstation(args.init))
    goal = load_workstation(resolve_workstation(args.goal, "goal"))
    if not several_programs(specs, init):
        return load_playback(argparse.Namespace(**{**vars(args), "commands": specs[0]}))
    if args.compat:
        raise UsageError(COMPAT_ONE_ROBOT)
    programs = load_robot_programs(robot_programs(specs, init))
    return JointPlayback(
        programs,
        init,
        goal,
        scoring=scoring,
        interchangeable=args.interchangeable,
        tolerance_mm=args.tolerance_mm,
        timing=args.timing,
    )


def add_job_options(parser: argparse.ArgumentParser) -> None:
    """The workstation (a file or an example's name, a2b1c1 by default) and --order: what the
    main job builds (run and trial alike)."""
    parser.add_argument(
        "workstation",
        nargs="?",
        help="workstation file or embedded example name (default: a2b1c1, one kit)",
    )
    parser.add_argument(
        "--order", action="append", metavar="DESIGN=N", help="N kits of DESIGN (repeatable)"
    )


def add_job_files_options(parser: argparse.ArgumentParser) -> None:
    """--db, --out and --format: where the main job keeps its state and files, and which
    written program it evaluates (run and interpret alike)."""
    parser.add_argument(
        "--db", metavar="URL", help="pose database URL (default: kitpipe.db in the output folder)"
    )
    parser.add_argument(
        "--out", metavar="DIR", default="kitpipe-out", help="output folder (default: kitpipe-out)"
    )
    parser.add_argument(
        "--format",
        choices=("text", "xml"),
        default="text",
        help="which written program is evaluated (both are written; default: text)",
    )


def output_stream(args: argparse.Namespace) -> IO[str]:
    """Where a command prints its progress lines: standard error with ``--json`` (standard
    output is the JSON), standard output otherwise."""
    return sys.stderr if args.json else sys.stdout


def _faults(args: argparse.Namespace) -> FaultModel | None:
    return fault_model(args) if getattr(args, "closed_loop", False) else None


def main_job(args: argparse.Namespace, *, command: str) -> RunReport:
    """The main job with the command line's arguments (one planner), its stages, metrics or
    JSON printed as they come, the planner's progress on a terminal; the report (its status
    not ok: one line on standard error)."""
    from kitpipe.cli.progress import PlannerProgress, wanted
    from kitpipe.ontology.goal import parse_order
    from kitpipe.pipeline.run import Stage, group_warnings, loop_lines, metric_lines, run_job

    stream = output_stream(args)
    progress = PlannerProgress(args.planner, args.timeout, enabled=wanted(json=args.json))

    def show(stage: Stage) -> None:
        progress.clear()
        print(f"{stage.name:<10} {stage.seconds:7.3f} s  {stage.summary}", file=stream, flush=True)

    with progress:
        report = run_job(
            args.workstation,
            order=parse_order(args.order) if args.order else None,
            goal_path=args.goal,
            planner=args.planner,
            db_url=args.db,
            out_dir=args.out,
            program_format=args.format,
            timeout_s=args.timeout,
            on_stage=show,
            plan_path=args.plan,
            on_wait=progress,
            closed_loop=_faults(args),
            robots=getattr(args, "robots", 1),
        )
    if args.json:
        print_json(report.to_json())
    else:
        total = sum(s.seconds for s in report.stages)
        print(f"{'total':<10} {total:7.3f} s  files in {args.out}/")
        if report.evaluation is not None:
            for line in loop_lines(report.evaluation.get("closed_loop") or {}):
                print(line)
            for line in metric_lines(report.evaluation):
                print(line)
        for line in group_warnings(report.warnings):
            print(f"warning: {line}")
    if report.status != JobStatus.OK:
        print(f"kitpipe {command}: {report.message}", file=sys.stderr)
    return report
