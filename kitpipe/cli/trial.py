"""``kitpipe trial``: NIST's test methods (NISTIR 7942) as a harness.

    kitpipe trial [WORKSTATION] [--order DESIGN=N] --method {1,2,3,4} [--trials T] [--seed S]
                  [--faults KINDS [--fault-count N]] [--fault K:O:A] [--planner NAME]
                  [--jobs N | --cluster tcp://HOST:PORT] [--out DIR] [--json]

Each trial is a fresh workstation (made by the method from the seed ``S + i``) and a full
closed-loop run (docs/closed-loop.md). Prints the summary (``--json``: the summary and every
row); ``--out`` writes trials.csv, trials.json, trials.md, trials.png and trials.html. Exit
code 0 when every trial met its goal or, where a fault made that impossible, was reported
unrecoverable with its reason; 1 when a trial failed (its program ran and the goal is not
met), found no plan or could not be run.
"""

from __future__ import annotations

import argparse

from kitpipe.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    add_fault_options,
    add_job_options,
    add_planner_option,
    integer,
    one_planner,
    print_json,
    real,
)
from kitpipe.status import JobStatus


def configure(parser: argparse.ArgumentParser) -> None:
    from kitpipe.pipeline.trials import METHODS

    add_job_options(parser)
    parser.add_argument(
        "--method",
        type=integer,
        required=True,
        choices=sorted(METHODS),
        help="; ".join(f"{n}: {name}" for n, name in METHODS.items()),
    )
    parser.add_argument("--trials", type=integer, default=10, metavar="T", help="how many trials")
    add_fault_options(
        parser,
        count_default=1,
        seed_help="trial i's seed is S + i: its workstation's and its faults' (default 0)",
    )
    add_planner_option(parser, uses="trial uses one (default kitting, kitpipe's own)")
    parser.add_argument("--timeout", type=real, default=60.0, metavar="S", help="planner limit (s)")
    parser.add_argument("--jobs", type=integer, default=1, metavar="N", help="trials in parallel")
    parser.add_argument(
        "--cluster",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed cluster instead of here (--jobs is then ignored)",
    )
    parser.add_argument("--out", metavar="DIR", help="write the reports into DIR")
    parser.add_argument("--json", action="store_true", help="print the summary and rows as JSON")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from kitpipe.cli.progress import JobsProgress, wanted
    from kitpipe.errors import UsageError
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import design_named, parse_order
    from kitpipe.pipeline.run import DEFAULT_RUN_PLANNER, default_order
    from kitpipe.pipeline.solve import check_planner
    from kitpipe.pipeline.trials import (
        make_trials,
        run_trials,
        summary,
        summary_lines,
        write_reports,
    )

    planner = one_planner(args.planner, default=DEFAULT_RUN_PLANNER, command="trial")
    spec = check_planner(planner)
    if args.timeout <= 0:
        raise UsageError("--timeout must be positive")
    if not 1 <= args.jobs <= 256:
        raise UsageError(f"--jobs is 1 to 256, not {args.jobs}")
    if not 0 <= args.fault_count <= 1000:
        raise UsageError(f"--fault-count is 0 to 1000, not {args.fault_count}")
    path = str(resolve_workstation(args.workstation))
    ws = load_workstation(path)  # refused here, once, if it is bad
    order = parse_order(args.order) if args.order else default_order(ws, args.workstation)
    order = {design_named(ws, d): n for d, n in order.items()}
    trials = make_trials(
        path,
        order,
        method=args.method,
        trials=args.trials,
        seed=args.seed,
        kinds=args.faults or (),
        fault_count=args.fault_count if args.faults else None,
        named=tuple(args.fault or ()),
        planner=spec.name,
        timeout_s=args.timeout,
    )
    with JobsProgress(len(trials), enabled=wanted(json=args.json), what="trials") as bar:

        def finished(done: int, total: int, row: object) -> None:
            bar.finish(getattr(row, "trial", done), f"trial {done}", getattr(row, "outcome", ""))

        rows = run_trials(trials, jobs=args.jobs, cluster=args.cluster, progress=finished)
    data = summary(args.method, rows)
    title = f"kitpipe trial: {ws.name}, method {args.method}, {len(rows)} trials"
    if args.out:
        names = write_reports(Path(args.out), data, rows, title=title)
        data["files"] = [str(Path(args.out) / n) for n in names]
    if args.json:
        print_json(data)
    else:
        for line in summary_lines(data):
            print(line)
        for row in rows:
            if row.outcome != JobStatus.OK:
                print(f"trial {row.trial} (seed {row.seed}): {row.outcome}: {row.reason}")
        if args.out:
            print(f"reports in {args.out}/")
    bad = data[JobStatus.GOAL_NOT_MET] + data[JobStatus.NO_PLAN] + data[JobStatus.ERROR]
    return EXIT_FAILED if bad else EXIT_OK
