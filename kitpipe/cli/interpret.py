"""``kitpipe interpret``: a plan from any planner, validated, then made a scored robot program.

    kitpipe interpret --domain D --problem P --plan FILE
    kitpipe interpret --domain D --problem P --plan FILE --workstation W (--goal G | --order D=N)
                      [--db URL] [--out DIR] [--format text|xml] [--json]

The plan (Fast Downward's ``sas_plan``, LAMA's, planutils' planners', IPC-style lines with
``;`` comments, temporal planners' timed lines) is read and validated against the domain and
problem; an invalid plan is an error naming the plan file's line and its first invalid step.
Without a workstation that is all (exit code 1 for a plan that is not one). With one, and its
goal, the plan is interpreted on the workstation's poses into a CRCL program and scored, as
``kitpipe run --plan FILE`` does (the
same files in ``--out``): the plan's symbols must be those kitpipe gives the workstation's
objects (the PDDL of ``kitpipe plan --out`` or ``kitpipe run``). Exit codes as ``kitpipe run``:
0 the goal met (or, without a workstation, a valid plan), 1 the goal not met, 3 bad input.
"""

from __future__ import annotations

import argparse

from kitpipe.cli.common import EXIT_FAILED, EXIT_OK, add_job_files_options, main_job, print_json
from kitpipe.status import JobStatus


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--domain", metavar="FILE", required=True, help="the PDDL domain")
    parser.add_argument("--problem", metavar="FILE", required=True, help="the PDDL problem")
    parser.add_argument(
        "--plan", metavar="FILE", required=True, help="the plan, as any planner wrote it"
    )
    parser.add_argument(
        "--workstation",
        metavar="W",
        help="workstation file or embedded example name: interpret the plan on its poses",
    )
    parser.add_argument("--goal", metavar="FILE", help="goal-state file (with --workstation)")
    parser.add_argument(
        "--order", action="append", metavar="DESIGN=N", help="N kits of DESIGN (with --workstation)"
    )
    add_job_files_options(parser)
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from kitpipe.errors import UsageError
    from kitpipe.pipeline.solve import check_plan_file, load_pddl_problem

    if args.workstation is None and (args.goal or args.order):
        raise UsageError("--goal and --order go with --workstation")
    if args.workstation is not None and bool(args.goal) == bool(args.order):
        raise UsageError("with --workstation, give exactly one of --goal FILE and --order DESIGN=N")
    problem = load_pddl_problem(Path(args.domain), Path(args.problem))
    checked = check_plan_file(args.plan, problem)
    if args.workstation is None:
        if args.json:
            print_json(
                {
                    "plan": args.plan,
                    "valid": checked.valid,
                    "length": len(checked.steps),
                    "reason": checked.reason,
                }
            )
        elif checked.valid:
            print(f"{args.plan}: a valid plan of {len(checked.steps)} steps for {args.problem}")
        if not checked.valid:
            print(f"kitpipe interpret: {checked.error()}", file=sys.stderr)
        return EXIT_OK if checked.valid else EXIT_FAILED
    if not checked.valid:
        raise checked.error()
    # the main job from the plan on: its own PDDL, which the plan must fit too, and the rest
    job = argparse.Namespace(**vars(args), planner="kitting", timeout=60.0)
    report = main_job(job, command="interpret")
    return EXIT_OK if report.status == JobStatus.OK else EXIT_FAILED
