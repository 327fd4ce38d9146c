"""The plan → program → score chain, written once for the main job, the comparisons and the
closed loop.

- :func:`interpret`: the plan's CRCL program, with the state in a pose store;
- :func:`program_texts`: a program as NIST's text CRCL and as CRCL XML, validated against
  CRCLProgramInstance.xsd;
- :func:`score_program`: a program evaluated and scored as NIST's Kitting Viewer does;
- :func:`robot_programs` and :func:`score_robots`: a plan for several robots, one program per
  robot synchronised with waits, and those programs evaluated together.

Each stage is imported where its step runs (the main job reports each step's time, imports
included).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from kitpipe.crcl.model import Command
    from kitpipe.interpreter.interpret import Interpretation
    from kitpipe.interpreter.state import StateStore
    from kitpipe.ontology.goal import Goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask
    from kitpipe.planners.results import PlanResult
    from kitpipe.viewer.evaluate import Evaluation
    from kitpipe.viewer.timeline import JointEvaluation


def interpret(
    task: PlanningTask,
    result: PlanResult,
    store: StateStore,
    *,
    workstation: Workstation,
    goal: Goal,
) -> Interpretation:
    """The CRCL program of ``result``'s plan for ``task`` (built from ``workstation`` and
    ``goal``), the poses read from and written to ``store``."""
    from kitpipe.interpreter import interpret_plan
    from kitpipe.pipeline.solve import ontology_plan

    plan = ontology_plan(task, result)
    return interpret_plan(plan, store, workstation=workstation, goal=goal)


def program_texts(commands: Sequence[Command], *, source: str | None = None) -> tuple[str, str]:
    """(text CRCL, CRCL XML) of a program; the XML is validated against the XSD (a
    CrclParseError naming ``source`` if it is not valid)."""
    from kitpipe.crcl import render_crcl_xml, render_text_crcl, validate_crcl_xml

    text = render_text_crcl(commands)
    xml_text = render_crcl_xml(tuple(commands))
    validate_crcl_xml(xml_text, source=source)
    return text, xml_text


def score_program(commands: Sequence[Command], workstation: Workstation, goal: Goal) -> Evaluation:
    """The program simulated from ``workstation`` and evaluated against the goal's state, with
    NIST's default scoring."""
    from kitpipe.viewer.evaluate import evaluate

    return evaluate(commands, workstation, goal.state)


def robot_programs(
    task: PlanningTask,
    result: PlanResult,
    store: StateStore,
    *,
    workstation: Workstation,
    goal: Goal,
) -> tuple[dict[str, tuple[Command, ...]], tuple[str, ...]]:
    """One program per robot of ``result``'s plan, synchronised with waits
    (``kitpipe.viewer.timeline.synchronise``); and the warnings met on the way."""
    from kitpipe.pipeline.solve import ontology_plan
    from kitpipe.viewer.timeline import synchronise

    programs, warnings = synchronise(ontology_plan(task, result), store, workstation, goal)
    return programs, tuple(warnings)


def score_robots(
    programs: dict[str, Sequence[Command]], workstation: Workstation, goal: Goal
) -> JointEvaluation:
    """Several robots' programs evaluated together, with NIST's default scoring."""
    from kitpipe.viewer.timeline import evaluate_together

    return evaluate_together(list(programs.items()), workstation, goal.state)
