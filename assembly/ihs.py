"""Iterated Heuristic Search (IHS), as the paper describes it.

From the committed partial sequence, a depth-first search bounded at depth ``c`` (the bound,
"cota") expands placeable pieces; the states reached at the bound (or complete sequences)
are valued by the paper's evaluation (:mod:`kitpipe.assembly.heuristic`). The best partial
sequence found is committed (its first piece, or all of it when it completes the structure)
and the search iterates from there until the sequence is complete.

The bound is adaptive: each iteration gets a share of the remaining time; when an iteration
finishes well within its share the bound grows by one, when it runs out the bound shrinks.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from kitpipe.assembly.heuristic import Evaluator, Partial, Score, score_of, step
from kitpipe.assembly.model import Graph


@dataclass(frozen=True)
class IhsOutcome:
    order: tuple[int, ...]
    iterations: int
    max_bound: int
    nodes: int
    timed_out: bool


class _OutOfTime(Exception):
    pass


def ihs(
    graph: Graph,
    *,
    robots: int = 2,
    time_limit_s: float = 10.0,
    bound: int | None = None,
    max_bound: int = 12,
) -> IhsOutcome:
    """Sequence all pieces with IHS; ``bound`` fixes the depth bound (default: adaptive)."""
    ev = Evaluator.of(graph, robots)
    start = time.perf_counter()
    deadline = start + max(0.0, time_limit_s)
    state = Partial()
    order: list[int] = []
    c = bound if bound is not None else 2
    iterations = 0
    nodes_total = 0
    used_bound = 0
    timed_out = False
    while len(order) < graph.n:
        if time.perf_counter() > deadline and iterations:
            # the time limit is spent: finish with the heuristic order (placeable, base first)
            order.extend(_greedy_rest(graph, ev, order))
            timed_out = True
            break
        iterations += 1
        remaining = graph.n - len(order)
        depth = max(1, min(c, remaining))
        now = time.perf_counter()
        # share of the remaining time for this iteration (at least a few milliseconds)
        share = max((deadline - now) / max(1, remaining - depth + 1), 0.002)
        search = _BoundedSearch(ev, depth, now + share)
        try:
            search.run(state)
            finished = True
        except _OutOfTime:
            finished = False
        nodes_total += search.nodes
        used_bound = max(used_bound, depth)
        path = search.best_path
        if not path:  # not even one leaf in time: take the heuristically best next piece
            path = [search.first_choice(state)]
            timed_out = True
        commit = path if len(order) + len(path) == graph.n and finished else path[:1]
        for v in commit:
            state = step(ev, state, v)
            order.append(v)
        if bound is None:
            spent = time.perf_counter() - now
            if not finished:
                c = max(1, depth - 1)
            elif spent * 8 < share and depth < max_bound:
                c = depth + 1
    return IhsOutcome(tuple(order), iterations, used_bound, nodes_total, timed_out)


def _greedy_rest(graph: Graph, ev: Evaluator, order: list[int]) -> list[int]:
    """The remaining pieces, each time the placeable one of lowest level first (linear time)."""
    import heapq

    done = set(order)
    missing = [sum(1 for u in graph.preds[v] if u not in done) for v in range(graph.n)]
    ready = [(-ev.base_weight[v], v) for v in range(graph.n) if v not in done and missing[v] == 0]
    heapq.heapify(ready)
    rest: list[int] = []
    while ready:
        _, v = heapq.heappop(ready)
        rest.append(v)
        for w in graph.succs[v]:
            missing[w] -= 1
            if missing[w] == 0:
                heapq.heappush(ready, (-ev.base_weight[w], w))
    return rest


class _BoundedSearch:
    """One bounded depth-first search from a state; keeps the best leaf path."""

    def __init__(self, ev: Evaluator, depth: int, deadline: float) -> None:
        self.ev = ev
        self.depth = depth
        self.deadline = deadline
        self.nodes = 0
        self.check = 255 if ev.graph.n < 200 else 7
        self.best: Score | None = None
        self.best_path: list[int] = []
        self._path: list[int] = []

    def children(self, state: Partial) -> list[int]:
        """Placeable pieces, best first by the evaluation of the state they lead to."""
        ev = self.ev
        cands = ev.placeable(state.placed)
        window = 0 if state.in_window == ev.k else state.window

        def key(v: int) -> tuple[int, int, int]:
            return (ev.pred_mask[v] & window != 0, -ev.base_weight[v], v)

        cands.sort(key=key)
        return cands

    def first_choice(self, state: Partial) -> int:
        return self.children(state)[0]

    def run(self, state: Partial) -> None:
        self._visit(state, self.depth)

    def _visit(self, state: Partial, depth: int) -> None:
        self.nodes += 1
        if self.nodes & self.check == 0 and time.perf_counter() > self.deadline:
            raise _OutOfTime
        if depth == 0 or state.length == self.ev.graph.n:
            score = score_of(self.ev, state)
            if self.best is None or score > self.best:
                self.best = score
                self.best_path = list(self._path)
            return
        for v in self.children(state):
            self._path.append(v)
            self._visit(step(self.ev, state, v), depth - 1)
            self._path.pop()
