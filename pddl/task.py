"""Planning tasks: a unified-planning problem with its name map, and plans in ontology names.

``build_task(ws, goal, variant=...)`` generates the problem of a workstation and a goal from
the SOAP domain of that variant; ``write_pddl`` writes ``domain.pddl`` and ``problem.pddl``;
``read_pddl`` reads any pair of PDDL files; ``plan_to_steps`` maps a plan back to ontology
names (for the counted encoding: to named parts, in the classical actions' signatures).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from kitpipe.errors import PddlError
from kitpipe.ontology.goal import Goal
from kitpipe.ontology.soap import VARIANTS, load_soap
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import up_adapter
from kitpipe.pddl.names import NameMap
from kitpipe.pddl.problem import CountedParts, diagnose, problem_facts
from kitpipe.pddl.steps import PlanStep

FOREIGN = "pddl"


@dataclass(frozen=True, eq=False)
class PlanningTask:
    """A planning problem ready for a planner, and how to read its plans.

    ``variant`` is "classical", "numeric", "counted" (generated from soap.owl) or "pddl"
    (read from files). ``problem`` is a unified-planning Problem. ``notes``: for a generated
    task, reasons visible in the workstation why no plan can exist (empty if none); for a
    read task, what the reader tidied.
    """

    problem: Any
    names: NameMap
    variant: str
    counted: CountedParts | None = None
    source: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def name(self) -> str:
        return str(self.problem.name)

    @property
    def numeric(self) -> bool:
        return up_adapter.has_numeric_fluents(self.problem)


def build_task(
    ws: Workstation,
    goal: Goal,
    *,
    variant: str = "classical",
    soap_path: str | Path | None = None,
) -> PlanningTask:
    """The planning task of reaching ``goal`` from ``ws``, in one of the SOAP domain variants."""
    if variant not in VARIANTS:
        raise PddlError(f"unknown variant {variant!r}; expected one of {', '.join(VARIANTS)}")
    soap = load_soap(soap_path)
    domain = soap.domain(variant)
    facts = problem_facts(ws, goal, domain)
    counted = facts.counted
    if counted is not None:
        classical = soap.domain("classical")
        signatures = tuple((a.name, tuple(p.name for p in a.parameters)) for a in classical.actions)
        counted = replace(counted, signatures=signatures)
    taken = [t.name for t in domain.types] + [p.name for p in domain.predicates]
    taken += [f.name for f in domain.functions] + [a.name for a in domain.actions]
    names = NameMap.build((name for name, _ in facts.objects), taken=taken)
    problem = up_adapter.domain_to_problem(domain, facts, names)
    return PlanningTask(
        problem=problem,
        names=names,
        variant=variant,
        counted=counted,
        notes=diagnose(ws, goal),
    )


def render_pddl(task: PlanningTask) -> tuple[str, str]:
    """The texts of ``domain.pddl`` and ``problem.pddl``."""
    return up_adapter.render(task.problem)


def write_pddl(task: PlanningTask, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``domain.pddl`` and ``problem.pddl`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    domain_text, problem_text = render_pddl(task)
    try:
        out.mkdir(parents=True, exist_ok=True)
        domain_path, problem_path = out / "domain.pddl", out / "problem.pddl"
        domain_path.write_text(domain_text, encoding="utf-8")
        problem_path.write_text(problem_text, encoding="utf-8")
    except OSError as exc:
        raise PddlError(f"cannot write PDDL: {exc.strerror}", path=out) from None
    return domain_path, problem_path


def read_pddl(domain_path: str | Path, problem_path: str | Path | None = None) -> PlanningTask:
    """A task from PDDL files of any origin (see ``kitpipe.pddl.reader`` for what is tolerated)."""
    from kitpipe.pddl.reader import load_pddl

    return load_pddl(domain_path, problem_path)


def plan_to_steps(task: PlanningTask, plan: Any) -> tuple[PlanStep, ...]:
    """The steps of a unified-planning plan, in ontology names."""
    steps = []
    for action, args in up_adapter.plan_tuples(plan):
        params = up_adapter.action_parameter_names(task.problem, action)
        steps.append(PlanStep(action, tuple(task.names.name(a) for a in args), params))
    if task.variant == "counted":
        from kitpipe.pddl.counted import name_parts

        if task.counted is None:
            raise PddlError("a counted task without its part inventory")
        return name_parts(tuple(steps), task.counted)
    return tuple(steps)


def steps_to_plan(task: PlanningTask, steps: Sequence[PlanStep]) -> Any:
    """The unified-planning plan of steps in ontology names (the inverse of plan_to_steps)."""
    return up_adapter.make_plan(
        task.problem, [(s.action, [task.names.symbol(a) for a in s.args]) for s in steps]
    )


def validate_plan(task: PlanningTask, plan: Any) -> tuple[bool, str]:
    """Whether ``plan`` (a unified-planning plan) solves the task, and why not."""
    return up_adapter.validate(task.problem, plan)
