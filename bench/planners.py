"""Planners on kitting problems of 1 to 50 kits of 4 parts: status, solve time, plan length.

The workstation is generated (``kitpipe.examples.generate``, the ``large`` layout: design
a2b1c1 of four parts, parts trays of 20 parts, a box of 10 empty kit trays per 10 kits) with
supplies for the largest order, and every end effector in a holder of the changing station.
Each order of N kits is one problem on that same workstation; every planner gets the PDDL
variant it takes (ENHSP the numeric one, the others the classical one).

The table and plot are written by ``kitpipe compare`` itself (run as a command), into
``--out``; this script prints the figures: per planner, the largest order solved within the
limit and the solve time (median over ``--repeats``) and plan length at each size.

    python bench/planners.py                                  # 1 2 5 10 20 50 kits, 60 s, 2 jobs
    python bench/planners.py --kits 1,2,5 --timeout 10 --planners fast-downward,lpg
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import subprocess
import sys
import tempfile
import time
from pathlib import Path

DESIGN = "kit_design_a2b1c1"
# Planners that sequence assemblies, not kitting problems: they refuse these problems.
NOT_FOR_KITTING_PREFIX = "assembly-"


def build_workstation_file(kits: int, path: Path) -> None:
    """Write the generated workstation with supplies for ``kits`` kits."""
    from kitpipe.examples.generate import build_workstation, large_spec
    from kitpipe.ontology import write_workstation

    spec = large_spec(kits)
    # The robot starts without an end effector, so that each one has its holder to go back to.
    effectors = tuple(dataclasses.replace(e, on_robot=False) for e in spec.effectors)
    write_workstation(build_workstation(dataclasses.replace(spec, effectors=effectors)), path)


def default_planners() -> list[str]:
    from kitpipe.pipeline.registry import available_planners

    return [s.name for s in available_planners() if not s.name.startswith(NOT_FOR_KITTING_PREFIX)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--kits", default="1,2,5,10,20,50", help="order sizes (kits)")
    parser.add_argument("--planners", help="comma-separated (default: every available one)")
    parser.add_argument("--timeout", type=float, default=60.0, help="limit per run (s)")
    parser.add_argument("--memory", type=int, default=4096, help="memory per run (MB)")
    parser.add_argument("--jobs", type=int, default=2, help="runs in parallel")
    parser.add_argument("--repeats", type=int, default=1, help="runs of each pair")
    parser.add_argument("--out", default="docs/benchmarks/planners", help="output directory")
    args = parser.parse_args(argv)

    kits = [int(k) for k in args.kits.split(",")]
    planners = args.planners.split(",") if args.planners else default_planners()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    workstation = Path(tempfile.mkdtemp(prefix="kitpipe-bench-")) / f"ws-{max(kits)}-kits.owl"
    build_workstation_file(max(kits), workstation)

    command = [
        sys.executable, "-m", "kitpipe.cli", "compare", str(workstation),
        "--order", f"{DESIGN}={','.join(map(str, kits))}",
        "--planners", ",".join(planners),
        "--timeout", str(args.timeout), "--memory", str(args.memory),
        "--jobs", str(args.jobs), "--repeats", str(args.repeats), "--out", str(out),
    ]  # fmt: skip
    print("$", " ".join(command), flush=True)
    start = time.monotonic()
    done = subprocess.run(command, check=False)
    if done.returncode != 0:
        return done.returncode
    print(f"wall time of the comparison: {time.monotonic() - start:.0f} s")
    report(out / "compare.csv", kits)
    return 0


def report(csv_path: Path, kits: list[int]) -> None:
    """Per planner: the largest order it solved, and time / length at each size."""
    from kitpipe.pipeline.compare import Row, summarise

    with open(csv_path, newline="") as f:
        rows = [
            Row(
                r["problem"],
                int(r["size"]),
                r["planner"],
                int(r["repeat"]),
                r["status"],
                float(r["time_s"]),
                int(r["length"]),
                r["valid"] == "True",
                r["variant"],
                r["message"],
            )
            for r in csv.DictReader(f)
        ]
    cells = summarise(rows)
    planners = list(dict.fromkeys(r.planner for r in rows))
    names = {r.size: r.problem for r in rows}
    for planner in planners:
        parts = []
        largest = 0
        for k in kits:
            cell = cells.get((names.get(k, ""), planner))
            if cell is None:
                continue
            if cell.time_s is not None:
                largest = max(largest, k)
                parts.append(f"{k}: {cell.time_s:.2f} s / {cell.length:g}")
            else:
                parts.append(f"{k}: {cell.status}")
        print(f"{planner:<18} largest solved {largest:>3} kits | " + "; ".join(parts))


if __name__ == "__main__":
    sys.exit(main())
