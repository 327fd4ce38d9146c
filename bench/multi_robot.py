"""The kitting planner's multi-robot mode: planning time and makespan, two robots against one.

Workstations are generated (``kitpipe.examples.generate``, ``two_robots_spec(kits=N)``: two
gantry robots, two work tables, one changing station, supplies for N kits of a2b1c1) with an
order of K kits (``order_goal``); the classical PDDL variant.

1. Planning time: for each order size, the kitting planner in this process
   (``kitting_output`` with the workstation's hints), and the whole run through the pipeline
   (``solve_pddl``: a child process reads the PDDL, plans, validates with kitpipe's plain
   validator), median of ``--repeats``.
2. Makespan: the joint schedule's makespan with both robots against the same order planned
   with the first robot alone (``first_robots(ws, 1)``), its plan timed step after step by the
   same durations (``kitpipe.planners.schedule.serial_schedule``); and the same for the
   embedded example ``--example`` (``two_robots``: supplies for 10 kits) with a 10-kit order.

    python bench/multi_robot.py
    python bench/multi_robot.py --kits 10,100 --supplies 100 --repeats 3
"""

from __future__ import annotations

import argparse
import statistics
import time

DESIGN = "kit_design_a2b1c1"


def _ints(text: str) -> list[int]:
    return [int(x) for x in text.split(",") if x.strip()]


def main() -> None:
    from kitpipe.examples.generate import build_workstation, two_robots_spec
    from kitpipe.ontology.edit import first_robots
    from kitpipe.ontology.goal import order_goal
    from kitpipe.ontology.workstation import Workstation
    from kitpipe.pddl import build_task
    from kitpipe.pipeline.solve import kitting_problem, solve_pddl
    from kitpipe.planners.kitting import kitting_output, workstation_hints
    from kitpipe.planners.schedule import serial_schedule

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kits", default="10,100", help="order sizes (comma list)")
    parser.add_argument("--supplies", type=int, default=100, help="kits the supplies allow")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--example", default="two_robots", help="embedded example ('': none)")
    args = parser.parse_args()

    def makespans(ws: Workstation, kits: int) -> tuple[float, float]:
        """(both robots, the first alone) of a ``kits`` order on the workstation."""
        out = []
        for one in (ws, first_robots(ws, 1)):
            goal = order_goal(one, {DESIGN: kits})
            task = build_task(one, goal, variant="classical")
            hints = workstation_hints(task, one, goal)
            output = kitting_output(task.problem, hints=hints)
            if output.schedule is not None:
                out.append(output.schedule.makespan_s)
            else:
                params = {a.name: tuple(p.name for p in a.parameters) for a in task.problem.actions}
                out.append(serial_schedule(output.steps, params, hints).makespan_s)
        return out[0], out[1]

    ws = build_workstation(two_robots_spec(kits=args.supplies))
    print(f"workstation: two_robots_spec(kits={args.supplies}), {len(ws.robots)} robots")
    print(
        "| kits | planner (s) | pipeline (s) | steps | makespan, 2 robots (s) | 1 robot (s) "
        "| ratio |"
    )
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for kits in _ints(args.kits):
        goal = order_goal(ws, {DESIGN: kits})
        task = build_task(ws, goal, variant="classical")
        hints = workstation_hints(task, ws, goal)
        up_problem = task.problem  # (built once, before the clock: unified-planning's import)
        planner: list[float] = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            output = kitting_output(up_problem, hints=hints)
            planner.append(time.perf_counter() - start)
        assert output.schedule is not None, output.message
        problem = kitting_problem(ws, goal, variant="classical").pddl
        wall: list[float] = []
        for _ in range(args.repeats):
            start = time.perf_counter()
            result = solve_pddl(problem, planner="kitting", timeout_s=120)
            wall.append(time.perf_counter() - start)
            assert result.valid, result.describe()
        joint, serial = makespans(ws, kits)
        assert joint == output.schedule.makespan_s
        print(
            f"| {kits} | {statistics.median(planner):.3f} | {statistics.median(wall):.2f} "
            f"| {len(output.steps)} | {joint:.1f} | {serial:.1f} | {joint / serial:.3f} |"
        )
    if args.example:
        from kitpipe.examples import resolve_workstation
        from kitpipe.ontology import load_workstation

        example = load_workstation(resolve_workstation(args.example))
        joint, serial = makespans(example, 10)
        print(
            f"\nexample {args.example}, 10 kits: {joint:.1f} s with {len(example.robots)} robots, "
            f"{serial:.1f} s with the first alone, ratio {joint / serial:.3f}"
        )


if __name__ == "__main__":
    main()
