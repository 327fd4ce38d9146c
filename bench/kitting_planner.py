"""The kitting planner beside other planners, and how its time grows with the number of kits.

Workstations are generated (``kitpipe.examples.generate``, ``large_spec(kits=N)``: design
a2b1c1 of four parts, one work table, the robot holding the tray gripper) with an order of N
kits (``order_goal``); the classical PDDL variant.

1. Lengths: every planner of ``--planners`` through the pipeline (``solve_pddl``: a child
   process reads the PDDL, plans, and unified-planning's validator checks the plan), at
   ``--kits`` sizes; optimal planners only up to ``--opt-max`` kits. Median planner time
   (inside the child), median wall time of the whole run, plan length.
2. Scale: at ``--scale`` sizes, where the time goes: generating the workstation and goal,
   building the unified-planning problem, writing and reading back its PDDL (up to
   ``--pddl-max`` kits: unified-planning's writer and reader grow faster than linearly), the
   kitting planner itself (from the problem alone, and with the workstation's positions and
   precedences), unified-planning's validation of the plan (up to ``--validate-max``), and the
   whole pipeline run (up to ``--e2e-max`` kits).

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


def scale(sizes: list[int], repeats: int, e2e_max: int, validate_max: int, pddl_max: int) -> None:
    from kitpipe.pddl import build_task, parse_pddl, render_pddl
    from kitpipe.pipeline.kitting_planner import plan_task
    from kitpipe.pipeline.solve import pddl_problem, solve_pddl
    from kitpipe.pipeline.up_engines import validate_steps

    print("\n## Where the time goes (s; planner: median of repeats)\n")
    print(
        "| kits | steps | workstation+goal | UP problem | PDDL write | PDDL read | planner "
        "(problem) | planner (+ws) | ms/kit | UP validation | pipeline run |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for n in sizes:
        clock = time.perf_counter()
        ws, goal = _order(n)
        t_ws, clock = _lap(clock)
        task = build_task(ws, goal, variant="classical")
        t_task, clock = _lap(clock)
        write_cell = read_cell = "-"
        if n <= pddl_max:
            domain, problem_text = render_pddl(task)
            t_write, clock = _lap(clock)
            parse_pddl(domain, problem_text)
            t_read, clock = _lap(clock)
            write_cell, read_cell = f"{t_write:.2f}", f"{t_read:.2f}"
        plain, hinted, steps = [], [], ()
        for _ in range(repeats):
            out, planned, _ = plan_task(task, validate=False)  # from the problem alone
            plain.append(planned)
            steps = out.steps
            out2, planned2, _ = plan_task(task, workstation=ws, goal=goal, validate=False)
            hinted.append(planned2)
            if out.status.value != "solved" or out2.status.value != "solved":
                print(f"{n} kits: {out.status.value} {out.message}", file=sys.stderr)
        valid_cell = "-"
        if n <= validate_max:
            clock = time.perf_counter()
            valid, reason = validate_steps(task.problem, steps)
            t_valid, clock = _lap(clock)
            valid_cell = f"{t_valid:.1f}" if valid else f"invalid: {reason}"
        run_cell = "-"
        if n <= min(e2e_max, pddl_max):
            pddl = pddl_problem(domain, problem_text, name=f"large-{n}", size=n)
            clock = time.perf_counter()
            result = solve_pddl(pddl, planner="kitting", timeout_s=600)
            t_run, clock = _lap(clock)
            run_cell = f"{t_run:.1f}" if result.valid else result.status.value
        p_plain, p_hint = _median(plain), _median(hinted)
        print(
            f"| {n} | {len(steps)} | {t_ws:.2f} | {t_task:.2f} | {write_cell} | {read_cell} "
            f"| {p_plain:.3f} | {p_hint:.3f} | {1000 * p_plain / n:.2f} | {valid_cell} "
            f"| {run_cell} |",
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
    parser.add_argument("--e2e-max", type=int, default=100, help="largest pipeline run (kits)")
    parser.add_argument("--pddl-max", type=int, default=100, help="largest PDDL write/read")
    parser.add_argument("--validate-max", type=int, default=1000, help="largest UP validation")
    args = parser.parse_args(argv)
    from unified_planning.shortcuts import get_environment

    get_environment().credits_stream = None
    if args.kits:
        planners = [p for p in args.planners.split(",") if p]
        lengths(_ints(args.kits), planners, args.repeats, args.timeout, args.opt_max)
    if args.scale:
        scale(_ints(args.scale), args.repeats, args.e2e_max, args.validate_max, args.pddl_max)
    return 0


if __name__ == "__main__":
    sys.exit(main())
