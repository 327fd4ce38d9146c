"""NIST's test method 1 (varied poses): how many varied workstations kitpipe solves, and how
its programs score.

For each workstation, ``--seeds`` varied copies (``kitpipe vary``: every station turned by any
angle, or by quarter turns for one seed in five, and moved by up to 0.3 m; parts turned in
their trays for every other seed) each get the order, a plan from the ``kitting`` planner, a
program from the interpreter (in-memory pose store) and an evaluation of the program as
written, in the documented mode and with ``--compat kittingviewer-2013``. A workstation is
*solved* when the evaluation finds every goal object where the goal wants it and no error.

Printed per workstation: seeds, solved (documented), solved (compat), the score's minimum,
median and maximum over the seeds, the score of the workstation as it is (the baseline, in
the same run), the median ratio of a varied copy's score to it, and the median time of one
trial (goal, plan, interpretation, both evaluations).

    python bench/method1.py                     # 200 seeds of a2b1c1, 50 of each other
    python bench/method1.py --seeds 20 --json
    python bench/method1.py --only nist2 --seeds 100
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests.workstations


def families() -> dict[str, tuple[Callable[[], Any], dict[str, int]]]:
    """NIST's a2b1c1 example, one kit, and the workstations the tests vary."""
    from kitpipe.examples import example_path
    from kitpipe.ontology import load_workstation
    from tests.workstations import FAMILIES

    a2b1c1 = (lambda: load_workstation(example_path("a2b1c1")), {"kit_design_a2b1c1": 1})
    return {"a2b1c1": a2b1c1, **FAMILIES}


def trial(ws: Any, order: dict[str, int]) -> dict[str, Any]:
    """One run: goal, plan, program, both evaluations."""
    from kitpipe.crcl import parse_text_crcl, render_text_crcl
    from kitpipe.interpreter import MemoryStore, interpret_plan
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.solve import (
        check_planner,
        kitting_problem_for,
        ontology_plan,
        solve_pddl,
    )
    from kitpipe.viewer.evaluate import evaluate

    started = time.perf_counter()
    goal = order_goal(ws, order)
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, ws, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    if not result.status.has_plan:
        return {"solved": False, "compat_solved": False, "score": 0.0, "time_s": 0.0}
    steps = list(ontology_plan(problem.task, result))
    text = render_text_crcl(
        interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal).program
    )
    documented = evaluate(parse_text_crcl(text).commands, ws, goal.state)
    compat = evaluate(parse_text_crcl(text, compat=True).commands, ws, goal.state, compat=True)
    return {
        "solved": documented.goal_met,
        "compat_solved": compat.goal_met,
        "score": documented.score,
        "compat_score": compat.score,
        "time_s": time.perf_counter() - started,
    }


def measure(name: str, seeds: int) -> dict[str, Any]:
    from kitpipe.errors import KitpipeError
    from kitpipe.examples.vary import Variation, vary_workstation

    build, order = families()[name]
    ws = build()
    baseline = trial(ws, order)["score"]
    rows = []
    for seed in range(seeds):
        turn = "quarter" if seed % 5 == 4 else "any"
        parts = "any" if seed % 2 else "none"
        varied = vary_workstation(ws, Variation(seed=seed, turn=turn, turn_parts=parts))
        try:
            rows.append(trial(varied.workstation, order))
        except KitpipeError as exc:  # a refusal counts as not solved
            print(f"  {name} seed {seed}: {exc}", file=sys.stderr)
            rows.append({"solved": False, "compat_solved": False, "score": 0.0, "time_s": 0.0})
    scores = [r["score"] for r in rows]
    return {
        "workstation": name,
        "order": order,
        "seeds": seeds,
        "solved": sum(r["solved"] for r in rows),
        "compat_solved": sum(r["compat_solved"] for r in rows),
        "score_min": min(scores),
        "score_median": statistics.median(scores),
        "score_max": max(scores),
        "unvaried_score": baseline,
        "score_ratio_median": statistics.median(s / baseline for s in scores) if baseline else 0,
        "trial_s_median": statistics.median(r["time_s"] for r in rows),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seeds", type=int, help="seeds per workstation (200 / 50)")
    parser.add_argument("--only", action="append", help="only this workstation (repeatable)")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    names = args.only or list(families())
    out = []
    for name in names:
        seeds = args.seeds or (200 if name == "a2b1c1" else 50)
        out.append(measure(name, seeds))
        r = out[-1]
        if not args.json:
            print(
                f"{r['workstation']:<18} seeds {r['seeds']:>3}  solved {r['solved']:>3}  "
                f"compat {r['compat_solved']:>3}  score {r['score_min']:.2f} / "
                f"{r['score_median']:.2f} / {r['score_max']:.2f}  unvaried "
                f"{r['unvaried_score']:.2f}  ratio {r['score_ratio_median']:.3f}  "
                f"trial {r['trial_s_median']:.3f} s",
                flush=True,
            )
    if args.json:
        json.dump(out, sys.stdout, indent=2)
        print()


if __name__ == "__main__":
    main()
