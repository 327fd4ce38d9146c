"""Solve a PDDL problem with a named planner: check it can take it, run it isolated, validate.

``solve_pddl(problem, planner=..., timeout_s=...) -> PlanResult`` is the verb. The problem is
a :class:`PddlProblem`: the two PDDL texts as a planner gets them, read once here so that
syntax errors are reported with file and line before any planner starts.
"""

from __future__ import annotations

import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from kitpipe.errors import PddlError, PlannerError
from kitpipe.pipeline import registry
from kitpipe.pipeline.isolation import OnWait, run_isolated
from kitpipe.planners.results import PlannerOutput, PlanResult, Status, Step

if TYPE_CHECKING:
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask

if TYPE_CHECKING:
    from kitpipe.pddl import Plan, PlanningTask

DEFAULT_PLANNER = "fast-downward"
DEFAULT_TIMEOUT_S = 60.0
DEFAULT_MEMORY_MB = 4096


@dataclass(frozen=True)
class PddlProblem:
    """A PDDL domain and problem as text, with what the problem needs from a planner.

    ``features`` are unified-planning's ProblemKind feature names, worked out on first use
    (from ``task`` when the problem was generated, else by reading the texts), since only the
    planners that declare what they accept need them; ``size`` is the number of objects (the x
    axis of comparisons unless a caller gives a better one, such as kits).
    """

    name: str
    domain_text: str
    problem_text: str
    size: int
    variant: str = ""
    domain_path: str = ""
    problem_path: str = ""
    notes: tuple[str, ...] = ()  # what the reader tidied (an unused requirement dropped, ...)
    kind: frozenset[str] | None = None
    task: PlanningTask | None = field(default=None, repr=False, compare=False)
    #: JSON data for planners that take it (the kitting planner: world positions of objects
    #: and placement precedences, which the PDDL does not state)
    hints: Any = field(default=None, repr=False, compare=False)

    @property
    def features(self) -> frozenset[str]:
        if self.kind is None:
            from kitpipe.pipeline.up_engines import problem_features

            task = self.task
            if task is None:
                from kitpipe.pddl import parse_pddl

                task = parse_pddl(self.domain_text, self.problem_text)
            object.__setattr__(self, "kind", problem_features(task.problem))
        assert self.kind is not None
        return self.kind

    def __getstate__(self) -> dict[str, Any]:
        # the task stays behind: a worker that needs the features reads the texts
        return {**self.__dict__, "task": None}


def load_pddl_problem(domain_path: Path, problem_path: Path, *, name: str = "") -> PddlProblem:
    """Read a PDDL domain and problem file; PddlError (with file and line) if unreadable."""
    texts = []
    for path in (domain_path, problem_path):
        try:
            texts.append(path.read_text(encoding="utf-8-sig"))
        except FileNotFoundError:
            raise PddlError("no such file", path=path) from None
        except (OSError, UnicodeDecodeError) as exc:
            raise PddlError(f"cannot read PDDL file: {exc}", path=path) from None
    return pddl_problem(
        texts[0],
        texts[1],
        name=name or problem_path.stem,
        domain_path=str(domain_path),
        problem_path=str(problem_path),
    )


def pddl_problem(
    domain_text: str,
    problem_text: str,
    *,
    name: str,
    size: int | None = None,
    variant: str = "",
    domain_path: str = "",
    problem_path: str = "",
) -> PddlProblem:
    """A PddlProblem from PDDL texts, read once to check them and find what they need."""
    from kitpipe.pddl import parse_pddl
    from kitpipe.pipeline.up_engines import problem_features

    task = parse_pddl(
        domain_text,
        problem_text,
        domain_path=domain_path or "domain.pddl",
        problem_path=problem_path or "problem.pddl",
    )
    return PddlProblem(
        name=name,
        domain_text=domain_text,
        problem_text=problem_text,
        kind=problem_features(task.problem),
        size=size if size is not None else len(task.problem.all_objects),
        variant=variant,
        domain_path=domain_path,
        problem_path=problem_path,
        notes=task.notes,
    )


def check_planner(name: str) -> registry.PlannerSpec:
    """The planner of that name, if it can run here; PlannerError saying why not otherwise."""
    spec = registry.get_planner(name)
    if not spec.available:
        raise PlannerError(f"planner {name} is not available: {spec.reason}", name=name)
    return spec


