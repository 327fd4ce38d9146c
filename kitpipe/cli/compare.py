"""``kitpipe compare``: planners × problems (× repeats), in parallel, as a report with plots.

    kitpipe compare WORKSTATION --order DESIGN=N [--order ...] [--scale K,K...]
                    [--planner NAME ...] [--scatter A,B] [--jobs N] [--out DIR]
    kitpipe compare --domain FILE --problem FILE [FILE ...] [--planner NAME ...] ...
    kitpipe compare ... --cluster tcp://HOST:PORT      # on a Dask distributed cluster

``--order`` is one order, as in ``kitpipe run`` and ``kitpipe plan``; ``--scale`` makes one
problem per factor K, with K times the order's kits of each design (1,2,5,10 on an order of
one kit: problems of 1, 2, 5 and 10 kits). Kitting problems are generated in every PDDL
variant a chosen planner takes, and each plan is scored (its CRCL program, interpreted in
memory, evaluated with the default scoring); PDDL files are given to every planner as they
are. Without ``--planner``: every available planner made for the problems (for kitting, the
assembly sequencers are left out). Writes ``compare.csv``, ``compare.md`` and the plots
(``compare.png``, for kitting ``compare-score.png``, with two planners to set against each
other ``compare-scatter.png``) into ``--out`` (default ``compare``). On a terminal a line
shows the jobs done of all and those running.
"""

from __future__ import annotations

import argparse
import re
import sys

from kitpipe.cli.common import EXIT_OK, add_planner_option, integer, planner_names, print_json, real


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "workstation", nargs="?", help="workstation file or embedded example name (a2b1c1, ...)"
    )
    parser.add_argument(
        "--order",
        action="append",
        metavar="DESIGN=N",
        help="N kits of DESIGN (repeatable: one order of several designs), as in run and plan",
    )
    parser.add_argument(
        "--scale",
        metavar="K[,K...]",
        help="one problem per factor K: the order with K times its kits (default 1)",
    )
    parser.add_argument("--domain", metavar="FILE", help="the domain of the PDDL problems")
    parser.add_argument("--problem", nargs="+", metavar="FILE", help="PDDL problem files")
    add_planner_option(
        parser,
        uses="compare runs each (default: every available planner made for the problems)",
    )
    parser.add_argument(  # the earlier name of --planner
        "--planners", action="append", dest="planner", help=argparse.SUPPRESS
    )
    parser.add_argument(
        "--scatter",
        metavar="A,B",
        help="a scatter plot of two of the planners, problem by problem (default: the two "
        "planners, when there are two)",
    )
    parser.add_argument("--variant", choices=("classical", "numeric", "counted", "temporal"),
                        help="give every planner this variant of generated problems")  # fmt: skip
    parser.add_argument(
        "--robots",
        type=integer,
        default=1,
        metavar="N",
        help="plan for the workstation's first N robots (default 1); their programs are "
        "synchronised and evaluated together, and the report gains their makespan",
    )
    parser.add_argument("--repeats", type=integer, default=1, metavar="R", help="runs of each pair")
    parser.add_argument("--timeout", type=real, default=60.0, metavar="S", help="limit per run")
    parser.add_argument("--memory", type=integer, default=4096, metavar="MB", help="memory per run")
    parser.add_argument("--jobs", type=integer, default=1, metavar="N", help="runs in parallel")
    parser.add_argument(
        "--cluster",
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed cluster instead of here (--jobs is then ignored)",
    )
    parser.add_argument("--out", default="compare", metavar="DIR", help="where to write results")
    parser.add_argument("--json", action="store_true", help="print the rows as JSON")


def _factors(text: str | None) -> list[int]:
    from kitpipe.errors import UsageError
    from kitpipe.ontology.goal import MAX_ORDER_KITS

    if text is None:
        return [1]
    if not re.fullmatch(r"\s*[0-9]+(\s*,\s*[0-9]+)*\s*", text):
        raise UsageError(f"--scale {text!r} is not K[,K...] (for example 1,2,5,10)")
    factors: list[int] = []
    for item in text.split(","):
        digits = item.strip().lstrip("0") or "0"
        if len(digits) > len(str(MAX_ORDER_KITS)) or int(digits) > MAX_ORDER_KITS:
            raise UsageError(f"--scale factors are at most {MAX_ORDER_KITS:,}")
        if int(digits) == 0:
            raise UsageError("--scale factors must be at least 1")
        if int(digits) not in factors:
            factors.append(int(digits))
    return factors


def _scaled(order: dict[str, int], factor: int) -> dict[str, int]:
    """The order with ``factor`` times its kits of each design (at most MAX_ORDER_KITS each)."""
    from kitpipe.errors import UsageError
    from kitpipe.ontology.goal import MAX_ORDER_KITS

    scaled = {design: kits * factor for design, kits in order.items()}
    for design, kits in scaled.items():
        if kits > MAX_ORDER_KITS:
            raise UsageError(
                f"--scale {factor}: {kits:,} kits of {design!r}, at most {MAX_ORDER_KITS:,} kits "
                "of a design"
            )
    return scaled


def _order(items: list[str]) -> dict[str, int]:
    from kitpipe.errors import UsageError
    from kitpipe.ontology.goal import parse_order

    for item in items:
        match = re.fullmatch(r"\s*([^=\s]+)\s*=\s*(\d+(?:\s*,\s*\d+)+)\s*", item)
        if match:  # the earlier form of compare's sizes
            sizes = re.sub(r"\s+", "", match.group(2))
            raise UsageError(
                f"--order takes one number of kits (DESIGN=N), as in run and plan; for problems "
                f"of several sizes add --scale: --order {match.group(1)}=1 --scale {sizes}"
            )
    return parse_order(items)


