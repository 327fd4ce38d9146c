"""Assembly sequencing benchmark: the seed paper's tables 1 and 2 next to ours, and the aims.

Run: ``python bench/assembly.py`` (about a minute; ``--quick`` cuts Backtracking+ at 5 s).

1. Tables 1 and 2 of the paper (Backtracking+ and IHS, C on an AMD Phenom X3) next to the same
   algorithms here (Python) and the optimal sequencer, on the paper's five structures.
2. Aims: 25 pieces optimal for 2 robots <= 10 ms; 1,000 pieces <= 1 s and 10,000 pieces <= 10 s
   optimal for 2 robots (random precedence graphs); k = 3..10 proven optimal on >= 95 % of the
   SALBP graphs, each within 10 s (and, beyond the aim, on random layered graphs).
3. Distance criterion: exact on the paper's geometric structures, bound gap on a larger one.

All times are medians of repeated runs unless the run is a single long enumeration.
"""

from __future__ import annotations

import argparse
import itertools
import random
import statistics
import time
from collections.abc import Callable
from functools import partial

from reference import SALBP

from kitpipe.assembly.distance import solve_distance
from kitpipe.assembly.formats import load_structure
from kitpipe.assembly.model import Piece, Structure
from kitpipe.assembly.paper import (
    PAPER_BACKTRACKING_S,
    PAPER_IHS_ITERATIONS,
    PAPER_IHS_S,
    paper_structures,
)
from kitpipe.assembly.solve import SequenceResult, sequence
from kitpipe.assembly.windows import level_lower_bound, optimal_windows


def median_time(run: Callable[[], SequenceResult], repeats: int) -> tuple[float, SequenceResult]:
    times = []
    result = run()
    for _ in range(repeats):
        start = time.perf_counter()
        result = run()
        times.append(time.perf_counter() - start)
    return statistics.median(times), result


def random_graph(n: int, seed: int, *, span: int = 50, max_preds: int = 3) -> Structure:
    """Each piece rests on 0..max_preds pieces among the ``span`` numbered just before it."""
    rng = random.Random(seed)
    edges = set()
    for j in range(1, n):
        for _ in range(rng.randint(0, max_preds)):
            edges.add((rng.randrange(max(0, j - span), j), j))
    return Structure(f"random{n}-{seed}", tuple(Piece(i) for i in range(n)), tuple(sorted(edges)))


def layered_graph(n: int, seed: int, k: int) -> Structure:
    """Layers of 1..2k pieces, each resting on 1..2 pieces of the layer below, a few long edges."""
    rng = random.Random(seed)
    layers: list[list[int]] = []
    count = 0
    while count < n:
        width = min(n - count, rng.randint(1, 2 * k))
        layers.append(list(range(count, count + width)))
        count += width
    edges = set()
    for below, above in itertools.pairwise(layers):
        for v in above:
            for u in rng.sample(below, min(len(below), rng.randint(1, 2))):
                edges.add((u, v))
    for v in range(6, n):
        if rng.random() < 0.1:
            edges.add((rng.randrange(0, v - 3), v))
    return Structure(
        f"layered{n}-{seed}-k{k}", tuple(Piece(i) for i in range(n)), tuple(sorted(edges))
    )


def fmt_s(value: float | None) -> str:
    if value is None:
        return "none"
    return f"{value * 1000:.2f} ms" if value < 1 else f"{value:.2f} s"


def tables(bt_limit: float, repeats: int) -> None:
    print("== Paper tables 1 and 2 side by side (2 robots) ==")
    header = (
        f"{'structure':<12} {'n':>3} | {'paper BT+':>10} {'our BT+':>10} {'sequences':>10} | "
        f"{'paper IHS':>10} {'itr':>4} | {'our IHS':>10} {'itr':>4} {'c':>3} {'win':>4} | "
        f"{'optimal':>9} {'win':>4} {'LB':>3} | {'A*':>9} | {'BT+/opt':>8} {'IHS/opt':>8}"
    )
    print(header)
    print("-" * len(header))
    sequence(paper_structures()["square"], algorithm="backtracking")  # warm up (imports)
    for name, s in paper_structures().items():
        n = len(s.pieces)
        bt = sequence(s, algorithm="backtracking", robots=2, time_limit_s=bt_limit)
        bt_stats = dict(bt.stats)
        bt_txt = fmt_s(bt.time_s) if bt_stats["complete"] else f">{bt_limit:g} s"
        ihs_t, ihs = median_time(partial(sequence, s, algorithm="ihs", robots=2), repeats)
        ihs_stats = dict(ihs.stats)
        opt_t, opt = median_time(partial(sequence, s, algorithm="optimal", robots=2), repeats * 20)
        astar_t, _ = median_time(partial(sequence, s, algorithm="astar", robots=2), repeats)
        itr = PAPER_IHS_ITERATIONS[name]
        print(
            f"{name:<12} {n:>3} | {fmt_s(PAPER_BACKTRACKING_S[name]):>10} {bt_txt:>10} "
            f"{int(bt_stats['leaves']):>10} | {fmt_s(PAPER_IHS_S[name]):>10} {itr or '-':>4} | "
            f"{fmt_s(ihs_t):>10} {int(ihs_stats['iterations']):>4} {int(ihs_stats['bound']):>3} "
            f"{ihs.num_windows:>4} | {fmt_s(opt_t):>9} {opt.num_windows:>4} "
            f"{opt.lower_bound:>3g} | "
            f"{fmt_s(astar_t):>9} | {bt.time_s / opt_t:>8.0f} {ihs_t / opt_t:>8.0f}"
        )
    print(
        "sequences = complete sequences Backtracking+ enumerated (all valid ones when it finished);"
        " win = 2-robot windows; c = largest IHS bound used"
    )
    s25 = paper_structures()["structure25"]
    fixed_t, fixed = median_time(
        partial(sequence, s25, algorithm="ihs", robots=2, bound=5), repeats
    )
    stats = dict(fixed.stats)
    print(
        f"IHS at the paper's bound 5 on 25 pieces: {fmt_s(fixed_t)}, "
        f"{int(stats['iterations']) - 1} one-piece commits + 1 final search "
        f"(paper: 20 iterations, 7.73 s), {fixed.num_windows} windows"
    )