def lacks(spec: registry.PlannerSpec, problem: PddlProblem) -> tuple[str, ...]:
    """The features of the problem the planner declares it lacks (empty when it declares none:
    then the problem's features are not even worked out)."""
    return () if spec.features is None else spec.missing(problem.features)


def unsupported_result(spec: registry.PlannerSpec, problem: PddlProblem) -> PlanResult | None:
    """The ``unsupported`` result if the planner declares it lacks a feature the problem needs."""
    missing = lacks(spec, problem)
    if not missing:
        return None
    return PlanResult(
        status=Status.UNSUPPORTED,
        planner=spec.name,
        message=f"{spec.name} cannot take {', '.join(missing)}",
        variant=problem.variant,
        capable=registry.capable_planners(problem.features, exclude=spec.name),
    )


def solve_pddl(
    problem: PddlProblem,
    *,
    planner: str = DEFAULT_PLANNER,
    timeout_s: float = DEFAULT_TIMEOUT_S,
    memory_mb: int | None = DEFAULT_MEMORY_MB,
    on_wait: OnWait | None = None,
) -> PlanResult:
    """Plan with one planner in a child process; the validated outcome as a PlanResult.

    ``on_wait(phase, seconds)`` is called while the child runs (see ``run_isolated``)."""
    spec = check_planner(planner)
    refused = unsupported_result(spec, problem)
    if refused is not None:
        return refused
    return run_spec(spec, problem, timeout_s=timeout_s, memory_mb=memory_mb, on_wait=on_wait)


def run_spec(
    spec: registry.PlannerSpec,
    problem: PddlProblem,
    *,
    timeout_s: float,
    memory_mb: int | None,
    on_wait: OnWait | None = None,
) -> PlanResult:
    """Run an available planner on a problem it declares it can take (no checks here)."""
    outcome = run_isolated(
        spec.name,
        spec.target,
        problem.domain_text,
        problem.problem_text,
        timeout_s=timeout_s,
        memory_mb=memory_mb,
        plain=spec.reads_plain,
        hints=problem.hints,
        on_wait=on_wait,
    )
    output = outcome.output
    status = output.status
    capable: tuple[str, ...] = ()
    if status is Status.UNSUPPORTED:
        capable = registry.capable_planners(problem.features, exclude=spec.name)
    failed = status in (Status.PLANNER_ERROR, Status.MEMORY_LIMIT)
    return PlanResult(
        status=status,
        planner=spec.name,
        steps=output.steps if status.has_plan or status is Status.INVALID_PLAN else (),
        time_s=outcome.time_s,
        valid=outcome.valid and status.has_plan,
        message=output.message,
        variant=problem.variant,
        capable=capable,
        log_tail=outcome.log_tail if failed else "",
        schedule=output.schedule if status.has_plan and outcome.valid else None,
        makespan=output.makespan if status.has_plan or status is Status.INVALID_PLAN else None,
    )


# --- kitting problems generated from a workstation and a goal --------------------------------


@dataclass(frozen=True)
class KittingProblem:
    """A generated kitting task and the PDDL a planner gets for it."""

    task: PlanningTask
    pddl: PddlProblem


def kitting_problem(
    ws: Workstation, goal: Goal, *, variant: str, name: str = "", size: int = 0
) -> KittingProblem:
    """The planning task of a workstation and a goal in one PDDL variant, as PDDL text."""
    from kitpipe.pddl import build_task, render_pddl
    from kitpipe.planners.kitting import workstation_hints

    task = build_task(ws, goal, variant=variant)
    domain_text, problem_text = render_pddl(task)
    hints = workstation_hints(task, ws, goal).to_json()
    pddl = PddlProblem(
        name=name or task.name,
        domain_text=domain_text,
        problem_text=problem_text,
        size=size or len(goal.kits),
        variant=variant,
        task=task,
        hints=hints,
    )
    return KittingProblem(task, pddl)


def kitting_problem_for(
    spec: registry.PlannerSpec, ws: Workstation, goal: Goal, *, variant: str = "", name: str = ""
) -> KittingProblem:
    """The kitting problem in the variant a planner takes: ``variant`` if given, else its own,
    else the other one if it lacks a feature of its own."""
    if variant:
        return kitting_problem(ws, goal, variant=variant, name=name)
    first = kitting_problem(ws, goal, variant=spec.variant, name=name)
    if not lacks(spec, first.pddl):
        return first
    for other in ("classical", "numeric"):
        if other != spec.variant:
            second = kitting_problem(ws, goal, variant=other, name=name)
            if not lacks(spec, second.pddl):
                return second
    return first


