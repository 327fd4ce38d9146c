"""``kitpipe evaluate``: score a CRCL program against an initial and a goal workstation."""

from __future__ import annotations

import argparse
import contextlib
import json
from typing import TYPE_CHECKING

from kitpipe import files
from kitpipe.cli.common import (
    COMPAT_ONE_ROBOT,
    add_evaluation_arguments,
    load_robot_programs,
    print_json,
    robot_programs,
    several_programs,
)

if TYPE_CHECKING:
    from kitpipe.ontology import Workstation
    from kitpipe.viewer.scoring import Scoring


def configure(parser: argparse.ArgumentParser) -> None:
    """Arguments of ``kitpipe evaluate`` (NIST's kittingViewer -c -i -g -s -e -t)."""
    add_evaluation_arguments(parser, several=True)
    parser.add_argument(
        "--report", metavar="FILE", help="several robots' programs: write their report page"
    )
    parser.add_argument(
        "--trace", metavar="FILE", help="write one JSON line per command and per goal object"
    )
    parser.add_argument("--json", action="store_true", help="print the metrics as JSON")


_LABELS = (
    ("action_commands_executed", "action commands executed successfully", "{}"),
    ("other_commands_executed", "other commands executed successfully", "{}"),
    ("total_robot_distance_m", "total robot distance moved", "{:.4f} m"),
    ("total_execution_time_s", "total execution time", "{:.2f} s"),
    ("useless_commands", "useless commands executed", "{}"),
    ("range_errors", "range errors", "{}"),
    ("parse_errors", "parse errors", "{}"),
    ("command_sequence_errors", "command sequence errors", "{}"),
    ("gripper_use_errors", "gripper use errors", "{}"),
    ("tool_change_errors", "tool change errors", "{}"),
    ("motion_errors", "motion errors", "{}"),
    ("total_errors", "total errors", "{}"),
    ("object_location_errors", "object location errors", "{}"),
    ("objects_located_correctly", "objects located correctly", "{}"),
    ("goal_object_distance_m", "total basic goal object distance moved", "{:.4f} m"),
    ("score", "score", "{:f}"),
)


def run(args: argparse.Namespace) -> int:
    """Evaluate the program; exit 0 whatever the score."""
    from kitpipe.crcl import iter_program
    from kitpipe.errors import EvaluationError, UsageError
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation
    from kitpipe.viewer.evaluate import evaluate
    from kitpipe.viewer.scoring import DEFAULT_SCORING, load_scoring

    if args.tolerance_mm < 0:
        raise UsageError(f"--tolerance-mm must not be negative (got {args.tolerance_mm})")
    compat = args.compat == "kittingviewer-2013"
    scoring = load_scoring(args.scoring) if args.scoring else DEFAULT_SCORING
    init = load_workstation(resolve_workstation(args.init))
    goal = load_workstation(resolve_workstation(args.goal, "goal"))
    if several_programs(args.commands, init):
        return _together(args, init, goal, scoring)
    if args.report:
        raise UsageError(
            "--report is for several robots' programs (kitpipe run writes one program's "
            "report.html)"
        )
    args.commands = args.commands[0]
    with contextlib.ExitStack() as stack:
        sink = None
        if args.trace:
            out = stack.enter_context(files.replacing(args.trace))  # whole, or the old file

            def sink(record: dict[str, object]) -> None:
                out.write(json.dumps(record) + "\n")

        try:
            result = evaluate(
                iter_program(args.commands, compat=compat),
                init,
                goal,
                scoring=scoring,
                interchangeable=args.interchangeable,
                tolerance_mm=args.tolerance_mm,
                compat=compat,
                timing=args.timing,
                trace=sink,
            )
        except EvaluationError as exc:
            if exc.line is None or exc.path is not None:
                raise
            raise EvaluationError(exc.message, path=args.commands, line=exc.line) from exc
    data = result.to_json()
    if args.json:
        print_json(data)
        return 0
    for key, label, fmt in _LABELS:
        print(f"{label}: {fmt.format(data[key])}")
    count = data["collisions"]
    print(f"collisions: {'not checked' if count is None else count}")
    for c in result.collisions:
        print(f"  line {c.line}: {c.command} swept {c.moving} through {c.obstacle}")
    print(scoring.factor_line(result.factors.as_tuple(), digits=6))
    return 0


def _together(
    args: argparse.Namespace, init: Workstation, goal: Workstation, scoring: Scoring
) -> int:
    """Several robots' programs evaluated together (documented mode only)."""
    from kitpipe.errors import UsageError
    from kitpipe.viewer.timeline import evaluate_together

    if args.compat:
        raise UsageError(COMPAT_ONE_ROBOT)
    if args.trace:
        raise UsageError("--trace is for one program")
    pairs = robot_programs(args.commands, init)
    programs = load_robot_programs(pairs)
    joint = evaluate_together(
        programs,
        init,
        goal,
        scoring=scoring,
        interchangeable=args.interchangeable,
        tolerance_mm=args.tolerance_mm,
        timing=args.timing,
    )
    if args.report:
        from kitpipe import files as kfiles
        from kitpipe.viewer.report import render_joint_report

        kfiles.write_text(
            args.report,
            render_joint_report(joint, scoring=scoring, sources=[p for _, p in pairs]),
        )
    data = joint.to_json()
    if args.json:
        print_json(data)
        return 0
    for key, label, fmt in _LABELS:
        print(f"{label}: {fmt.format(data[key])}")
    print(f"makespan: {joint.makespan_s:.2f} s")
    print(f"collisions: {data['collisions']}")
    for r in joint.robots:
        for c in r.collisions:
            print(f"  {r.robot} line {c.line}: {c.command} swept {c.moving} through {c.obstacle}")
    print(f"robot-robot collisions: {len(joint.robot_collisions)}")
    for meeting in joint.robot_collisions:
        print(f"  {meeting.message}")
    for r in joint.robots:
        m = r.metrics
        print(
            f"{r.robot}: {m.action_commands_executed + m.other_commands_executed} commands, "
            f"{m.total_robot_distance_m:.4f} m, {m.total_execution_time_s:.2f} s, "
            f"{m.errors} errors"
        )
    print(scoring.factor_line(joint.evaluation.factors.as_tuple(), digits=6))
    return 0
