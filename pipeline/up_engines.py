"""The one adapter between the planning pipeline and unified-planning's engines.

It finds the installed one-shot engines and what each supports, runs one of them on a
problem, reads PDDL files, and validates plans with unified-planning's sequential plan
validator. unified-planning's exceptions are turned into kitpipe's here.
"""

from __future__ import annotations

import importlib
import re
import shutil
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from fractions import Fraction
from functools import cache
from typing import IO, Any

from kitpipe.errors import PlannerError
from kitpipe.planners.results import PlannerOutput, Status, Step


@dataclass(frozen=True)
class KnownEngine:
    """A unified-planning engine kitpipe knows by name, and where it comes from."""

    package: str  # the PyPI distribution
    module: str  # the module that registers it
    needs: str = ""  # an outside program it needs ("java")


# The engines of the unified-planning planner packages (names are exact: "fast-downward").
KNOWN_ENGINES: dict[str, KnownEngine] = {
    "fast-downward": KnownEngine("up-fast-downward", "up_fast_downward"),
    "fast-downward-opt": KnownEngine("up-fast-downward", "up_fast_downward"),
    "lpg": KnownEngine("up-lpg", "up_lpg"),
    "lpg-anytime": KnownEngine("up-lpg", "up_lpg"),
    "lpg-repairer": KnownEngine("up-lpg", "up_lpg"),
    "enhsp": KnownEngine("up-enhsp", "up_enhsp", needs="java"),
    "enhsp-opt": KnownEngine("up-enhsp", "up_enhsp", needs="java"),
    "enhsp-any": KnownEngine("up-enhsp", "up_enhsp", needs="java"),
    "symk": KnownEngine("up-symk", "up_symk"),
    "symk-opt": KnownEngine("up-symk", "up_symk"),
    "pyperplan": KnownEngine("up-pyperplan", "up_pyperplan"),
    "pyperplan-opt": KnownEngine("up-pyperplan", "up_pyperplan"),
    "aries": KnownEngine("up-aries", "up_aries"),
    "kairos": KnownEngine("up-kairos", "up_kairos"),
    "tamer": KnownEngine("up-tamer", "up_tamer"),
    # multi-agent problems only (kitpipe.pddl.up_adapter.multi_agent_problem), not the PDDL
    "fmap": KnownEngine("up-fmap", "up_fmap", needs="java"),
}

# Engines that take the numeric PDDL variant by preference (the others get the classical one).
NUMERIC_FIRST = frozenset({"enhsp", "enhsp-opt", "enhsp-any"})
# Engines that take the temporal variant by preference (durative actions, the makespan). LPG
# and Kairos take it too (`--variant temporal`) but keep the classical variant by default:
# LPG starts a step at the time point another ends on the same lock, which the validator
# refuses; Kairos, anytime, spends its whole time limit on it.
TEMPORAL_FIRST = frozenset({"tamer", "aries"})

# A problem's metric that an engine may ignore: it still plans, only without minimising it
# (Tamer and LPG take no makespan metric; they are given the problem without it).
OPTIONAL_FEATURES = frozenset({"MAKESPAN"})

# Problem features by the summary tag `kitpipe planners` shows for them.
_TAGS: tuple[tuple[str, frozenset[str]], ...] = (
    ("classical", frozenset({"ACTION_BASED"})),
    ("typing", frozenset({"FLAT_TYPING"})),
    ("negative-preconditions", frozenset({"NEGATIVE_CONDITIONS"})),
    ("disjunctive-preconditions", frozenset({"DISJUNCTIVE_CONDITIONS"})),
    ("quantifiers", frozenset({"EXISTENTIAL_CONDITIONS", "UNIVERSAL_CONDITIONS"})),
    ("conditional-effects", frozenset({"CONDITIONAL_EFFECTS"})),
    ("numeric", frozenset({"NUMERIC_FLUENTS", "INT_FLUENTS", "REAL_FLUENTS"})),
    ("action-costs", frozenset({"ACTIONS_COST"})),
    ("temporal", frozenset({"CONTINUOUS_TIME", "DISCRETE_TIME"})),
    ("multi-agent", frozenset({"ACTION_BASED_MULTI_AGENT"})),
)

