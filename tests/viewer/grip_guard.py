"""Random gripping programs on NIST's workstation and digests of every state they go through.

Used by test_simulation_grip_guard.py, which compares the digests with those recorded in
data/grip_states.json. That file was written by the simulation of commit 280962d (before the
gripper's commands were made faster): in a checkout of that commit, with kitpipe installed
from it (``pip install -e .``) and this file copied into its tests/viewer::

    python -m tests.viewer.grip_guard tests/viewer/data/grip_states.json

It was written anew twice, on purpose. Once when tool changes came to leave an end effector as
it lies in the documented mode (put into a holder: its axes relative to the holder from its
pose in the workstation, no longer its axes relative to the robot; taken up: its axes as it
lay, no longer X 1,0,0; docs/evaluator.md, departure 23): the same axes on NIST's files,
without the negative zeros the old rule gave, and other axes where the random programs turn
the gripper before a tool change. Once when the evaluator took up its departures 20 to 22:
the documented mode's digests changed only by the warning on a release in mid-air (they were
the same with that message left out), the 2013 mode's by its rotation rate and its stop at
such a release.

Its program digests were written anew once more when CRCL's pose class was renamed: they
now digest each command's name and values, no class names; the programs were checked to be
the same as those of the previous digests, in a checkout of the commit before the rename.

Regenerate it only on purpose, when the simulation's behaviour is meant to change.

A program is a list of CRCL command objects made from a seeded random.Random (only random(),
randrange() and choice(), whose sequences Python keeps from version to version): moves over
the parts, grips and releases in the parts trays, the kit tray, on the work table, in the
large boxes and in the air, tool changes, odd orientations, units, speeds and dwells. Each is
executed command by command with Simulator.execute in both modes (documented and compat);
after every command the state is written down: the metrics, the message, the robot's settings
and, for every object in name order, its kind, reference object, primary pose, workstation
pose, children (in order) and other attributes, pickled (every float as its 8 bytes, the sign
of zero included). One run per mode also calls fresh() after every command, as a viewer does
before drawing; with the trapezoid timing model (which changes only the time) the metrics and
the message after every command, and the last state, are written down. The sha256 of it all
is the digest of the run.

The floats come from IEEE arithmetic and the C library's sqrt, atan2, cos, sin and hypot;
the digests were made with CPython 3.11 on x86-64 Linux (glibc).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import json
import pickle
import sys
from pathlib import Path
from random import Random

from kitpipe.crcl.model import (
    CloseGripper,
    CloseToolChanger,
    Command,
    CrclPose,
    Dwell,
    EndCanon,
    InitCanon,
    Message,
    MoveStraightTo,
    MoveThroughTo,
    MoveTo,
    OpenGripper,
    OpenToolChanger,
    SetAbsoluteAcceleration,
    SetAbsoluteSpeed,
    SetLengthUnits,
    SetRelativeSpeed,
)
from kitpipe.ontology import Workstation, load_workstation
from kitpipe.viewer.simulation import Simulator
from kitpipe.viewer.world import World
from tests.conftest import NIST_EXAMPLES

NIST = NIST_EXAMPLES
PROGRAMS = 30
KITTING = 4
COMMANDS = 150

Vec3 = tuple[float, float, float]
DOWN: Vec3 = (0.0, 0.0, -1.0)
X: Vec3 = (1.0, 0.0, 0.0)
#: X axes with Z pointing down (mostly the usual one), and a few tilted Z axes
X_AXES: tuple[Vec3, ...] = (X,) * 6 + (
    (0.0, 1.0, 0.0),
    (0.6, 0.8, 0.0),
    (-1.0, 0.0, 0.0),
    (1.0, 0.00005, 0.0),
    (0.70710678, -0.70710678, 0.0),
)
TILTED: tuple[tuple[Vec3, Vec3], ...] = (
    ((0.0, 0.6, -0.8), X),
    ((0.00005, 0.0, -1.0), X),
    ((0.0, 0.0, 1.0), X),
)
#: parts (m): where each one's bottom is at first (every part is 0.15 m high)
PARTS: dict[str, Vec3] = {
    "part_a_1": (5.659, 1.1, 0.0001),
    "part_a_2": (5.659, 0.9, 0.0001),
    "part_b_1": (6.42, 1.0, 0.0001),
    "part_c_1": (7.61, 1.02, 0.0001),
}
HEIGHT = 0.15
#: trays (their bottoms): the kit tray and the parts trays (with their parts)
TRAYS: dict[str, Vec3] = {
    "kit_tray_1": (1.5, 1.0, 0.0001),
    "part_a_supply": (5.5, 1.0, 0.0),
    "part_b_supply": (6.5, 1.0, 0.0),
    "part_c_supply": (7.5, 1.0, 0.0),
}
#: the large boxes' bottoms (finished kits, empty kit trays)
BOXES: tuple[Vec3, ...] = ((2.5, 1.0, 0.0), (1.5, 1.0, 0.0))
#: spots on the work table (top at 0.5 m around (4, 1)) and offsets within trays
TABLE = tuple((4.0 + dx, 1.0 + dy, 0.5) for dx in (-0.5, 0.0, 0.3) for dy in (-0.2, 0.0, 0.2))
OFFSETS = ((0.0, 0.0), (0.1, 0.05), (-0.2, 0.0), (0.0, -0.1), (0.14, 0.07), (-0.14, -0.07))
#: tool holders (quill end at z 0.49991 m): the tray gripper's (length 0.1 m) at x 8.25, the
#: part gripper's (0.025 m) at x 8.75
HOLDER_Z = 0.49991
LENGTH = {"tray": 0.1, "part": 0.025}
HOLDER_X = {"tray": 8.25, "part": 8.75}
JITTER = (0.0,) * 8 + (0.00005, -0.00005, 0.0005, -0.003)


class Maker:
    """Builds one random program, keeping a rough idea of where things are (the idea may be
    wrong: an object that was not gripped is thought to be where it was put)."""

    def __init__(self, seed: int) -> None:
        self.rng = Random(seed)
        self.cmds: list[Command] = [InitCanon(), SetLengthUnits("meter"), SetAbsoluteSpeed(1.0)]
        self.factor = 1.0  # program units per meter
        self.tool = "tray"
        self.parts = dict(PARTS)
        self.trays = dict(TRAYS)

    def add(self, cmd: Command) -> None:
        self.cmds.append(cmd)

    def axes(self) -> tuple[Vec3, Vec3]:
        rng = self.rng
        return (DOWN, rng.choice(X_AXES)) if rng.random() < 0.93 else rng.choice(TILTED)

    def pose(self, p: Vec3, axes: tuple[Vec3, Vec3]) -> CrclPose:
        f = self.factor
        return CrclPose((p[0] * f, p[1] * f, p[2] * f), *axes)

    def jitter(self, p: Vec3) -> Vec3:
        c = self.rng.choice
        return (p[0] + c(JITTER), p[1] + c(JITTER), p[2] + c(JITTER[:10]))

    def move(self, p: Vec3, axes: tuple[Vec3, Vec3] = (DOWN, X)) -> None:
        rng = self.rng
        kind = rng.randrange(4)
        if kind == 0:
            self.add(MoveTo(self.pose(p, axes)))
        elif kind == 1:
            self.add(MoveStraightTo(self.pose(p, axes)))
        else:  # through a point above it (or two)
            poses: tuple[CrclPose, ...] = (
                self.pose((p[0], p[1], p[2] + 0.3), axes),
                self.pose(p, axes),
            )
            if kind == 3:
                poses = (self.pose((p[0] - 0.1, p[1], 0.9), axes), *poses)
            self.add(MoveThroughTo(poses))

    def lift(self, p: Vec3) -> None:
        if self.rng.random() < 0.7:
            self.move((p[0], p[1], p[2] + 0.3))

    def destination(self, part: bool) -> Vec3:
        """Where the bottom of a held part (or tray or kit) may be put."""
        rng = self.rng
        r = rng.random()
        if part and r < 0.3:  # into the kit tray (which makes a kit, or adds to it)
            x, y, z = self.trays["kit_tray_1"]
            dx, dy = rng.choice(OFFSETS)
            return (x + dx, y + dy, z)
        if r < 0.35:  # in a tray
            x, y, z = self.trays[rng.choice(sorted(self.trays))]
            dx, dy = rng.choice(OFFSETS)
            return (x + dx, y + dy, z)
        if r < 0.6:
            return rng.choice(TABLE)
        if r < 0.75 or (not part and r < 0.85):
            return rng.choice(BOXES)
        if r < 0.9:  # on a part
            x, y, z = self.parts[rng.choice(sorted(self.parts))]
            return (x, y, z + HEIGHT)
        return (rng.random() * 9.0, rng.random() * 2.0, 0.3 + rng.random())  # nowhere

    def pick_and_place(self, name: str | None = None, to: Vec3 | None = None) -> None:
        rng = self.rng
        part = (self.tool == "part") == (rng.random() < 0.9)  # now and then the wrong tool
        if name is not None:
            part = name in self.parts
        things = self.parts if part else self.trays
        if name is None:
            name = rng.choice(sorted(things))
        x, y, z = things[name]
        grip = self.jitter((x, y, z + HEIGHT if part else z))
        self.move((grip[0], grip[1], grip[2] + 0.2))
        self.move(grip)
        if rng.random() < 0.1:
            self.add(OpenGripper())
        self.add(CloseGripper())
        self.lift(grip)
        bottom = self.jitter(self.destination(part)) if to is None else to
        axes = self.axes() if rng.random() < 0.4 else (DOWN, X)
        tip = (bottom[0], bottom[1], bottom[2] + HEIGHT if part else bottom[2])
        self.move(tip, axes)
        self.add(OpenGripper())
        if rng.random() < 0.1:
            self.add(OpenGripper())
        self.lift(tip)
        things[name] = bottom

    def change_tools(self) -> None:
        rng = self.rng
        tool = self.tool
        if rng.random() < 0.8:
            self.add(OpenGripper())
        quill = HOLDER_Z + rng.choice(JITTER[:9])
        self.move((HOLDER_X[tool], 1.0, quill - LENGTH[tool]))
        self.add(OpenToolChanger())
        other = ("part" if tool == "tray" else "tray") if rng.random() < 0.9 else tool
        self.move((HOLDER_X[other], 1.0, HOLDER_Z + rng.choice(JITTER[:9])))
        self.add(CloseToolChanger())
        self.move((HOLDER_X[other], 1.0, 0.9))
        self.tool = other

    def episode(self) -> None:
        rng = self.rng
        r = rng.random()
        if r < 0.5:
            self.pick_and_place()
        elif r < 0.65:
            self.change_tools()
        elif r < 0.8:  # a grip or a release somewhere
            p = self.jitter(self.destination(rng.random() < 0.5))
            self.move(p, self.axes())
            self.add(CloseGripper() if rng.random() < 0.5 else OpenGripper())
            self.lift(p)
        elif r < 0.85:
            self.add(Dwell(rng.choice((0.0, 0.25, -1.0))))
        elif r < 0.89:
            self.add(SetRelativeSpeed(rng.choice((100.0, 30.0, 0.5, 0.0))))
        elif r < 0.92:
            self.add(SetAbsoluteAcceleration(rng.choice((1.0, 10.0, 4.0)) * self.factor))
        elif r < 0.96:  # units change (the next poses are written in them)
            unit, self.factor = rng.choice((("meter", 1.0), ("millimeter", 1000.0)))
            self.add(SetLengthUnits(unit))
        else:
            self.add(rng.choice((CloseToolChanger(), OpenToolChanger(), Message("hello"))))

    def kitting(self) -> None:
        """NIST's task, more or less: the kit tray to the table, the parts into it, the kit
        into the finished kit box."""
        tray = self.rng.choice(TABLE)
        self.add(OpenGripper())  # (it is closed at first)
        self.pick_and_place("kit_tray_1", tray)
        self.change_tools()
        for name, (dx, dy) in zip(sorted(PARTS), OFFSETS[1:], strict=False):
            self.pick_and_place(name, (tray[0] + dx, tray[1] + dy, tray[2]))
        self.change_tools()
        self.pick_and_place("kit_tray_1", BOXES[0])

    def program(self, length: int) -> list[Command]:
        if self.rng.random() < 0.5:  # the kit tray on the table first, where kits are made
            self.pick_and_place("kit_tray_1", self.rng.choice(TABLE))
            self.change_tools()
        while len(self.cmds) < length:
            self.episode()
        self.add(EndCanon())
        return self.cmds


def bench_cycle(cycles: int) -> list[Command]:
    """bench/evaluate.py's program: tool change, then part_b_1 out of its tray and back."""
    down = (DOWN, X)
    cmds: list[Command] = [
        InitCanon(),
        SetLengthUnits("meter"),
        SetAbsoluteSpeed(1.0),
        OpenGripper(),
        MoveTo(CrclPose((8.25, 1, 0.4), *down)),
        OpenToolChanger(),
        MoveTo(CrclPose((8.75, 1, 0.5), *down)),
        CloseToolChanger(),
    ]
    for i in range(cycles):
        x = 6.42 + i * 3e-9
        top, up = CrclPose((x, 1, 0.1501), *down), CrclPose((x, 1, 0.5), *down)
        cmds += [
            MoveThroughTo((up, top)),
            CloseGripper(),
            MoveTo(up),
            MoveStraightTo(top),
            OpenGripper(),
            Dwell(0.05 + i * 1e-9),
            Message(f"cycle {i}"),
            SetRelativeSpeed(80 - i * 1e-7),
        ]
    cmds.append(EndCanon())
    return cmds


