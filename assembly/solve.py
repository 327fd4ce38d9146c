"""One verb for every sequencing algorithm: ``sequence(structure, algorithm=..., robots=...)``.

Whatever the algorithm, the result is a complete sequence that respects every precedence
(checked before it is returned), cut into k-robot windows. ``lower_bound`` and ``optimal``
refer to the number of windows, except for ``distance``, where they refer to the travel cost.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

from kitpipe.assembly.model import (
    Graph,
    PieceId,
    Structure,
    check_windows,
    greedy_windows,
    violations,
)
from kitpipe.errors import SequencingError
from kitpipe.status import Status

ALGORITHMS = ("ihs", "backtracking", "astar", "optimal", "distance")


@dataclass(frozen=True)
class SequenceResult:
    """A sequencing outcome. ``status`` in kitpipe's vocabulary: ``solved_optimally`` (the
    windows, or for ``distance`` the travel cost, proven optimal), ``solved`` (a sequence, none
    proven) or ``timeout`` (no sequence within the time limit); ``limit_reached``: the time limit
    cut the search short (a sequence may still be given)."""

    sequence: tuple[PieceId, ...]
    robots: int
    windows: tuple[tuple[PieceId, ...], ...]
    lower_bound: float
    optimal: bool
    algorithm: str
    time_s: float
    status: Status = Status.SOLVED
    limit_reached: bool = False
    cost: float | None = None  # travel cost (distance criterion)
    stats: tuple[tuple[str, float], ...] = field(default=())

    @property
    def num_windows(self) -> int:
        return len(self.windows)

    def to_json(self) -> dict[str, object]:
        """The ``kitpipe sequence --json`` object (exactly these keys)."""
        lb: float = self.lower_bound
        return {
            "sequence": list(self.sequence),
            "robots": self.robots,
            "windows": [list(w) for w in self.windows],
            "num_windows": self.num_windows,
            "lower_bound": int(lb) if float(lb).is_integer() else lb,
            "optimal": self.optimal,
            "algorithm": self.algorithm,
            "time_s": round(self.time_s, 6),
        }


def sequence(
    structure: Structure,
    *,
    algorithm: str = "optimal",
    robots: int = 2,
    time_limit_s: float = 10.0,
    bound: int | None = None,
) -> SequenceResult:
    """Sequence the structure's pieces with the named algorithm (see ``ALGORITHMS``)."""
    if algorithm not in ALGORITHMS:
        raise SequencingError(
            f"unknown algorithm {algorithm!r}; expected one of {', '.join(ALGORITHMS)}"
        )
    if robots < 1:
        raise SequencingError(f"the number of robots must be at least 1, not {robots}")
    graph = structure.graph
    if graph.n == 0:  # nothing to place: the empty sequence, trivially optimal
        return SequenceResult(
            (),
            robots,
            (),
            0,
            True,
            algorithm,
            0.0,
            status=Status.SOLVED_OPTIMALLY,
            cost=0.0 if algorithm == "distance" else None,
        )
    start = time.perf_counter()
    limit_reached = False
    sequenced = True  # a sequence was found
    cost: float | None = None
    stats: list[tuple[str, float]] = []
    windows_idx: list[list[int]]
    if algorithm == "optimal":
        from kitpipe.assembly.windows import optimal_windows

        outcome = optimal_windows(graph, robots, time_limit_s=time_limit_s)
        windows_idx = [list(w) for w in outcome.windows]
        lower: float = outcome.lower_bound
        optimal = outcome.optimal
        limit_reached = not optimal
    elif algorithm == "astar":
        from kitpipe.assembly.astar import astar
        from kitpipe.assembly.windows import best_heuristic, level_lower_bound

        found = astar(graph, robots=robots, time_limit_s=time_limit_s)
        stats.append(("expanded", found.expanded))
        if found.windows is not None:
            windows_idx = [list(w) for w in found.windows]
            lower, optimal = len(windows_idx), True
        else:  # out of time: the best list schedule, with the bound A* reached
            windows_idx = best_heuristic(graph, robots)[0]
            lower = max(found.lower_bound, level_lower_bound(graph, robots))
            optimal = lower >= len(windows_idx)
            limit_reached = True
    elif algorithm in ("ihs", "backtracking"):
        from kitpipe.assembly.windows import level_lower_bound

        order = _search_order(graph, algorithm, robots, time_limit_s, bound, stats)
        if order is None:  # not even one complete sequence within the time limit
            sequenced, limit_reached = False, True
            order = []
        elif dict(stats).get("timed_out", 0) or not dict(stats).get("complete", 1):
            limit_reached = True  # IHS finished greedily, or Backtracking+ did not finish
        windows_idx = greedy_windows(graph, order, robots)
        lower = level_lower_bound(graph, robots)
        optimal = bool(order) and len(windows_idx) <= lower
    else:  # distance
        from kitpipe.assembly.distance import solve_distance

        dist = solve_distance(structure, time_limit_s=time_limit_s)
        windows_idx = greedy_windows(graph, list(dist.order), robots)
        lower, optimal, cost = dist.lower_bound, dist.optimal, dist.cost
    elapsed = time.perf_counter() - start
    order_idx = [v for w in windows_idx for v in w]
    # every result is checked: a broken precedence here is a bug, never an output
    if sequenced:
        if len(order_idx) != graph.n or violations(graph, order_idx):
            raise SequencingError(f"internal error: {algorithm} produced an invalid sequence")
        check_windows(graph, windows_idx, robots)
    ids = structure.ids
    return SequenceResult(
        sequence=tuple(ids[v] for v in order_idx),
        robots=robots,
        windows=tuple(tuple(ids[v] for v in w) for w in windows_idx),
        lower_bound=lower,
        optimal=optimal,
        algorithm=algorithm,
        time_s=elapsed,
        status=(Status.SOLVED_OPTIMALLY if optimal else Status.SOLVED)
        if sequenced
        else Status.TIMEOUT,
        limit_reached=limit_reached,
        cost=cost,
        stats=tuple(stats),
    )


def _search_order(
    graph: Graph,
    algorithm: str,
    robots: int,
    time_limit_s: float,
    bound: int | None,
    stats: list[tuple[str, float]],
) -> list[int] | None:
    if algorithm == "ihs":
        from kitpipe.assembly.ihs import ihs

        run = ihs(graph, robots=robots, time_limit_s=time_limit_s, bound=bound)
        stats.extend(
            [
                ("iterations", run.iterations),
                ("bound", run.max_bound),
                ("nodes", run.nodes),
                ("timed_out", float(run.timed_out)),
            ]
        )
        return list(run.order)
    from kitpipe.assembly.backtracking import backtracking

    bt = backtracking(graph, robots=robots, time_limit_s=time_limit_s)
    stats.extend([("nodes", bt.nodes), ("leaves", bt.leaves), ("complete", float(bt.complete))])
    return list(bt.order) if bt.order is not None else None
