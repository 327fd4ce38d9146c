"""The compiled kernel (viewer/_kernel.c) changes nothing but speed.

Random programs on NIST's workstation, mixing the usual lines the kernel takes with every kind
of line near them it must leave to Python (other layouts, numbers float() does not read,
speeds out of range, unusual axes, sequence errors, blank and non-ASCII lines, the last command),
are evaluated with the kernel (``Simulator.run_lines``) and without it (``Simulator.run`` on the
commands of the text reader); the state of the simulator and of every object must be the same to
the last bit, and so must any error. The kernel must also really take the usual lines.
"""

from __future__ import annotations

import hashlib
import random
from pathlib import Path
from typing import Any

import pytest

from kitpipe.crcl import TextFile, iter_program, iter_text_crcl
from kitpipe.crcl import text as crcl_text
from kitpipe.errors import EvaluationError
from kitpipe.ontology import load_workstation
from kitpipe.viewer import _kernel as kernel
from kitpipe.viewer import simulation
from kitpipe.viewer.evaluate import evaluate
from kitpipe.viewer.simulation import Simulator
from kitpipe.viewer.world import World
from tests.conftest import NIST_EXAMPLES, ROOT


@pytest.fixture(scope="module")
def init():
    return load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")


@pytest.fixture(scope="module")
def goal():
    return load_workstation(NIST_EXAMPLES / "kittingInstancesGoal1.xml")


def test_the_kernel_is_built_from_the_current_source() -> None:
    source = hashlib.sha256((ROOT / "viewer" / "_kernel.c").read_bytes()).hexdigest()
    assert source == kernel.SOURCE, "viewer/_kernel.c changed: run ./setup.sh --no-run again"
    assert simulation.KERNEL is kernel


# ------------------------------------------------------------------------------ the programs
USUAL = "{0,0,-1}, {1,0,0}"
AXES = [USUAL] * 12 + [
    "{0,0,-1},{1,0,0}",
    "{0.0,0,-1}, {1,0,0}",
    "{0,0,-1},  {1,0,0}",
    "{0,0,-1}, {0,1,0}",
    "{0,0,1}, {1,0,0}",
    "{0,0,-1}, {1,0,1}",  # not orthogonal: an error in both
]
#: places worth going to (m): parts, trays, the table, the holders, nowhere
PLACES = [
    (6.42, 1, 0.1501),
    (6.42, 1, 0.5),
    (6.5, 1.05, 0.1501),
    (1.5, 1, 0.0001),
    (4, 1, 0.5001),
    (4.14, 0.93, 0.6501),
    (4.1, 1.1, 0.5251),
    (8.25, 1, 0.4),
    (8.75, 1, 0.5),
    (8.75, 1, 0.475),
    (2, 3, 1),
]


def number(rng: random.Random, value: float) -> str:
    """``value`` written in one of the ways a program may, now and then as no number at all."""
    form = rng.randrange(14)
    if form == 0:
        return f"{value:e}"
    if form == 1:
        return f"+{value}" if value >= 0 else f"{value}"
    if form == 2:
        return f"{value:.3f}".rstrip("0")  # "1." and the like
    if form == 3:
        return rng.choice(["1e", "1..2", "--1", "1e5e", ".", "e3"])
    if form == 4:
        return f"{value + rng.uniform(-1e-3, 1e-3)!r}"
    return repr(value)


def pose(rng: random.Random, inch: bool = False) -> str:
    x, y, z = rng.choice(PLACES)
    if rng.random() < 0.3:
        x, y, z = x + rng.uniform(-0.002, 0.002), y + rng.uniform(-0.002, 0.002), z
    if inch:
        x, y, z = x / 0.0254, y / 0.0254, z / 0.0254
    return f"{{{{{number(rng, x)},{number(rng, y)},{number(rng, z)}}}, {rng.choice(AXES)}}}"


