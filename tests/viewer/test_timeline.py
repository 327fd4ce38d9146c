"""Several robots' programs: synchronised with waits, simulated together on one timeline,
robot–robot collisions found, evaluated once against the goal."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path

import pytest

from kitpipe.crcl import load_program, render_text_crcl
from kitpipe.crcl.model import (
    CrclPose,
    Dwell,
    EndCanon,
    InitCanon,
    MoveTo,
    SetLengthUnits,
    SetRelativeSpeed,
)
from kitpipe.examples import resolve_workstation
from kitpipe.examples.robots import add_robots
from kitpipe.interpreter import MemoryStore
from kitpipe.ontology import load_workstation
from kitpipe.ontology.goal import Goal, order_goal, parse_order
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import build_task
from kitpipe.pipeline.chain import program_texts
from kitpipe.pipeline.solve import ontology_plan, plan_task
from kitpipe.viewer.evaluate import evaluate
from kitpipe.viewer.timeline import evaluate_together, synchronise


@cache
def two_robots() -> Workstation:
    return load_workstation(resolve_workstation("two_robots"))


def joint(ws: Workstation, order: str) -> tuple[Goal, dict, list[str], object]:
    goal = order_goal(ws, parse_order(order.split()))
    task = build_task(ws, goal)
    output, _, _ = plan_task(task, workstation=ws, goal=goal)
    from kitpipe.planners.results import PlanResult

    result = PlanResult(output.status, "kitting", output.steps, valid=True)
    plan = ontology_plan(task, result)
    programs, warnings = synchronise(plan, MemoryStore(ws), ws, goal)
    return goal, programs, warnings, plan


def check_joint(ws: Workstation, order: str) -> None:
    """The programs synchronised and evaluated together: no collision, the goal met, each
    program valid alone."""
    goal, programs, warnings, steps = joint(ws, order)
    warnings = [w for w in warnings if w.startswith("step ")]  # the synchroniser's
    assert warnings == []
    assert len(programs) >= 2
    result = evaluate_together(list(programs.items()), ws, goal.state)
    assert result.robot_collisions == (), [c.message for c in result.robot_collisions]
    assert result.evaluation.metrics.collisions == 0, [
        c for r in result.robots for c in r.collisions
    ]
    assert result.goal_met, result.evaluation.not_located
    # the makespan is the latest robot's end, and no robot's program is longer
    assert result.makespan_s == max(r.metrics.total_execution_time_s for r in result.robots)
    assert result.evaluation.metrics.total_execution_time_s == result.makespan_s
    # every robot's program is valid on its own: CRCL XML valid, no sequence or other error
    for robot, commands in programs.items():
        program_texts(commands, source=robot)
        alone = evaluate(commands, ws, goal.state, collisions=False)
        assert alone.metrics.errors == 0, robot
    # each robot's program has a Message for each step the plan gave it
    for robot, commands in programs.items():
        mine = [s for s in steps if "robot" in s.params and s.arg("robot") == robot]
        said = [c.text for c in commands if c.name == "Message"]
        assert [f"{s.action} {' '.join(s.args)}" for s in mine] == [
            t for t in said if not t.startswith("create-kit")
        ]


@pytest.mark.parametrize("kits", [1, 2, 10])
def test_two_robots_together_without_collision(kits: int) -> None:
    check_joint(two_robots(), f"kit_design_a2b1c1={kits}")


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_generated_workstations_with_two_robots(seed: int) -> None:
    ws = load_workstation(resolve_workstation("a2b1c1"))
    check_joint(add_robots(ws, 2, seed=seed).workstation, "kit_design_a2b1c1=1")


@pytest.mark.parametrize(("seed", "robots"), [(0, 2), (1, 2), (2, 3), (3, 3)])
def test_generated_robots_on_three_designs(seed: int, robots: int) -> None:
    """Vacuum and finger grippers, three designs, a kit of each, 2 or 3 robots (seed 1 makes
    the robots cross: the one in the way moves away from the other's step)."""
    base = load_workstation(resolve_workstation("three_designs"))
    ws = add_robots(base, robots, seed=seed).workstation
    check_joint(ws, " ".join(f"{d}=1" for d in ws.kit_designs))


@pytest.mark.parametrize(
    ("name", "kits", "seed", "robots"),
    [
        ("a2b1c1", 1, 0, 2),
        ("a2b1c1", 1, 1, 2),
        ("a2b1c1", 1, 2, 3),
        ("three_designs", 1, 3, 2),
        ("three_designs", 1, 4, 3),
        ("large", 2, 2, 2),
        ("large", 3, 5, 2),
    ],
)
def test_varied_workstations_with_more_robots(name: str, kits: int, seed: int, robots: int) -> None:
    """Test method 1 (every station turned and moved), then robots added."""
    from kitpipe.examples.vary import Variation, vary_workstation

    base = load_workstation(resolve_workstation(name))
    varied = vary_workstation(base, Variation(seed=seed)).workstation
    ws = add_robots(varied, robots, seed=seed).workstation
    check_joint(ws, " ".join(f"{d}={kits}" for d in ws.kit_designs))


def test_two_robots_take_at_most_055_of_one_on_ten_kits() -> None:
    """The issue's aim, as the evaluator measures it: two_robots with a 10-kit order, the
    synchronised programs against the first robot alone (``kitpipe run --robots 1``)."""
    from kitpipe.ontology.edit import first_robots
    from kitpipe.pipeline.chain import interpret

    ws = two_robots()
    goal, programs, _, _ = joint(ws, "kit_design_a2b1c1=10")
    together = evaluate_together(list(programs.items()), ws, goal.state)
    assert together.goal_met and together.evaluation.metrics.collisions == 0
    alone = first_robots(ws, 1)
    goal1 = order_goal(alone, parse_order(["kit_design_a2b1c1=10"]))
    task = build_task(alone, goal1)
    output, _, _ = plan_task(task, workstation=alone, goal=goal1)
    from kitpipe.planners.results import PlanResult

    result = PlanResult(output.status, "kitting", output.steps, valid=True)
    program = interpret(task, result, MemoryStore(alone), workstation=alone, goal=goal1).program
    one = evaluate(program.commands, alone, goal1.state)
    assert one.goal_met
    assert together.makespan_s <= 0.55 * one.metrics.total_execution_time_s


def test_waits_keep_the_robots_apart() -> None:
    """Without their waits the same programs meet: the waits are what keeps them apart."""
    ws = two_robots()
    goal, programs, _, _ = joint(ws, "kit_design_a2b1c1=10")
    assert any(isinstance(c, Dwell) for cmds in programs.values() for c in cmds)
    rushed = [(r, [c for c in cmds if not isinstance(c, Dwell)]) for r, cmds in programs.items()]
    result = evaluate_together(rushed, ws, goal.state)
    assert result.robot_collisions or not result.goal_met


def _program(points: list[tuple[float, float, float]], wait: float = 0.0) -> list:
    down = ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0))
    moves = [MoveTo(CrclPose(p, *down)) for p in points]
    return [
        InitCanon(),
        SetLengthUnits("meter"),
        SetRelativeSpeed(100.0),
        *([Dwell(wait)] if wait else []),
        *moves,
        EndCanon(0),
    ]