# Readable names of the features a problem may need (the rest are shown as they are).
FEATURE_NAMES: dict[str, str] = {
    "NEGATIVE_CONDITIONS": "negative preconditions",
    "DISJUNCTIVE_CONDITIONS": "disjunctive preconditions",
    "EXISTENTIAL_CONDITIONS": "existential preconditions",
    "UNIVERSAL_CONDITIONS": "universal preconditions",
    "EQUALITIES": "equality",
    "CONDITIONAL_EFFECTS": "conditional effects",
    "FORALL_EFFECTS": "universal effects",
    "HIERARCHICAL_TYPING": "a type hierarchy",
    "NUMERIC_FLUENTS": "numeric fluents",
    "INT_FLUENTS": "integer fluents",
    "REAL_FLUENTS": "real-valued fluents",
    "INCREASE_EFFECTS": "increase effects",
    "DECREASE_EFFECTS": "decrease effects",
    "SIMPLE_NUMERIC_PLANNING": "simple numeric planning",
    "GENERAL_NUMERIC_PLANNING": "general numeric planning",
    "CONTINUOUS_TIME": "durative actions",
    "ACTIONS_COST": "action costs",
    "ACTION_BASED": "single-agent actions",
    "PLAN_LENGTH": "a plan-length metric",
}


@dataclass(frozen=True)
class EngineInfo:
    """One unified-planning one-shot engine: whether it can run here, and what it accepts."""

    name: str
    available: bool
    reason: str  # why not, when not available
    features: frozenset[str]  # the ProblemKind features it accepts
    optimal: bool  # it guarantees optimal plans
    description: str
    package: str


@contextmanager
def _quiet_imports() -> Iterator[None]:
    # up-lpg imports pkg_resources, which warns on every import.
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*pkg_resources.*")
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        yield


@cache
def _environment() -> Any:
    """unified-planning's global environment, quiet, with every installed engine registered."""
    with _quiet_imports():
        from unified_planning.shortcuts import get_environment

        env = get_environment()
        env.credits_stream = None  # no credits banner for every engine
        try:  # Kairos is only in the factory once registered
            import up_kairos
        except ImportError:
            pass
        else:
            up_kairos.register(env)
        _ = env.factory.engines  # imports every engine package now, with warnings silenced
    return env


def _import_failure(module: str) -> str:
    """Why a planner package's module does not import ("" if it does)."""
    try:
        with _quiet_imports():
            importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name == module:
            return "not installed"
        hint = " (setuptools>=81 removed it: pip install 'setuptools<81')"
        return f"{module} fails to import: {exc}" + (hint if exc.name == "pkg_resources" else "")
    except Exception as exc:  # a broken plugin package must not stop the listing
        return f"{module} fails to import: {type(exc).__name__}: {exc}"
    return ""


def _engine_class(name: str) -> Any:
    env = _environment()
    with _quiet_imports():
        return env.factory.engine(name)


def _is_oneshot(engine: Any) -> bool:
    try:
        return bool(engine.is_oneshot_planner())
    except Exception:  # a third-party engine with a broken class method
        return False


@cache
def discover_engines() -> tuple[EngineInfo, ...]:
    """Every known or installed one-shot engine, available or not (with the reason)."""
    from unified_planning.engines import OptimalityGuarantee

    env = _environment()
    installed = [n for n in env.factory.engines if "[" not in n]  # no meta-engines
    infos: list[EngineInfo] = []
    for name in installed:
        engine = _engine_class(name)
        if not _is_oneshot(engine):
            continue
        known = KNOWN_ENGINES.get(name)
        reason = ""
        if known and known.needs and shutil.which(known.needs) is None:
            reason = f"needs {known.needs}, which is not on PATH"
        infos.append(
            EngineInfo(
                name=name,
                available=not reason,
                reason=reason,
                features=frozenset(engine.supported_kind().features),
                optimal=bool(engine.satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY)),
                description=_first_line(engine.__doc__) or engine.__name__,
                package=known.package if known else engine.__module__.split(".")[0],
            )
        )
    for name, known in KNOWN_ENGINES.items():
        if name in installed:
            continue
        failure = _import_failure(known.module) or "installed, but it registers no such engine"
        if failure == "not installed":
            failure = f"not installed (pip install {known.package})"
        infos.append(EngineInfo(name, False, failure, frozenset(), False, "", known.package))
    return tuple(infos)


