"""NIST's test methods 2 (a new kit variety) and 3 (several varieties in one order): how many
generated workstations kitpipe builds, and how its programs score.

For each base workstation and seed, the generator (``kitpipe.examples.varieties``) makes a
workstation and an order, on the base as it is for even seeds and on the base turned by test
method 1 (``vary_workstation``, the same seed) for odd ones: method 2 for 1 to 5 kits of the
new design (``1 + seed % 5``), method 3 without an order for seeds 0 and 1 modulo 4 and with
the base's own order for the others. Each then gets a plan from the ``kitting`` planner, a
program from the interpreter (in-memory pose store) and an evaluation in the documented mode.
A trial is *solved* when every goal object is where the goal wants it and the program has no
error; *refused* when the generator refused the workstation (UsageError, with the reason).

Printed per method and workstation: seeds, solved, refused, failed, the score's minimum and
median, and the median time of one trial (generation, goal, plan, interpretation, evaluation).

    python bench/varieties.py                    # 200 seeds of a2b1c1 and three_designs
    python bench/varieties.py --seeds 20 --families --json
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


def bases(with_families: bool) -> dict[str, tuple[Callable[[], Any], dict[str, int]]]:
    from kitpipe.examples import example_path
    from kitpipe.ontology import load_workstation

    out: dict[str, tuple[Callable[[], Any], dict[str, int]]] = {
        "a2b1c1": (lambda: load_workstation(example_path("a2b1c1")), {"kit_design_a2b1c1": 1}),
        "three_designs": (
            lambda: load_workstation(example_path("three_designs")),
            {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1},
        ),
    }
    if with_families:
        from tests.workstations import FAMILIES

        out.update({n: f for n, f in FAMILIES.items() if n != "three_designs"})
    return out


def trial(ws: Any, order: dict[str, int], method: int, seed: int) -> tuple[str, float, str]:
    """(outcome, score, reason) of one trial."""
    from kitpipe.crcl import parse_text_crcl, render_text_crcl
    from kitpipe.errors import UsageError
    from kitpipe.examples.varieties import new_variety, several_varieties
    from kitpipe.examples.vary import Variation, vary_workstation
    from kitpipe.interpreter import MemoryStore, interpret_plan
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.solve import (
        check_planner,
        kitting_problem_for,
        ontology_plan,
        solve_pddl,
    )
    from kitpipe.viewer.evaluate import evaluate

    if seed % 2:
        ws = vary_workstation(ws, Variation(seed=seed)).workstation
    try:
        if method == 2:
            variety = new_variety(ws, seed, kits=1 + seed % 5)
            made, wanted = variety.workstation, {variety.design: variety.kits}
        else:
            made, wanted = several_varieties(ws, seed, order=order if seed % 4 >= 2 else None)
    except UsageError as exc:
        return "refused", 0.0, str(exc)
    goal = order_goal(made, wanted)
    spec = check_planner("kitting")
    problem = kitting_problem_for(spec, made, goal)
    result = solve_pddl(problem.pddl, planner=spec.name, timeout_s=120)
    if not result.status.has_plan:
        return "failed", 0.0, result.describe()
    steps = list(ontology_plan(problem.task, result))
    try:
        program = interpret_plan(steps, MemoryStore(made), workstation=made, goal=goal).program
    except Exception as exc:  # (an interpretation error is a failed trial, reported)
        return "failed", 0.0, f"{type(exc).__name__}: {exc}"
    text = render_text_crcl(program)
    evaluation = evaluate(parse_text_crcl(text).commands, made, goal.state)
    placed = all(c.located for c in evaluation.checks)
    if evaluation.goal_met and placed and evaluation.metrics.total_errors == 0:
        return "solved", evaluation.score, ""
    return "failed", evaluation.score, "goal not met"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=200, help="seeds per method and workstation")
    parser.add_argument("--families", action="store_true", help="the test families too")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    rows = []
    for name, (make, order) in bases(args.families).items():
        ws = make()
        for method in (2, 3):
            outcomes: dict[str, int] = {"solved": 0, "refused": 0, "failed": 0}
            scores, times, reasons = [], [], []
            for seed in range(args.seeds):
                started = time.perf_counter()
                outcome, score, reason = trial(ws, order, method, seed)
                times.append(time.perf_counter() - started)
                outcomes[outcome] += 1
                if outcome == "solved":
                    scores.append(score)
                elif reason:
                    reasons.append(f"seed {seed}: {reason}")
            rows.append(
                {
                    "method": method,
                    "workstation": name,
                    "seeds": args.seeds,
                    **outcomes,
                    "score_min": round(min(scores), 2) if scores else None,
                    "score_median": round(statistics.median(scores), 2) if scores else None,
                    "median_time_s": round(statistics.median(times), 3),
                    "reasons": reasons[:5],
                }
            )
    if args.json:
        print(json.dumps(rows, indent=2))
        return 0
    print("method  workstation       seeds  solved  refused  failed  score min/median  time (s)")
    for r in rows:
        score = f"{r['score_min']}/{r['score_median']}" if r["score_min"] is not None else "-"
        print(
            f"{r['method']:<7} {r['workstation']:<17} {r['seeds']:>5}  {r['solved']:>6}  "
            f"{r['refused']:>7}  {r['failed']:>6}  {score:>16}  {r['median_time_s']:>8}"
        )
        for reason in r["reasons"]:
            print(f"        {reason}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