def programs() -> list[list[Command]]:
    """The programs: the benchmark's cycle, then the random ones."""
    kitting = []
    for seed in range(KITTING):
        maker = Maker(1000 + seed)
        maker.kitting()
        kitting.append(maker.program(COMMANDS))
    randomly = [Maker(seed).program(COMMANDS) for seed in range(1, PROGRAMS)]
    return [bench_cycle(40), *kitting, *randomly]


def state(sim: Simulator) -> bytes:
    """Everything the simulation keeps that a command may change, exactly (pickled without
    its memo, so that the bytes depend on the values only, not on which objects are shared)."""
    w = sim.world
    things = []
    for name in sorted(w.things):
        t = w.things[name]
        things.append(
            (
                t.name,
                t.kind,
                t.sku,
                t.ref,
                tuple(t.rel),
                tuple(t.world),
                tuple(t.children),
                t.relative_location,
                t.design,
                t.tray,
                t.holds,
            )
        )
    values = (
        repr(sim.metrics()),
        sim.message,
        sim.state,
        sim.gripper_open,
        sim.changer_open,
        w.robot_effector,
        sim.now,
        sim.now_x,
        sim.now_z,
        sim.length_unit,
        sim.speed,
        sim.accel,
        tuple(things),
    )
    out = io.BytesIO()
    pickler = pickle.Pickler(out, protocol=4)
    pickler.fast = True
    pickler.dump(values)
    return out.getvalue()