def _first_line(doc: str | None) -> str:
    lines = [line.strip() for line in (doc or "").strip().splitlines()]
    return lines[0] if lines else ""


def tags_of(features: frozenset[str], *, optimal: bool) -> tuple[str, ...]:
    """Short names of what an engine supports: classical, numeric, temporal, optimal, ..."""
    tags = [tag for tag, needed in _TAGS if features & needed]
    if optimal:
        tags.append("optimal")
    return tuple(tags)


def missing_features(accepted: frozenset[str], needed: frozenset[str]) -> tuple[str, ...]:
    """The features a problem needs that an engine does not accept, as readable names."""
    from unified_planning.model import ProblemKind

    needed = needed - (OPTIONAL_FEATURES - accepted)
    if ProblemKind(needed) <= ProblemKind(accepted):  # unified-planning's own test
        return ()
    return tuple(sorted(FEATURE_NAMES.get(f, f.lower()) for f in needed - accepted))


# --- problems -----------------------------------------------------------------------------


def problem_features(problem: Any) -> frozenset[str]:
    """The ProblemKind features a unified-planning Problem needs."""
    return frozenset(problem.kind.features)


def has_quality_metric(problem: Any) -> bool:
    return bool(problem.quality_metrics)


# --- running an engine ---------------------------------------------------------------------

_MEMORY_SIGNS = ("MemoryError", "std::bad_alloc", "OutOfMemoryError", "out of memory")


def run_engine(name: str, problem: Any, *, timeout_s: float, log: IO[str]) -> PlannerOutput:
    """Run one unified-planning engine on a problem; the outcome as a PlannerOutput."""
    from unified_planning.engines import OptimalityGuarantee, PlanGenerationResultStatus
    from unified_planning.exceptions import UPException, UPUsageError
    from unified_planning.plans import SequentialPlan, TimeTriggeredPlan
    from unified_planning.shortcuts import OneshotPlanner

    _environment()
    engine_class = _engine_class(name)
    optimal = bool(engine_class.satisfies(OptimalityGuarantee.SOLVED_OPTIMALLY))
    accepted = frozenset(engine_class.supported_kind().features)
    if "REAL_TYPE_DURATIONS" in problem_features(problem) - accepted:
        problem = integer_durations(problem)  # (PDDL functions are read back as reals)
    if problem_features(problem) & OPTIONAL_FEATURES - accepted:
        problem = problem.clone()
        problem.clear_quality_metrics()
    try:
        with _quiet_imports(), _lpg_plan_fix(name), OneshotPlanner(name=name) as planner:
            planner.error_on_failed_checks = True  # refuse a problem it cannot handle
            result = planner.solve(problem, timeout=timeout_s, output_stream=log)
    except UPUsageError as exc:
        return PlannerOutput(Status.UNSUPPORTED, message=str(exc) or "refused the problem")
    except MemoryError:
        return PlannerOutput(Status.MEMORY_LIMIT, message="ran out of memory")
    except UPException as exc:
        return PlannerOutput(Status.PLANNER_ERROR, message=f"{type(exc).__name__}: {exc}")

    for message in result.log_messages or ():
        log.write(f"{message.level.name}: {message.message}\n")
    status = result.status
    S = PlanGenerationResultStatus
    if status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY):
        plan = result.plan
        timing: tuple[tuple[float, float], ...] = ()
        if isinstance(plan, TimeTriggeredPlan):
            timed = sorted(plan.timed_actions, key=lambda t: Fraction(str(t[0])))
            steps = tuple(_step(a) for _, a, _ in timed)
            timing = tuple(
                (float(Fraction(str(start))), float(Fraction(str(d or 0)))) for start, _, d in timed
            )
        elif isinstance(plan, SequentialPlan):
            steps = tuple(_step(a) for a in plan.actions)
        else:
            return PlannerOutput(
                Status.PLANNER_ERROR,
                message=f"returned a {type(plan).__name__}, not a sequential or timed plan",
            )
        # An optimal engine's plan is length-optimal on a problem without another metric.
        proven = optimal and (status is S.SOLVED_OPTIMALLY or not has_quality_metric(problem))
        solved = Status.SOLVED_OPTIMALLY if proven else Status.SOLVED
        return PlannerOutput(solved, steps, timing=timing)
    if status is S.UNSOLVABLE_PROVEN:
        return PlannerOutput(Status.UNSOLVABLE, message="proven unsolvable")
    if status is S.UNSOLVABLE_INCOMPLETELY:
        return PlannerOutput(
            Status.UNSOLVABLE, message="the planner gave up: its search found no plan, no proof"
        )
    if status is S.TIMEOUT:
        return PlannerOutput(Status.TIMEOUT, message=f"no plan within {timeout_s:g} s")
    if status is S.MEMOUT:
        return PlannerOutput(Status.MEMORY_LIMIT, message="ran out of memory")
    if status is S.UNSUPPORTED_PROBLEM:
        return PlannerOutput(Status.UNSUPPORTED, message="the planner refused the problem")
    return PlannerOutput(Status.PLANNER_ERROR, message=f"the planner reported {status.name}")


