"""``kitpipe plan``: plan a kitting order (or any PDDL) with a named planner.

    kitpipe plan WORKSTATION (--order DESIGN=N | --goal FILE) [--planner NAME] [--out DIR]
    kitpipe plan --domain FILE --problem FILE [--planner NAME] [--out DIR]
    kitpipe plan --domain FILE --problem FILE --check PLAN

With ``--out`` it writes ``domain.pddl`` and ``problem.pddl`` (as the planner got them) and,
when there is a plan, ``plan.txt`` (one ``(action arg ...)`` per line, in PDDL symbols).
Exit code 0 with a validated plan, 1 without one (unsolvable, timeout, unsupported, ...).
``--check PLAN`` validates a plan file against the PDDL files instead: 0 valid, 1 invalid.
"""

from __future__ import annotations

import argparse

from kitpipe.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    add_planner_option,
    integer,
    one_planner,
    print_json,
    real,
)


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "workstation", nargs="?", help="workstation file or embedded example name (a2b1c1, ...)"
    )
    parser.add_argument(
        "--order", action="append", metavar="DESIGN=N", help="N kits of DESIGN (repeatable)"
    )
    parser.add_argument("--goal", metavar="FILE", help="goal-state file (instead of --order)")
    parser.add_argument("--domain", metavar="FILE", help="plan any PDDL: the domain file")
    parser.add_argument("--problem", metavar="FILE", help="plan any PDDL: the problem file")
    add_planner_option(parser, uses="plan uses one (default fast-downward)")
    parser.add_argument(
        "--variant",
        choices=("classical", "numeric", "counted", "temporal"),
        help="PDDL variant of a generated problem (default: the one the planner takes)",
    )
    parser.add_argument("--timeout", type=real, default=60.0, metavar="S", help="time limit (s)")
    parser.add_argument(
        "--memory",
        type=integer,
        default=4096,
        metavar="MB",
        help="memory limit of the planner (MB)",
    )
    parser.add_argument(
        "--check",
        metavar="PLAN",
        help="with --domain/--problem: check a plan file (one (action arg ...) per line) "
        "against them instead of planning (exit 0 valid, 1 invalid)",
    )
    parser.add_argument("--out", metavar="DIR", help="write domain.pddl, problem.pddl, plan.txt")
    parser.add_argument("--json", action="store_true", help="print the result as JSON")


def _check_usage(args: argparse.Namespace) -> None:
    from kitpipe.errors import UsageError

    pddl = args.domain is not None or args.problem is not None
    if args.check is not None and not pddl:
        raise UsageError("--check PLAN needs --domain and --problem")
    if pddl:
        if args.domain is None or args.problem is None:
            raise UsageError("--domain and --problem go together")
        if args.workstation or args.order or args.goal:
            raise UsageError("give either WORKSTATION with --order/--goal, or --domain/--problem")
        if args.variant:
            raise UsageError("--variant is for generated problems, not PDDL files")
        return
    if not args.workstation:
        raise UsageError("give a WORKSTATION (with --order or --goal), or --domain and --problem")
    if bool(args.order) == bool(args.goal):
        raise UsageError("give exactly one of --order DESIGN=N and --goal FILE")
    if args.timeout <= 0:
        raise UsageError("--timeout must be positive")
    if args.memory <= 0:
        raise UsageError("--memory must be positive")


def run(args: argparse.Namespace) -> int:
    import sys
    from pathlib import Path

    from kitpipe.cli.progress import PlannerProgress, wanted
    from kitpipe.pipeline.solve import (
        DEFAULT_PLANNER,
        check_planner,
        kitting_problem_for,
        load_pddl_problem,
        ontology_plan,
        solve_pddl,
    )
    from kitpipe.planners.results import render_plan

    _check_usage(args)
    if args.check is not None:
        return _check_plan(args)
    spec = check_planner(one_planner(args.planner, default=DEFAULT_PLANNER, command="plan"))
    task = None
    if args.domain is not None:
        problem = load_pddl_problem(Path(args.domain), Path(args.problem))
    else:
        from kitpipe.examples import resolve_workstation
        from kitpipe.ontology import load_workstation
        from kitpipe.ontology.goal import load_goal, order_goal, parse_order

        ws = load_workstation(resolve_workstation(args.workstation))
        goal = (
            load_goal(args.goal, init=ws) if args.goal else order_goal(ws, parse_order(args.order))
        )
        kitting = kitting_problem_for(spec, ws, goal, variant=args.variant or "")
        task, problem = kitting.task, kitting.pddl
    for note in problem.notes:
        print(f"kitpipe plan: note: {note}", file=sys.stderr)

    with PlannerProgress(spec.name, args.timeout, enabled=wanted(json=args.json)) as on_wait:
        result = solve_pddl(
            problem,
            planner=spec.name,
            timeout_s=args.timeout,
            memory_mb=args.memory,
            on_wait=on_wait,
        )
    steps = [list(s) for s in result.steps]
    if task is not None and result.status.has_plan:
        steps = ontology_plan(task, result).as_lists()

    if args.out:
        out = Path(args.out)
        _write(out / "domain.pddl", problem.domain_text)
        _write(out / "problem.pddl", problem.problem_text)
        if result.status.has_plan:
            _write(out / "plan.txt", render_plan(result.steps))

    if args.json:
        data = result.to_json()
        data["steps"] = steps
        print_json(data)
        if not result.status.has_plan:
            print(f"kitpipe plan: {result.describe()}", file=sys.stderr)
    elif result.status.has_plan:
        print(result.describe())
        for step in steps:
            print("  " + " ".join(step))
    else:
        hint = " (--debug shows the planner's last lines)" if result.log_tail else ""
        print(f"kitpipe plan: {result.describe()}{'' if args.debug else hint}", file=sys.stderr)
        if result.log_tail and args.debug:
            print("last lines of the planner's output:", file=sys.stderr)
            print(result.log_tail, file=sys.stderr)
    return EXIT_OK if result.status.has_plan else EXIT_FAILED


def _check_plan(args: argparse.Namespace) -> int:
    """``--check PLAN``: the plan file's steps validated against the PDDL files."""
    import sys
    from pathlib import Path

    from kitpipe.pipeline.solve import check_plan_file, load_pddl_problem

    checked = check_plan_file(args.check, load_pddl_problem(Path(args.domain), Path(args.problem)))
    if args.json:
        print_json({"valid": checked.valid, "length": len(checked.steps), "reason": checked.reason})
    elif checked.valid:
        print(f"valid plan: {len(checked.steps)} steps")
    if not checked.valid:
        print(f"kitpipe plan: {checked.error()}", file=sys.stderr)
    return EXIT_OK if checked.valid else EXIT_FAILED


def _write(path: object, text: str) -> None:
    from pathlib import Path

    from kitpipe import files
    from kitpipe.errors import OutputError

    target = Path(str(path))
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create the folder: {exc.strerror}", path=target.parent) from None
    files.write_text(target, text)
