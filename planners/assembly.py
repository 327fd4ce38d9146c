"""The assembly sequencing algorithms as planner plug-ins.

Each class takes a planner request whose problem is one of the assembly domains
(:mod:`kitpipe.assembly.pddl`), sequences it with its algorithm and returns the plan in the
problem's PDDL symbols. Any other problem is ``unsupported``. The sequencers are imported
inside ``solve``, which only ever runs inside the planner's process.
"""

from __future__ import annotations

from typing import ClassVar

from kitpipe.planners.request import PlanRequest
from kitpipe.planners.results import PlannerOutput, Status


class _AssemblyPlanner:
    algorithm: ClassVar[str] = ""
    description: ClassVar[str] = ""
    variant: ClassVar[str] = "classical"
    features: ClassVar[frozenset[str] | None] = None  # it checks the problem itself
    optimal: ClassVar[bool] = False
    domain: ClassVar[str] = "assembly"  # made for the assembly domains only

    @staticmethod
    def unavailable_reason() -> str:
        return ""

    def solve(self, request: PlanRequest) -> PlannerOutput:
        from kitpipe.assembly.pddl import is_assembly_problem, plan_steps, structure_from_problem
        from kitpipe.assembly.solve import sequence

        problem = request.problem
        if not is_assembly_problem(problem):
            return PlannerOutput(Status.UNSUPPORTED, message="not an assembly problem")
        structure, robots = structure_from_problem(problem)
        result = sequence(
            structure,
            algorithm=self.algorithm,
            robots=max(1, len(robots)),
            time_limit_s=max(0.1, 0.9 * request.timeout_s),
        )
        request.log.write(
            f"{self.algorithm}: {result.num_windows} windows, lower bound {result.lower_bound:g}, "
            f"{result.time_s:.3f} s, status {result.status}\n"
        )
        if result.status == Status.TIMEOUT:
            return PlannerOutput(Status.TIMEOUT, message="no sequence within the time limit")
        steps = plan_steps(result.windows, robots=robots)
        proven = result.optimal and self.algorithm != "distance"
        status = Status.SOLVED_OPTIMALLY if proven else Status.SOLVED
        message = (
            "optimal windows proven" if proven else f"lower bound {result.lower_bound:g} windows"
        )
        return PlannerOutput(status, steps, message)


class IhsPlanner(_AssemblyPlanner):
    """Iterated Heuristic Search (Vera, Maza, Ollero) for assembly sequencing."""

    algorithm = "ihs"
    description = "assembly: Iterated Heuristic Search (the seed paper's IHS)"


class BacktrackingPlanner(_AssemblyPlanner):
    """Backtracking+ (the seed paper's baseline): every valid sequence, in heuristic order."""

    algorithm = "backtracking"
    description = "assembly: Backtracking+ (the seed paper's baseline)"


class AstarPlanner(_AssemblyPlanner):
    """A* over assembly states, fewest k-robot windows."""

    algorithm = "astar"
    description = "assembly: A* for the fewest k-robot windows"
    optimal = True


class OptimalPlanner(_AssemblyPlanner):
    """Optimal k-robot windows: Coffman–Graham, Hu, list scheduling, bounds, CP-SAT."""

    algorithm = "optimal"
    description = "assembly: optimal k-robot windows (Coffman–Graham / Hu / CP-SAT)"
    optimal = True