def integer_durations(problem: Any) -> Any:
    """The problem with its duration functions as integer fluents, when they are used only in
    durations and every value of theirs is a whole number (as in kitpipe's temporal variant,
    which counts milliseconds): a PDDL file does not say that a function is an integer, so
    unified-planning's reader makes it real, and Aries takes integer durations only. The
    same problem otherwise."""
    from unified_planning.model import DurativeAction, Problem
    from unified_planning.shortcuts import IntType

    durative = [a for a in problem.actions if isinstance(a, DurativeAction)]
    in_durations = set()
    for action in durative:
        for bound in (action.duration.lower, action.duration.upper):
            if bound.is_fluent_exp():
                in_durations.add(bound.fluent())
    used_elsewhere = set(problem.fluents) - set(problem.get_static_fluents())  # not static
    candidates = {f for f in in_durations if f.type.is_real_type() and f not in used_elsewhere}
    values = problem.explicit_initial_values
    for key, value in values.items():
        if key.fluent() in candidates and not (
            value.is_constant() and Fraction(str(value.constant_value())).denominator == 1
        ):
            candidates.discard(key.fluent())
    defaults = problem.fluents_defaults
    for f in list(candidates):
        default = defaults.get(f)
        if default is not None and Fraction(str(default.constant_value())).denominator != 1:
            candidates.discard(f)
    if not candidates:
        return problem
    env = problem.environment
    em = env.expression_manager
    new_fluent = {f: type(f)(f.name, IntType(), f.signature, env) for f in candidates}
    out = Problem(problem.name, env)
    for f in problem.fluents:
        g = new_fluent.get(f, f)
        default = defaults.get(f)
        if default is not None and f in new_fluent:
            default = em.Int(int(Fraction(str(default.constant_value()))))
        out.add_fluent(g, default_initial_value=default)
    out.add_objects(problem.all_objects)
    for action in problem.actions:
        if isinstance(action, DurativeAction):
            action = action.clone()
            bound = action.duration.lower
            if bound == action.duration.upper and bound.is_fluent_exp():
                fluent = bound.fluent()
                if fluent in new_fluent:
                    action.set_fixed_duration(new_fluent[fluent](*bound.args))
        out.add_action(action)
    for key, value in values.items():
        fluent = key.fluent()
        if fluent in new_fluent:
            key = new_fluent[fluent](*key.args)
            value = em.Int(int(Fraction(str(value.constant_value()))))
        out.set_initial_value(key, value)
    for goal in problem.goals:
        out.add_goal(goal)
    for metric in problem.quality_metrics:
        out.add_quality_metric(metric)
    return out


@contextmanager
def _lpg_plan_fix(name: str) -> Iterator[None]:
    """For the LPG engines: LPG-td writes a timed plan's steps as ``0.0003: (PICK R1 P1)
    [2.0000])``, with a stray ")" after the duration, which up-lpg 0.1.3's reader refuses; the
    plan file loses that ")" before up-lpg reads it. Other engines are left alone."""
    if not name.startswith("lpg"):
        yield
        return
    try:
        from up_lpg import lpg_planner
    except ImportError:
        yield
        return
    engine = lpg_planner.LPGEngine
    original = engine._plan_from_file

    def plan_from_file(self: Any, problem: Any, plan_filename: str, get_item_named: Any) -> Any:
        with open(plan_filename, encoding="utf-8") as f:
            text = f.read()
        fixed = re.sub(r"\]\)\s*$", "]", text, flags=re.M)
        if fixed != text:
            with open(plan_filename, "w", encoding="utf-8") as f:
                f.write(fixed)
        return original(self, problem, plan_filename, get_item_named)

    engine._plan_from_file = plan_from_file
    try:
        yield
    finally:
        engine._plan_from_file = original


