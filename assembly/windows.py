"""Optimal k-robot windows: unit tasks with precedences on k identical machines (P|prec,p_j=1|Cmax).

A window is one time step: up to k pieces placed in parallel, each resting only on pieces of
earlier windows. What is known and used here:

* k = 2: the Coffman–Graham schedule is optimal (Coffman & Graham 1972), in O((n + e) log n);
* in-forests (every piece supports at most one piece): Hu's highest-level-first is optimal
  (Hu 1961); out-forests: the same applied to the reversed graph, read backwards;
* k >= 3: list scheduling with several priority rules gives an upper bound, the level bounds
  below give a lower bound, and CP-SAT (:mod:`kitpipe.assembly.cpsat`) closes the gap.

Lower bound: a piece at depth a (a - 1 pieces must precede it in a chain) and height b (b - 1
pieces must follow it) lies in a window of the range [a, C - b + 1], so for every (a, b)
``C >= (a - 1) + (b - 1) + ceil(N(a, b) / k)`` with N(a, b) the pieces of depth >= a and
height >= b. It contains ceil(n / k) (a = b = 1) and the critical path.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass

from kitpipe.assembly.model import Graph


@dataclass(frozen=True)
class WindowsOutcome:
    windows: tuple[tuple[int, ...], ...]
    lower_bound: int
    optimal: bool
    method: str  # which argument proves or bounds it


def coffman_graham_labels(graph: Graph) -> list[int]:
    """Coffman–Graham labels 1..n (computed on the graph as given).

    Repeatedly label, among the pieces whose successors are all labelled, the one whose
    successors' labels, sorted in decreasing order, form the lexicographically smallest
    sequence. Once a piece is a candidate its key no longer changes, so a heap suffices.
    """
    n = graph.n
    label = [0] * n
    waiting = [len(s) for s in graph.succs]
    heap: list[tuple[tuple[int, ...], int]] = [((), v) for v in range(n) if waiting[v] == 0]
    heapq.heapify(heap)
    next_label = 1
    while heap:
        _, v = heapq.heappop(heap)
        label[v] = next_label
        next_label += 1
        for u in graph.preds[v]:
            waiting[u] -= 1
            if waiting[u] == 0:
                key = tuple(sorted((label[w] for w in graph.succs[u]), reverse=True))
                heapq.heappush(heap, (key, u))
    return label


def list_schedule(graph: Graph, k: int, priority: Sequence[float]) -> list[list[int]]:
    """Greedy list schedule: at each step place up to k placeable pieces, highest priority first."""
    n = graph.n
    missing = [len(p) for p in graph.preds]
    ready = [(-priority[v], v) for v in range(n) if missing[v] == 0]
    heapq.heapify(ready)
    windows: list[list[int]] = []
    while ready:
        window = [heapq.heappop(ready)[1] for _ in range(min(k, len(ready)))]
        windows.append(window)
        for v in window:
            for w in graph.succs[v]:
                missing[w] -= 1
                if missing[w] == 0:
                    heapq.heappush(ready, (-priority[w], w))
    return windows


def transitive_reduction(graph: Graph) -> Graph:
    """The graph without precedences implied by others (bit-set reachability)."""
    n = graph.n
    reach = [0] * n  # descendants of v, v excluded
    for v in reversed(graph.topo):
        r = 0
        for w in graph.succs[v]:
            r |= reach[w] | (1 << w)
        reach[v] = r
    succs: list[tuple[int, ...]] = []
    for v in range(n):
        implied = 0
        for w in graph.succs[v]:
            implied |= reach[w]
        succs.append(tuple(w for w in graph.succs[v] if not implied >> w & 1))
    preds_l: list[list[int]] = [[] for _ in range(n)]
    for v, ws in enumerate(succs):
        for w in ws:
            preds_l[w].append(v)
    return Graph(
        n, tuple(tuple(p) for p in preds_l), tuple(succs), graph.topo, graph.depth, graph.height
    )


REDUCTION_MAX_PIECES = 30_000  # bit-set reachability needs n * n bits


def coffman_graham(graph: Graph, k: int = 2) -> list[list[int]]:
    """The Coffman–Graham schedule (optimal for k = 2), computed on the transitive reduction.

    Beyond ``REDUCTION_MAX_PIECES`` pieces the labels are computed on the graph as given, and
    the schedule is only claimed optimal where it meets the lower bound.
    """
    reduced = transitive_reduction(graph) if graph.n <= REDUCTION_MAX_PIECES else graph
    return list_schedule(graph, k, coffman_graham_labels(reduced))


def is_in_forest(graph: Graph) -> bool:
    return all(len(s) <= 1 for s in graph.succs)


def is_out_forest(graph: Graph) -> bool:
    return all(len(p) <= 1 for p in graph.preds)


def reversed_graph(graph: Graph) -> Graph:
    return Graph(
        graph.n, graph.succs, graph.preds, tuple(reversed(graph.topo)), graph.height, graph.depth
    )


def hu_schedule(graph: Graph, k: int) -> list[list[int]]:
    """Highest level first (optimal for in-forests; out-forests are scheduled reversed)."""
    if is_out_forest(graph) and not is_in_forest(graph):
        back = reversed_graph(graph)
        return [list(w) for w in reversed(list_schedule(back, k, back.height))]
    return list_schedule(graph, k, graph.height)


def level_lower_bound(graph: Graph, k: int, *, max_cells: int = 4_000_000) -> int:
    """max over (a, b) of (a - 1) + (b - 1) + ceil(N(a, b) / k); see the module text."""
    n = graph.n
    if n == 0:
        return 0
    depth_max = max(graph.depth)
    height_max = max(graph.height)
    best = max(-(-n // k), max(d + h - 1 for d, h in zip(graph.depth, graph.height, strict=True)))
    by_depth: list[list[int]] = [[] for _ in range(depth_max + 2)]
    for v in range(n):
        by_depth[graph.depth[v]].append(graph.height[v])
    if depth_max * height_max > max_cells:
        # one-dimensional bounds only: depth >= a (b = 1) and height >= b (a = 1)
        count = 0
        for a in range(depth_max, 0, -1):
            count += len(by_depth[a])
            best = max(best, a - 1 + -(-count // k))
        per_height = [0] * (height_max + 2)
        for h in graph.height:
            per_height[h] += 1
        count = 0
        for b in range(height_max, 0, -1):
            count += per_height[b]
            best = max(best, b - 1 + -(-count // k))
        return best
    # counts[b] = pieces with depth >= a and height == b, swept from the deepest a
    counts = [0] * (height_max + 2)
    for a in range(depth_max, 0, -1):
        for h in by_depth[a]:
            counts[h] += 1
        suffix = 0
        for b in range(height_max, 0, -1):
            suffix += counts[b]
            if suffix:
                best = max(best, a - 1 + b - 1 + -(-suffix // k))
    return best


def best_heuristic(graph: Graph, k: int) -> tuple[list[list[int]], str]:
    """The shortest of several list schedules (Coffman–Graham, Hu, and tie-broken variants)."""
    reduced = transitive_reduction(graph) if graph.n <= REDUCTION_MAX_PIECES else graph
    cg_labels = coffman_graham_labels(reduced)
    n = graph.n
    descendants = _descendant_counts(graph) if n <= 5000 else [len(s) for s in graph.succs]
    rules: list[tuple[str, Sequence[float]]] = [
        ("coffman-graham", cg_labels),
        ("hu", [graph.height[v] * (n + 1) + cg_labels[v] / (n + 1) for v in range(n)]),
        (
            "hu+descendants",
            [
                graph.height[v] * (n + 1) ** 2 + descendants[v] * (n + 1) + cg_labels[v]
                for v in range(n)
            ],
        ),
        ("descendants", [descendants[v] * (n + 1) + graph.height[v] for v in range(n)]),
    ]
    best: list[list[int]] | None = None
    best_name = ""
    for name, priority in rules:
        windows = list_schedule(graph, k, priority)
        if best is None or len(windows) < len(best):
            best, best_name = windows, name
    if is_out_forest(graph) and not is_in_forest(graph):
        windows = hu_schedule(graph, k)
        if best is None or len(windows) < len(best):
            best, best_name = windows, "hu-reversed"
    assert best is not None
    return best, best_name


def _descendant_counts(graph: Graph) -> list[int]:
    reach = [0] * graph.n
    for v in reversed(graph.topo):
        r = 0
        for w in graph.succs[v]:
            r |= reach[w] | (1 << w)
        reach[v] = r
    return [r.bit_count() for r in reach]


def optimal_windows(graph: Graph, k: int, *, time_limit_s: float = 10.0) -> WindowsOutcome:
    """Fewest windows for k robots, with a lower bound and whether it is proven optimal."""
    k = max(1, k)
    if k == 1:
        return WindowsOutcome(tuple((v,) for v in graph.topo), graph.n, True, "one robot")
    if k == 2:
        windows = coffman_graham(graph, 2)
        lb = level_lower_bound(graph, 2)
        if graph.n > REDUCTION_MAX_PIECES and len(windows) > lb:
            return WindowsOutcome(_freeze(windows), lb, False, "coffman-graham (unreduced)")
        return WindowsOutcome(_freeze(windows), max(lb, len(windows)), True, "coffman-graham")
    if is_in_forest(graph) or is_out_forest(graph):
        windows = hu_schedule(graph, k)
        return WindowsOutcome(_freeze(windows), len(windows), True, "hu")
    windows, rule = best_heuristic(graph, k)
    lb = level_lower_bound(graph, k)
    if len(windows) <= lb:
        return WindowsOutcome(_freeze(windows), lb, True, f"{rule} = level bound")
    from kitpipe.assembly.cpsat import solve_windows

    result = solve_windows(graph, k, upper=windows, lower_bound=lb, time_limit_s=time_limit_s)
    return WindowsOutcome(_freeze(result.windows), result.lower_bound, result.optimal, "cp-sat")


def _freeze(windows: Sequence[Sequence[int]]) -> tuple[tuple[int, ...], ...]:
    """Immutable windows, each listed in piece order."""
    return tuple(tuple(sorted(w)) for w in windows)