def through(rng: random.Random) -> str:
    n = rng.randint(1, 4)
    poses = [pose(rng) for _ in range(n)]
    count = n if rng.random() < 0.85 else n + 1
    form = rng.randrange(6)
    if form == 0:  # one line
        return f"MoveThroughTo({{ {', '.join(poses)} }}, {count})\n"
    if form == 1:  # spaces after a comma (the 2013 parser wants the line to end there)
        return "MoveThroughTo({ " + ", \n  ".join(poses) + f" }}, {count})\n"
    if form == 2:  # unfinished: the next command starts before it ends
        return "MoveThroughTo({ " + ",\n  ".join(poses) + ",\n"
    if form == 3:  # a blank line inside
        return "MoveThroughTo({ " + ",\n\n  ".join(poses) + f" }}, {count})\n"
    return "MoveThroughTo({ " + ",\n  ".join(poses) + f" }}, {count})\n"


def line(rng: random.Random) -> str:
    kind = rng.randrange(32)
    if kind < 8:
        return f"{rng.choice(['MoveTo', 'MoveStraightTo'])}({pose(rng)})\n"
    if kind < 11:
        return through(rng)
    if kind < 15:
        return rng.choice(["CloseGripper()\n", "OpenGripper()\n"])
    if kind == 15:
        return f"Dwell({number(rng, rng.choice([0.05, 0.0, 1.5, -0.2]))})\n"
    if kind == 16:
        return rng.choice(['Message("cycle 3")\n', 'Message("")\n', 'Message("é")\n'])
    if kind in (17, 18):
        name = rng.choice(["SetRelativeSpeed", "SetRelativeAcceleration"])
        value = rng.choice([0.0, 0.5, 1.0, 37.5, 80.0, 100.0, 100.5, -3.0])
        return f"{name}({number(rng, value)})\n"
    if kind == 19:
        return rng.choice(["SetAbsoluteSpeed(0.5)\n", "SetAbsoluteSpeed(0)\n"])
    if kind == 20:
        unit = rng.choice(["meter", "millimeter", "inch", "mm"])
        return f'SetLengthUnits("{unit}")\n'
    if kind == 21:
        return rng.choice(["OpenToolChanger()\n", "CloseToolChanger()\n"])
    if kind == 22:
        return rng.choice(["InitCanon()\n", "EndCanon(0)\n"])
    if kind == 23:
        return rng.choice(["\n", "   \n", "\t\n", "\f\n", " \r x\n"])
    if kind == 24:  # the usual lines, written otherwise
        text = f"MoveTo({pose(rng)})"
        return rng.choice([f"  {text}\n", f"{text}\t\n", f"{text}\r\n", f"{text} x\n"])
    if kind == 25:
        return rng.choice(["MoveT({{1,1,1}, {0,0,-1}, {1,0,0}})\n", "Dwel(1)\n", "junk\n"])
    if kind == 26:
        return f"SetEndPointTolerance({rng.choice(['0.1', '-1'])})\n"
    if kind == 27:
        return "SetTimingModel()\n"
    if kind == 28:
        return f'SetAngleUnits("{rng.choice(["degree", "radian"])}")\n'
    return f"MoveTo({pose(rng)})\n"


def program(seed: int) -> list[str]:
    rng = random.Random(seed)
    lines = ["InitCanon()\n"] if rng.random() < 0.9 else []
    lines.append('SetLengthUnits("meter")\n')
    for _ in range(rng.randint(20, 70)):
        lines.append(line(rng))
    if rng.random() < 0.7:
        lines.append("EndCanon(0)\n")
    lines.extend(rng.choice([[], ["\n"], ["  \n", "\n"], [f"MoveTo({pose(rng)})\n"]]))
    text = "".join(lines)
    return text.splitlines(keepends=True)


def state(sim: Simulator) -> str:
    """Everything the simulation knows, as text (repr keeps every bit, and the sign of zero)."""
    fields = [
        "action",
        "other",
        "distance",
        "time",
        "useless",
        "range_errors",
        "parse_errors",
        "sequence_errors",
        "gripper_errors",
        "tool_errors",
        "motion_errors",
        "state",
        "length_unit",
        "length_factor",
        "angle_unit",
        "angle_factor",
        "rel_speed",
        "speed",
        "rel_accel",
        "accel",
        "end_point_tol",
        "end_angle_tol",
        "int_point_tol",
        "frame",
        "gripper_open",
        "changer_open",
        "index",
        "now",
        "now_x",
        "now_z",
        "robot_dirty",
        "message",
    ]
    w = sim.world
    things = [
        (t.name, t.kind, t.ref, t.rel, t.world, t.children, t.holds, t.relative_location)
        for t in w.sorted_things()
    ]
    return repr(([getattr(sim, f) for f in fields], w.robot_effector, things))


