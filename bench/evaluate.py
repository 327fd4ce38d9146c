"""Evaluation speed: a generated CRCL program of many commands, streamed from disk.

The program repeats a kitting cycle on NIST's example workstation (kittingInstancesInit1.xml):
after switching to the part gripper, the robot picks part_b_1 out of its parts tray, lifts it,
puts it back, dwells, prints a message and sets its speed (8 commands, 6 of them actions, with
one two-pose MoveThroughTo over two lines). ``--distinct`` shifts the part's position slightly
in every cycle (within the 1 mm the gripper allows), so that no line repeats: the reader's
line cache cannot help then.

Figures (medians over ``--repeat`` runs, in one process, in CPU time of the process so that
other load on the machine does not distort them):

* read: iterating over the file's lines (the floor any reader pays);
* parse: reading the commands (``iter_program``);
* evaluate: reading, simulating and scoring (``evaluate``), in commands per second, and as a
  ratio to read.

Peak memory (ru_maxrss) is measured in fresh child processes for a program a tenth as long and
for the full program: streaming keeps it flat.

    python bench/evaluate.py                    # 1,000,000 commands, lines repeat
    python bench/evaluate.py --distinct         # every line different
    python bench/evaluate.py --commands 200000 --repeat 5 --json
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _clock() -> float:
    """CPU time of this process: robust when other processes share the machine."""
    return time.process_time()


NIST = Path("/work/shared/reference/nist/examples")
DOWN = "{0,0,-1},{1,0,0}"
HEAD = (
    "InitCanon()\n",
    'SetLengthUnits("meter")\n',
    "SetAbsoluteSpeed(1.0)\n",
    "OpenGripper()\n",
    f"MoveTo({{{{8.25,1,0.4}},{DOWN}}})\n",
    "OpenToolChanger()\n",
    f"MoveTo({{{{8.75,1,0.5}},{DOWN}}})\n",
    "CloseToolChanger()\n",
)
CYCLE = 8


def cycle(i: int, distinct: bool) -> list[str]:
    # part_b_1's top is at (6.42, 1, 0.1501); shifting it stays within the gripper's 1 mm
    x = f"{6.42 + (i % 1000) * 4e-7:.7f}" if distinct else "6.42"
    return [
        f"MoveThroughTo({{ {{{{{x},1,0.5}},{DOWN}}},\n",
        f"  {{{{{x},1,0.1501}},{DOWN}}} }}, 2)\n",
        "CloseGripper()\n",
        f"MoveTo({{{{{x},1,0.5}},{DOWN}}})\n",
        f"MoveStraightTo({{{{{x},1,0.1501}},{DOWN}}})\n",
        "OpenGripper()\n",
        f"Dwell({0.05 + (i % 1000) * 1e-6 if distinct else 0.05})\n",
        f'Message("cycle {i if distinct else 0}")\n',
        "SetRelativeSpeed(80)\n",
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


def time_read(path: Path) -> float:
    start = _clock()
    with path.open(encoding="utf-8") as f:
        for _ in f:
            pass
    return _clock() - start


def time_parse(path: Path, compat: bool) -> tuple[float, int]:
    from kitpipe.viewer.crcl import iter_program

    start = _clock()
    n = sum(1 for _ in iter_program(path, compat=compat))
    return _clock() - start, n


def time_evaluate(path: Path, compat: bool) -> tuple[float, int]:
    from kitpipe.viewer.crcl import iter_program
    from kitpipe.viewer.evaluate import evaluate

    init, goal = _states()
    start = _clock()
    result = evaluate(iter_program(path, compat=compat), init, goal, compat=compat)
    elapsed = _clock() - start
    m = result.metrics
    errors = m.total_errors - m.object_location_errors
    return elapsed, m.action_commands_executed + m.other_commands_executed + errors


def peak_rss_mb(path: Path, compat: bool) -> float:
    """Peak resident memory of a fresh process that evaluates ``path``."""
    here, target = str(Path(__file__).parent), str(path)
    code = (
        "import resource, sys\n"
        f"sys.path.insert(0, {here!r})\n"
        "import evaluate as b\n"
        f"b.time_evaluate(b.Path({target!r}), {compat!r})\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return int(out.stdout.split()[-1]) / 1024.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=1_000_000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--distinct", action="store_true", help="no line repeats")
    parser.add_argument("--compat", action="store_true", help="the 2013 program's rules")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)

    with tempfile.TemporaryDirectory() as tmp:
        full = Path(tmp) / "program.crcl"
        tenth = Path(tmp) / "program_tenth.crcl"
        write_program(full, args.commands, args.distinct)
        write_program(tenth, max(args.commands // 10, 20), args.distinct)
        reads, parses, evals = [], [], []
        count = 0
        for _ in range(args.repeat):
            reads.append(time_read(full))
            t, count = time_parse(full, args.compat)
            parses.append(t)
            t, checked = time_evaluate(full, args.compat)
            evals.append(t)
        if checked != count:
            raise SystemExit(f"evaluated {checked} commands of {count}")
        read_s, parse_s, eval_s = (statistics.median(x) for x in (reads, parses, evals))
        rss_tenth = peak_rss_mb(tenth, args.compat)
        rss_full = peak_rss_mb(full, args.compat)
    figures = {
        "commands": count,
        "distinct_lines": args.distinct,
        "compat": args.compat,
        "repeat": args.repeat,
        "read_lines_per_s": count / read_s,
        "parse_commands_per_s": count / parse_s,
        "evaluate_commands_per_s": count / eval_s,
        "evaluate_seconds": eval_s,
        "evaluate_vs_read": eval_s / read_s,
        "peak_rss_mb_tenth": rss_tenth,
        "peak_rss_mb_full": rss_full,
        "own_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    }
    if args.json:
        print(json.dumps(figures, indent=2))
        return 0
    print(f"program: {count:,} commands ({'distinct' if args.distinct else 'repeating'} lines)")
    print(f"medians of {args.repeat} runs")
    print(f"  read lines      {count / read_s:12,.0f} /s")
    print(f"  parse           {count / parse_s:12,.0f} commands/s")
    print(
        f"  evaluate        {count / eval_s:12,.0f} commands/s   ({eval_s:.2f} s, "
        f"{eval_s / read_s:.1f}x the time to read the lines)"
    )
    print(f"  peak RSS        {rss_tenth:8.1f} MB for {args.commands // 10:,} commands, "
          f"{rss_full:.1f} MB for {count:,}")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
