"""The one module of ``kitpipe.pddl`` that talks to unified-planning.

It turns a SOAP domain and the facts of a problem into a unified-planning ``Problem``, writes
and reads PDDL with unified-planning's writer and reader, builds and validates plans, and turns
unified-planning's exceptions into PddlError.
"""

from __future__ import annotations

import contextlib
import io
import warnings
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, TypeAlias

import pyparsing
import unified_planning.model as upm
from unified_planning.engines.plan_validator import SequentialPlanValidator
from unified_planning.exceptions import UPException
from unified_planning.io import PDDLReader, PDDLWriter
from unified_planning.plans import ActionInstance, SequentialPlan
from unified_planning.shortcuts import (
    GE,
    GT,
    LE,
    LT,
    BoolType,
    DurativeAction,
    EndTiming,
    Equals,
    IntType,
    Not,
    OpenTimeInterval,
    Problem,
    RealType,
    StartTiming,
    UserType,
    get_environment,
)

from kitpipe.errors import PddlError
from kitpipe.ontology.soap import (
    Action,
    Domain,
    FunctionTerm,
    NumericCondition,
    NumericEffect,
    PredicateLiteral,
)
from kitpipe.pddl.names import NameMap, pddl_symbol
from kitpipe.pddl.problem import ProblemFacts
from kitpipe.pddl.temporal import IDLE, TemporalFacts, deleted, free_predicate

UpProblem: TypeAlias = Any  # unified_planning.model.Problem
UpPlan: TypeAlias = Any  # unified_planning.plans.SequentialPlan

with warnings.catch_warnings():  # some engine packages warn on import (pkg_resources)
    warnings.simplefilter("ignore")
    get_environment().credits_stream = None


@contextlib.contextmanager
def up_errors(what: str, *, path: str | Path | None = None) -> Iterator[None]:
    """Turn unified-planning's exceptions inside the block into PddlError."""
    try:
        yield
    except UPException as exc:
        raise PddlError(f"{what}: {exc or type(exc).__name__}", path=path) from None


def _check_symbol(name: str, what: str) -> str:
    if pddl_symbol(name) != name.lower():
        raise PddlError(f"the {what} name {name!r} is not a valid PDDL symbol", name=name)
    return name


def _types_and_predicates(
    domain: Domain,
) -> tuple[dict[str, UserType], dict[str, upm.Fluent]]:
    """The domain's types, and its predicates as Boolean fluents (by name), not yet added."""
    types = {t.name: UserType(_check_symbol(t.name, "type")) for t in domain.types}
    fluents: dict[str, upm.Fluent] = {}
    for pred in domain.predicates:
        params = {p.name: types[p.type.name] for p in pred.parameters}
        fluents[pred.name] = upm.Fluent(_check_symbol(pred.name, "predicate"), BoolType(), **params)
    return types, fluents


def domain_to_problem(domain: Domain, facts: ProblemFacts, names: NameMap) -> UpProblem:
    """A unified-planning Problem: the SOAP domain's actions and the problem's facts."""
    with up_errors(f"cannot build the {domain.variant} problem"):
        problem = Problem(_check_symbol(facts.name, "problem"))
        types, fluents = _types_and_predicates(domain)
        for fluent in fluents.values():
            problem.add_fluent(fluent, default_initial_value=False)
        for fn in domain.functions:
            params = {p.name: types[p.type.name] for p in fn.parameters}
            fluents[fn.name] = upm.Fluent(_check_symbol(fn.name, "function"), RealType(), **params)
            problem.add_fluent(fluents[fn.name], default_initial_value=0)
        for action in domain.actions:
            problem.add_action(_action(action, types, fluents))
        objects: dict[str, upm.Object] = {}
        for name, type_name in facts.objects:
            objects[name] = upm.Object(names.symbol(name), types[type_name])
            problem.add_object(objects[name])

        def ground(fluent: str, args: Sequence[str]) -> upm.FNode:
            # build_task has checked that every fact names objects of the problem
            return fluents[fluent](*(objects[a] for a in args))

        for pred_name, args in facts.init:
            problem.set_initial_value(ground(pred_name, args), True)
        for fn_name, args, value in facts.numeric_init:
            problem.set_initial_value(ground(fn_name, args), value)
        for pred_name, args in facts.goal:
            problem.add_goal(ground(pred_name, args))
    return problem


