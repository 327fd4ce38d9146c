"""The temporal engines on the temporal variant, and FMAP on the multi-agent problem.

For the two_robots example and its one-robot version (``first_robots(ws, 1)``) and orders of
N kits of kit_design_a2b1c1, each engine's status, wall time (the planner's child process, as
``kitpipe plan`` runs it, with its time limit enforced) and the plan's makespan (the temporal
variant's, in seconds); medians over the repeats. Tamer, Aries, LPG and Kairos (anytime: it
uses its whole time limit) get the temporal variant through ``solve_pddl``, their plans
validated by unified-planning's time-triggered validator (a refused plan is ``invalid_plan``,
its makespan still shown); FMAP gets the multi-agent problem (one agent per robot) in a child
process, its plan mapped back to the classical actions and validated against the classical
problem (no durations: no makespan).

    python bench/temporal.py [--kits 1 2 4] [--repeats 3] [--timeout 60]
                             [--engines tamer aries lpg kairos fmap]
"""

from __future__ import annotations

import argparse
import multiprocessing
import statistics
import time
from typing import Any

from kitpipe.examples import example_path
from kitpipe.ontology import load_workstation
from kitpipe.ontology.edit import first_robots
from kitpipe.ontology.goal import order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline import registry
from kitpipe.pipeline.solve import kitting_problem_for, solve_pddl

DESIGN = "kit_design_a2b1c1"


def run_temporal(engine: str, ws: Workstation, kits: int, timeout_s: float) -> dict[str, Any]:
    spec = registry.get_planner(engine)
    kitting = kitting_problem_for(spec, ws, order_goal(ws, {DESIGN: kits}), variant="temporal")
    result = solve_pddl(kitting.pddl, planner=engine, timeout_s=timeout_s)
    return {
        "status": result.status.value,
        "time_s": result.time_s,
        "makespan_s": result.makespan_s,
        "length": result.length,
    }


def _fmap_child(ws_robots: int, kits: int, queue: Any) -> None:
    from unified_planning.shortcuts import OneshotPlanner

    from kitpipe.pddl import build_task
    from kitpipe.pddl.up_adapter import agent_plan_steps, multi_agent_problem
    from kitpipe.pipeline.up_engines import _environment, validate_steps

    _environment()
    ws = _workstation(ws_robots)
    task = build_task(ws, order_goal(ws, {DESIGN: kits}), variant="classical")
    assert task.domain is not None and task.facts is not None
    problem = multi_agent_problem(task.domain, task.facts, task.names)
    start = time.perf_counter()
    with OneshotPlanner(name="fmap") as planner:
        result = planner.solve(problem)
    elapsed = time.perf_counter() - start
    status = result.status.name.lower()
    length = 0
    if result.plan is not None:
        steps = agent_plan_steps(task.domain, result.plan, task.names)
        valid, _ = validate_steps(task.problem, tuple((a, *args) for a, args in steps))
        status = "solved" if valid else "invalid_plan"
        length = len(steps)
    queue.put({"status": status, "time_s": elapsed, "makespan_s": None, "length": length})


def run_fmap(robots: int, kits: int, timeout_s: float) -> dict[str, Any]:
    queue: Any = multiprocessing.Queue()
    start = time.perf_counter()
    child = multiprocessing.Process(target=_fmap_child, args=(robots, kits, queue))
    child.start()
    child.join(timeout_s)
    if child.is_alive():
        child.kill()  # and FMAP's java, its child, ends with its pipe
        child.join()
        return {"status": "timeout", "time_s": time.perf_counter() - start, "makespan_s": None}
    if queue.empty():
        return {"status": "planner_error", "time_s": time.perf_counter() - start}
    out: dict[str, Any] = queue.get()
    return out


def _workstation(robots: int) -> Workstation:
    ws = load_workstation(example_path("two_robots"))
    return first_robots(ws, robots)


def _median(values: list[float | None]) -> str:
    known = [v for v in values if v is not None]
    return f"{statistics.median(known):.2f}" if known else "—"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kits", type=int, nargs="+", default=[1, 2, 4])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=60.0)
    parser.add_argument("--engines", nargs="+", default=["tamer", "aries", "lpg", "kairos", "fmap"])
    args = parser.parse_args()
    print("| robots | kits | engine | status | time s | makespan s | steps |")
    print("|---|---|---|---|---|---|---|")
    for robots in (2, 1):
        ws = _workstation(robots)
        for kits in args.kits:
            for engine in args.engines:
                runs = []
                for _ in range(args.repeats):
                    if engine == "fmap":
                        runs.append(run_fmap(robots, kits, args.timeout))
                    else:
                        runs.append(run_temporal(engine, ws, kits, args.timeout))
                statuses = sorted({r["status"] for r in runs})
                times = [r.get("time_s") for r in runs]
                spans = [r.get("makespan_s") for r in runs]
                lengths = [float(r["length"]) for r in runs if r.get("length")]
                steps = f"{statistics.median(lengths):.0f}" if lengths else "—"
                print(
                    f"| {robots} | {kits} | {engine} | {', '.join(statuses)} | "
                    f"{_median(times)} | {_median(spans)} | {steps} |",
                    flush=True,
                )


if __name__ == "__main__":
    main()
