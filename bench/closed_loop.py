"""The closed loop and NIST's test methods (NISTIR 7942) as ``kitpipe trial`` runs them.

Figures, each from fresh trials (a fresh workstation made by the method from its seed, a full
closed-loop run with the ``kitting`` planner, the final goal check):

* methods 1 to 3 on NIST's a2b1c1 workstation (one kit; method 3 its own order), ``--trials``
  each: how many succeeded, the median score;
* method 4, one fault per trial, ``--trials`` per fault kind, on a2b1c1 (no spare part: a part
  found missing or dropped on the floor cannot be replaced) and on the three_designs example
  (a kit of each of its three designs, spare parts): per kind, how many trials succeeded, how
  many were unrecoverable (each with its reason), how many failed or could not be run (the
  aim: none), and the faults detected and recovered;
* replanning on a 10-kit order, ``--replan-trials`` per fault kind, one trial at a time (the
  times not shared with a parallel trial): on a workstation with supplies for 10 kits
  (``build_workstation(large_spec(kits=10))``) and on the ``large`` example (stock for 100
  kits, 3,643 objects). A replan's time runs from the departure sensed to the new plan ready to
  interpret: the sensed state written into the pose database and sensed again, the workstation
  read back from the database, the order's goal, the PDDL problem generated and solved, the
  interpreter set up at the robot's pose and tool. Printed: its median and maximum, and the
  ratio of the median to the median time of the first plan of the same trials (generated and
  solved from the workstation as loaded), the baseline in the same run;
* a 100-kit ``kitpipe run large --order kit_design_a2b1c1=100`` (open loop), ``--runs``
  times: the median of its interpretation stage and of its total.

    .venv/bin/python bench/closed_loop.py                  # everything (about 25 min, 2 jobs)
    .venv/bin/python bench/closed_loop.py --only replan,run
    .venv/bin/python bench/closed_loop.py --trials 20 --json
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("methods", "faults", "replan", "run")
METHODS = (1, 2, 3)
THREE = {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1, "kit_design_a1peg1gear1": 1}


def trials(
    workstation: str,
    order: dict[str, int],
    method: int,
    count: int,
    jobs: int,
    kinds: tuple[str, ...] = (),
) -> dict[str, Any]:
    from kitpipe.pipeline.trials import make_trials, run_trials, summary

    made = make_trials(workstation, order, method=method, trials=count, seed=0, kinds=kinds)
    started = time.perf_counter()
    rows = run_trials(made, jobs=jobs)
    data = summary(method, rows)
    data["wall_s"] = time.perf_counter() - started
    return data


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def methods(count: int, jobs: int, chosen: tuple[int, ...] = METHODS) -> list[dict[str, Any]]:
    from kitpipe.examples import example_path

    a2b1c1 = str(example_path("a2b1c1"))
    out = []
    for method in chosen:
        data = trials(a2b1c1, {"kit_design_a2b1c1": 1}, method, count, jobs)
        out.append({"workstation": "a2b1c1", **_counts(data)})
    return out


def _counts(data: dict[str, Any]) -> dict[str, Any]:
    reasons: dict[str, int] = {}
    for row in data["rows"]:
        if row["outcome"] != "ok":
            # the reason without its numbers: one line per cause
            cause = re.sub(r"\d+", "N", row["reason"])[:100]
            reasons[f"{row['outcome']}: {cause}"] = reasons.get(f"{row['outcome']}: {cause}", 0) + 1
    return {
        "method": data["method"],
        "trials": data["trials"],
        "succeeded": data["succeeded"],
        "unrecoverable": data["unrecoverable"],
        "goal_not_met": data["goal_not_met"],
        "no_plan": data["no_plan"],
        "error": data["error"],
        "unrecoverable_without_reason": sum(
            1 for r in data["rows"] if r["outcome"] == "unrecoverable" and not r["reason"]
        ),
        "faults_injected": data["faults_injected"],
        "faults_detected": data["faults_detected"],
        "faults_recovered": data["faults_recovered"],
        "median_score": data["median_score"],
        "reasons": reasons,
        "wall_s": round(data["wall_s"], 1),
    }


def faults(count: int, jobs: int) -> list[dict[str, Any]]:
    from kitpipe.examples import example_path
    from kitpipe.pipeline.faults import FAULT_KINDS

    out = []
    cases = (("a2b1c1", {"kit_design_a2b1c1": 1}), ("three_designs", THREE))
    for name, order in cases:
        for kind in FAULT_KINDS:
            data = trials(str(example_path(name)), order, 4, count, jobs, (kind,))
            out.append({"workstation": name, "kind": kind, **_counts(data)})
    return out


def replan(count: int) -> list[dict[str, Any]]:
    from kitpipe.examples import example_path
    from kitpipe.examples.generate import build_workstation, large_spec
    from kitpipe.ontology import write_workstation
    from kitpipe.pipeline.faults import FAULT_KINDS

    out = []
    with tempfile.TemporaryDirectory() as folder:
        ten = Path(folder) / "ten_kits.xml"
        write_workstation(build_workstation(large_spec(kits=10)), ten)
        for name, path in (("10-kit supplies", str(ten)), ("large", str(example_path("large")))):
            times: list[float] = []
            firsts: list[float] = []
            outcomes: dict[str, int] = {}
            for kind in FAULT_KINDS:
                data = trials(path, {"kit_design_a2b1c1": 10}, 4, count, 1, (kind,))
                for row in data["rows"]:
                    times += row["replan_times_s"]
                    if row["plan_time_s"] is not None:
                        firsts.append(row["plan_time_s"])
                    outcomes[row["outcome"]] = outcomes.get(row["outcome"], 0) + 1
            first = _median(firsts)
            median = _median(times)
            out.append(
                {
                    "workstation": name,
                    "replans": len(times),
                    "median_replan_s": median,
                    "max_replan_s": max(times) if times else None,
                    "replans_over_0.5_s": sum(1 for t in times if t > 0.5),
                    "median_first_plan_s": first,
                    "ratio_to_first_plan": median / first if median and first else None,
                    "outcomes": outcomes,
                }
            )
    return out


def run(runs: int) -> dict[str, Any]:
    kitpipe = str(Path(sys.executable).with_name("kitpipe"))
    interpret: list[float] = []
    total: list[float] = []
    with tempfile.TemporaryDirectory() as folder:
        for n in range(runs):
            argv = [kitpipe, "run", "large", "--order", "kit_design_a2b1c1=100"]
            argv += ["--out", f"{folder}/{n}", "--json"]
            done = subprocess.run(argv, capture_output=True, text=True, check=False)
            report = json.loads(done.stdout)
            if report["status"] != "ok":
                raise SystemExit(f"the 100-kit run is {report['status']}: {done.stderr}")
            interpret.append(report["stage_times_s"]["interpret"])
            total.append(report["total_time_s"])
    return {
        "runs": runs,
        "median_interpret_s": statistics.median(interpret),
        "median_total_s": statistics.median(total),
        "interpret_s": interpret,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=100, help="trials per method and kind")
    parser.add_argument("--replan-trials", type=int, default=10, help="per fault kind")
    parser.add_argument("--runs", type=int, default=3, help="100-kit runs")
    parser.add_argument("--jobs", type=int, default=2, help="trials in parallel")
    parser.add_argument("--only", default=",".join(PARTS), help=f"some of {','.join(PARTS)}")
    parser.add_argument("--methods", default="1,2,3", help="which of methods 1-3 to run")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args()
    parts = set(args.only.split(","))
    figures: dict[str, Any] = {"load_average": os.getloadavg()[0]}
    if "methods" in parts:
        chosen = tuple(int(m) for m in args.methods.split(","))
        figures["methods"] = methods(args.trials, args.jobs, chosen)
    if "faults" in parts:
        figures["faults"] = faults(args.trials, args.jobs)
    if "replan" in parts:
        figures["replan"] = replan(args.replan_trials)
    if "run" in parts:
        figures["run"] = run(args.runs)
    figures["load_average_after"] = os.getloadavg()[0]
    if args.json:
        print(json.dumps(figures, indent=1))
        return
    show(figures)


def show(figures: dict[str, Any]) -> None:
    print(f"load average {figures['load_average']:.2f} .. {figures['load_average_after']:.2f}")
    head = "trials succeeded unrecoverable goal_not_met no_plan error detected recovered score"
    for key in ("methods", "faults"):
        if key not in figures:
            continue
        print(f"\n{'workstation':<14} {'method/kind':<17} {head}")
        for f in figures[key]:
            what = f.get("kind") or f"method {f['method']}"
            score = f"{f['median_score']:.2f}" if f["median_score"] is not None else "-"
            print(
                f"{f['workstation']:<14} {what:<17} {f['trials']:>6} {f['succeeded']:>9} "
                f"{f['unrecoverable']:>13} {f['goal_not_met']:>12} {f['no_plan']:>7} "
                f"{f['error']:>5} {f['faults_detected']:>8} {f['faults_recovered']:>9} {score:>5}"
            )
            for reason, n in f["reasons"].items():
                print(f"{'':<32} {n:>4} x {reason}")
    if "replan" in figures:
        print("\nreplanning, 10-kit order (kitting planner, one trial at a time)")
        for f in figures["replan"]:
            print(
                f"{f['workstation']:<16} {f['replans']:>4} replans: median "
                f"{f['median_replan_s']:.3f} s, max {f['max_replan_s']:.3f} s, "
                f"{f['replans_over_0.5_s']} over 0.5 s; first plan median "
                f"{f['median_first_plan_s']:.3f} s (ratio {f['ratio_to_first_plan']:.2f}); "
                f"outcomes {f['outcomes']}"
            )
    if "run" in figures:
        r = figures["run"]
        print(
            f"\nkitpipe run large --order kit_design_a2b1c1=100: interpretation median "
            f"{r['median_interpret_s']:.2f} s, total {r['median_total_s']:.2f} s "
            f"({r['runs']} runs: {', '.join(f'{t:.2f}' for t in r['interpret_s'])})"
        )


if __name__ == "__main__":
    main()
