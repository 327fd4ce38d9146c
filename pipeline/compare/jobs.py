"""The jobs of a comparison of planners on problems: planners × problems × repeats, run in
parallel, each job one row of the table.

The unit of work is a :class:`Job`, plain data, and :func:`run_compare_job` is a top-level
function, so a job runner can run jobs anywhere that can import kitpipe: :class:`LocalRunner`
runs them from a pool of threads, each watching its own planner child process;
:class:`DaskRunner` submits the same ``run_compare_job`` to the workers of a Dask distributed
cluster. A job whose run fails in the runner (a worker that dies) becomes a row with status
``planner_error`` and the reason; the rest of the table still completes.

For kitting problems (generated from a workstation and a goal) a job also scores its plan,
where it ran: the plan is interpreted into a CRCL program with the state in memory, and the
program is evaluated against the initial and goal states with NIST's default scoring. A
failure of that step is the row's ``score_status`` and message, never the end of the run.

Each row records the planner's version and the run's limits. The rows, their CSV, tables and
plots are :mod:`kitpipe.pipeline.compare.report`'s.
"""

from __future__ import annotations

import uuid
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import Future, ThreadPoolExecutor, as_completed
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Protocol, TypeVar

from kitpipe.errors import PlannerError
from kitpipe.pipeline import registry
from kitpipe.pipeline.compare.report import Row
from kitpipe.pipeline.solve import PddlProblem, lacks, run_spec, unsupported_result
from kitpipe.planners.results import PlanResult, Status
from kitpipe.status import JobStatus

if TYPE_CHECKING:
    from kitpipe.ontology.goal import Goal, KitGoal
    from kitpipe.ontology.node import Node
    from kitpipe.ontology.schema import KittingSchema
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import PlanningTask
    from kitpipe.viewer.evaluate import Evaluation

    #: what a Workstation is rebuilt from: its node tree, schema and source
    WorkstationParts = tuple[Node, KittingSchema, str | None]


@dataclass(frozen=True)
class ProblemSet:
    """One problem to compare on, in every PDDL variant it was written in.

    ``variants`` maps a variant name ("classical", "numeric"; "" for PDDL read from files)
    to the problem in that variant; each planner gets the variant it takes.
    """

    name: str
    size: int
    variants: Mapping[str, PddlProblem]
    #: for a kitting problem: what a plan of each variant is scored with
    scoring: Mapping[str, KittingScoring] | None = None


@dataclass(frozen=True)
class KittingScoring:
    """What scores a kitting plan: the planning task (to read the plan in the workstation's
    names), the workstation in its initial state and the goal."""

    task: PlanningTask
    workstation: Workstation
    goal: Goal

    def __reduce__(self) -> tuple[Any, ...]:
        # A Workstation refuses to be unpickled attribute by attribute: it travels to a
        # worker as its node tree, schema and source, and is built again there.
        ws, state = self.workstation, self.goal.state
        return (
            _rebuild_scoring,
            (self.task, _workstation_parts(ws), _workstation_parts(state), self.goal.kits),
        )


def _workstation_parts(ws: Workstation) -> WorkstationParts:
    return (ws.root, ws.schema, ws.source)


def _rebuild_scoring(
    task: PlanningTask,
    init: WorkstationParts,
    state: WorkstationParts,
    kits: tuple[KitGoal, ...],
) -> KittingScoring:
    from kitpipe.ontology import Workstation
    from kitpipe.ontology.goal import Goal

    def build(parts: WorkstationParts) -> Workstation:
        return Workstation(parts[0], schema=parts[1], source=parts[2])

    return KittingScoring(task, build(init), Goal(build(state), kits))


@dataclass(frozen=True)
class CrclScore:
    """A plan's CRCL program as the evaluator sees it (or why it could not be scored)."""

    #: a job status: ok (the program meets the goal), goal_not_met, or error (the message says
    #: which stage failed: interpretation or evaluation)
    status: JobStatus
    score: float | None = None
    robot_distance_m: float | None = None
    execution_time_s: float | None = None
    goal_objects_ok: str = ""  # "located correctly / movable goal objects"
    message: str = ""
    #: several robots' programs evaluated together: when the last robot ends (else None)
    makespan_s: float | None = None


@dataclass(frozen=True)
class JobOutcome:
    """What a job returns from wherever it ran: the planner's result and the plan's score."""

    plan: PlanResult
    crcl: CrclScore | None = None


@dataclass(frozen=True)
class Job:
    """One planner run: which planner, which problem (as text), which repeat, which limits.

    The planner's spec travels with the job, so that a worker runs exactly the planner the
    caller chose without looking it up (and without importing every engine to do so).
    """

    index: int
    planner: str
    spec: registry.PlannerSpec
    problem_name: str
    size: int
    repeat: int
    problem: PddlProblem
    timeout_s: float
    memory_mb: int | None
    scoring: KittingScoring | None = None