def looks_like_memory_exhaustion(log_text: str) -> bool:
    """Whether a planner's output says it ran out of memory."""
    return any(sign in log_text for sign in _MEMORY_SIGNS)


def _step(action: Any) -> Step:
    args = []
    for p in action.actual_parameters:
        args.append(p.object().name if p.is_object_exp() else str(p))
    return (action.action.name, *args)


# --- validation ----------------------------------------------------------------------------


def validate_steps(
    problem: Any, steps: tuple[Step, ...], timing: tuple[tuple[float, float], ...] = ()
) -> tuple[bool, str]:
    """Check a plan against its problem with unified-planning's sequential plan validator, or,
    with ``timing`` ((start, duration) of each step), its time-triggered plan validator.

    Returns (valid, reason); the reason names the first step that fails or the unmet goals.
    """
    from unified_planning.exceptions import UPTypeError
    from unified_planning.plans import ActionInstance, SequentialPlan
    from unified_planning.shortcuts import PlanValidator

    env = _environment()
    actions = {a.name.lower(): a for a in problem.actions}
    objects = {o.name.lower(): o for o in problem.all_objects}
    instances = []
    for index, step in enumerate(steps, start=1):
        action = actions.get(step[0].lower())
        if action is None:
            return False, f"step {index}: no action named {step[0]!r}"
        if len(step) - 1 != len(action.parameters):
            return False, f"step {index}: {step[0]} takes {len(action.parameters)} arguments"
        args = []
        for arg in step[1:]:
            obj = objects.get(arg.lower())
            if obj is None:
                return False, f"step {index}: no object named {arg!r}"
            args.append(obj)
        try:
            instances.append(ActionInstance(action, tuple(args)))
        except UPTypeError as exc:  # an argument of the wrong type
            return False, f"step {index}: {exc}"
    if timing:
        return _validate_timed(problem, instances, timing)
    plan = SequentialPlan(instances, environment=env)
    with PlanValidator(name="sequential_plan_validator") as validator:
        return _verdict(validator, problem, plan, with_log=False)


def _validate_timed(
    problem: Any, instances: list[Any], timing: tuple[tuple[float, float], ...]
) -> tuple[bool, str]:
    from unified_planning.plans import TimeTriggeredPlan
    from unified_planning.shortcuts import PlanValidator

    if len(timing) != len(instances):
        return False, f"{len(timing)} step times for {len(instances)} steps"
    timed = [
        (Fraction(str(start)), action, Fraction(str(duration)))
        for (start, duration), action in zip(timing, instances, strict=True)
    ]
    plan = TimeTriggeredPlan(timed, environment=problem.environment)
    _environment()
    with PlanValidator(problem_kind=problem.kind, plan_kind=plan.kind) as validator:
        return _verdict(validator, problem, plan, with_log=True)


def _verdict(validator: Any, problem: Any, plan: Any, *, with_log: bool) -> tuple[bool, str]:
    """(valid, why not) from a unified-planning validator on ``plan``; ``with_log``: the
    validator's messages added to the reason."""
    from unified_planning.engines import ValidationResultStatus

    validator.skip_checks = True  # it refuses problems with undefined numeric fluents
    try:
        result = validator.validate(problem, plan)
    except Exception as exc:  # the validator raises on plans that break its typing
        return False, f"the validator refused the plan: {type(exc).__name__}: {exc}"
    if result.status is ValidationResultStatus.VALID:
        return True, ""
    reason = result.reason.name.lower().replace("_", " ") if result.reason else "invalid"
    where = f" at {result.inapplicable_action}" if result.inapplicable_action is not None else ""
    said = "; ".join(m.message for m in result.log_messages or ()) if with_log else ""
    return False, f"{reason}{where}" + (f" ({said})" if said else "")


def engine_info(name: str) -> EngineInfo:
    """One engine's information; PlannerError if unified-planning has no engine by that name."""
    for info in discover_engines():
        if info.name == name:
            return info
    raise PlannerError(f"unified-planning has no one-shot engine named {name!r}", name=name)
