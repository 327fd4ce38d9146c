"""The collision check's cost: ``evaluate`` with and without it, on kitpipe's own programs.

For each workstation the order is planned by the ``kitting`` planner and interpreted once
(in-memory pose store); the program's text is read from a file each run, as ``kitpipe
evaluate`` reads it. Three timings, medians over ``--repeat`` runs in one process (wall and
CPU time of the process):

* compat: ``--compat kittingviewer-2013`` (no collision check; the compiled kernel simulates
  the usual lines);
* documented, unchecked: the documented mode with ``collisions=False`` (the kernel too);
* documented, Python: the same with the kernel switched off (every command simulated in
  Python, as the checked mode does);
* documented, checked: the documented mode as ``kitpipe evaluate`` runs it, every move swept
  (viewer/collisions.py; the moves go through Python, not the kernel).

Printed per workstation: commands, moves, collisions found, the four medians and the sweep's
own cost per move (checked minus Python).

    python bench/collisions.py                        # a2b1c1 (1 kit) and large (100 kits)
    python bench/collisions.py --repeat 3 --json
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

WORKSTATIONS = {"a2b1c1": {"kit_design_a2b1c1": 1}, "large": {"kit_design_a2b1c1": 100}}


def program(name: str, order: dict[str, int]) -> tuple[Any, Any, str]:
    """The workstation, the goal state and the interpreter's program (text) for the order."""
    from kitpipe.crcl import render_text_crcl
    from kitpipe.examples import example_path
    from kitpipe.interpreter import MemoryStore, interpret_plan
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.solve import (
        check_planner,
        kitting_problem_for,
        ontology_plan,
        solve_pddl,
    )

    ws = load_workstation(example_path(name))
    goal = order_goal(ws, order)
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=300)
    if not result.status.has_plan:
        raise SystemExit(f"{name}: no plan ({result.describe()})")
    steps = list(ontology_plan(problem.task, result))
    text = render_text_crcl(
        interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal).program
    )
    return ws, goal.state, text


def timed(path: Path, ws: Any, goal: Any, mode: str) -> tuple[float, float, Any]:
    """One evaluation of the program file in ``mode``: wall and CPU seconds, the evaluation."""
    from kitpipe.crcl import iter_program
    from kitpipe.viewer import simulation
    from kitpipe.viewer.evaluate import evaluate

    compat = mode == "compat"
    built = simulation.KERNEL
    if mode == "python":
        simulation.KERNEL = None
    try:
        wall, cpu = time.perf_counter(), time.process_time()
        result = evaluate(
            iter_program(path, compat=compat),
            ws,
            goal,
            compat=compat,
            collisions=mode == "checked",
        )
        return time.perf_counter() - wall, time.process_time() - cpu, result
    finally:
        simulation.KERNEL = built


def measure(name: str, order: dict[str, int], repeat: int) -> dict[str, Any]:
    from kitpipe.crcl import MoveStraightTo, MoveThroughTo, MoveTo, iter_program

    ws, goal, text = program(name, order)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "program.crcl"
        path.write_text(text, encoding="utf-8")
        commands = list(iter_program(path))
        moves = sum(isinstance(c, MoveTo | MoveStraightTo | MoveThroughTo) for c in commands)
        row: dict[str, Any] = {
            "workstation": name,
            "order": order,
            "commands": len(commands),
            "moves": moves,
        }
        for mode in ("compat", "unchecked", "python", "checked"):
            runs = [timed(path, ws, goal, mode) for _ in range(repeat)]
            row[f"{mode}_wall_s"] = statistics.median(r[0] for r in runs)
            row[f"{mode}_cpu_s"] = statistics.median(r[1] for r in runs)
            if mode == "checked":
                row["collisions"] = runs[0][2].metrics.collisions
                row["score"] = runs[0][2].score
    cost = row["checked_cpu_s"] - row["python_cpu_s"]
    row["check_us_per_move"] = 1e6 * cost / moves if moves else 0.0
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=5, help="runs per figure (median)")
    parser.add_argument("--only", action="append", choices=sorted(WORKSTATIONS))
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    for name in args.only or list(WORKSTATIONS):
        row = measure(name, WORKSTATIONS[name], args.repeat)
        rows.append(row)
        if not args.json:
            print(
                f"{name:<8} {row['commands']:>6} commands {row['moves']:>5} moves  "
                f"collisions {row['collisions']}  compat {row['compat_cpu_s']:.3f} s  "
                f"documented {row['unchecked_cpu_s']:.3f} s  Python {row['python_cpu_s']:.3f} s  "
                f"checked {row['checked_cpu_s']:.3f} s  (sweep {row['check_us_per_move']:.0f} us "
                "per move, CPU medians)",
                flush=True,
            )
    if args.json:
        json.dump(rows, sys.stdout, indent=2)
        print()


if __name__ == "__main__":
    main()