def test_robots_meeting_are_found_and_counted_as_errors() -> None:
    ws = two_robots()
    goal = order_goal(ws, parse_order(["kit_design_a2b1c1=1"]))
    # both robots go to one point above the work table at once
    meet = (4.0, 1.0, 0.9)
    one = _program([(4.0, 1.0, 1.0), meet])
    two = _program([(4.0, 1.2, 1.0), meet])
    result = evaluate_together([("robot_1", one), ("robot_2", two)], ws, goal.state)
    assert len(result.robot_collisions) >= 1
    first = result.robot_collisions[0]
    assert first.robots == ("robot_1", "robot_2")
    assert first.lines[0] is not None and first.lines[1] is not None
    assert result.evaluation.metrics.motion_errors >= len(result.robot_collisions)
    assert not result.goal_met
    # one robot waiting until the other has left: no meeting
    away = (1.3, 1.0, 1.0)  # robot_1's side (robot_2 comes from the other end)
    one = _program([(4.0, 1.0, 1.0), meet, away])
    two = _program([(4.0, 1.2, 1.0), meet], wait=30.0)
    apart = evaluate_together([("robot_1", one), ("robot_2", two)], ws, goal.state)
    assert apart.robot_collisions == ()
    assert apart.makespan_s > 30.0
    assert apart.robots[1].metrics.total_execution_time_s == apart.makespan_s