def _check_usage(args: argparse.Namespace) -> None:
    from kitpipe.errors import UsageError

    if args.domain is not None or args.problem is not None:
        if args.domain is None or args.problem is None:
            raise UsageError("--domain and --problem go together")
        if args.workstation or args.order:
            raise UsageError("give either WORKSTATION with --order, or --domain/--problem")
        if args.variant:
            raise UsageError("--variant is for generated problems, not PDDL files")
        if args.scale is not None:
            raise UsageError("--scale is for generated problems, not PDDL files")
    elif not args.workstation or not args.order:
        raise UsageError("give a WORKSTATION with --order DESIGN=N, or --domain and --problem")
    for name, value in (("--repeats", args.repeats), ("--jobs", args.jobs)):
        if value < 1:
            raise UsageError(f"{name} must be at least 1")
    if args.timeout <= 0 or args.memory <= 0:
        raise UsageError("--timeout and --memory must be positive")


def _scatter(text: str | None, planners: list[str]) -> tuple[str, str] | None:
    """The two planners of the scatter plot: ``--scatter A,B``, else the two compared."""
    from kitpipe.errors import UsageError

    if text is None:
        return (planners[0], planners[1]) if len(planners) == 2 else None
    names = [n.strip() for n in text.split(",")]
    if len(names) != 2 or not all(names) or names[0] == names[1]:
        raise UsageError(f"--scatter {text!r} is not two different planners A,B")
    for name in names:
        if name not in planners:
            raise UsageError(
                f"--scatter: {name} is not among the compared planners ({', '.join(planners)})"
            )
    return names[0], names[1]


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from kitpipe.cli.progress import JobsProgress, wanted
    from kitpipe.errors import UsageError
    from kitpipe.pipeline.compare.jobs import (
        DaskRunner,
        Job,
        JobRunner,
        KittingScoring,
        LocalRunner,
        ProblemSet,
        compare,
        default_planners,
        make_jobs,
    )
    from kitpipe.pipeline.compare.report import Row, write_reports
    from kitpipe.pipeline.solve import check_planner, kitting_problem, load_pddl_problem

    _check_usage(args)
    kitting = args.domain is None
    order = _order(args.order) if kitting else {}
    orders = [_scaled(order, factor) for factor in _factors(args.scale)] if kitting else []
    names = planner_names(args.planner)
    if names:
        specs = [check_planner(n) for n in names]
    else:
        specs = default_planners("kitting" if kitting else "")
        if not specs:
            raise UsageError("no planner is available here (see kitpipe planners)")
    scatter = _scatter(args.scatter, [s.name for s in specs])
    problems: list[ProblemSet] = []
    if not kitting:
        size_label = "objects"
        for path in args.problem:
            problem = load_pddl_problem(Path(args.domain), Path(path))
            problems.append(ProblemSet(problem.name, problem.size, {"": problem}))
    else:
        from kitpipe.examples import resolve_workstation
        from kitpipe.ontology import load_workstation
        from kitpipe.ontology.goal import order_goal

        size_label = "kits"
        ws = load_workstation(resolve_workstation(args.workstation))
        if not 1 <= args.robots <= len(ws.robots):
            raise UsageError(
                f"--robots {args.robots}: the workstation has {len(ws.robots)} robot(s)"
            )
        if len(ws.robots) > args.robots:
            from kitpipe.ontology.edit import first_robots

            if args.robots == 1:
                print(
                    f"{ws.name}: {ws.robot.name} alone of {len(ws.robots)} robots", file=sys.stderr
                )
            ws = first_robots(ws, args.robots)
        wanted_variants = [args.variant] if args.variant else sorted({s.variant for s in specs})
        if not args.variant and "numeric" in wanted_variants and "classical" not in wanted_variants:
            wanted_variants.append("classical")  # the fallback of numeric planners
        for scaled in orders:
            goal = order_goal(ws, scaled)
            name = "+".join(f"{design}-{kits}" for design, kits in scaled.items())
            size = sum(scaled.values())
            generated = {
                v: kitting_problem(ws, goal, variant=v, name=name, size=size)
                for v in wanted_variants
            }
            variants = {v: k.pddl for v, k in generated.items()}
            scoring = {v: KittingScoring(k.task, ws, goal) for v, k in generated.items()}
            problems.append(ProblemSet(name, size, variants, scoring))

    jobs = make_jobs(
        [s.name for s in specs],
        problems,
        repeats=args.repeats,
        timeout_s=args.timeout,
        memory_mb=args.memory,
    )
    runner: JobRunner = DaskRunner(args.cluster) if args.cluster else LocalRunner(args.jobs)
    where = (
        f"Runs on the Dask cluster at {args.cluster}."
        if args.cluster
        else f"Runs: {args.jobs} at a time on this machine."
    )

    def label(job: Job) -> str:
        return f"{job.planner} on {job.problem_name}"

    with JobsProgress(len(jobs), enabled=wanted(json=args.json)) as bar:

        def started(job: Job) -> None:
            bar.start(job.index, label(job))

        def finished(done: int, total: int, job: Job, row: Row) -> None:
            bar.finish(job.index, label(job), row.status.replace("_", " "))

        rows = compare(jobs, runner=runner, progress=finished, on_start=started)
    paths = write_reports(
        rows, Path(args.out), size_label=size_label, scatter=scatter, context=[where]
    )
    if args.json:
        print_json(
            {
                "rows": [r.__dict__ for r in rows],
                "files": {k: str(p) for k, p in paths.items()},
            }
        )
    else:
        print(Path(paths["markdown"]).read_text(encoding="utf-8"), end="")
        print(f"written: {', '.join(str(p) for p in paths.values())}")
    return EXIT_OK
