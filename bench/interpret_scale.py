"""Interpretation at scale: plan → CRCL in memory on a large workstation, and the pose database's
cost per ``move``.

    .venv/bin/python bench/interpret_scale.py                      # this tree
    .venv/bin/python bench/interpret_scale.py --old-tree /tmp/old  # and another commit's
    .venv/bin/python bench/interpret_scale.py --old-tree /tmp/old --no-new --save old.json
    .venv/bin/python bench/interpret_scale.py --old-json old.json  # the old figures kept

Figures:

* in memory: ``interpret_plan(steps, MemoryStore(ws), ...)`` on the workstation generated with
  supplies for 1,000 kits (``build_workstation(large_spec(kits=1000))``, 5,942 objects), for
  plans of 10, 100 and 1,000 kits of kit_design_a2b1c1 from the ``kitting`` planner; median of
  ``--repeats`` runs (one run when a run takes more than a minute);
* in the database: the same interpretation with ``DatabaseStore`` on a SQLite file holding the
  ``large`` example (100 kits, the order of ``kitpipe run examples/large --order
  kit_design_a2b1c1=100``): the time of each ``kitpipe.db.updates.move`` (median and mean) and
  of the whole interpretation (wall-clock, and this process's CPU time: SQLite runs in it);
* a SHA-256 digest of each program's CRCL text, so that two trees can be seen to write the
  same programs.

With ``--old-tree DIR`` each measurement runs in a fresh process twice: once with
``kitpipe.interpreter`` and ``kitpipe.db`` taken from DIR (a checkout of an older commit, e.g.
``git worktree add /tmp/old HEAD``), everything else from this tree, then with this tree alone;
the figures are printed side by side with their ratios. With ``--rounds N`` the pair is run N
times, old and new in turn (so that both see the same drift of a shared machine), and each
figure is the median of its N runs (in memory: of each run's median); the interpretation time
through SQLite of each run is printed too. The load average is printed as well: the machine
is shared.

    .venv/bin/python bench/interpret_scale.py --old-tree /tmp/old --kits 10 --rounds 5
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
SUBPACKAGES = (
    "ontology",
    "db",
    "pddl",
    "pipeline",
    "interpreter",
    "crcl",
    "viewer",
    "assembly",
    "examples",
)
FROM_OLD = ("interpreter", "db")


def _plan(ws: Any, goal: Any) -> tuple[Any, ...]:
    from kitpipe.pipeline.solve import kitting_problem, ontology_plan, solve_pddl

    problem = kitting_problem(ws, goal, variant="classical")
    result = solve_pddl(problem.pddl, planner="kitting", timeout_s=600)
    return ontology_plan(problem.task, result)


def _digest(program: Any) -> str:
    from kitpipe.crcl import render_text_crcl

    return hashlib.sha256(render_text_crcl(program).encode("utf-8")).hexdigest()[:16]


def measure_memory(kits: list[int], repeats: int) -> list[dict[str, Any]]:
    from kitpipe.examples.generate import build_workstation, large_spec
    from kitpipe.interpreter import MemoryStore, interpret_plan
    from kitpipe.ontology.goal import order_goal

    ws = build_workstation(large_spec(kits=max(1000, *kits)))
    out = []
    for n in kits:
        goal = order_goal(ws, {"kit_design_a2b1c1": n})
        steps = _plan(ws, goal)
        times = []
        program = None
        for _ in range(repeats):
            start = time.perf_counter()
            program = interpret_plan(steps, MemoryStore(ws), workstation=ws, goal=goal).program
            times.append(time.perf_counter() - start)
            if times[-1] > 60.0:
                break
        assert program is not None
        out.append(
            {
                "kits": n,
                "objects": len(ws.objects),
                "steps": len(steps),
                "commands": len(program.commands),
                "runs": len(times),
                "median_s": statistics.median(times),
                "digest": _digest(program),
            }
        )
    return out


def measure_database(kits: int) -> dict[str, Any]:
    from kitpipe.db import PoseDatabase, updates
    from kitpipe.examples import example_path
    from kitpipe.interpreter import interpret_plan
    from kitpipe.interpreter.db_store import DatabaseStore
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal

    ws = load_workstation(example_path("large"))
    goal = order_goal(ws, {"kit_design_a2b1c1": kits})
    steps = _plan(ws, goal)
    timed: list[float] = []
    original = updates.move

    def move(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            timed.append(time.perf_counter() - start)

    updates.move = move  # type: ignore[assignment]
    try:
        with (
            tempfile.TemporaryDirectory() as tmp,
            PoseDatabase(f"sqlite:///{tmp}/poses.db") as db,
        ):
            db.load(ws)
            start, start_cpu = time.perf_counter(), time.process_time()
            result = interpret_plan(steps, DatabaseStore(db), workstation=ws, goal=goal)
            total = time.perf_counter() - start
            cpu = time.process_time() - start_cpu
    finally:
        updates.move = original  # type: ignore[assignment]
    return {
        "kits": kits,
        "steps": len(steps),
        "moves": len(timed),
        "move_median_ms": statistics.median(timed) * 1000,
        "move_mean_ms": statistics.mean(timed) * 1000,
        "interpret_s": total,
        "interpret_cpu_s": cpu,
        "digest": _digest(result.program),
    }


def _farm(old: Path) -> Path:
    """A package folder: ``kitpipe`` from this tree but interpreter/ and db/ from ``old``."""
    farm = Path(tempfile.mkdtemp(prefix="kitpipe-old-"))
    pkg = farm / "kitpipe"
    pkg.mkdir()
    for item in (ROOT / "kitpipe").iterdir():
        if item.suffix == ".py":
            (pkg / item.name).symlink_to(item)
    for sub in SUBPACKAGES:
        (pkg / sub).symlink_to((old if sub in FROM_OLD else ROOT) / sub)
    return farm


def _child(args: argparse.Namespace, old: Path | None) -> dict[str, Any]:
    env = dict(os.environ)
    kits = (args.old_kits or args.kits) if old is not None else args.kits
    command = [sys.executable, __file__, "--child", "--kits", kits]
    command += ["--repeats", str(args.repeats), "--db-kits", str(args.db_kits)]
    if old is not None:
        env["PYTHONPATH"] = str(_farm(old))
    done = subprocess.run(command, env=env, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"measurement failed:\n{done.stderr}")
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def _measure(args: argparse.Namespace) -> dict[str, Any]:
    import kitpipe.interpreter

    kits = [int(k) for k in args.kits.split(",") if k]
    return {
        "interpreter_from": str(Path(kitpipe.interpreter.__file__).resolve().parent),
        "memory": measure_memory(kits, args.repeats),
        "database": measure_database(args.db_kits) if args.db_kits > 0 else None,
    }


def _medians(runs: list[dict[str, Any]]) -> dict[str, Any]:
    """One result whose figures are the medians of those of ``runs`` (same kits in each)."""

    def median_of(rows: list[dict[str, Any]]) -> dict[str, Any]:
        out = dict(rows[0])
        for key, value in rows[0].items():
            if isinstance(value, float):
                out[key] = statistics.median(row[key] for row in rows)
        if "median_s" in out:
            out["runs"] = sum(row["runs"] for row in rows)
        return out

    first = runs[0]
    return {
        "interpreter_from": first["interpreter_from"],
        "memory": [
            median_of([run["memory"][i] for run in runs]) for i in range(len(first["memory"]))
        ],
        "database": (
            median_of([run["database"] for run in runs]) if first["database"] is not None else None
        ),
    }


def _print(label: str, result: dict[str, Any]) -> None:
    print(f"{label}: interpreter from {result['interpreter_from']}")
    for row in result["memory"]:
        print(
            f"  memory  {row['kits']:5d} kits  {row['steps']:6d} steps  "
            f"{row['commands']:7d} commands  {row['median_s']:8.3f} s  "
            f"(median of {row['runs']})  program {row['digest']}"
        )
    db = result["database"]
    if db is not None:
        print(
            f"  sqlite  {db['kits']:5d} kits  {db['moves']:6d} moves  "
            f"move {db['move_median_ms']:.3f} ms median, {db['move_mean_ms']:.3f} ms mean  "
            f"interpretation {db['interpret_s']:.2f} s ({db.get('interpret_cpu_s', 0):.2f} s CPU)  "
            f"program {db['digest']}"
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kits", default="10,100,1000", help="plan sizes in kits (in memory)")
    parser.add_argument("--old-kits", default="", help="plan sizes for --old-tree (default --kits)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--db-kits", type=int, default=100, help="kits of the SQLite run (0: none)")
    parser.add_argument("--old-tree", type=Path, default=None)
    parser.add_argument("--old-json", type=Path, default=None, help="old figures saved by --save")
    parser.add_argument("--save", type=Path, default=None, help="write the figures as JSON")
    parser.add_argument("--new", action=argparse.BooleanOptionalAction, default=True)
    parser.add_argument(
        "--rounds", type=int, default=1, help="runs of each tree, in turn (figures: medians)"
    )
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        print(json.dumps(_measure(args)))
        return
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    olds: list[dict[str, Any]] = []
    news: list[dict[str, Any]] = []
    for _ in range(max(1, args.rounds)):
        if args.old_tree is not None:
            olds.append(_child(args, args.old_tree))
        if args.new:
            news.append(_child(args, None))
    old = _medians(olds) if olds else None
    if args.old_json is not None:
        old = json.loads(args.old_json.read_text(encoding="utf-8"))["old"]
    new = _medians(news) if news else None
    if args.rounds > 1:
        for label, runs in (("old", olds), ("new", news)):
            seconds = [run["database"]["interpret_s"] for run in runs if run["database"]]
            if seconds:
                each = ", ".join(f"{x:.2f}" for x in seconds)
                print(f"{label} sqlite interpretation, each run: {each} s")
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    if args.save is not None:
        args.save.write_text(json.dumps({"old": old, "new": new}, indent=1), encoding="utf-8")
    if old is not None:
        _print("old", old)
    if new is not None:
        _print("new", new)
    if old is not None and new is not None:
        before = {row["kits"]: row for row in old["memory"]}
        for row in new["memory"]:
            was = before.get(row["kits"])
            if was is not None:
                same = "same program" if was["digest"] == row["digest"] else "PROGRAMS DIFFER"
                print(
                    f"  memory {row['kits']:5d} kits: {was['median_s'] / row['median_s']:7.1f}x "
                    f"faster ({same})"
                )
        if old["database"] is not None and new["database"] is not None:
            a, b = old["database"], new["database"]
            same = "same program" if a["digest"] == b["digest"] else "PROGRAMS DIFFER"
            print(
                f"  sqlite move: {a['move_median_ms'] / b['move_median_ms']:.1f}x faster "
                f"(median), interpretation {a['interpret_s'] / b['interpret_s']:.1f}x ({same})"
            )


if __name__ == "__main__":
    main()