def test_evaluate_command_with_two_programs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from kitpipe.cli import main

    ws = two_robots()
    goal, programs, _, _ = joint(ws, "kit_design_a2b1c1=2")
    paths = []
    for robot, commands in programs.items():
        path = tmp_path / f"{robot}.crcl"
        path.write_text(render_text_crcl(commands))
        paths.append(str(path))
    goal_file = tmp_path / "goal.owl"
    from kitpipe.ontology import write_workstation

    write_workstation(goal.state, goal_file)
    report = tmp_path / "report.html"
    args = ["evaluate", "--init", "two_robots", "--goal", str(goal_file), "--json"]
    args += ["--commands", f"robot_2={paths[1]}", "--commands", f"robot_1={paths[0]}"]
    assert main([*args, "--report", str(report)]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok"
    assert data["robot_collisions"] == 0
    assert {r["robot"] for r in data["robots"]} == {"robot_1", "robot_2"}
    assert data["makespan_s"] == max(r["total_execution_time_s"] for r in data["robots"])
    page = report.read_text()
    assert 'id="plot-gantt"' in page and "robot_2" in page
    # the robots by their order in the workstation, and refusals
    assert (
        main(
            [
                "evaluate",
                "--init",
                "two_robots",
                "--goal",
                str(goal_file),
                "--commands",
                paths[0],
                "--commands",
                paths[1],
                "--json",
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["status"] == "ok"
    bad = ["evaluate", "--init", "two_robots", "--goal", str(goal_file)]
    assert main([*bad, "--commands", paths[0], "--commands", f"robot_1={paths[1]}"]) != 0
    assert "two programs for robot_1" in capsys.readouterr().err
    assert main([*bad, "--commands", f"robot_9={paths[0]}", "--commands", paths[1]]) != 0
    assert "robot_9 is not a robot" in capsys.readouterr().err
    assert main([*bad, "--commands", paths[0], "--report", str(tmp_path / "one.html")]) != 0
    assert "kitpipe run writes one program's report.html" in capsys.readouterr().err


def test_run_with_two_robots(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from kitpipe.cli import main

    out = tmp_path / "out"
    args = ["run", "two_robots", "--robots", "2", "--order", "kit_design_a2b1c1=2"]
    assert main([*args, "--out", str(out), "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["status"] == "ok"
    assert [r["robot"] for r in data["robots"]] == ["robot_1", "robot_2"]
    assert data["collisions"] == 0 and data["robot_collisions"] == 0
    assert data["makespan_s"] > 0
    for robot in ("robot_1", "robot_2"):
        text = load_program(out / f"program-{robot}.crcl").commands
        xml = load_program(out / f"program-{robot}.xml").commands
        assert [c.name for c in text] == [c.name for c in xml]
    assert 'id="plot-gantt"' in (out / "report.html").read_text()
    # one robot: the same figures' keys
    assert (
        main(
            [
                "run",
                "two_robots",
                "--order",
                "kit_design_a2b1c1=1",
                "--out",
                str(tmp_path / "one"),
                "--json",
            ]
        )
        == 0
    )
    one = json.loads(capsys.readouterr().out)
    assert one["makespan_s"] == one["total_execution_time_s"]
    assert [r["robot"] for r in one["robots"]] == ["robot_1"]
    assert main(["run", "two_robots", "--robots", "3", "--out", str(tmp_path / "x")]) != 0
    assert "the workstation has 2 robot(s)" in capsys.readouterr().err
    # what run --view serves: every robot's program, on one timeline
    from kitpipe.pipeline.run import run_job
    from kitpipe.viewer.playback import JointPlayback

    report = run_job("two_robots", order={"kit_design_a2b1c1": 1}, robots=2, out_dir=tmp_path / "v")
    assert isinstance(report.playback, JointPlayback)
    written = [load_program(tmp_path / "v" / f"program-{r}.crcl") for r in ("robot_1", "robot_2")]
    assert report.playback.count == sum(len(p.commands) for p in written)


def test_another_planners_plan_for_two_robots() -> None:
    """Fast Downward's plan names both robots in its own order: synchronised all the same, the
    robots never meet and every kit is built (a kit tray the plan puts on a table and leaves
    there is the plan's doing: the goal check names it)."""
    from kitpipe.pipeline.solve import kitting_problem, solve_pddl

    ws = two_robots()
    goal = order_goal(ws, parse_order(["kit_design_a2b1c1=2"]))
    kitting = kitting_problem(ws, goal, variant="classical")
    result = solve_pddl(kitting.pddl, planner="fast-downward", timeout_s=120)
    assert result.status.has_plan and result.valid, result.describe()
    plan = ontology_plan(kitting.task, result)
    assert {s.arg("robot") for s in plan if "robot" in s.params} == {"robot_1", "robot_2"}
    programs, warnings = synchronise(plan, MemoryStore(ws), ws, goal)
    assert [w for w in warnings if w.startswith("step ")] == []
    joint = evaluate_together(list(programs.items()), ws, goal.state)
    assert joint.robot_collisions == ()
    kinds = {c.name: c.kind for c in joint.evaluation.checks}
    assert all(kinds[n] == "KitTray" for n in joint.evaluation.not_located)
    assert all(c.located for c in joint.evaluation.checks if c.kind in ("Kit", "Part"))
