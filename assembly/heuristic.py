"""The paper's evaluation of (partial) sequences, shared by IHS and Backtracking+.

The evaluation conciliates, in this order of importance:

1. precedences: every placed piece rests only on pieces placed before it (a sequence that
   breaks one is worthless);
2. the parallelism criterion: the sequence is cut into consecutive windows of k pieces (one
   per robot); a window counts when no piece in it rests on another piece of the same window;
3. base first: sequences that place the pieces of the base (low levels of the structure)
   earlier are valued higher;
4. (tie-break) how many pieces are placeable after the sequence, so that the next window can
   be filled.

Scores are tuples compared lexicographically, so each criterion only breaks ties of the
previous one.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from kitpipe.assembly.model import Graph

Score = tuple[int, int, int, int]


@dataclass(frozen=True)
class Evaluator:
    """Bit-mask form of a graph with the paper's evaluation for k robots."""

    graph: Graph
    k: int
    pred_mask: tuple[int, ...]
    base_weight: tuple[int, ...]  # higher for lower levels

    @classmethod
    def of(cls, graph: Graph, k: int) -> Evaluator:
        masks = tuple(sum(1 << u for u in graph.preds[v]) for v in range(graph.n))
        top = max(graph.depth, default=1)
        return cls(graph, max(1, k), masks, tuple(top - d for d in graph.depth))

    def placeable(self, placed: int) -> list[int]:
        """Pieces not yet placed whose supports are all placed."""
        masks = self.pred_mask
        return [
            v for v in range(self.graph.n) if not placed >> v & 1 and masks[v] & placed == masks[v]
        ]

    def evaluate(self, order: Sequence[int]) -> Score:
        """The score of a (partial or complete) sequence."""
        masks = self.pred_mask
        placed = 0
        broken = 0
        good_windows = 0
        base = 0
        n = len(order)
        for start in range(0, n, self.k):
            window = order[start : start + self.k]
            if len(window) < self.k and n < self.graph.n:
                # an unfinished window of a partial sequence: judged when it is complete
                for v in window:
                    broken += masks[v] & placed != masks[v]
                    placed |= 1 << v
                continue
            window_mask = 0
            clean = True
            for v in window:
                if masks[v] & placed != masks[v]:
                    broken += 1
                if masks[v] & window_mask:
                    clean = False
                window_mask |= 1 << v
                placed |= 1 << v
            good_windows += clean
        for position, v in enumerate(order):
            base += self.base_weight[v] * (self.graph.n - position)
        return (-broken, good_windows, base, len(self.placeable(placed)))

    def windows_upper_bound(self) -> int:
        """Most clean windows a complete sequence can have (every window clean)."""
        return -(-self.graph.n // self.k)


@dataclass(frozen=True)
class Partial:
    """Incremental evaluation state of a partial sequence (see :meth:`Evaluator.step`)."""

    placed: int = 0
    window: int = 0  # mask of the pieces in the current (unfinished) window
    in_window: int = 0  # how many pieces the current window holds
    clean: bool = True  # no dependency inside the current window so far
    good: int = 0  # finished clean windows
    base: int = 0
    length: int = 0


def step(ev: Evaluator, state: Partial, v: int) -> Partial:
    """The state after placing piece v (which must be placeable)."""
    window, in_window, clean, good = state.window, state.in_window, state.clean, state.good
    if in_window == ev.k:
        window, in_window, clean = 0, 0, True
    if ev.pred_mask[v] & window:
        clean = False
    window |= 1 << v
    in_window += 1
    if in_window == ev.k and clean:
        good += 1
    base = state.base + ev.base_weight[v] * (ev.graph.n - state.length)
    return Partial(state.placed | 1 << v, window, in_window, clean, good, base, state.length + 1)


def score_of(ev: Evaluator, state: Partial, *, lookahead: bool = True) -> Score:
    """The evaluation of a state, equal to ``Evaluator.evaluate`` of its sequence."""
    good = state.good
    if state.length == ev.graph.n and 0 < state.in_window < ev.k and state.clean:
        good += 1
    ahead = len(ev.placeable(state.placed)) if lookahead else 0
    return (0, good, state.base, ahead)
