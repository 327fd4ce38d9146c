"""``kitpipe run``: the main job, from a goal to a scored robot program.

    kitpipe run [WORKSTATION] [--order DESIGN=N | --goal FILE] [--robots N]
                [--planner NAME | --plan FILE] [--db URL] [--out DIR] [--format text|xml] [--json]
                [--view [--host H] [--port P]]
                [--closed-loop [--faults KINDS [--fault-count N]] [--fault K:O:A] [--seed S]]

Without arguments it runs the embedded default: NIST's a2b1c1 workstation, one kit. Files go to
``--out`` (default ``kitpipe-out/`` in the current folder). With ``--view`` the browser viewer
then serves the generated program (127.0.0.1:8080 unless ``--host``/``--port`` say otherwise;
Ctrl-C stops it). ``--robots N`` plans for the workstation's first N robots: one program per
robot, synchronised with waits, evaluated together (and all animated with ``--view``).
Exit code 0 when the program meets the goal (every goal object where the goal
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

from kitpipe.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    add_fault_options,
    add_job_files_options,
    add_job_options,
    add_planner_option,
    integer,
    main_job,
    one_planner,
    output_stream,
    real,
)
from kitpipe.pipeline.run import DEFAULT_RUN_PLANNER
from kitpipe.status import JobStatus


def configure(parser: argparse.ArgumentParser) -> None:
    add_job_options(parser)
    parser.add_argument("--goal", metavar="FILE", help="goal-state file (instead of --order)")
    parser.add_argument(
        "--robots",
        type=integer,
        default=1,
        metavar="N",
        help="plan for the workstation's first N robots (default 1): one program per robot, "
        "synchronised, evaluated together",
    )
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
        "--view",
        action="store_true",
        help="then open the generated program (every robot's, with --robots) in the viewer",
    )
    parser.add_argument(
        "--closed-loop",
        action="store_true",
        help="execute action by action on the simulated workstation, sense after each, plan "
        "again from the pose database after a departure (with --faults/--fault injected)",
    )
    add_fault_options(parser, count_default=1)
    parser.add_argument(
        "--host", default="127.0.0.1", help="viewer address with --view (default 127.0.0.1)"
    )
    parser.add_argument(
        "--port", type=integer, default=8080, help="viewer port with --view (default 8080; 0: any)"
    )


def run(args: argparse.Namespace) -> int:
    from kitpipe.errors import UsageError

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
    if report.status == JobStatus.NO_PLAN:
        return EXIT_FAILED
    if args.view:
        from kitpipe.viewer.web import KittingViewer, serve

        stream = output_stream(args)

        def announce(viewer: KittingViewer) -> None:
            print(f"Kitting Viewer: {viewer.url}  (g: next command, Ctrl-C: stop)", file=stream)
            stream.flush()

        assert report.playback is not None  # a run with a plan has its program evaluated
        serve(report.playback, host=args.host, port=args.port, dump_dir=args.out, on_ready=announce)
    return EXIT_OK if report.status == JobStatus.OK else EXIT_FAILED