def outcome(sim: Simulator, run: Any) -> tuple[str, str | None]:
    try:
        run()
    except EvaluationError as exc:
        return state(sim), f"{exc} (line {exc.line})"
    return state(sim), None


def both(init, goal, lines: list[str], compat: bool, timing: str) -> tuple[Any, Any, int]:
    """The outcome with the kernel and without, and how many commands the kernel took."""
    taken = 0

    class Counting:  # the kernel, counting what it takes
        Feed = kernel.Feed

        @staticmethod
        def run(sim: Simulator, feed: Any) -> int:
            nonlocal taken
            done: int = kernel.run(sim, feed)
            taken += done
            return done

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(simulation, "KERNEL", Counting)
        fast = Simulator(World(init), World(goal), compat=compat, timing=timing)
        with_kernel = outcome(fast, lambda: fast.run_lines(lines, compat=compat))
    slow = Simulator(World(init), World(goal), compat=compat, timing=timing)
    without = outcome(slow, lambda: slow.run(iter_text_crcl(lines, compat=compat)))
    return with_kernel, without, taken


@pytest.mark.parametrize("compat", [False, True])
@pytest.mark.parametrize("timing", ["nist", "trapezoid"])
def test_random_programs_come_out_the_same_with_and_without_the_kernel(
    init, goal, compat, timing
) -> None:
    taken = errors = 0
    for seed in range(150):
        lines = program(seed)
        with_kernel, without, n = both(init, goal, lines, compat, timing)
        assert with_kernel == without, f"program {seed}:\n{''.join(lines)}"
        taken += n
        errors += without[1] is not None
    # the programs exercise both the kernel and the errors that stop an evaluation
    assert errors > 0
    if timing == "nist":
        assert taken > 500
    else:
        assert taken > 100  # no move under this timing, the other usual commands still


def cycle(i: int) -> list[str]:
    x = f"{6.42 + i * 3e-9:.10f}"
    return [
        f"MoveThroughTo({{ {{{{{x},1,0.5}}, {USUAL}}},\n",
        f"  {{{{{x},1,0.1501}}, {USUAL}}} }}, 2)\n",
        "CloseGripper()\n",
        f"MoveTo({{{{{x},1,0.5}}, {USUAL}}})\n",
        f"MoveStraightTo({{{{{x},1,0.1501}}, {USUAL}}})\n",
        "OpenGripper()\n",
        f"Dwell({0.05 + i * 1e-9:.9f})\n",
        f'Message("cycle {i}")\n',
        f"SetRelativeSpeed({80 - i * 1e-7:.7f})\n",
    ]


HEAD = [
    "InitCanon()\n",
    'SetLengthUnits("meter")\n',
    "OpenGripper()\n",
    f"MoveTo({{{{8.25,1,0.4}}, {USUAL}}})\n",
    "OpenToolChanger()\n",
    f"MoveTo({{{{8.75,1,0.5}}, {USUAL}}})\n",
    "CloseToolChanger()\n",
]


@pytest.mark.parametrize("compat", [False, True])
def test_the_kernel_takes_the_usual_lines(init, goal, compat) -> None:
    # the picking cycle of bench/evaluate.py: all but the gripper commands are the kernel's
    lines = HEAD + [text for i in range(300) for text in cycle(i)] + ["EndCanon(0)\n"]
    with_kernel, without, taken = both(init, goal, lines, compat, "nist")
    assert with_kernel == without
    assert without[1] is None
    # the head's first move (the second has no gripper to move), and six commands of each cycle
    assert taken == 1 + 300 * 6


@pytest.mark.parametrize("compat", [False, True])
def test_nist_program_scores_the_same_through_the_kernel(init, goal, compat) -> None:
    path = NIST_EXAMPLES / "commands1"
    fast = evaluate(iter_program(path, compat=compat), init, goal, compat=compat)
    commands = list(iter_program(path, compat=compat))
    slow = evaluate(commands, init, goal, compat=compat)
    assert fast == slow
    assert fast.metrics.action_commands_executed == 34