def _action(action: Action, types: dict[str, upm.Type], fluents: dict[str, upm.Fluent]) -> Any:
    params = {p.name: types[p.type.name] for p in action.parameters}
    up_action = upm.InstantaneousAction(_check_symbol(action.name, "action"), **params)
    var = {p.name: up_action.parameter(p.name) for p in action.parameters}

    def term(t: FunctionTerm | float) -> Any:
        if isinstance(t, FunctionTerm):
            return fluents[t.function](*(var[a] for a in t.args))
        return t

    for pre in action.preconditions:
        if isinstance(pre, PredicateLiteral):
            atom = fluents[pre.predicate](*(var[a] for a in pre.args))
            up_action.add_precondition(atom if pre.positive else Not(atom))
        elif isinstance(pre, NumericCondition):
            compare = {"<": LT, "<=": LE, ">": GT, ">=": GE, "=": Equals}[pre.comparator]
            up_action.add_precondition(compare(term(pre.left), term(pre.right)))
    for eff in action.effects:
        if isinstance(eff, PredicateLiteral):
            up_action.add_effect(fluents[eff.predicate](*(var[a] for a in eff.args)), eff.positive)
        elif isinstance(eff, NumericEffect):
            target, value = term(eff.target), term(eff.value)
            if eff.operator == "increase":
                up_action.add_increase_effect(target, value)
            elif eff.operator == "decrease":
                up_action.add_decrease_effect(target, value)
            else:
                up_action.add_effect(target, value)
    return up_action


def temporal_problem(
    domain: Domain, facts: ProblemFacts, names: NameMap, timing: TemporalFacts
) -> UpProblem:
    """The temporal variant's Problem: the classical domain's actions as durative actions
    timed as ``kitpipe.pddl.temporal`` says, the makespan as the metric."""
    from unified_planning.model.metrics import MinimizeMakespan

    with up_errors("cannot build the temporal problem"):
        problem = Problem(_check_symbol(facts.name, "problem"))
        types, fluents = _types_and_predicates(domain)
        fluents[IDLE] = upm.Fluent(IDLE, BoolType(), robot=types["Robot"])
        for type_name in {a.place_type for a in timing.actions if a.place_type}:
            name = free_predicate(type_name)
            fluents[name] = upm.Fluent(name, BoolType(), **{type_name.lower(): types[type_name]})
        for fluent in fluents.values():
            problem.add_fluent(fluent, default_initial_value=False)
        by_action = {a.name: a for a in domain.actions}
        # the predicates some action deletes: only their facts can be taken away meanwhile
        changed = {pred for a in domain.actions for pred, _ in deleted(a)}
        for timed in timing.actions:
            action = by_action[timed.action]
            duration = None
            if timed.keyed:
                params = {p: types[_param_type(action, p)] for p in timed.keyed}
                duration = upm.Fluent(
                    _check_symbol(timed.action + "-duration", "function"), IntType(), **params
                )
                problem.add_fluent(duration, default_initial_value=1)
                fluents[duration.name] = duration
            problem.add_action(_durative(action, timed, types, fluents, duration, changed))
        objects: dict[str, upm.Object] = {}
        for name, type_name in facts.objects:
            objects[name] = upm.Object(names.symbol(name), types[type_name])
            problem.add_object(objects[name])

        def ground(fluent: str, args: Sequence[str]) -> upm.FNode:
            return fluents[fluent](*(objects[a] for a in args))

        for pred_name, args in (*facts.init, *timing.init):
            if pred_name in fluents:
                problem.set_initial_value(ground(pred_name, args), True)
        for fn_name, args, ms in timing.durations:
            problem.set_initial_value(ground(fn_name, args), ms)
        for pred_name, args in facts.goal:
            problem.add_goal(ground(pred_name, args))
        problem.add_quality_metric(MinimizeMakespan())
    return problem