#: mode, timing model, fresh() after every command; the trapezoid model changes only the time,
#: so with it only the metrics and the message after every command, and the last state, count
VARIANTS = (
    ("documented", "nist", False),
    ("compat", "nist", False),
    ("documented", "nist", True),
    ("compat", "nist", True),
    ("documented", "trapezoid", False),
    ("compat", "trapezoid", False),
)


def metrics(sim: Simulator) -> bytes:
    return repr((sim.metrics(), sim.message)).encode()


def digest(
    program: list[Command],
    init: Workstation,
    goal: Workstation,
    mode: str,
    timing: str,
    fresh: bool,
) -> str:
    """The sha256 of the states after every command (and of the error that stops it, if any)."""
    sim = Simulator(World(init), World(goal), compat=mode == "compat", timing=timing)
    full = timing == "nist"
    h = hashlib.sha256()
    for i, cmd in enumerate(program):
        try:
            sim.execute(cmd, last=i == len(program) - 1)
        except Exception as exc:  # an evaluation error ends the program: part of the result
            h.update(f"{type(exc).__name__}: {exc}\n".encode())
            break
        if fresh:
            sim.fresh()
        h.update(state(sim) if full else metrics(sim))
        h.update(b"\n\n")
    h.update(state(sim))
    return h.hexdigest()


def program_digest(program: list[Command]) -> str:
    """The program's commands by name and values (nested values as plain tuples, so that the
    digest does not depend on what the model's classes are called)."""
    canon = [(type(c).__name__, dataclasses.astuple(c)) for c in program]
    return hashlib.sha256(repr(canon).encode()).hexdigest()


def digests() -> dict[str, str]:
    init = load_workstation(NIST / "kittingInstancesInit1.xml")
    goal = load_workstation(NIST / "kittingInstancesGoal1.xml")
    out = {}
    for n, program in enumerate(programs()):
        out[f"{n}/program"] = program_digest(program)
        for mode, timing, fresh in VARIANTS:
            key = f"{n}/{mode}/{timing}" + ("/fresh" if fresh else "")
            out[key] = digest(program, init, goal, mode, timing, fresh)
    return out


if __name__ == "__main__":
    target = Path(sys.argv[1])
    target.write_text(json.dumps(digests(), indent=1, sort_keys=True) + "\n")
