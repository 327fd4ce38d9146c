"""The kitting planner beside other planners, and how its time grows with the number of kits.

Workstations are generated (``kitpipe.examples.generate``, ``large_spec(kits=N)``: design
a2b1c1 of four parts, one work table, the robot holding the tray gripper) with an order of N
kits (``order_goal``); the classical PDDL variant.

1. Lengths: every planner of ``--planners`` through the pipeline (``solve_pddl``: a child
   process reads the PDDL, plans, and the plan is validated: by unified-planning's validator
   for unified-planning's engines, by kitpipe's plain validator for the kitting planner), at
   ``--kits`` sizes; optimal planners only up to ``--opt-max`` kits. Median planner time
   (inside the child), median wall time of the whole run, plan length.
2. Scale: at ``--scale`` sizes, where the time goes from a goal to a validated plan: the PDDL
   (the task, its text by kitpipe's plain writer, the planner's hints: positions and
   precedences), and the run through the pipeline (``solve_pddl``: a child process reads the
   plain PDDL, plans and validates with kitpipe's plain validator), with the read, the planner
   and the validation also timed alone in this process; and, up to ``--up-max`` kits, what
   unified-planning's writer and validator take on the same task.

    python bench/kitting_planner.py
    python bench/kitting_planner.py --kits 1,2,5 --scale 10,100 --repeats 1
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from typing import Any

DESIGN = "kit_design_a2b1c1"
OPTIMAL = ("fast-downward-opt", "symk-opt")


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def _lap(since: float) -> tuple[float, float]:
    """(seconds since ``since``, now)."""
    now = time.perf_counter()
    return now - since, now


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _order(kits: int) -> tuple[Any, Any]:
    from kitpipe.examples.generate import build_workstation, large_spec
    from kitpipe.ontology.goal import order_goal

    ws = build_workstation(large_spec(kits=kits))
    return ws, order_goal(ws, {DESIGN: kits})


def lengths(
    kits: list[int], planners: list[str], repeats: int, timeout: float, opt_max: int
) -> None:
    from kitpipe.pipeline.solve import kitting_problem, solve_pddl

    print("## Plan length and time, through the pipeline (child process, validated)\n")
    print("| kits | planner | status | planner s | run s | length |")
    print("|---:|---|---|---:|---:|---:|")
    for n in kits:
        ws, goal = _order(n)
        problem = kitting_problem(ws, goal, variant="classical").pddl
        for planner in planners:
            if planner in OPTIMAL and n > opt_max:
                continue
            times, walls, length, status = [], [], 0, ""
            for _ in range(repeats):
                clock = time.perf_counter()
                result = solve_pddl(problem, planner=planner, timeout_s=timeout)
                wall, _ = _lap(clock)
                status = result.status.value
                if result.status.has_plan and result.valid:
                    times.append(result.time_s)
                    walls.append(wall)
                    length = result.length
            cell = f"{length}" if length else "-"
            print(
                f"| {n} | {planner} | {status} | {_median(times):.3f} | {_median(walls):.2f} "
                f"| {cell} |",
                flush=True,
            )


def scale(sizes: list[int], repeats: int, up_max: int) -> None:
    from kitpipe.pddl import plain
    from kitpipe.pddl.up_adapter import render
    from kitpipe.pipeline.solve import kitting_problem, solve_pddl
    from kitpipe.pipeline.up_engines import validate_steps
    from kitpipe.planners.kitting import KittingHints, kitting_output

    print("\n## Where the time goes (s; medians of repeats)\n")
    print(
        "Goal to validated plan = PDDL (task, text, hints) + run (child process: plain read, "
        "planner, plain validation). unified-planning's writer and validator on the same task, "
        f"up to {up_max} kits, for comparison.\n"
    )
    print(
        "| kits | steps | workstation+goal | PDDL | read | planner | validation | run "
        "| goal to plan | ms/kit | UP writer | UP validator |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        clock = time.perf_counter()
        ws, goal = _order(n)
        t_ws, clock = _lap(clock)
        gen, reads, plans, checks, runs = [], [], [], [], []
        steps: tuple[Any, ...] = ()
        kp = None
        for _ in range(repeats):
            clock = time.perf_counter()
            kp = kitting_problem(ws, goal, variant="classical")
            t, clock = _lap(clock)
            gen.append(t)
            task = plain.read(kp.pddl.domain_text, kp.pddl.problem_text)
            t, clock = _lap(clock)
            reads.append(t)
            out = kitting_output(task, hints=KittingHints.from_json(kp.pddl.hints))
            t, clock = _lap(clock)
            plans.append(t)
            steps = out.steps
            valid, reason = plain.validate(task, steps)
            t, clock = _lap(clock)
            checks.append(t)
            if not valid:
                print(f"{n} kits: invalid plan: {reason}", file=sys.stderr)
            result = solve_pddl(kp.pddl, planner="kitting", timeout_s=600)
            t, clock = _lap(clock)
            runs.append(t)
            if not result.valid:
                print(f"{n} kits: {result.status.value} {result.message}", file=sys.stderr)
        up_write = up_check = "-"
        if n <= up_max and kp is not None:
            clock = time.perf_counter()
            render(kp.task.problem)
            t, clock = _lap(clock)
            up_write = f"{t:.2f}"
            ok, why = validate_steps(kp.task.problem, steps)
            t, clock = _lap(clock)
            up_check = f"{t:.2f}" if ok else f"invalid: {why}"
        total = _median(gen) + _median(runs)
        print(
            f"| {n} | {len(steps)} | {t_ws:.2f} | {_median(gen):.3f} | {_median(reads):.3f} "
            f"| {_median(plans):.3f} | {_median(checks):.3f} | {_median(runs):.3f} "
            f"| {total:.3f} | {1000 * total / n:.2f} | {up_write} | {up_check} |",
            flush=True,
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kits", default="1,2,5,10,20", help="sizes of the length comparison")
    parser.add_argument(
        "--planners",
        default="kitting,fast-downward,fast-downward-opt,symk-opt",
        help="planners of the length comparison",
    )
    parser.add_argument("--opt-max", type=int, default=2, help="largest size for optimal ones")
    parser.add_argument("--scale", default="10,100,300,1000", help="sizes of the scale part")
    parser.add_argument("--repeats", type=int, default=3, help="runs of each measurement")
    parser.add_argument("--timeout", type=float, default=120.0, help="limit per planner run (s)")
    parser.add_argument(
        "--up-max", type=int, default=100, help="largest unified-planning writer and validator"
    )
    args = parser.parse_args(argv)
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None
    if args.kits:
        planners = [p for p in args.planners.split(",") if p]
        lengths(_ints(args.kits), planners, args.repeats, args.timeout, args.opt_max)
    if args.scale:
        scale(_ints(args.scale), args.repeats, args.up_max)
    return 0


if __name__ == "__main__":
    sys.exit(main())