def _param_type(action: Action, name: str) -> str:
    return next(p.type.name for p in action.parameters if p.name == name)


def _durative(
    action: Action,
    timed: Any,
    types: dict[str, upm.Type],
    fluents: dict[str, upm.Fluent],
    duration: upm.Fluent | None,
    changed: set[str],
) -> Any:
    params = {p.name: types[p.type.name] for p in action.parameters}
    up_action = DurativeAction(_check_symbol(action.name, "action"), **params)
    var = {p.name: up_action.parameter(p.name) for p in action.parameters}
    if duration is None:
        up_action.set_fixed_duration(1)
    else:
        up_action.set_fixed_duration(duration(*(var[p] for p in timed.keyed)))
    start, end, during = StartTiming(), EndTiming(), OpenTimeInterval(StartTiming(), EndTiming())
    gone = deleted(action)
    locks = []
    if timed.robot:
        locks.append(fluents[IDLE](var[timed.robot]))
    if timed.place:
        locks.append(fluents[free_predicate(timed.place_type)](var[timed.place]))
    for lock in locks:
        up_action.add_condition(start, lock)
        up_action.add_effect(start, lock, False)
        up_action.add_effect(end, lock, True)
    for pre in action.preconditions:
        if not isinstance(pre, PredicateLiteral):
            continue
        atom = fluents[pre.predicate](*(var[a] for a in pre.args))
        up_action.add_condition(start, atom if pre.positive else Not(atom))
        kept = (pre.predicate, pre.args) not in gone
        if pre.positive and kept and pre.predicate in changed:
            up_action.add_condition(during, atom)
    for eff in action.effects:
        if isinstance(eff, PredicateLiteral):
            atom = fluents[eff.predicate](*(var[a] for a in eff.args))
            up_action.add_effect(end if eff.positive else start, atom, eff.positive)
    return up_action


# ---- PDDL text ------------------------------------------------------------------------------


def render(problem: UpProblem) -> tuple[str, str]:
    """The PDDL domain and problem texts of a problem (unified-planning's writer)."""
    with up_errors("cannot write PDDL"):
        writer = PDDLWriter(problem)
        domain, prob = writer.get_domain(), writer.get_problem()
        for obj in problem.all_objects:
            if writer.get_pddl_name(obj) != obj.name:
                raise PddlError(
                    f"the PDDL writer renamed {obj.name!r} to {writer.get_pddl_name(obj)!r}",
                    name=obj.name,
                )
    return domain, prob


def parse(domain_text: str, problem_text: str | None, *, path: str | None = None) -> UpProblem:
    """A Problem from PDDL texts (unified-planning's reader); errors become PddlError."""
    with up_errors("cannot read PDDL", path=path):
        reader = PDDLReader()
        try:
            return reader.parse_problem_string(domain_text, problem_text)
        except pyparsing.ParseBaseException as exc:
            raise PddlError(
                f"{exc.msg} (found {_found(exc)})", path=path, line=exc.lineno, column=exc.col
            ) from None
        except SyntaxError as exc:
            raise PddlError(f"cannot read PDDL: {exc.msg or exc}", path=path) from None
        except RecursionError:
            raise PddlError("cannot read PDDL: forms nested too deeply", path=path) from None
        except (KeyError, ValueError, TypeError, AttributeError, IndexError) as exc:
            # the grammar passed, the translation failed (for example an undeclared name)
            raise PddlError(f"cannot read PDDL: {type(exc).__name__}: {exc}", path=path) from None


def _found(exc: pyparsing.ParseBaseException) -> str:
    rest = exc.line[exc.col - 1 :].split() if exc.line else []
    return repr(rest[0]) if rest else "the end of the line"


