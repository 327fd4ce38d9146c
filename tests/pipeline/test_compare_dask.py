"""``kitpipe compare`` on a Dask cluster when things go wrong: a worker dies, a job times out."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import dask
from distributed import Client, LocalCluster

from kitpipe.pipeline import registry
from kitpipe.pipeline.compare.jobs import DaskRunner, Job, ProblemSet, compare, make_jobs
from kitpipe.pipeline.solve import load_pddl_problem, pddl_problem

DATA = Path(__file__).resolve().parents[1] / "data" / "pipeline"


def problem_set(problem: str, *, comment: str = "") -> ProblemSet:
    p = load_pddl_problem(DATA / "gripper-domain.pddl", DATA / f"{problem}.pddl")
    if comment:
        p = pddl_problem(p.domain_text, p.problem_text + f"\n; {comment}\n", name=p.name)
    return ProblemSet(p.name, p.size, {"": p})


def jobs_of(planner: str, target: str, problem: ProblemSet, timeout_s: float) -> list[Job]:
    registry.register_planner(planner, target)
    try:
        return make_jobs([planner], [problem], timeout_s=timeout_s, memory_mb=2048)
    finally:
        registry.unregister_planner(planner)


def test_a_dead_worker_and_a_timeout_are_rows_and_the_rest_of_the_table_completes() -> None:
    # One worker process of one thread, sent one task at a time; a task is given up after the
    # first worker that dies running it (Dask's default retries it on three more workers).
    config = {
        "distributed.scheduler.allowed-failures": 0,
        "distributed.scheduler.worker-saturation": 1.0,
    }
    with (
        dask.config.set(config),
        LocalCluster(
            n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
        ) as cluster,
        Client(cluster) as client,
    ):
        (pid,) = client.run(os.getpid).values()
        assert pid != os.getpid()  # a separate worker process
        killer = problem_set("gripper-1ball", comment=f"worker-pid {pid}")
        jobs = jobs_of("worker-killer", "compare_test_planners:WorkerKiller", killer, 20)
        jobs += jobs_of(
            "stubborn", "pipeline_test_planners:StubbornPlanner", problem_set("gripper-1ball"), 1
        )
        jobs += make_jobs(
            ["fast-downward"],
            [problem_set("gripper-1ball"), problem_set("gripper-unsolvable")],
            timeout_s=20,
            memory_mb=2048,
        )
        jobs = [dataclasses.replace(j, index=i) for i, j in enumerate(jobs)]
        rows = compare(jobs, runner=DaskRunner(cluster.scheduler_address))
        (new_pid,) = client.run(os.getpid).values()

    assert new_pid != pid  # the killed worker was replaced by its nanny
    assert [(r.planner, r.problem) for r in rows] == [
        ("worker-killer", "gripper-1ball"),
        ("stubborn", "gripper-1ball"),
        ("fast-downward", "gripper-1ball"),
        ("fast-downward", "gripper-unsolvable"),
    ]
    dead, stubborn, solved, unsolvable = rows
    assert dead.status == "planner_error"
    assert "worker process died" in dead.message and "KilledWorker" in dead.message
    assert stubborn.status == "timeout" and stubborn.time_s >= 1.0
    assert solved.status == "solved" and solved.valid and solved.length >= 3
    assert unsolvable.status == "unsolvable"


def test_kitting_plans_are_scored_on_the_workers_as_they_are_here() -> None:
    from kitpipe.examples import resolve_workstation
    from kitpipe.ontology import load_workstation
    from kitpipe.ontology.goal import order_goal
    from kitpipe.pipeline.compare.jobs import KittingScoring, LocalRunner
    from kitpipe.pipeline.solve import kitting_problem

    ws = load_workstation(resolve_workstation("a2b1c1"))
    goal = order_goal(ws, {"kit_design_a2b1c1": 1})
    kitting = kitting_problem(ws, goal, variant="classical", name="a2b1c1-1", size=1)
    scoring = {"classical": KittingScoring(kitting.task, ws, goal)}
    problems = [ProblemSet("a2b1c1-1", 1, {"classical": kitting.pddl}, scoring)]
    jobs = make_jobs(["kitting", "fast-downward"], problems, timeout_s=30, memory_mb=4096)
    local = compare(jobs, runner=LocalRunner(2))
    with LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = compare(jobs, runner=DaskRunner(cluster.scheduler_address))

    def scores(rows: list) -> list[tuple[str, str, float | None, str]]:
        return [(r.planner, r.score_status, r.score, r.goal_objects_ok) for r in rows]

    assert scores(remote) == scores(local)
    assert [s[1] for s in scores(local)] == ["ok", "ok"]
    assert all(s[3] == "13/13" for s in scores(local))  # NIST's a2b1c1: 13 movable goal objects
