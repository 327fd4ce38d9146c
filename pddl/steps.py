"""Plans in ontology names (what the later stages read): a :class:`Plan` of :class:`PlanStep`\\ s,
each step keeping the names of its action's parameters.

``soap_step(action, args)`` names a step's arguments by the signature of its action in the SOAP
ontology (``soap.owl``, the classical domain, whose signatures every kitting plan is given
in); ``soap_plan(steps)`` does it for a whole plan. An action soap.owl does not define, or a
step with another number of arguments than the action's parameters, is a PddlError naming
the step.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass
from typing import Protocol, overload

from kitpipe.errors import PddlError


class StepLike(Protocol):
    """A plan step as given: an action and its arguments (and the parameters' names, if known)."""

    @property
    def action(self) -> str: ...

    @property
    def args(self) -> tuple[str, ...]: ...


@dataclass(frozen=True, slots=True)
class PlanStep:
    """One plan step in ontology names: ``action`` with ``args`` for ``params``."""

    action: str
    args: tuple[str, ...]
    params: tuple[str, ...] = ()

    def arg(self, param: str) -> str:
        """The argument given for a parameter (by its SOAP name, e.g. ``"part"``)."""
        try:
            return self.args[self.params.index(param)]
        except ValueError:
            raise PddlError(f"{self.action} has no parameter {param!r}", name=self.action) from None

    def as_list(self) -> list[str]:
        return [self.action, *self.args]

    def __str__(self) -> str:
        """The step as a plan line: ``take-part robot_1 part_a_1 part_a_tray``."""
        return " ".join((self.action, *self.args))


@dataclass(frozen=True, slots=True)
class Plan(Sequence[PlanStep]):
    """A plan: its steps, in order, each with its parameters' names."""

    steps: tuple[PlanStep, ...] = ()

    @overload
    def __getitem__(self, index: int) -> PlanStep: ...

    @overload
    def __getitem__(self, index: slice) -> Plan: ...

    def __getitem__(self, index: int | slice) -> PlanStep | Plan:
        if isinstance(index, slice):
            return Plan(self.steps[index])
        return self.steps[index]

    def __len__(self) -> int:
        return len(self.steps)

    def __iter__(self) -> Iterator[PlanStep]:
        return iter(self.steps)

    def as_lists(self) -> list[list[str]]:
        """Each step as ``[action, *args]`` (JSON)."""
        return [step.as_list() for step in self.steps]


_SIGNATURES: dict[str, tuple[str, ...]] = {}


def soap_signatures() -> dict[str, tuple[str, ...]]:
    """Each SOAP action's parameter names (soap.owl's classical domain), read once."""
    if not _SIGNATURES:
        from kitpipe.ontology.soap import load_soap

        domain = load_soap().domain("classical")
        _SIGNATURES.update({a.name: tuple(p.name for p in a.parameters) for a in domain.actions})
    return _SIGNATURES


def soap_step(step: StepLike, number: int | None = None) -> PlanStep:
    """``step`` with its arguments named by its action's signature in soap.owl.

    A PlanStep already named so is returned as it is. ``number`` (the step's place in the plan,
    from 1) is said in the error of a step that does not match soap.owl.
    """
    signatures = soap_signatures()
    where = f"step {number}: " if number is not None else ""
    params = signatures.get(step.action)
    if params is None:
        raise PddlError(
            f"{where}unknown plan action {step.action!r} "
            f"(soap.owl's actions: {', '.join(signatures)})",
            name=step.action,
        )
    if isinstance(step, PlanStep) and step.params == params:
        return step
    args = tuple(step.args)
    given = getattr(step, "params", ())
    if given and tuple(given) != params:
        raise PddlError(
            f"{where}{step.action} has the parameters ({', '.join(given)}), "
            f"soap.owl's ({', '.join(params)})",
            name=step.action,
        )
    if len(args) != len(params):
        raise PddlError(
            f"{where}{step.action} takes {len(params)} arguments ({', '.join(params)}), "
            f"the plan gives {len(args)}",
            name=step.action,
        )
    return PlanStep(step.action, args, params)


def soap_plan(steps: Iterable[StepLike]) -> Plan:
    """A plan of steps named by soap.owl's signatures (see ``soap_step``)."""
    if isinstance(steps, Plan) and all(
        soap_signatures().get(s.action) == s.params for s in steps.steps
    ):
        return steps
    return Plan(tuple(soap_step(step, i) for i, step in enumerate(steps, 1)))
