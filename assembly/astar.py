"""A* over assembly states for the fewest k-robot windows.

A state is the set of pieces placed; a move places one window: min(k, placeable) placeable
pieces (placing fewer is never better: a placeable piece pulled into an unfilled window keeps
every precedence). Each move costs one window. The heuristic is admissible (the height bound
on the pieces left: ``max_b (b - 1) + ceil(#{left pieces of height >= b} / k)``), so the first
complete state taken from the queue has the fewest windows.
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass

from kitpipe.assembly.model import Graph


@dataclass(frozen=True)
class AstarOutcome:
    windows: tuple[tuple[int, ...], ...] | None  # None if the time limit came first
    optimal: bool
    expanded: int
    lower_bound: int  # the smallest f value still open (a lower bound on the optimum)


def astar(graph: Graph, *, robots: int = 2, time_limit_s: float = 10.0) -> AstarOutcome:
    """Fewest windows by A*; within the time limit, else no schedule and the best bound."""
    n, k = graph.n, max(1, robots)
    pred_mask = [sum(1 << u for u in graph.preds[v]) for v in range(n)]
    height = graph.height
    full = (1 << n) - 1
    deadline = time.perf_counter() + max(0.0, time_limit_s)
    check = 4095 if n < 100 else 15  # how often to look at the clock

    def h(placed: int) -> int:
        counts: dict[int, int] = {}
        for v in range(n):
            if not placed >> v & 1:
                counts[height[v]] = counts.get(height[v], 0) + 1
        best = 0
        total = 0
        for b in sorted(counts, reverse=True):
            total += counts[b]
            best = max(best, b - 1 + -(-total // k))
        return best

    g_best: dict[int, int] = {0: 0}
    parent: dict[int, tuple[int, tuple[int, ...]]] = {}
    tie = itertools.count()
    heap: list[tuple[int, int, int, int]] = [(h(0), 0, next(tie), 0)]
    expanded = 0
    while heap:
        f, neg_g, _, placed = heapq.heappop(heap)
        g = -neg_g
        if g > g_best.get(placed, n + 1):
            continue
        if placed == full:
            return AstarOutcome(_rebuild(parent, placed), True, expanded, g)
        expanded += 1
        if (expanded & 63 == 0 or n >= 100) and time.perf_counter() > deadline:
            return AstarOutcome(None, False, expanded, f)
        ready = [
            v for v in range(n) if not placed >> v & 1 and pred_mask[v] & placed == pred_mask[v]
        ]
        size = min(k, len(ready))
        for count, window in enumerate(itertools.combinations(ready, size)):
            if count & check == check and time.perf_counter() > deadline:
                return AstarOutcome(None, False, expanded, f)
            nxt = placed
            for v in window:
                nxt |= 1 << v
            if g + 1 < g_best.get(nxt, n + 1):
                g_best[nxt] = g + 1
                parent[nxt] = (placed, window)
                heapq.heappush(heap, (g + 1 + h(nxt), -(g + 1), next(tie), nxt))
    return AstarOutcome(None, False, expanded, 0)  # pragma: no cover - the graph is acyclic


def _rebuild(
    parent: dict[int, tuple[int, tuple[int, ...]]], state: int
) -> tuple[tuple[int, ...], ...]:
    windows: list[tuple[int, ...]] = []
    while state in parent:
        state, window = parent[state]
        windows.append(window)
    return tuple(reversed(windows))
