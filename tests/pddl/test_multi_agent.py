"""The multi-agent problem of several robots (one agent per robot), solved by FMAP."""

from __future__ import annotations

import importlib.util
import shutil

from kitpipe.examples import example_path
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.pddl import build_task
from kitpipe.pddl.up_adapter import agent_plan_steps, multi_agent_problem
from kitpipe.pipeline.up_engines import validate_steps


def _task():
    ws = load_workstation(example_path("two_robots"))
    return build_task(ws, order_goal(ws, {"kit_design_a2b1c1": 1}), variant="classical")


def test_one_agent_per_robot_with_its_own_fluents():
    task = _task()
    assert task.domain is not None and task.facts is not None
    problem = multi_agent_problem(task.domain, task.facts, task.names)
    assert [a.name for a in problem.agents] == ["robot_1", "robot_2"]
    for agent in problem.agents:
        private = {f.name for f in agent.private_fluents}
        assert {"robot-empty", "robot-holds-part", "robot-with-end-effector"} <= private
        assert {a.name for a in agent.actions} == {a.name for a in task.domain.actions}
    shared = {f.name for f in problem.ma_environment.fluents}
    assert "part-location-kit" in shared and "robot-empty" not in shared
    assert "ACTION_BASED_MULTI_AGENT" in problem.kind.features


def test_fmap_solves_the_two_robot_one_kit_problem():
    # ./setup.sh installs both (the planners extra, Java for HermiT): missing, this fails
    assert importlib.util.find_spec("up_fmap") is not None, "up-fmap is not installed"
    assert shutil.which("java") is not None, "FMAP needs java"
    from unified_planning.shortcuts import OneshotPlanner

    from kitpipe.pipeline.up_engines import _environment

    _environment()
    task = _task()
    assert task.domain is not None and task.facts is not None
    problem = multi_agent_problem(task.domain, task.facts, task.names)
    with OneshotPlanner(name="fmap") as planner:
        result = planner.solve(problem, timeout=120)
    assert result.status.name == "SOLVED_SATISFICING"
    steps = agent_plan_steps(task.domain, result.plan, task.names)
    # the plan, its robots put back, is a valid plan of the classical two-robot problem
    assert validate_steps(task.problem, tuple((a, *args) for a, args in steps)) == (True, "")
