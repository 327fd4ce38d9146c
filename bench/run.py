"""The main job end to end: ``kitpipe run`` from the shell prompt back to the prompt.

* default: ``kitpipe run`` on the embedded default (NIST's a2b1c1, one kit), ``--repeat``
  times in fresh processes; the median wall time, the median CPU time of the run and the
  processes it starts (robust to other load on the machine) and, for the median run, each
  stage's share (from its report.json; the rest is Python starting and importing);
* kits: ``kitpipe run`` with the default planner for N kits (``--kits 10 20``) on the embedded
  large example.

Wall times depend on the machine's load: the load average is printed with the figures.

    python bench/run.py                       # 5 default runs, then 10 and 20 kits
    python bench/run.py --repeat 9 --kits     # default runs only
    python bench/run.py --json
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def kitpipe_command() -> list[str]:
    """The ``kitpipe`` console script next to this Python, else ``python -m kitpipe.cli``."""
    script = Path(sys.executable).with_name("kitpipe")
    return [str(script)] if script.exists() else [sys.executable, "-m", "kitpipe.cli"]


def timed_run(argv: list[str], out: Path) -> dict[str, Any]:
    """One ``kitpipe run`` in a fresh process: wall time, exit code and its report."""
    if out.exists():
        shutil.rmtree(out)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    done = subprocess.run(
        [*kitpipe_command(), "run", *argv, "--out", str(out)],
        capture_output=True,
        text=True,
        check=False,
    )
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    report_path = out / "report.json"
    report = json.loads(report_path.read_text()) if report_path.exists() else {}
    if "stage_times_s" not in report:  # the run stopped early: the stages it printed
        report["stage_times_s"] = printed_stages(done.stdout)
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "code": done.returncode,
        "report": report,
        "stderr": done.stderr[-300:],
    }


def printed_stages(stdout: str) -> dict[str, float]:
    """The stage lines ``NAME  SECONDS s  summary`` that ``kitpipe run`` printed."""
    stages = {}
    for line in stdout.splitlines():
        parts = line.split()
        if len(parts) >= 3 and parts[2] == "s" and parts[0] != "total":
            try:
                stages[parts[0]] = float(parts[1])
            except ValueError:
                continue
    return stages


def shares(run: dict[str, Any]) -> dict[str, float]:
    """Each stage's share of the wall time, and the rest (start-up and imports)."""
    stages: dict[str, float] = run["report"].get("stage_times_s", {})
    wall = run["wall_s"]
    out = {name: t / wall for name, t in stages.items()}
    out["start-up and imports"] = max(0.0, wall - sum(stages.values())) / wall
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="default runs (median taken)")
    parser.add_argument("--kits", type=int, nargs="*", default=[10, 20], help="kit counts")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    results: dict[str, Any] = {"load_average": os.getloadavg(), "cpus": os.cpu_count()}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        runs = [timed_run([], folder / f"default_{i}") for i in range(args.repeat)]
        walls = sorted(r["wall_s"] for r in runs)
        median = statistics.median(walls)
        middle = min(runs, key=lambda r: abs(r["wall_s"] - median))
        results["default"] = {
            "runs": args.repeat,
            "median_wall_s": median,
            "min_wall_s": walls[0],
            "max_wall_s": walls[-1],
            "median_cpu_s": statistics.median(r["cpu_s"] for r in runs),
            "exit_codes": sorted({r["code"] for r in runs}),
            "score": middle["report"].get("score"),
            "stage_times_s": middle["report"].get("stage_times_s"),
            "shares": shares(middle),
        }
        for kits in args.kits:
            run = timed_run(
                ["large", "--order", f"kit_design_a2b1c1={kits}", "--timeout", "600"],
                folder / f"kits_{kits}",
            )
            report = run["report"]
            results[f"kits_{kits}"] = {
                "wall_s": run["wall_s"],
                "cpu_s": run["cpu_s"],
                "code": run["code"],
                "status": report.get("status"),
                "plan_steps": report.get("plan_steps"),
                "stage_times_s": report.get("stage_times_s"),
                "score": report.get("score"),
                "objects_located_correctly": report.get("objects_located_correctly"),
                "object_location_errors": report.get("object_location_errors"),
                "total_errors": report.get("total_errors"),
                "stderr": run["stderr"] if run["code"] else "",
            }
    results["load_average_after"] = os.getloadavg()
    if args.json:
        json.dump(results, sys.stdout, indent=2)
        print()
        return 0
    d = results["default"]
    print(f"load average {results['load_average'][0]:.2f} on {results['cpus']} CPUs")
    print(
        f"kitpipe run (default): median {d['median_wall_s']:.2f} s over {d['runs']} runs "
        f"(min {d['min_wall_s']:.2f}, max {d['max_wall_s']:.2f}); CPU time of the run and its "
        f"planner process {d['median_cpu_s']:.2f} s; score {d['score']}"
    )
    for name, share in d["shares"].items():
        seconds = (d["stage_times_s"] or {}).get(name)
        extra = f" {seconds:.3f} s" if seconds is not None else ""
        print(f"  {name:<22} {share:6.1%}{extra}")
    for kits in args.kits:
        r = results[f"kits_{kits}"]
        print(
            f"{kits} kits: {r['wall_s']:.2f} s wall, {r['cpu_s']:.2f} s CPU, exit {r['code']}, "
            f"{r['plan_steps']} plan steps, stages {r['stage_times_s']}, score {r['score']}, "
            f"located {r['objects_located_correctly']}, "
            f"location errors {r['object_location_errors']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