def test_a_text_file_streams_its_commands(tmp_path: Path) -> None:
    path = tmp_path / "p.txt"
    path.write_text("InitCanon()\nDwell(1)\n\nEndCanon(0)\n", encoding="utf-8")
    stream = iter_program(path)
    assert isinstance(stream, TextFile) and not stream.started
    assert [(c.name, c.line) for c in stream] == [
        ("InitCanon", 1),
        ("Dwell", 2),
        ("EndCanon", 4),
    ]
    assert stream.started


# ------------------------------------------------------------------------------ the feed
@pytest.mark.parametrize("compat", [False, True])
def test_the_readers_read_the_same_from_the_feed_and_from_python_lines(compat) -> None:
    reader = crcl_text._iter_compat if compat else crcl_text._iter_strict
    for seed in range(150):
        lines = program(seed)
        from_feed = list(reader(kernel.Feed(lines)))
        from_python = list(reader(crcl_text._Lines(lines)))
        assert [(c, c.line) for c in from_feed] == [(c, c.line) for c in from_python]


@pytest.mark.parametrize("feed", [kernel.Feed, crcl_text._Lines])
def test_feed_numbers_its_lines_and_gives_one_back(feed) -> None:
    lines = feed(["a\n", "b\n", "c\n"])
    assert next(lines) == "a\n" and lines.number == 1
    assert lines.next() == "b\n" and lines.number == 2
    lines.unread()
    assert lines.number == 1
    assert list(lines) == ["b\n", "c\n"] and lines.number == 3
    assert lines.next() is None


def test_feed_tells_whether_a_command_is_still_to_come() -> None:
    lines = kernel.Feed(["Dwell(1)\n", "  \n", "\f\n", " \r x\n"])
    assert lines.has_command(False) and lines.has_command(True)
    next(lines)
    # documented: " \r x" is a line with a command; the 2013 program skips it, as it does
    # nothing but spaces and tabs before a line break, but not a form feed
    assert lines.has_command(False)
    assert lines.has_command(True)
    next(lines), next(lines)
    assert lines.has_command(False) and not lines.has_command(True)
    next(lines)
    assert not lines.has_command(False)
    assert lines.number == 4  # looking ahead takes no line


def test_feed_refuses_lines_that_are_not_text() -> None:
    feed = kernel.Feed(iter(["Dwell(1)\n", b"Dwell(2)\n"]))
    with pytest.raises(TypeError, match="must be str"):
        feed.has_command(False)
        feed.has_command(False)
        next(feed), next(feed)


def test_the_kernel_reads_numbers_as_float_does() -> None:
    # every bit, the sign of zero included; and no number where float() reads none
    rng = random.Random(7)
    chars = "0123456789.eE+-"
    checked = exact = 0
    for _ in range(60000):
        r = rng.random()
        if r < 0.3:  # anything made of number characters
            field = "".join(rng.choice(chars) for _ in range(rng.randint(1, 8)))
        elif r < 0.6:  # floats as Python writes them
            v = rng.uniform(-1e4, 1e4) * 10.0 ** rng.randint(-30, 30)
            places = rng.randint(0, 20)
            field = rng.choice([repr(v), f"{v:e}", f"{v:.{places}f}", f"{v:.{places + 1}g}"])
        else:  # decimal literals of up to 20 digits, around the kernel's exact limits
            digits = "".join(rng.choice("0123456789") for _ in range(rng.randint(1, 20)))
            at = rng.randint(0, len(digits))
            field = digits[:at] + "." + digits[at:]
            if rng.random() < 0.5:
                field += rng.choice("eE") + rng.choice(["", "+", "-"]) + str(rng.randint(0, 40))
            if rng.random() < 0.3:
                field = rng.choice("+-") + field
        if len(field) > 64 or any(c not in chars for c in field):
            continue
        try:
            expected: float | None = float(field)
        except ValueError:
            expected = None
        got = kernel.number(field)
        assert repr(got) == repr(expected), field
        checked += 1
        exact += expected is not None
    assert checked > 50000 and exact > 20000
