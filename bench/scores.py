"""Score breakdown of generated programs: the interpreter's motion before and after optimising.

For each example workstation and order, one plan (``--planner``, default ``kitting``) is
interpreted twice on the in-memory state, and both programs are evaluated with the default
scoring:

* ``as planned``: the part picks in the plan's order, the kit tray at the work table's origin,
  5 cm clearance and 1 cm intermediate point tolerance (the interpreter's first settings);
* ``optimised``: the default ``MotionSettings`` (shortest order of the part picks, the kit tray
  where the table is nearest its parts, 2 cm clearance, 5 mm intermediate point tolerance).

Printed per case: score, distance factor D = 2J/(L·F), time factor T = (2J/Q)/(H·F), robot
distance L, execution time H, goal object distance J, objects located, errors, useless
commands.

    python bench/scores.py
    python bench/scores.py --json
    python bench/scores.py --examples /tmp/before/examples   # another layout of the examples
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

#: (example, order): one kit of every design of every example, every design of three_designs
#: at once (as many kits as its supplies allow: two of each), and 100 kits on large
CASES = (
    ("a2b1c1", {"kit_design_a2b1c1": 1}),
    ("three_designs", {"kit_design_a2b1": 1}),
    ("three_designs", {"kit_design_peg2gear2": 1}),
    ("three_designs", {"kit_design_a1peg1gear1": 1}),
    (
        "three_designs",
        {"kit_design_a2b1": 2, "kit_design_peg2gear2": 2, "kit_design_a1peg1gear1": 2},
    ),
    ("large", {"kit_design_a2b1c1": 1}),
    ("large", {"kit_design_a2b1c1": 100}),
)


def settings_pair() -> dict[str, Any]:
    from kitpipe.interpreter import MotionSettings

    return {
        "as planned": MotionSettings(
            clearance_m=0.05,
            intermediate_point_tolerance_m=0.01,
            order_picks=False,
            kit_tray_near_parts=False,
        ),
        "optimised": MotionSettings(),
    }


def score_case(
    example: str, order: dict[str, int], planner: str, examples: Path | None = None
) -> dict[str, Any]:
    """Both programs of one plan, evaluated; the example read from ``examples`` if given."""
    from kitpipe.examples import example_path
    from kitpipe.interpreter import MemoryStore, interpret
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.solve import (
        check_planner,
        kitting_problem_for,
        ontology_plan,
        solve_pddl,
    )
    from kitpipe.viewer.evaluate import evaluate

    ws = load_workstation(examples / example / "init.owl" if examples else example_path(example))
    goal = order_goal(ws, order)
    spec = check_planner(planner)
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    if not result.status.has_plan:
        return {"example": example, "order": order, "status": result.describe()}
    steps = list(ontology_plan(problem.task, result))
    out: dict[str, Any] = {"example": example, "order": order, "plan_steps": len(steps)}
    for label, settings in settings_pair().items():
        program = interpret(steps, MemoryStore(ws), workstation=ws, goal=goal, settings=settings)
        data = evaluate(program, ws, goal.state).to_json()
        out[label] = {
            "score": data["score"],
            "distance_factor": data["factors"]["distance"],
            "time_factor": data["factors"]["time"],
            "robot_distance_m": data["total_robot_distance_m"],
            "execution_time_s": data["total_execution_time_s"],
            "goal_object_distance_m": data["goal_object_distance_m"],
            "objects_located_correctly": data["objects_located_correctly"],
            "total_errors": data["total_errors"],
            "useless_commands": data["useless_commands"],
        }
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--planner", default="kitting")
    parser.add_argument("--json", action="store_true")
    parser.add_argument(
        "--examples",
        type=Path,
        help="read the example workstations from DIR/<example>/init.owl (e.g. an earlier "
        "commit's examples/, from `git archive`), not the installed ones",
    )
    parser.add_argument(
        "--case",
        action="append",
        type=int,
        help="only case N of CASES (0-based, repeatable)",
    )
    args = parser.parse_args(argv)
    chosen = [CASES[i] for i in args.case] if args.case else list(CASES)
    results = [score_case(example, order, args.planner, args.examples) for example, order in chosen]
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
        return 0
    print(
        "| example, order | program | score | D | T | L (m) | H (s) | J (m) | located "
        "| errors | useless |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for r in results:
        case = f"{r['example']}, " + ", ".join(f"{k}={v}" for k, v in r["order"].items())
        if "status" in r:
            print(f"| {case} | {r['status']} | | | | | | | | | |")
            continue
        for label in ("as planned", "optimised"):
            m = r[label]
            print(
                f"| {case} | {label} | {m['score']:.2f} | {m['distance_factor']:.4f} | "
                f"{m['time_factor']:.4f} | {m['robot_distance_m']:.3f} | "
                f"{m['execution_time_s']:.2f} | {m['goal_object_distance_m']:.4f} | "
                f"{m['objects_located_correctly']} | {m['total_errors']} | "
                f"{m['useless_commands']} |"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
