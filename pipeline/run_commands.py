"""``kitpipe run``: the main job, from a goal to a scored robot program.

    kitpipe run [WORKSTATION] [--order DESIGN=N | --goal FILE] [--planner NAME | --plan FILE]
                [--db URL] [--out DIR] [--format text|xml] [--json] [--view [--host H] [--port P]]
                [--closed-loop [--faults KINDS [--fault-count N]] [--fault K:O:A] [--seed S]]

Without arguments it runs the embedded default: NIST's a2b1c1 workstation, one kit. Files go to
``--out`` (default ``kitpipe-out/`` in the current folder). With ``--view`` the browser viewer
then serves the generated program (127.0.0.1:8080 unless ``--host``/``--port`` say otherwise;
Ctrl-C stops it). Exit code 0 when the program meets the goal (every goal object where the goal
wants it, no error), 1 when it does not (status ``goal_not_met``, the objects named), the
planner finds no plan, or a closed-loop run cannot recover from a fault (status
``unrecoverable``, the reason given), 2 on usage errors, 3 on bad input.

With ``--closed-loop`` the program is executed action by action on the simulated workstation
(the evaluator's world), with the faults asked for injected, the world sensed after every
action, and on a departure the pose database is told what was sensed and the plan made again
from it (docs/closed-loop.md).
"""

from __future__ import annotations

import argparse
from typing import Any

from kitpipe.args import integer, real
from kitpipe.pipeline.run import DEFAULT_RUN_PLANNER


def configure(parser: argparse.ArgumentParser) -> None:
    from kitpipe.pipeline.planner_option import add_planner_option

    add_job_options(parser)
    parser.add_argument("--goal", metavar="FILE", help="goal-state file (instead of --order)")
    parser.add_argument(
        "--plan",
        metavar="FILE",
        help="a plan written by any planner for this job's PDDL (classical variant), read and "
        "validated instead of running a planner",
    )
    add_planner_option(parser, uses=f"run uses one (default {DEFAULT_RUN_PLANNER}, kitpipe's own)")
    add_job_files_options(parser)
    parser.add_argument("--timeout", type=real, default=60.0, metavar="S", help="planner limit (s)")
    parser.add_argument("--json", action="store_true", help="print report.json's content")
    parser.add_argument(
        "--view", action="store_true", help="then open the generated program in the viewer"
    )
    parser.add_argument(
        "--closed-loop",
        action="store_true",
        help="execute action by action on the simulated workstation, sense after each, plan "
        "again from the pose database after a departure (with --faults/--fault injected)",
    )
    from kitpipe.pipeline.fault_commands import add_fault_options

    add_fault_options(parser, count_default=1)
    parser.add_argument(
        "--host", default="127.0.0.1", help="viewer address with --view (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=integer, default=8080, help="viewer port with --view (default 8080; 0: any)"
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


def run(args: argparse.Namespace) -> int:
    from kitpipe.cli import EXIT_FAILED, EXIT_OK
    from kitpipe.errors import UsageError
    from kitpipe.pipeline.planner_option import one_planner

    # main_job takes one planner's name, as kitpipe interpret gives it
    args.planner = one_planner(args.planner, default=DEFAULT_RUN_PLANNER, command="run")
    if args.order and args.goal:
        raise UsageError("give either --order DESIGN=N or --goal FILE, not both")
    if args.timeout <= 0:
        raise UsageError("--timeout must be positive")
    if args.view:
        from kitpipe.viewer.web import check_port_free

        if not 0 <= args.port <= 65535:
            raise UsageError(f"--port must be between 0 and 65535 (got {args.port})")
        check_port_free(args.host, args.port)  # before the run, not after it
    faulty = args.faults is not None or args.fault
    if faulty and not args.closed_loop:
        raise UsageError("faults are injected in a closed-loop run: add --closed-loop")
    if args.closed_loop and args.view:
        raise UsageError(
            "--view replays a written program; a closed-loop run's depends on its faults "
            "(its records are in the output folder)"
        )
    report = main_job(args, command="run")
    if report.status == "no_plan":
        return EXIT_FAILED
    if args.view:
        from kitpipe.viewer.web import KittingViewer, serve

        stream = _stream(args)

        def announce(viewer: KittingViewer) -> None:
            print(f"Kitting Viewer: {viewer.url}  (g: next command, Ctrl-C: stop)", file=stream)
            stream.flush()

        serve(report.playback, host=args.host, port=args.port, dump_dir=args.out, on_ready=announce)
    return EXIT_OK if report.status == "ok" else EXIT_FAILED


def _stream(args: argparse.Namespace) -> Any:
    import sys

    return sys.stderr if args.json else sys.stdout


def _faults(args: argparse.Namespace) -> Any:
    from kitpipe.pipeline.fault_commands import fault_model

    return fault_model(args) if getattr(args, "closed_loop", False) else None


def main_job(args: argparse.Namespace, *, command: str) -> Any:
    """The main job with the command line's arguments (one planner), its stages, metrics or
    JSON printed as they come, the planner's progress on a terminal; the report (its status
    not ok: one line on standard error)."""
    import sys

    from kitpipe.cli import print_json
    from kitpipe.ontology.goal import parse_order
    from kitpipe.pipeline.progress import PlannerProgress, wanted
    from kitpipe.pipeline.run import Stage, group_warnings, loop_lines, metric_lines, run_job

    stream = _stream(args)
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
    if report.status != "ok":
        print(f"kitpipe {command}: {report.message}", file=sys.stderr)
    return report
