"""The plan → program → score chain that the main job, the comparisons and the closed loop
share: plan steps with their parameter names, the program as text and validated XML that read
back to the same commands, and the score the main job reports."""

from __future__ import annotations

from kitpipe.crcl import parse_crcl_xml, parse_text_crcl
from kitpipe.examples import example_path
from kitpipe.interpreter import MemoryStore
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.pipeline import chain
from kitpipe.pipeline.solve import kitting_problem, ontology_plan, plan_task
from kitpipe.planners.results import PlanResult, Status

#: ``kitpipe run``'s score of one a2b1c1 kit with the kitting planner (docs/benchmarks.md)
RUN_SCORE = 91.11238233599963


def test_a_kitting_plan_goes_through_the_chain_to_the_main_jobs_score() -> None:
    ws = load_workstation(example_path("a2b1c1"))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    kitting = kitting_problem(ws, goal, variant="classical")
    output, _, _ = plan_task(kitting.task, workstation=ws, goal=goal)
    result = PlanResult(Status.SOLVED, "kitting", output.steps, valid=True)

    steps = ontology_plan(kitting.task, result)
    assert len(steps) == len(result.steps) and steps[0].action == result.steps[0][0]
    assert all(len(s.params) == len(s.args) for s in steps)
    assert steps[0].arg("robot") == steps[0].args[0]

    interpretation = chain.interpret(
        kitting.task, result, MemoryStore(ws), workstation=ws, goal=goal
    )
    commands = interpretation.program.commands
    text, xml_text = chain.program_texts(commands)
    assert tuple(parse_text_crcl(text).commands) == tuple(commands)
    assert tuple(parse_crcl_xml(xml_text).commands) == tuple(commands)
    assert chain.score_program(commands, ws, goal).score == RUN_SCORE