def object_symbols(problem: UpProblem) -> list[str]:
    return [o.name for o in problem.all_objects]


def has_numeric_fluents(problem: UpProblem) -> bool:
    return any(not f.type.is_bool_type() for f in problem.fluents)


# ---- plans ----------------------------------------------------------------------------------


def plan_tuples(plan: UpPlan) -> list[tuple[str, tuple[str, ...]]]:
    """(action name, argument symbols) of each step of a sequential plan."""
    out = []
    for ai in plan.actions:
        out.append((ai.action.name, tuple(str(p) for p in ai.actual_parameters)))
    return out


def action_parameter_names(problem: UpProblem, action: str) -> tuple[str, ...]:
    with up_errors(f"no action {action!r}"):
        return tuple(p.name for p in problem.action(action).parameters)


def make_plan(problem: UpProblem, steps: Sequence[tuple[str, Sequence[str]]]) -> UpPlan:
    """A sequential plan of the problem from (action name, argument symbols) steps."""
    actions = []
    for i, (name, args) in enumerate(steps, 1):
        if not problem.has_action(name):
            raise PddlError(f"step {i}: the problem has no action {name!r}", name=name)
        action = problem.action(name)
        if len(args) != len(action.parameters):
            raise PddlError(
                f"step {i}: {name} takes {len(action.parameters)} arguments, got {len(args)}",
                name=name,
            )
        with up_errors(f"step {i}"):
            params = [problem.object(a) for a in args]
            actions.append(ActionInstance(action, params))
    return SequentialPlan(actions)


def parse_plan_text(problem: UpProblem, text: str) -> UpPlan:
    """A plan from its text (``(action arg ...)`` per line, as planners print them)."""
    with up_errors("cannot read the plan"):
        plan = PDDLReader().parse_plan_string(problem, text)
    if not isinstance(plan, SequentialPlan):
        raise PddlError("the plan is not sequential")
    return plan


def validate(problem: UpProblem, plan: UpPlan) -> tuple[bool, str]:
    """Whether the plan is valid for the problem, and why not (unified-planning's validator)."""
    with up_errors("cannot validate the plan"):
        validator = SequentialPlanValidator()
        result = validator.validate(problem, plan)
    valid = result.status.name == "VALID"
    reason = (
        ""
        if valid
        else str(result.reason or "")
        + (f": {result.inapplicable_action}" if result.inapplicable_action is not None else "")
    )
    return valid, reason


def solve_here(problem: UpProblem, engine: str, *, timeout_s: float = 60.0) -> UpPlan | None:
    """Solve in this process with a named unified-planning engine (tests and benchmarks only;
    kitpipe's pipeline runs planners in their own processes).

    The engine runs in a private working directory: Fast Downward writes ``output.sas`` into the
    current one, where two runs at once would read each other's task.
    """
    import tempfile

    from unified_planning.shortcuts import OneshotPlanner

    with (
        tempfile.TemporaryDirectory(prefix="kitpipe-solve-") as workdir,
        contextlib.chdir(workdir),
        up_errors(f"planner {engine}"),
        OneshotPlanner(name=engine) as planner,
    ):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            result = planner.solve(problem, timeout=timeout_s)
    plan = result.plan
    return plan if isinstance(plan, SequentialPlan) else None


# ---- the multi-agent problem ----------------------------------------------------------------

ROBOT_TYPE = "Robot"


