"""Several robots end to end: the makespan the evaluator measures, two robots against one.

For each workstation and order: the plan of the ``kitting`` planner, then

- **one robot** (``first_robots(ws, 1)``, as ``kitpipe run WS`` does): its program interpreted
  and evaluated; its execution time;
- **two robots** (as ``kitpipe run WS --robots 2`` does): one program per robot, synchronised
  with waits (``kitpipe.viewer.timeline.synchronise``) and evaluated together; their makespan,
  the collisions with the workstation and between the robots, and whether the goal is met.

The ratio is the two robots' makespan over the one robot's execution time (the issue's aim:
at most 0.55 on a 10-kit order). The times of interpreting, synchronising and evaluating the
two robots' programs are medians of ``--repeats``.

    python bench/robots.py
    python bench/robots.py --kits 1,10,100 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask
    from kitpipe.planners.results import PlanResult
    from kitpipe.viewer.timeline import JointEvaluation

DESIGN = "kit_design_a2b1c1"


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def main() -> None:
    from kitpipe.examples import resolve_workstation
    from kitpipe.examples.generate import build_workstation, two_robots_spec
    from kitpipe.interpreter import MemoryStore
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.edit import first_robots
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pddl import build_task
    from kitpipe.pipeline import chain
    from kitpipe.pipeline.solve import plan_task
    from kitpipe.planners.results import PlanResult

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kits", default="1,2,10,100", help="order sizes (comma list)")
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    kits_list = _ints(args.kits)
    stations = [("two_robots", load_workstation(resolve_workstation("two_robots")))]
    if max(kits_list) > 10:
        stations.append(
            (
                f"two_robots_spec(kits={max(kits_list)})",
                build_workstation(two_robots_spec(kits=max(kits_list))),
            )
        )
    print(
        "| workstation | kits | 1 robot (s) | 2 robots (s) | ratio | collisions "
        "| robot-robot | goal met | interpret and synchronise (s) | evaluate (s) |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---|---:|---:|")
    for label, ws in stations:
        for kits in kits_list:
            if kits > 10 and label == "two_robots":
                continue
            alone = first_robots(ws, 1)
            goal1 = order_goal(alone, {DESIGN: kits})
            task1 = build_task(alone, goal1)
            out1, _, _ = plan_task(task1, workstation=alone, goal=goal1)
            result1 = PlanResult(out1.status, "kitting", out1.steps, valid=True)
            program = chain.interpret(
                task1, result1, MemoryStore(alone), workstation=alone, goal=goal1
            ).program
            one = chain.score_program(program.commands, alone, goal1)
            assert one.goal_met, one.not_located
            one_s = one.metrics.total_execution_time_s

            goal2 = order_goal(ws, {DESIGN: kits})
            task2 = build_task(ws, goal2)
            out2, _, _ = plan_task(task2, workstation=ws, goal=goal2)
            result2 = PlanResult(out2.status, "kitting", out2.steps, valid=True)
            times: dict[str, list[float]] = {"sync": [], "evaluate": []}
            for _ in range(args.repeats):
                warnings, joint = _robots_run(task2, result2, ws, goal2, times)
            two_s = joint.makespan_s
            print(
                f"| {label} | {kits} | {one_s:.1f} | {two_s:.1f} | {two_s / one_s:.3f} "
                f"| {joint.evaluation.metrics.collisions} | {len(joint.robot_collisions)} "
                f"| {'yes' if joint.goal_met else 'no'} "
                f"| {statistics.median(times['sync']):.3f} "
                f"| {statistics.median(times['evaluate']):.3f} |"
            )
            if warnings:
                print(f"  warnings: {'; '.join(warnings[:3])}")


def _robots_run(
    task: PlanningTask,
    result: PlanResult,
    ws: Workstation,
    goal: Goal,
    times: dict[str, list[float]],
) -> tuple[list[str], JointEvaluation]:
    """Interpret and synchronise the two robots' programs, then evaluate them, timing both."""
    from kitpipe.interpreter import MemoryStore
    from kitpipe.pipeline.solve import ontology_plan
    from kitpipe.viewer.timeline import evaluate_together, synchronise

    start = time.perf_counter()
    programs, warnings = synchronise(ontology_plan(task, result), MemoryStore(ws), ws, goal)
    times["sync"].append(time.perf_counter() - start)
    start = time.perf_counter()
    joint = evaluate_together(list(programs.items()), ws, goal.state)
    times["evaluate"].append(time.perf_counter() - start)
    return warnings, joint


if __name__ == "__main__":
    main()