def aims(repeats: int) -> None:
    print("\n== Aims ==")
    s25 = paper_structures()["structure25"]
    t25, r25 = median_time(lambda: sequence(s25, algorithm="optimal", robots=2), repeats * 20)
    verdict = "PASS" if t25 <= 0.010 and r25.optimal else "FAIL"
    print(f"25 pieces, 2 robots, optimal: median {fmt_s(t25)} (aim <= 10 ms) {verdict}")
    for n, aim in ((1000, 1.0), (10000, 10.0)):
        times = []
        proven = 0
        bound_met = 0
        for seed in range(5):
            s = random_graph(n, seed)
            start = time.perf_counter()
            r = sequence(s, algorithm="optimal", robots=2)
            times.append(time.perf_counter() - start)
            proven += r.optimal
            bound_met += r.num_windows == level_lower_bound(s.graph, 2)
        med = statistics.median(times)
        verdict = "PASS" if med <= aim and proven == 5 else "FAIL"
        print(
            f"{n} pieces (5 random graphs), 2 robots, Coffman–Graham: median {fmt_s(med)}, "
            f"max {fmt_s(max(times))}, optimal {proven}/5, level bound met {bound_met}/5 "
            f"(aim <= {aim:g} s) {verdict}"
        )
    salbp = [load_structure(p) for p in sorted(SALBP.iterdir())]
    for label, graphs in (
        ("SALBP graphs", [(s, k) for s in salbp for k in range(3, 11)]),
        (
            "random layered graphs (30-100 pieces)",
            [
                (layered_graph(n, seed, k), k)
                for n in (30, 60, 100)
                for seed in range(5)
                for k in range(3, 11)
            ],
        ),
    ):
        proven = 0
        times = []
        by_cp_sat = 0
        for s, k in graphs:
            start = time.perf_counter()
            out = optimal_windows(s.graph, k, time_limit_s=10)
            times.append(time.perf_counter() - start)
            proven += out.optimal
            by_cp_sat += out.method == "cp-sat"
        share = 100 * proven / len(graphs)
        verdict = "PASS" if share >= 95 and max(times) <= 10 else "FAIL"
        print(
            f"k = 3..10 on {len(graphs)} {label} instances: "
            f"proven optimal {proven} ({share:.1f} %), "
            f"CP-SAT needed {by_cp_sat}, median {fmt_s(statistics.median(times))}, "
            f"max {fmt_s(max(times))} (aim >= 95 % within 10 s) {verdict}"
        )


def distance() -> None:
    print("\n== Distance criterion (one robot) ==")
    structures = paper_structures()
    for name in ("square", "cube"):
        out = solve_distance(structures[name])
        print(
            f"{name}: travel {out.cost:.3f} m, lower bound {out.lower_bound:.3f}, "
            f"optimal {out.optimal}"
        )
    rng = random.Random(11)
    n = 60
    pieces = tuple(
        Piece(
            i,
            storage=(rng.uniform(0, 5), -1.0, 0.0),
            position=(rng.uniform(0, 2), rng.uniform(0, 2), i / n),
        )
        for i in range(n)
    )
    edges = tuple((i, j) for j in range(n) for i in range(max(0, j - 6), j) if rng.random() < 0.2)
    start = time.perf_counter()
    out = solve_distance(Structure("r60", pieces, edges), time_limit_s=10)
    elapsed = time.perf_counter() - start
    gap = 100 * (out.cost - out.lower_bound) / out.cost
    print(
        f"random 60 pieces: travel {out.cost:.3f}, assignment bound {out.lower_bound:.3f} "
        f"(gap {gap:.1f} %), {fmt_s(elapsed)}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="cut Backtracking+ at 5 s, fewer repeats"
    )
    parser.add_argument("--bt-limit", type=float, default=60.0, help="Backtracking+ time limit (s)")
    args = parser.parse_args()
    limit = 5.0 if args.quick else args.bt_limit
    repeats = 3 if args.quick else 5
    tables(limit, repeats)
    aims(repeats)
    distance()


if __name__ == "__main__":
    main()