def choose_variant(spec: registry.PlannerSpec, variants: Mapping[str, PddlProblem]) -> PddlProblem:
    """The problem in the variant a planner takes: its own if it can, else any it can."""
    ordered = [spec.variant, *sorted(v for v in variants if v != spec.variant)]
    present = [variants[v] for v in ordered if v in variants]
    if not present:
        raise ValueError("a problem set without problems")
    for problem in present:
        if not lacks(spec, problem):
            return problem
    return present[0]


def run_compare_job(job: Job) -> JobOutcome:
    """Run one job (in whatever process a job runner chose): refused, or run isolated; a kitting
    plan is then scored."""
    spec = job.spec
    if not spec.available:
        raise PlannerError(f"planner {spec.name} is not available: {spec.reason}", name=spec.name)
    refused = unsupported_result(spec, job.problem)
    if refused is not None:
        return JobOutcome(refused)
    result = run_spec(spec, job.problem, timeout_s=job.timeout_s, memory_mb=job.memory_mb)
    if job.scoring is None or not (result.status.has_plan and result.valid):
        return JobOutcome(result)
    return JobOutcome(result, score_plan(job.scoring, result))


def score_plan(scoring: KittingScoring, result: PlanResult) -> CrclScore:
    """Interpret a kitting plan (state in memory) and evaluate its program (default scoring).

    Whatever goes wrong in another stage on the way is the score's status, not an exception:
    one plan the interpreter or the evaluator cannot take must not end a comparison.
    """
    from kitpipe.errors import KitpipeError
    from kitpipe.interpreter import MemoryStore
    from kitpipe.pipeline import chain

    ws, goal = scoring.workstation, scoring.goal
    if len(ws.robots) > 1:
        return _score_robots(scoring, result)
    try:
        interpretation = chain.interpret(
            scoring.task, result, MemoryStore(ws), workstation=ws, goal=goal
        )
        program = interpretation.program
    except KitpipeError as exc:
        return CrclScore(JobStatus.ERROR, message=f"interpretation: {exc}")
    except Exception as exc:  # a defect of another stage: reported in the row, the run goes on
        return CrclScore(JobStatus.ERROR, message=f"interpretation: {type(exc).__name__}: {exc}")
    try:
        evaluation = chain.score_program(program.commands, ws, goal)
    except KitpipeError as exc:
        return CrclScore(JobStatus.ERROR, message=f"evaluation: {exc}")
    except Exception as exc:  # as above: RecursionError, ValueError, ... of the evaluator
        return CrclScore(JobStatus.ERROR, message=f"evaluation: {type(exc).__name__}: {exc}")
    return _crcl_score(evaluation)


def _crcl_score(evaluation: Evaluation, makespan_s: float | None = None) -> CrclScore:
    metrics = evaluation.metrics
    return CrclScore(
        JobStatus.OK if evaluation.goal_met else JobStatus.GOAL_NOT_MET,
        score=round(evaluation.score, 4),
        robot_distance_m=round(metrics.total_robot_distance_m, 4),
        execution_time_s=round(metrics.total_execution_time_s, 3),
        goal_objects_ok=f"{metrics.objects_located_correctly}/{len(evaluation.checks)}",
        makespan_s=None if makespan_s is None else round(makespan_s, 3),
    )


def _score_robots(scoring: KittingScoring, result: PlanResult) -> CrclScore:
    """A plan for several robots: one program per robot, synchronised, evaluated together."""
    from kitpipe.errors import KitpipeError
    from kitpipe.interpreter import MemoryStore
    from kitpipe.pipeline import chain

    ws, goal = scoring.workstation, scoring.goal
    try:
        programs, _ = chain.robot_programs(
            scoring.task, result, MemoryStore(ws), workstation=ws, goal=goal
        )
    except KitpipeError as exc:
        return CrclScore(JobStatus.ERROR, message=f"interpretation: {exc}")
    except Exception as exc:  # a defect of another stage: reported in the row, the run goes on
        return CrclScore(JobStatus.ERROR, message=f"interpretation: {type(exc).__name__}: {exc}")
    try:
        joint = chain.score_robots(dict(programs), ws, goal)
    except KitpipeError as exc:
        return CrclScore(JobStatus.ERROR, message=f"evaluation: {exc}")
    except Exception as exc:  # as above
        return CrclScore(JobStatus.ERROR, message=f"evaluation: {type(exc).__name__}: {exc}")
    return _crcl_score(joint.evaluation, joint.makespan_s)


# --- job runners ----------------------------------------------------------------------------


OnStart = Callable[["Job"], None]


class JobRunner(Protocol):
    """Runs jobs, yielding each with its result (or the exception its run raised).

    ``on_start(job)``, where the runner knows when a job begins, is called then (from
    whatever thread runs it)."""

    def run(
        self, jobs: Sequence[Job], on_start: OnStart | None = None
    ) -> Iterator[tuple[Job, JobOutcome | BaseException]]: ...


class LocalRunner:
    """Runs jobs ``workers`` at a time on this machine, each in its own child process."""

    def __init__(self, workers: int = 1) -> None:
        self.workers = max(1, workers)

    def run(
        self, jobs: Sequence[Job], on_start: OnStart | None = None
    ) -> Iterator[tuple[Job, JobOutcome | BaseException]]:
        def start(job: Job) -> JobOutcome:
            if on_start is not None:
                on_start(job)
            return run_compare_job(job)

        with ThreadPoolExecutor(max_workers=self.workers) as pool:
            futures: dict[Future[JobOutcome], Job] = {pool.submit(start, j): j for j in jobs}
            for future in as_completed(futures):
                error = future.exception()
                yield futures[future], (error if error is not None else future.result())