def ontology_plan(task: PlanningTask, result: PlanResult) -> Plan:
    """A kitting plan's steps with the workstation's object names instead of PDDL symbols,
    each step keeping its action's parameter names (the interpreter reads ``step.arg(...)``)."""
    from kitpipe.pddl.task import symbol_steps_to_steps

    return symbol_steps_to_steps(task, [(s[0], s[1:]) for s in result.steps])


def plan_task(
    task: PlanningTask,
    *,
    workstation: Workstation | None = None,
    goal: Goal | None = None,
    validate: bool = True,
) -> tuple[PlannerOutput, float, float]:
    """Plan a kitpipe PlanningTask with the ``kitting`` planner, in this process; (outcome,
    planner seconds, validation seconds).

    With the workstation and goal it was built from, picks follow world positions and parts
    resting on parts come after them. Every plan is checked by unified-planning's validator
    (``validate=False`` skips that, for measurements only); a refused plan is ``invalid_plan``.
    """
    from kitpipe.pipeline.up_engines import validate_steps
    from kitpipe.planners.kitting import kitting_output, workstation_hints

    start = time.perf_counter()
    hints = (
        workstation_hints(task, workstation, goal)
        if workstation is not None and goal is not None
        else None
    )
    output = kitting_output(task.problem, hints=hints)
    planned = time.perf_counter() - start
    if not validate or not output.status.has_plan:
        return output, planned, 0.0
    start = time.perf_counter()
    valid, reason = validate_steps(task.problem, output.steps)
    checked = time.perf_counter() - start
    if not valid:
        output = PlannerOutput(Status.INVALID_PLAN, output.steps, f"validator: {reason}")
    return output, planned, checked


# --- plans from elsewhere ------------------------------------------------------------------


def check_plan(
    domain_text: str,
    problem_text: str,
    steps: tuple[Step, ...],
    *,
    domain_path: str = "domain.pddl",
    problem_path: str = "problem.pddl",
) -> tuple[bool, str]:
    """Whether ``steps`` (in PDDL symbols) are a valid plan of the problem, and why not: by
    kitpipe's plain validator where the PDDL is in its subset, else unified-planning's."""
    from kitpipe.pddl import plain

    try:
        task = plain.read(
            domain_text, problem_text, domain_path=domain_path, problem_path=problem_path
        )
    except plain.Unsupported:
        from kitpipe.pddl import parse_pddl
        from kitpipe.pipeline import up_engines

        problem = parse_pddl(
            domain_text, problem_text, domain_path=domain_path, problem_path=problem_path
        ).problem
        return up_engines.validate_steps(problem, steps)
    return plain.validate(task, steps)


@dataclass(frozen=True)
class PlanCheck:
    """A plan file read and checked against a problem: its steps (PDDL symbols), whether it
    is a plan of the problem, and if not why, with the plan file's line of the first invalid
    step (None: the plan as a whole, e.g. a goal it does not reach)."""

    path: str
    steps: tuple[Step, ...]
    valid: bool
    reason: str = ""
    line: int | None = None

    def error(self) -> PddlError:
        return PddlError(
            f"not a plan of the problem: {self.reason}", path=self.path, line=self.line
        )


def check_plan_file(path: str | Path, problem: PddlProblem) -> PlanCheck:
    """A plan file written by any planner (``kitpipe.pddl.plans``), checked against
    ``problem``; an unreadable file is a PddlError naming its line."""
    from kitpipe.pddl.plans import read_plan_file

    lines = read_plan_file(path)
    steps = tuple(line.symbols for line in lines)
    valid, reason = check_plan(problem.domain_text, problem.problem_text, steps)
    found = re.match(r"step (\d+)\b", reason)
    index = int(found[1]) if found else 0
    line = lines[index - 1].line if 0 < index <= len(lines) else None
    return PlanCheck(str(path), steps, valid, reason, None if valid else line)


def read_external_plan(path: str | Path, problem: PddlProblem) -> tuple[Step, ...]:
    """A plan file written by any planner, validated against ``problem``; an error naming the
    plan file and the line of its first invalid step if it is not a plan of it."""
    checked = check_plan_file(path, problem)
    if not checked.valid:
        raise checked.error()
    return checked.steps
