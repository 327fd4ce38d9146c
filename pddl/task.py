"""Planning tasks: a problem with its name map, and plans in ontology names.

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

from kitpipe import files
from kitpipe.errors import PddlError
from kitpipe.ontology.goal import Goal
from kitpipe.ontology.soap import VARIANTS, Domain, PredicateLiteral, load_soap
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl.names import NameMap, pddl_symbol
from kitpipe.pddl.problem import CountedParts, ProblemFacts, diagnose, problem_facts
from kitpipe.pddl.steps import Plan, PlanStep
from kitpipe.pddl.temporal import TemporalFacts, temporal_facts

FOREIGN = "pddl"
TEMPORAL = "temporal"
#: the variants build_task generates: soap.owl's domains, and the temporal one made from its
#: classical domain (kitpipe.pddl.temporal)
TASK_VARIANTS = (*VARIANTS, TEMPORAL)


@dataclass(frozen=True, eq=False)
class PlanningTask:
    """A planning problem ready for a planner, and how to read its plans.

    ``variant`` is "classical", "numeric", "counted" (generated from soap.owl), "temporal"
    (soap.owl's classical domain as durative actions, ``timing`` saying how they are timed)
    or "pddl" (read from files). A generated task keeps its SOAP ``domain`` and its
    ``facts``, from which its PDDL is written without unified-planning; ``problem``, the
    unified-planning Problem, is built the first time it is asked for. ``notes``: for a
    generated task, reasons visible in the workstation why no plan can exist (empty if none);
    for a read task, what the reader tidied.
    """

    names: NameMap
    variant: str
    counted: CountedParts | None = None
    source: tuple[str, ...] = ()
    notes: tuple[str, ...] = field(default=())
    domain: Domain | None = None
    facts: ProblemFacts | None = None
    up_problem: Any = field(default=None, repr=False)
    timing: TemporalFacts | None = None

    @property
    def problem(self) -> Any:
        """The unified-planning Problem (built on first use for a generated task)."""
        if self.up_problem is None:
            if self.domain is None or self.facts is None:
                raise PddlError("a planning task with neither a problem nor its facts")
            from kitpipe.pddl import up_adapter

            if self.timing is not None:
                problem = up_adapter.temporal_problem(
                    self.domain, self.facts, self.names, self.timing
                )
            else:
                problem = up_adapter.domain_to_problem(self.domain, self.facts, self.names)
            object.__setattr__(self, "up_problem", problem)
        return self.up_problem

    @property
    def name(self) -> str:
        return self.facts.name if self.facts is not None else str(self.problem.name)

    @property
    def numeric(self) -> bool:
        if self.domain is not None:
            return self.domain.is_numeric
        from kitpipe.pddl import up_adapter

        return up_adapter.has_numeric_fluents(self.problem)

    def parameters(self, action: str) -> tuple[str, ...]:
        """The parameter names of an action of the task."""
        if self.domain is not None:
            try:
                return tuple(p.name for p in self.domain.action(action.lower()).parameters)
            except KeyError:
                raise PddlError(f"the problem has no action {action!r}", name=action) from None
        from kitpipe.pddl import up_adapter

        return up_adapter.action_parameter_names(self.problem, action)


def without_idle_actions(domain: Domain, init: Sequence[tuple[str, tuple[str, ...]]]) -> Domain:
    """The domain without the actions no plan from ``init`` can ever take: those that need a
    fact of a predicate that the initial state has none of and no action makes true (such as
    the recovery actions, take-part-from-table with no part on a table)."""
    held = {pred for pred, _ in init}
    actions = list(domain.actions)
    while True:
        added = {
            e.predicate
            for a in actions
            for e in a.effects
            if isinstance(e, PredicateLiteral) and e.positive
        }
        keep = [
            a
            for a in actions
            if all(
                c.predicate in held or c.predicate in added
                for c in a.preconditions
                if isinstance(c, PredicateLiteral) and c.positive
            )
        ]
        if len(keep) == len(actions):
            break
        actions = keep
    return (
        domain if len(actions) == len(domain.actions) else replace(domain, actions=tuple(actions))
    )


def build_task(
    ws: Workstation,
    goal: Goal,
    *,
    variant: str = "classical",
    soap_path: str | Path | None = None,
) -> PlanningTask:
    """The planning task of reaching ``goal`` from ``ws``, in one of the SOAP domain variants
    (or the temporal one, made from the classical domain)."""
    if variant not in TASK_VARIANTS:
        raise PddlError(f"unknown variant {variant!r}; expected one of {', '.join(TASK_VARIANTS)}")
    soap = load_soap(soap_path)
    domain = soap.domain("classical" if variant == TEMPORAL else variant)
    facts = problem_facts(ws, goal, domain)
    domain = without_idle_actions(domain, facts.init)
    timing = None
    if variant == TEMPORAL:
        facts = replace(facts, name=f"{ws.name}-{TEMPORAL}")
        timing = temporal_facts(ws, domain, facts)
    counted = facts.counted
    if counted is not None:
        classical = soap.domain("classical")
        signatures = tuple((a.name, tuple(p.name for p in a.parameters)) for a in classical.actions)
        counted = replace(counted, signatures=signatures)
    if pddl_symbol(facts.name) != facts.name.lower():
        raise PddlError(f"the problem name {facts.name!r} is not a valid PDDL symbol")
    taken = [t.name for t in domain.types] + [p.name for p in domain.predicates]
    taken += [f.name for f in domain.functions] + [a.name for a in domain.actions]
    taken += timing.names() if timing is not None else []
    names = NameMap.build((name for name, _ in facts.objects), taken=taken)
    numeric = ((fn_name, args) for fn_name, args, _ in facts.numeric_init)
    for pred_name, args in (*facts.init, *numeric, *facts.goal):  # every fact names objects
        for arg in args:
            if not names.has_name(arg):
                raise PddlError(
                    f"({pred_name} {' '.join(args)}) names {arg!r}, which is no object of the "
                    "problem",
                    name=arg,
                )
    return PlanningTask(
        names=names,
        variant=variant,
        counted=counted,
        notes=diagnose(ws, goal),
        domain=domain,
        facts=facts,
        timing=timing,
    )


def render_pddl(task: PlanningTask) -> tuple[str, str]:
    """The texts of ``domain.pddl`` and ``problem.pddl`` (for a generated task, kitpipe's own
    writer, which writes what unified-planning's writer does, in time linear in the task; for
    the temporal variant, unified-planning's writer: PDDL 2.1 durative actions)."""
    if task.domain is not None and task.facts is not None and task.timing is None:
        from kitpipe.pddl import plain

        return plain.render(task.domain, task.facts, task.names)
    from kitpipe.pddl import up_adapter

    return up_adapter.render(task.problem)


def write_pddl(task: PlanningTask, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``domain.pddl`` and ``problem.pddl`` into ``out_dir``; return their paths."""
    out = Path(out_dir)
    domain_text, problem_text = render_pddl(task)
    try:
        out.mkdir(parents=True, exist_ok=True)
        domain_path, problem_path = out / "domain.pddl", out / "problem.pddl"
        files.write_text(domain_path, domain_text)
        files.write_text(problem_path, problem_text)
    except OSError as exc:
        raise PddlError(f"cannot write PDDL: {exc.strerror}", path=out) from None
    return domain_path, problem_path


def read_pddl(domain_path: str | Path, problem_path: str | Path | None = None) -> PlanningTask:
    """A task from PDDL files of any origin (see ``kitpipe.pddl.reader`` for what is tolerated)."""
    from kitpipe.pddl.reader import load_pddl

    return load_pddl(domain_path, problem_path)


def plan_to_steps(task: PlanningTask, plan: Any) -> Plan:
    """The plan of a unified-planning plan, in ontology names."""
    from kitpipe.pddl import up_adapter

    return symbol_steps_to_steps(task, up_adapter.plan_tuples(plan))


def symbol_steps_to_steps(task: PlanningTask, plan: Sequence[tuple[str, Sequence[str]]]) -> Plan:
    """The plan of steps given as (action, argument symbols), in ontology names, each step
    with its action's parameter names."""
    steps = []
    for i, (action, args) in enumerate(plan, 1):
        try:
            params = task.parameters(action)
        except PddlError as exc:
            raise PddlError(f"step {i}: {exc.message}", name=action) from None
        if len(params) != len(args):
            raise PddlError(f"step {i}: {action} takes {len(params)} arguments, got {len(args)}")
        steps.append(PlanStep(action, tuple(task.names.name(a) for a in args), params))
    if task.variant == "counted":
        from kitpipe.pddl.counted import name_parts

        if task.counted is None:
            raise PddlError("a counted task without its part inventory")
        return Plan(name_parts(tuple(steps), task.counted))
    return Plan(tuple(steps))


def steps_to_plan(task: PlanningTask, steps: Sequence[PlanStep]) -> Any:
    """The unified-planning plan of steps in ontology names (the inverse of plan_to_steps)."""
    from kitpipe.pddl import up_adapter

    return up_adapter.make_plan(
        task.problem, [(s.action, [task.names.symbol(a) for a in s.args]) for s in steps]
    )


def validate_plan(task: PlanningTask, plan: Any) -> tuple[bool, str]:
    """Whether ``plan`` (a unified-planning plan) solves the task, and why not."""
    from kitpipe.pddl import up_adapter

    return up_adapter.validate(task.problem, plan)
