"""Plans in ontology names: steps keep their SOAP parameter names, checked against soap.owl."""

from __future__ import annotations

import pytest

from kitpipe.errors import PddlError
from kitpipe.pddl import Plan, PlanStep, soap_plan, soap_step

TAKE = ("robot_1", "part_a_1", "part_a_tray")


def test_a_step_is_named_by_soap_owl() -> None:
    step = soap_step(PlanStep("take-part", TAKE))
    assert step.params == ("robot", "part", "vessel")
    assert step.arg("vessel") == "part_a_tray"
    assert soap_step(step) is step  # already named: as it is
    assert str(step) == "take-part robot_1 part_a_1 part_a_tray"


def test_a_plan_is_a_frozen_sequence_of_named_steps() -> None:
    plan = soap_plan([PlanStep("take-part", TAKE), PlanStep("place-kit", ("r", "k", "b"))])
    assert isinstance(plan, Plan) and len(plan) == 2
    assert [s.action for s in plan] == ["take-part", "place-kit"]
    assert plan[1].arg("box") == "b" and isinstance(plan[:1], Plan)
    assert plan.as_lists()[0] == ["take-part", *TAKE]
    assert soap_plan(plan) is plan
    with pytest.raises(AttributeError):
        plan.steps = ()  # type: ignore[misc]


def test_an_unknown_action_or_arity_is_an_error_naming_the_step() -> None:
    with pytest.raises(PddlError, match="step 2: unknown plan action 'fly'") as caught:
        soap_plan([PlanStep("take-part", TAKE), PlanStep("fly", ("robot_1",))])
    assert caught.value.name == "fly"
    with pytest.raises(PddlError, match=r"step 1: take-part takes 3 arguments \(robot, part"):
        soap_plan([PlanStep("take-part", TAKE[:2])])
    with pytest.raises(PddlError, match="take-part has the parameters"):
        soap_step(PlanStep("take-part", TAKE, ("r", "p", "v")))
    with pytest.raises(PddlError, match="take-part has no parameter 'kit'"):
        soap_step(PlanStep("take-part", TAKE)).arg("kit")
