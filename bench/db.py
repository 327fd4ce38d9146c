"""Pose database benchmark: load a 10,000-object workstation, then 10,000 world-pose lookups.

    python bench/db.py [--objects 10000] [--repeat 3] [--lookups 10000] [--no-mariadb]

Backends side by side: SQLite file, SQLite in memory, and MariaDB (a throwaway server started
from the installed binaries, as the tests do). Figures are medians of ``--repeat`` runs; the
ratio column compares each backend with the SQLite file measured in the same run. Each timed
load replaces a loaded 10,000-object content (on MariaDB: the table swap). Lookups run on one
connection (``PoseDatabase.view()``, as the interpreter uses it), each one a parameterised
SELECT by name; "batched" is the same names asked by ``view.world_poses`` (500 per query);
"model" is the same lookups in the in-memory Workstation, for scale. CPU seconds are this
process's (the MariaDB server's own are not in them). The load average is printed before and
after: on a shared machine wall-clock times grow with it.
"""

from __future__ import annotations

import argparse
import os
import random
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path

from kitpipe.db import PoseDatabase
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.ontology.validate import check_workstation

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tests' helpers
from tests.db.synthetic import scale_up

NIST_INIT = (
    Path(__file__).resolve().parents[2] / "shared/reference/nist/examples/kittingInstancesInit1.xml"
)
AIMS = {"sqlite file": (2.0, 1.0), "sqlite memory": (2.0, 1.0), "mariadb": (10.0, None)}


def median_time(work: Callable[[], object], repeat: int) -> float:
    return median_times(work, repeat)[0]


def median_times(work: Callable[[], object], repeat: int) -> tuple[float, float]:
    """Median wall-clock and median CPU seconds of this process."""
    wall, cpu = [], []
    for _ in range(repeat):
        start, start_cpu = time.perf_counter(), time.process_time()
        work()
        wall.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    return statistics.median(wall), statistics.median(cpu)


Figures = tuple[float, float, float, float, float]


def measure(url: str, ws: Workstation, names: list[str], repeat: int) -> Figures:
    """Median seconds: load (wall, CPU), lookups one by one (wall, CPU), batched lookups (wall)."""
    with PoseDatabase(url) as db:
        db.load(ws)  # first load creates the tables; the timed ones replace the content

        def lookups() -> None:
            with db.view() as view:
                for name in names:
                    view.world_pose(name)

        def batched() -> None:
            with db.view() as view:
                view.world_poses(names)

        load_s, load_cpu = median_times(lambda: db.load(ws), repeat)
        lookup_s, lookup_cpu = median_times(lookups, repeat)
        batched_s = median_time(batched, repeat)
        # the figures are only worth something if the answers are right
        for name in names[:: max(1, len(names) // 100)]:
            if db.world_pose(name) != ws.world_pose(name):
                raise SystemExit(f"wrong world pose for {name}")
    return load_s, load_cpu, lookup_s, lookup_cpu, batched_s


def load_average() -> str:
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--objects", type=int, default=10_000)
    parser.add_argument("--lookups", type=int, default=10_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--no-mariadb", action="store_true", help="SQLite only")
    args = parser.parse_args(argv)

    # a workstation as load_workstation gives it: checked (world poses known to the model)
    ws = check_workstation(scale_up(load_workstation(NIST_INIT), args.objects))
    rows = None
    rng = random.Random(7)
    names = [rng.choice(ws.objects).name for _ in range(args.lookups)]
    model_s = median_time(lambda: [ws.world_pose(n) for n in names], args.repeat)

    results: dict[str, Figures] = {}
    before = load_average()
    with ExitStack() as stack:
        folder = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="kitpipe-bench-")))
        backends = {"sqlite file": f"sqlite:///{folder / 'bench.db'}", "sqlite memory": "sqlite://"}
        if not args.no_mariadb:
            from tests.db.mariadb_server import throwaway_mariadb

            server = stack.enter_context(throwaway_mariadb())
            backends["mariadb"] = server.create_database("kitpipe_bench")
        for label, url in backends.items():
            results[label] = measure(url, ws, names, args.repeat)
            print(f"  measured {label}", file=sys.stderr)
        with PoseDatabase(backends["sqlite file"]) as db:
            rows = db.load(ws)

    base_load, _, base_lookup, _, _ = results["sqlite file"]
    print(
        f"pose database: {len(ws.objects)} objects ({rows} rows), {args.lookups} world-pose "
        f"lookups, medians of {args.repeat}; load average {before} before, "
        f"{load_average()} after ({os.cpu_count()} CPUs)"
    )
    print(
        f"{'backend':<15}{'load s':>9}{'cpu s':>7}{'ratio':>7}{'aim s':>7}{'lookups s':>11}"
        f"{'cpu s':>7}{'ratio':>7}{'aim s':>7}{'µs each':>9}{'batched s':>11}"
    )
    for label, (load_s, load_cpu, lookup_s, lookup_cpu, batched_s) in results.items():
        load_aim, lookup_aim = AIMS[label]
        print(
            f"{label:<15}{load_s:>9.3f}{load_cpu:>7.2f}{load_s / base_load:>7.2f}{load_aim:>7.1f}"
            f"{lookup_s:>11.3f}{lookup_cpu:>7.2f}{lookup_s / base_lookup:>7.2f}"
            f"{(f'{lookup_aim:.1f}' if lookup_aim else '-'):>7}"
            f"{lookup_s / args.lookups * 1e6:>9.1f}{batched_s:>11.3f}"
        )
    print(f"{'model (memory)':<15}{'':>30}{model_s:>11.3f}{'':>7}{model_s / base_lookup:>7.2f}")
    print("cpu s: CPU time of this process (the MariaDB server's is not in it)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
