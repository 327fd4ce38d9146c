"""Backtracking+: the paper's baseline.

A complete depth-first backtracking over placeable pieces, each node's children ordered by
the same heuristic as IHS. Like IHS it looks for the best sequence by the paper's
evaluation, so it visits every valid sequence (the linear extensions of the precedences);
this is why it explodes with the size of the structure. Within the time limit it returns the
best sequence seen, and says whether the enumeration finished (then the result is the best).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

from kitpipe.assembly.heuristic import Evaluator, Partial, Score, score_of, step
from kitpipe.assembly.model import Graph


@dataclass(frozen=True)
class BacktrackingOutcome:
    order: tuple[int, ...] | None  # None when no complete sequence was reached in time
    complete: bool  # the whole tree was enumerated
    nodes: int
    leaves: int


class _OutOfTime(Exception):
    pass


def backtracking(
    graph: Graph,
    *,
    robots: int = 2,
    time_limit_s: float = 10.0,
    stop_when_perfect: bool = False,
) -> BacktrackingOutcome:
    """Enumerate valid sequences in heuristic order; keep the best by the evaluation.

    With ``stop_when_perfect`` the search stops at the first sequence whose windows are all
    free of dependencies (an improvement over the paper, off by default).
    """
    ev = Evaluator.of(graph, robots)
    search = _Search(ev, time.perf_counter() + max(0.0, time_limit_s), stop_when_perfect)
    try:
        search.visit(Partial())
        complete = True
    except _OutOfTime:
        complete = False
    except _Perfect:
        complete = True
    order = tuple(search.best_path) if search.best is not None else None
    return BacktrackingOutcome(order, complete, search.nodes, search.leaves)


class _Perfect(Exception):
    pass


class _Search:
    def __init__(self, ev: Evaluator, deadline: float, stop_when_perfect: bool) -> None:
        self.ev = ev
        self.deadline = deadline
        self.stop = stop_when_perfect
        self.perfect = ev.windows_upper_bound()
        self.nodes = 0
        self.leaves = 0
        self.best: Score | None = None
        self.best_path: list[int] = []
        self.path: list[int] = []

    def visit(self, root: Partial) -> None:
        """Depth-first over placeable pieces (an explicit stack: structures can be deep)."""
        ev = self.ev
        n = ev.graph.n
        check = 1023 if n < 200 else 15
        stack: list[tuple[Partial, list[int], int]] = [(root, self.children(root), 0)]
        self.nodes += 1
        while stack:
            state, children, i = stack[-1]
            if i == len(children):
                stack.pop()
                if self.path:
                    self.path.pop()
                continue
            stack[-1] = (state, children, i + 1)
            v = children[i]
            child = step(ev, state, v)
            self.path.append(v)
            self.nodes += 1
            if self.nodes & check == 0 and time.perf_counter() > self.deadline:
                raise _OutOfTime
            if child.length == n:
                self.leaf(child)
                self.path.pop()
                continue
            stack.append((child, self.children(child), 0))

    def children(self, state: Partial) -> list[int]:
        ev = self.ev
        window = 0 if state.in_window == ev.k else state.window
        out = ev.placeable(state.placed)
        out.sort(key=lambda v: (ev.pred_mask[v] & window != 0, -ev.base_weight[v], v))
        return out

    def leaf(self, state: Partial) -> None:
        self.leaves += 1
        score = score_of(self.ev, state, lookahead=False)
        if self.best is None or score > self.best:
            self.best = score
            self.best_path = list(self.path)
            if self.stop and score[1] == self.perfect:
                raise _Perfect
