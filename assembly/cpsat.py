"""CP-SAT (OR-Tools) models for the assembly problems; the only module that imports ortools.

Windows: a time-indexed model. ``x[v, t]`` says piece v is in window t, for t in the range
its depth and height allow under the horizon (the best known schedule minus one window).
Each piece is in one window, each window holds at most k pieces, and a piece is in a
window only if each of its supports was in an earlier one (aggregated form:
``sum_{t' <= t} x[v, t'] <= sum_{t' < t} x[u, t']``). The objective is the number of windows.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from kitpipe.assembly.model import Graph
from kitpipe.errors import SequencingError

MAX_CELLS = 400_000  # piece-window Booleans beyond which no model is built


@dataclass(frozen=True)
class CpSatWindows:
    windows: tuple[tuple[int, ...], ...]
    lower_bound: int
    optimal: bool


def solve_windows(
    graph: Graph,
    k: int,
    *,
    upper: Sequence[Sequence[int]],
    lower_bound: int,
    time_limit_s: float = 10.0,
    workers: int = 2,
) -> CpSatWindows:
    """Improve the schedule ``upper`` (or prove it optimal) within the time limit."""
    try:
        from ortools.sat.python import cp_model
    except ImportError as exc:  # pragma: no cover - ortools is a dependency
        raise SequencingError(f"OR-Tools is not installed ({exc})") from None

    best = tuple(tuple(w) for w in upper)
    horizon = len(best) - 1  # look for a schedule with fewer windows
    if horizon < lower_bound or horizon <= 0:
        return CpSatWindows(best, len(best), True)
    n = graph.n
    model = cp_model.CpModel()
    first = [graph.depth[v] - 1 for v in range(n)]
    last = [horizon - graph.height[v] for v in range(n)]
    if any(first[v] > last[v] for v in range(n)):
        return CpSatWindows(best, len(best), True)
    cells = sum(last[v] - first[v] + 1 for v in range(n))
    if cells > MAX_CELLS or cells * max(1, graph.num_edges) // max(1, n) > MAX_CELLS * 4:
        return CpSatWindows(best, lower_bound, False)  # too large a model to build here
    x: dict[tuple[int, int], cp_model.IntVar] = {}
    for v in range(n):
        for t in range(first[v], last[v] + 1):
            x[v, t] = model.new_bool_var(f"x{v}_{t}")
        model.add_exactly_one(x[v, t] for t in range(first[v], last[v] + 1))
    for t in range(horizon):
        in_t = [x[v, t] for v in range(n) if (v, t) in x]
        if len(in_t) > k:
            model.add(sum(in_t) <= k)
    for v in range(n):
        for u in graph.preds[v]:
            # v placed by window t  =>  u placed by window t - 1
            for t in range(first[v], last[v] + 1):
                v_by_t = [x[v, s] for s in range(first[v], t + 1)]
                u_before = [x[u, s] for s in range(first[u], min(last[u], t - 1) + 1)]
                model.add(sum(v_by_t) <= sum(u_before))
    # used[t]: window t holds a piece; windows are used as a prefix
    used = [model.new_bool_var(f"used{t}") for t in range(horizon)]
    for t in range(horizon):
        for v in range(n):
            if (v, t) in x:
                model.add_implication(x[v, t], used[t])
        if t:
            model.add_implication(used[t], used[t - 1])
    model.add(sum(used) >= lower_bound)
    model.minimize(sum(used))
    # hint: the known schedule, truncated (it is one window too long, so a partial hint)
    for t, window in enumerate(best):
        for v in window:
            if (v, t) in x:
                model.add_hint(x[v, t], 1)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = max(0.01, time_limit_s)
    solver.parameters.num_workers = workers
    status = solver.solve(model)
    if status == cp_model.INFEASIBLE:
        return CpSatWindows(best, len(best), True)
    if status in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        windows: list[list[int]] = [[] for _ in range(horizon)]
        for (v, t), var in x.items():
            if solver.value(var):
                windows[t].append(v)
        found = tuple(tuple(sorted(w)) for w in windows if w)
        bound = max(lower_bound, int(-(-solver.best_objective_bound // 1)))
        return CpSatWindows(
            found, bound if status != cp_model.OPTIMAL else len(found), status == cp_model.OPTIMAL
        )
    # UNKNOWN: no better schedule found in time
    return CpSatWindows(best, lower_bound, False)
