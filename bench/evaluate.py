"""Evaluation speed: a generated CRCL program of many commands, streamed from disk.

The program repeats a kitting cycle on NIST's example workstation (kittingInstancesInit1.xml),
written in the layout of NIST's commands1 (``{{x,y,z}, {Z axis}, {X axis}}``): after switching
to the part gripper, the robot picks part_b_1 out of its parts tray, lifts it, puts it back,
dwells, prints a message and sets its speed (8 commands, 6 of them actions, with one two-pose
MoveThroughTo over two lines). Two programs are measured:

* distinct (the headline figure): the part's position shifts by 3 nm in every cycle (staying
  within the 1 mm the gripper allows), and the dwell time, message and speed differ too, so no
  line with a number or a text repeats (only ``CloseGripper()`` and ``OpenGripper()`` do): the
  reader's cache of parsed lines cannot help, as in a real program whose poses all differ;
* repeating: every cycle is the same text.

Each is measured in both the documented grammar and rules and ``--compat`` (the 2013 program);
the documented mode without its collision check (``collisions=False``: the simulation alone;
``bench/collisions.py`` measures the check).
Figures are medians over ``--repeat`` runs in one process, each in wall time and in CPU time
of the process (the machine's load average is printed before and after; CPU time is the
figure to compare when other jobs share the cores):

* read: iterating over the file's lines (the floor any reader pays);
* parse: reading the commands (``iter_program``);
* evaluate: end to end, reading from disk, parsing, simulating and scoring
  (``evaluate(iter_program(...))``), in commands per second, and as a ratio to read; the
  compiled kernel (viewer/_kernel.c) reads and simulates the usual lines;
* baseline: the same evaluation in Python alone (the kernel switched off), measured in the same
  run, and the kernel's speed-up over it (``--no-baseline`` skips it).

Peak memory (ru_maxrss) is measured in fresh child processes evaluating the distinct program of
a tenth of the length and of the full length: streaming keeps it flat.

``--instructions`` also counts the instructions executed per command, a figure the machine's
load does not change: valgrind (callgrind) runs child processes evaluating the distinct program
of 20,000 and of 40,000 commands, with the kernel and in Python alone, and the difference
between the two lengths is divided by 20,000 (start-up and loading cancel out).

    python bench/evaluate.py                       # 1,000,000 commands, both programs and modes
    python bench/evaluate.py --programs distinct --modes compat
    python bench/evaluate.py --commands 200000 --repeat 5 --json
    python bench/evaluate.py --no-baseline --no-memory      # the kernel's figures only
    python bench/evaluate.py --programs distinct --instructions  # and instructions per command
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from reference import NIST_EXAMPLES as NIST

DOWN = "{0,0,-1}, {1,0,0}"
HEAD = (
    "InitCanon()\n",
    'SetLengthUnits("meter")\n',
    "SetAbsoluteSpeed(1.0)\n",
    "OpenGripper()\n",
    f"MoveTo({{{{8.25,1,0.4}}, {DOWN}}})\n",
    "OpenToolChanger()\n",
    f"MoveTo({{{{8.75,1,0.5}}, {DOWN}}})\n",
    "CloseToolChanger()\n",
)
CYCLE = 8


def cycle(i: int, distinct: bool) -> list[str]:
    """The lines of cycle ``i``."""
    # part_b_1's top is at (6.42, 1, 0.1501); 125,000 cycles shift it by 0.375 mm at most
    x = f"{6.42 + i * 3e-9:.10f}" if distinct else "6.42"
    dwell = f"{0.05 + i * 1e-9:.9f}" if distinct else "0.05"
    speed = f"{80 - i * 1e-7:.7f}" if distinct else "80"
    return [
        f"MoveThroughTo({{ {{{{{x},1,0.5}}, {DOWN}}},\n",
        f"  {{{{{x},1,0.1501}}, {DOWN}}} }}, 2)\n",
        "CloseGripper()\n",
        f"MoveTo({{{{{x},1,0.5}}, {DOWN}}})\n",
        f"MoveStraightTo({{{{{x},1,0.1501}}, {DOWN}}})\n",
        "OpenGripper()\n",
        f"Dwell({dwell})\n",
        f'Message("cycle {i if distinct else 0}")\n',
        f"SetRelativeSpeed({speed})\n",
    ]


def write_program(path: Path, commands: int, distinct: bool) -> None:
    """A program of exactly ``commands`` commands (written line by line)."""
    with path.open("w", encoding="utf-8") as out:
        out.writelines(HEAD)
        done, i = len(HEAD), 0
        while done + CYCLE < commands:
            out.writelines(cycle(i, distinct))
            done += CYCLE
            i += 1
        while done < commands - 1:
            out.write("Dwell(0.01)\n")
            done += 1
        out.write("EndCanon(0)\n")


def _states():  # type: ignore[no-untyped-def]
    from kitpipe.ontology import load_workstation

    return (
        load_workstation(NIST / "kittingInstancesInit1.xml"),
        load_workstation(NIST / "kittingInstancesGoal1.xml"),
    )


Times = tuple[float, float]  # wall and CPU seconds


def _clocks() -> Times:
    return time.perf_counter(), time.process_time()


def _since(start: Times) -> Times:
    wall, cpu = _clocks()
    return wall - start[0], cpu - start[1]


def time_read(path: Path) -> Times:
    start = _clocks()
    with path.open(encoding="utf-8") as f:
        for _ in f:
            pass
    return _since(start)


def time_parse(path: Path, compat: bool) -> tuple[Times, int]:
    from kitpipe.crcl import iter_program

    start = _clocks()
    n = sum(1 for _ in iter_program(path, compat=compat))
    return _since(start), n


def time_evaluate(path: Path, compat: bool, kernel: bool = True) -> tuple[Times, int]:
    from kitpipe.crcl import iter_program
    from kitpipe.viewer import simulation
    from kitpipe.viewer.evaluate import evaluate

    if kernel and simulation.KERNEL is None:
        raise SystemExit("the evaluator's kernel is not built: run ./setup.sh --no-run")
    init, goal = _states()
    built = simulation.KERNEL
    if not kernel:
        simulation.KERNEL = None
    try:
        start = _clocks()
        # (the simulation alone: bench/collisions.py measures the documented mode's sweep)
        result = evaluate(
            iter_program(path, compat=compat), init, goal, compat=compat, collisions=False
        )
        elapsed = _since(start)
    finally:
        simulation.KERNEL = built
    m = result.metrics
    errors = m.total_errors - m.object_location_errors
    return elapsed, m.action_commands_executed + m.other_commands_executed + errors


def _evaluating(path: Path, compat: bool, kernel: bool = True, then: str = "") -> list[str]:
    """A fresh Python process that evaluates ``path`` (then runs the code ``then``)."""
    code = (
        "import resource, sys\n"
        f"sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "import evaluate as b\n"
        f"b.time_evaluate(b.Path({str(path)!r}), {compat!r}, {kernel!r})\n"
        f"{then}\n"
    )
    return [sys.executable, "-c", code]


def peak_rss_mb(path: Path, compat: bool) -> float:
    """Peak resident memory of a fresh process that evaluates ``path``."""
    peak = "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)"
    out = subprocess.run(
        _evaluating(path, compat, then=peak), capture_output=True, text=True, check=True
    )
    return int(out.stdout.split()[-1]) / 1024.0


def instructions(path: Path, compat: bool, kernel: bool) -> int:
    """Instructions (callgrind's count) of a fresh process that evaluates ``path``."""
    command = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null"]
    try:
        out = subprocess.run(
            [*command, *_evaluating(path, compat, kernel)],
            capture_output=True,
            text=True,
            check=True,
        )
    except FileNotFoundError:
        raise SystemExit("--instructions needs valgrind") from None
    counts = [line.split()[-1] for line in out.stderr.splitlines() if "Collected :" in line]
    return int(counts[-1])


def instructions_per_command(tmp: Path, compat: bool, kernel: bool) -> float:
    short, long = tmp / "i20k.crcl", tmp / "i40k.crcl"
    if not long.exists():
        write_program(short, 20_000, True)
        write_program(long, 40_000, True)
    return (instructions(long, compat, kernel) - instructions(short, compat, kernel)) / 20_000


def _median(times: list[Times]) -> Times:
    return statistics.median(t[0] for t in times), statistics.median(t[1] for t in times)


def measure(path: Path, compat: bool, repeat: int, baseline: bool) -> dict[str, float]:
    """Median figures of one program in one mode."""
    reads: list[Times] = []
    parses: list[Times] = []
    evals: list[Times] = []
    pythons: list[Times] = []
    count = checked = 0
    for _ in range(repeat):
        reads.append(time_read(path))
        t, count = time_parse(path, compat)
        parses.append(t)
        t, checked = time_evaluate(path, compat)
        evals.append(t)
        if checked != count:
            raise SystemExit(f"evaluated {checked} commands of {count}")
        if baseline:
            t, checked = time_evaluate(path, compat, kernel=False)
            pythons.append(t)
            if checked != count:
                raise SystemExit(f"evaluated {checked} commands of {count} without the kernel")
    (_read_w, read_c), (parse_w, parse_c), (eval_w, eval_c) = map(_median, (reads, parses, evals))
    extra: dict[str, float] = {}
    if baseline:
        py_w, py_c = _median(pythons)
        extra = {
            "python_commands_per_s_cpu": count / py_c,
            "python_commands_per_s_wall": count / py_w,
            "kernel_speedup_cpu": py_c / eval_c,
        }
    return {
        "commands": count,
        "read_lines_per_s_cpu": count / read_c,
        "parse_commands_per_s_cpu": count / parse_c,
        "parse_commands_per_s_wall": count / parse_w,
        "evaluate_commands_per_s_cpu": count / eval_c,
        "evaluate_commands_per_s_wall": count / eval_w,
        "evaluate_cpu_s": eval_c,
        "evaluate_wall_s": eval_w,
        "evaluate_vs_read_cpu": eval_c / read_c,
        **extra,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument(
        "--programs", default="distinct,repeating", help="distinct and/or repeating (comma list)"
    )
    parser.add_argument("--modes", default="documented,compat", help="documented and/or compat")
    parser.add_argument("--no-memory", action="store_true", help="skip the peak RSS runs")
    parser.add_argument(
        "--no-baseline", action="store_true", help="skip the evaluation in Python alone"
    )
    parser.add_argument(
        "--instructions", action="store_true", help="count instructions per command (valgrind)"
    )
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    programs = [p for p in args.programs.split(",") if p]
    modes = [m for m in args.modes.split(",") if m]
    if not set(programs) <= {"distinct", "repeating"} or not set(modes) <= {"documented", "compat"}:
        parser.error("--programs: distinct,repeating; --modes: documented,compat")

    load_before = os.getloadavg()
    runs: list[dict[str, object]] = []
    with tempfile.TemporaryDirectory() as tmp:
        for program in programs:
            full = Path(tmp) / f"{program}.crcl"
            write_program(full, args.commands, program == "distinct")
            tenth = Path(tmp) / f"{program}_tenth.crcl"
            if program == "distinct" and not args.no_memory:
                write_program(tenth, max(args.commands // 10, 20), True)
            for mode in modes:
                compat = mode == "compat"
                run: dict[str, object] = {"program": program, "mode": mode}
                run.update(measure(full, compat, args.repeat, not args.no_baseline))
                if program == "distinct" and not args.no_memory:
                    run["peak_rss_mb_tenth"] = peak_rss_mb(tenth, compat)
                    run["peak_rss_mb_full"] = peak_rss_mb(full, compat)
                if program == "distinct" and args.instructions:
                    for kernel, key in ((True, "kernel"), (False, "python")):
                        count = instructions_per_command(Path(tmp), compat, kernel)
                        run[f"instructions_per_command_{key}"] = count
                runs.append(run)
    load_after = os.getloadavg()
    figures = {
        "commands": args.commands,
        "repeat": args.repeat,
        "cpus": os.cpu_count(),
        "load_average_before": load_before,
        "load_average_after": load_after,
        "runs": runs,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"program of {args.commands:,} commands; medians of {args.repeat} runs; "
          f"{os.cpu_count()} CPUs, load average (1, 5, 15 min) "
          f"{_load(load_before)} before, {_load(load_after)} after")  # fmt: skip
    for run in runs:
        n = run["commands"]
        print(f"{run['program']} lines, {run['mode']} mode:")
        print(f"  read lines   {run['read_lines_per_s_cpu']:12,.0f} /s (CPU)")
        print(f"  parse        {run['parse_commands_per_s_cpu']:12,.0f} commands/s (CPU), "
              f"{run['parse_commands_per_s_wall']:,.0f} (wall)")  # fmt: skip
        print(f"  evaluate     {run['evaluate_commands_per_s_cpu']:12,.0f} commands/s (CPU), "
              f"{run['evaluate_commands_per_s_wall']:,.0f} (wall); {run['evaluate_cpu_s']:.2f} s "
              f"CPU, {run['evaluate_wall_s']:.2f} s wall, {run['evaluate_vs_read_cpu']:.1f}x "
              f"the time to read the lines")  # fmt: skip
        if "python_commands_per_s_cpu" in run:
            print(f"  baseline     {run['python_commands_per_s_cpu']:12,.0f} commands/s (CPU), "
                  f"{run['python_commands_per_s_wall']:,.0f} (wall) in Python alone; the kernel "
                  f"is {run['kernel_speedup_cpu']:.2f}x as fast")  # fmt: skip
        if "instructions_per_command_kernel" in run:
            k, p = run["instructions_per_command_kernel"], run["instructions_per_command_python"]
            print(f"  instructions {k:12,.0f} per command, {p:,.0f} in Python alone "
                  f"({p / k:.2f}x)")  # type: ignore[operator]  # fmt: skip
        if "peak_rss_mb_full" in run:
            print(f"  peak RSS     {run['peak_rss_mb_tenth']:8.1f} MB for {args.commands // 10:,} "
                  f"commands, {run['peak_rss_mb_full']:.1f} MB for {n:,}")  # fmt: skip
    return 0


def _load(load: tuple[float, float, float]) -> str:
    return "/".join(f"{x:.1f}" for x in load)


if __name__ == "__main__":
    sys.exit(main())
