"""Planners on kitting problems of 1 to 50 kits of 4 parts: status, solve time, plan length.

The workstation is generated (``kitpipe.examples.generate``, the ``large`` layout: design
a2b1c1 of four parts, parts trays and boxes of empty kit trays in rows) with supplies for the
largest order: the robot holds the tray gripper, the part gripper is in its
holder of the changing station beside an empty one.
Each order of N kits is one problem on that same workstation; every planner gets the PDDL
variant it takes (ENHSP the numeric one, the others the classical one). By default every
available planner made for kitting problems runs (kitpipe compare's own default: kitpipe's
``kitting`` planner among them, the assembly sequencers left out).

The report and its plots are written by ``kitpipe compare`` itself (run as a command), into
``--out``, with a scatter plot of Fast Downward against the kitting planner when both run;
this script prints the figures: per planner, the largest order solved within the limit and
the solve time (median over ``--repeats``), plan length and CRCL score (the plan interpreted
and evaluated with the default scoring) at each size.

    python bench/planners.py                                  # 1 2 5 10 20 50 kits, 60 s, 2 jobs
    python bench/planners.py --kits 1,2,5 --timeout 10 --planners fast-downward,lpg
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DESIGN = "kit_design_a2b1c1"


def build_workstation_file(kits: int, path: Path) -> None:
    """Write the generated workstation with supplies for ``kits`` kits."""
    from kitpipe.examples.generate import build_workstation, large_spec
    from kitpipe.ontology import write_workstation

    write_workstation(build_workstation(large_spec(kits)), path)


def default_planners() -> list[str]:
    """What kitpipe compare runs on kitting problems by default (no assembly sequencer)."""
    from kitpipe.pipeline.compare.jobs import default_planners

    return [s.name for s in default_planners("kitting")]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kits", default="1,2,5,10,20,50", help="order sizes (kits)")
    parser.add_argument("--planners", help="comma-separated (default: every available one)")
    parser.add_argument("--timeout", type=float, default=60.0, help="limit per run (s)")
    parser.add_argument("--memory", type=int, default=4096, help="memory per run (MB)")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each pair")
    parser.add_argument("--out", default="docs/benchmarks/planners", help="output directory")
    parser.add_argument(
        "--scatter",
        default="fast-downward,kitting",
        help="the two planners of the scatter plot, when both run ('' for none)",
    )
    args = parser.parse_args(argv)

    kits = [int(k) for k in args.kits.split(",")]
    planners = args.planners.split(",") if args.planners else default_planners()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    workstation = Path(tempfile.mkdtemp(prefix="kitpipe-bench-")) / f"ws-{max(kits)}-kits.owl"
    build_workstation_file(max(kits), workstation)

    command = [
        sys.executable, "-m", "kitpipe.cli", "compare", str(workstation),
        "--order", f"{DESIGN}=1", "--scale", ",".join(map(str, kits)),
        "--planner", ",".join(planners),
        "--timeout", str(args.timeout), "--memory", str(args.memory),
        "--jobs", str(args.jobs), "--repeats", str(args.repeats), "--out", str(out),
    ]  # fmt: skip
    scatter = [p for p in args.scatter.split(",") if p]
    if len(scatter) == 2 and all(p in planners for p in scatter):
        command += ["--scatter", ",".join(scatter)]
    print("$", " ".join(command), flush=True)
    print(f"load average at the start: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    start = time.monotonic()
    done = subprocess.run(command, check=False)
    if done.returncode != 0:
        return done.returncode
    print(f"wall time of the comparison: {time.monotonic() - start:.0f} s")
    report(out / "compare.csv", kits)
    return 0


def report(csv_path: Path, kits: list[int]) -> None:
    """Per planner: the largest order it solved, and time / length / score at each size."""
    from kitpipe.pipeline.compare.report import parse_csv, summarise

    rows = parse_csv(csv_path.read_text(encoding="utf-8"))
    cells = summarise(rows)
    planners = list(dict.fromkeys(r.planner for r in rows))
    names = {r.size: r.problem for r in rows}
    scores: dict[tuple[str, str], list[float]] = {}
    for r in rows:
        if r.score is not None:
            scores.setdefault((r.problem, r.planner), []).append(r.score)
    for planner in planners:
        parts = []
        largest = 0
        for k in kits:
            cell = cells.get((names.get(k, ""), planner))
            if cell is None:
                continue
            if cell.time_s is not None:
                largest = max(largest, k)
                text = f"{k}: {cell.time_s:.2f} s / {cell.length:g}"
                got = scores.get((names[k], planner))
                text += f" / score {statistics.median(got):.2f}" if got else " / no score"
                parts.append(text)
            else:
                parts.append(f"{k}: {cell.status}")
        print(f"{planner:<18} largest solved {largest:>3} kits | " + "; ".join(parts))
    print(f"load average at the end: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")


if __name__ == "__main__":
    sys.exit(main())