def multi_agent_problem(domain: Domain, facts: ProblemFacts, names: NameMap) -> Any:
    """The problem as a unified-planning ``MultiAgentProblem``: one agent per robot (named by
    the robot's symbol). A predicate whose first parameter is the robot becomes a private
    fluent of each agent, without that parameter (what it holds, its end effector, the part it
    found); every other predicate is the shared environment's. Each agent has the SOAP actions
    without their robot parameter; an action without a robot (create-kit) belongs to every
    agent. ``domain`` is the classical one."""
    from unified_planning.model.multi_agent import Agent, MultiAgentProblem
    from unified_planning.shortcuts import Dot

    with up_errors("cannot build the multi-agent problem"):
        problem = MultiAgentProblem(_check_symbol(facts.name + "-agents", "problem"))
        types = {t.name: UserType(_check_symbol(t.name, "type")) for t in domain.types}
        private: dict[str, upm.Fluent] = {}
        shared: dict[str, upm.Fluent] = {}
        for pred in domain.predicates:
            params = [(p.name, types[p.type.name]) for p in pred.parameters]
            if pred.parameters and pred.parameters[0].type.name == ROBOT_TYPE:
                private[pred.name] = upm.Fluent(pred.name, BoolType(), **dict(params[1:]))
            else:
                shared[pred.name] = upm.Fluent(pred.name, BoolType(), **dict(params))
                problem.ma_environment.add_fluent(shared[pred.name], default_initial_value=False)
        actions = [_agent_action(a, types, private, shared) for a in domain.actions]
        robots = [name for name, t in facts.objects if t == ROBOT_TYPE]
        agents = {}
        for robot in robots:
            agent = Agent(names.symbol(robot), problem)
            for fluent in private.values():
                agent.add_private_fluent(fluent, default_initial_value=False)
            for action in actions:
                agent.add_action(action)
            problem.add_agent(agent)
            agents[robot] = agent
        objects: dict[str, upm.Object] = {}
        for name, type_name in facts.objects:
            if type_name != ROBOT_TYPE:
                objects[name] = upm.Object(names.symbol(name), types[type_name])
                problem.add_object(objects[name])
        for pred_name, args in facts.init:
            if pred_name in private:
                atom = private[pred_name](*(objects[a] for a in args[1:]))
                problem.set_initial_value(Dot(agents[args[0]], atom), True)
            else:
                problem.set_initial_value(shared[pred_name](*(objects[a] for a in args)), True)
        for pred_name, args in facts.goal:
            problem.add_goal(shared[pred_name](*(objects[a] for a in args)))
    return problem


def _agent_action(
    action: Action,
    types: dict[str, upm.Type],
    private: dict[str, upm.Fluent],
    shared: dict[str, upm.Fluent],
) -> Any:
    robot = next((p.name for p in action.parameters if p.type.name == ROBOT_TYPE), "")
    params = {p.name: types[p.type.name] for p in action.parameters if p.name != robot}
    up_action = upm.InstantaneousAction(_check_symbol(action.name, "action"), **params)
    var = {name: up_action.parameter(name) for name in params}

    def atom(lit: PredicateLiteral) -> Any:
        if lit.predicate in private:
            return private[lit.predicate](*(var[a] for a in lit.args[1:]))
        return shared[lit.predicate](*(var[a] for a in lit.args))

    for pre in action.preconditions:
        if isinstance(pre, PredicateLiteral):
            up_action.add_precondition(atom(pre) if pre.positive else Not(atom(pre)))
    for eff in action.effects:
        if isinstance(eff, PredicateLiteral):
            up_action.add_effect(atom(eff), eff.positive)
    return up_action


def agent_plan_steps(
    domain: Domain, plan: Any, names: NameMap
) -> list[tuple[str, tuple[str, ...]]]:
    """(action, argument symbols) of each step of a multi-agent plan (a partial-order plan is
    taken in one of its orders), the agent's robot put back as the robot argument."""
    from unified_planning.plans import PartialOrderPlan

    if isinstance(plan, PartialOrderPlan):
        instances = list(next(iter(plan.all_sequential_plans())).actions)
    else:
        instances = list(plan.actions)
    out = []
    for ai in instances:
        action = domain.action(ai.action.name)
        given = iter(str(p) for p in ai.actual_parameters)
        args = []
        for p in action.parameters:
            if p.type.name == ROBOT_TYPE:
                if ai.agent is None:
                    raise PddlError(f"a step of {action.name} without its agent")
                args.append(ai.agent.name)
            else:
                args.append(next(given))
        out.append((action.name, tuple(args)))
    return out
