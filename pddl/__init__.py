"""kitpipe.pddl: PDDL domains and problems generated from the SOAP ontology, and any PDDL read.

task = build_task(ws, goal, variant="classical" | "numeric" | "counted")
write_pddl(task, out_dir)            # domain.pddl, problem.pddl
task = read_pddl(domain_path, problem_path)
plan = plan_to_steps(task, up_plan)  # a Plan of PlanStep(action, args, params), ontology names
plan = soap_plan(steps)               # steps named by soap.owl's signatures (the interpreter's)
"""

from __future__ import annotations

if __name__ != "kitpipe.pddl":  # the folder imported as ``pddl`` from the repository's root
    from kitpipe._shadow import step_aside

    step_aside(__name__, __file__)
else:
    from kitpipe.pddl.names import NameMap
    from kitpipe.pddl.reader import load_pddl, parse_pddl
    from kitpipe.pddl.steps import Plan, PlanStep, soap_plan, soap_step
    from kitpipe.pddl.task import (
        PlanningTask,
        build_task,
        plan_to_steps,
        read_pddl,
        render_pddl,
        steps_to_plan,
        validate_plan,
        write_pddl,
    )

    __all__ = [
        "NameMap",
        "Plan",
        "PlanStep",
        "PlanningTask",
        "build_task",
        "load_pddl",
        "parse_pddl",
        "plan_to_steps",
        "read_pddl",
        "render_pddl",
        "soap_plan",
        "soap_step",
        "steps_to_plan",
        "validate_plan",
        "write_pddl",
    ]
