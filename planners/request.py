"""The plug-in interface of a planner: the request it gets and the protocol it implements.

A planner (built in, like :mod:`kitpipe.planners.kitting`, or a third party's, registered by
an entry point) is a class with ``solve(request: PlanRequest) -> PlannerOutput``; it imports
these types and :mod:`kitpipe.planners.results`, never the pipeline that runs it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any, Protocol

from kitpipe.planners.results import PlannerOutput

if TYPE_CHECKING:
    from kitpipe.pddl import PlanningTask
    from kitpipe.pddl.plain import PlainTask


@dataclass(frozen=True)
class PlanRequest:
    """What a planner gets in its child process: the PDDL files and its limits.

    ``task`` is the files read as kitpipe reads any PDDL (a ``kitpipe.pddl.PlanningTask``)
    and ``problem`` its unified-planning Problem; a planner may use them or read the files
    itself. A planner declaring ``reads_plain = True`` gets ``plain`` instead (a
    ``kitpipe.pddl.plain.PlainTask``; ``task`` and ``problem`` are then None), unless the PDDL
    is outside the plain subset. ``hints`` is what the caller sent for this planner (JSON data,
    for the kitting planner: positions and precedences), or None. ``log`` is where it should
    write its output. Plans are returned in the PDDL symbols of the files.
    """

    domain_path: Path
    problem_path: Path
    timeout_s: float
    memory_mb: int | None
    problem: Any  # unified_planning.model.Problem, or None with ``plain``
    task: PlanningTask | None
    log: IO[str]
    plain: PlainTask | None = None
    hints: Any = None  # JSON data


class Planner(Protocol):
    """A planner: solves one request inside the child process."""

    def solve(self, request: PlanRequest) -> PlannerOutput: ...