J = TypeVar("J")


class DaskRunner:
    """Runs jobs on an existing Dask distributed cluster (``tcp://HOST:PORT``).

    Each job is one task (``run_compare_job``), which starts its planner child process on the worker
    that runs it. A task whose workers keep dying fails with Dask's ``KilledWorker``: that job
    becomes a ``planner_error`` row, the others complete.
    """

    def __init__(
        self,
        address: str,
        *,
        connect_timeout_s: float = 20.0,
        work: Callable[[Any], Any] | None = None,
    ) -> None:
        self.address = address
        self.connect_timeout_s = connect_timeout_s
        self.work = (
            work or run_compare_job
        )  # what each task does with its job (a top-level function)

    def run(self, jobs: Sequence[J], on_start: OnStart | None = None) -> Iterator[tuple[J, Any]]:
        """Each job's outcome (what ``work`` returns: a ``JobOutcome`` for
        ``run_compare_job``) or the exception its task ended with, as they complete."""
        # on_start is not called: a job starts on a worker when the scheduler says so
        try:
            from distributed import Client, as_completed
        except ImportError as exc:
            raise PlannerError(
                "a cluster needs Dask distributed: pip install 'kitpipe[cluster]'"
            ) from exc
        try:
            client = Client(self.address, timeout=self.connect_timeout_s)
        except (OSError, TimeoutError) as exc:
            raise PlannerError(f"cannot reach the Dask cluster at {self.address}: {exc}") from exc
        try:
            batch = uuid.uuid4().hex[:8]
            # One submission of all the jobs: the scheduler sees them as one group and queues
            # them, sending a worker about one job per thread at a time: a worker that dies takes
            # only the jobs it was running with it, and only those are counted against it.
            keys = [f"kitpipe-{batch}-{getattr(job, 'index', n)}" for n, job in enumerate(jobs)]
            submitted = client.map(self.work, list(jobs), key=keys, pure=False)
            futures = dict(zip(submitted, jobs, strict=True))
            for future in as_completed(futures):
                job = futures[future]
                try:
                    yield job, future.result()
                except Exception as exc:  # a dead worker, a lost task: a row, not the end
                    yield job, exc
        finally:
            client.close()


# --- the comparison -------------------------------------------------------------------------


def default_planners(domain: str = "") -> list[registry.PlannerSpec]:
    """The planners a comparison runs when none is named: every available planner made for
    problems of that family (for ``"kitting"``: not the assembly sequencers); for "" (PDDL
    files, of any family) every available planner."""
    return [s for s in registry.available_planners() if not domain or s.plans_for(domain)]


def make_jobs(
    planners: Sequence[str],
    problems: Sequence[ProblemSet],
    *,
    repeats: int = 1,
    timeout_s: float,
    memory_mb: int | None,
) -> list[Job]:
    """Every (problem, planner, repeat), problems in order of size, each planner its variant."""
    specs = [registry.get_planner(name) for name in planners]
    jobs: list[Job] = []
    for problem_set in sorted(problems, key=lambda p: (p.size, p.name)):
        for spec in specs:
            problem = choose_variant(spec, problem_set.variants)
            scoring = (problem_set.scoring or {}).get(problem.variant)
            for repeat in range(1, repeats + 1):
                jobs.append(
                    Job(
                        index=len(jobs),
                        planner=spec.name,
                        spec=spec,
                        problem_name=problem_set.name,
                        size=problem_set.size,
                        repeat=repeat,
                        problem=problem,
                        timeout_s=timeout_s,
                        memory_mb=memory_mb,
                        scoring=scoring,
                    )
                )
    return jobs


Progress = Callable[[int, int, "Job", "Row"], None]


def compare(
    jobs: Sequence[Job],
    *,
    runner: JobRunner,
    progress: Progress | None = None,
    on_start: OnStart | None = None,
) -> list[Row]:
    """Run every job with the runner; the rows in job order, whatever happened to each.

    ``progress(done, total, job, row)`` is called as each job ends, ``on_start(job)`` as each
    begins where the runner knows it."""
    rows: dict[int, Row] = {}
    for job, outcome in runner.run(jobs, on_start):
        if isinstance(outcome, BaseException):
            kind = type(outcome).__name__
            message = f"the job failed: {kind}: {outcome}"
            if kind == "KilledWorker":  # Dask's word for a task whose worker processes died
                message = f"the job's worker process died ({kind}: {outcome})"
            outcome = JobOutcome(PlanResult(Status.PLANNER_ERROR, job.planner, message=message))
        rows[job.index] = Row.from_result(job, outcome.plan, outcome.crcl)
        if progress is not None:
            progress(len(rows), len(jobs), job, rows[job.index])
    return [rows[j.index] for j in jobs if j.index in rows]
