"""The interpreter's programs, byte for byte, on fixed plans: a guard for its speed-ups.

Each case interprets a stored plan (``data/*.plan``: the kitting planner's plans of the
examples and of a generated workstation with supplies for 1,000 kits, and NIST's commands1
as plan steps) and compares SHA-256 digests of the CRCL text, the CRCL XML, the warnings and
the final state with digests recorded from the interpreter as it was before the spatial index
of obstacles and the incrementally kept children map (``docs/benchmarks.md``, "Interpretation
at scale"). A program that differs in one digit of one coordinate fails.

Recorded again where a change of the model changed them, nothing else: when the gantry came to
keep its axes as in the Kitting Viewer (the end effector's pose on the robot exact, not
5.6e-17 off; the robot's height without a rounding of 1.1e-16) and the interpreter came to put
parts where the goal puts them (NIST's goal file has part_a_2 at z 0, its design's slot at
0.0001: one release 0.1 mm lower in NIST's commands1 and a2b1c1, and a shorter way after it),
and when the transfers came to keep the end effector's cup clear of what they pass, not only
what it carries (the evaluator's collision checks found the cup of an empty gripper clipping a
part standing near its way: some way points move by a few centimetres).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from functools import cache
from pathlib import Path

import pytest

from kitpipe.crcl import render_crcl_xml, render_text_crcl
from kitpipe.examples import example_path
from kitpipe.examples.generate import build_workstation, large_spec
from kitpipe.interpreter import MemoryStore, MotionSettings, interpret_plan
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.interpreter.state import StateStore
from kitpipe.ontology import load_goal, load_workstation
from kitpipe.ontology.goal import Goal, order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pddl import PlanStep
from tests.conftest import NIST_EXAMPLES

# the settings of test_interpret's hand-computed poses: plan order kept, tray at the origin
from tests.interpreter.test_interpret import AS_PLANNED, read_plan

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
NIST_PLAN = HERE.parent / "data" / "interpreter" / "a2b1c1_plan.txt"


@cache
def nist() -> tuple[Workstation, Goal]:
    ws = load_workstation(NIST_EXAMPLES / "kittingInstancesInit1.xml")
    return ws, load_goal(NIST_EXAMPLES / "kittingInstancesGoal1.xml", init=ws)


@cache
def example(name: str) -> tuple[Workstation, Goal]:
    ws = load_workstation(example_path(name))
    return ws, load_goal(example_path(name, "goal"), init=ws)


@cache
def generated() -> tuple[Workstation, Goal]:
    ws = build_workstation(large_spec(kits=1000))
    return ws, order_goal(ws, {"kit_design_a2b1c1": 10})


def digests(
    ws: Workstation,
    goal: Goal | None,
    plan: list[PlanStep],
    settings: MotionSettings,
    store: StateStore | None = None,
) -> dict[str, str]:
    """Digests of the program (text and XML), its warnings and, in memory, the final state."""
    memory = MemoryStore(ws) if store is None else None
    result = interpret_plan(plan, memory or store, workstation=ws, goal=goal, settings=settings)  # type: ignore[arg-type]

    def sha(text: str) -> str:
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    out = {
        "text": sha(render_text_crcl(result.program)),
        "xml": sha(render_crcl_xml(result.program)),
        "warnings": sha("\n".join(result.warnings)),
    }
    if memory is not None:
        names = sorted({o.name for o in ws.objects} | {k.kit for k in (goal.kits if goal else ())})
        lines = [f"{n} {memory.location(n)!r}" for n in names if memory.has(n)]
        out["state"] = sha("\n".join(lines))
    return out


Case = Callable[[], tuple[Workstation, Goal | None, list[PlanStep], MotionSettings]]

CASES: dict[str, Case] = {
    "nist commands1, as planned": lambda: (*nist(), read_plan(NIST_PLAN), AS_PLANNED),
    "nist commands1": lambda: (*nist(), read_plan(NIST_PLAN), MotionSettings()),
    "a2b1c1": lambda: (*example("a2b1c1"), read_plan(DATA / "a2b1c1.plan"), MotionSettings()),
    "three_designs": lambda: (
        *example("three_designs"),
        read_plan(DATA / "three_designs.plan"),
        MotionSettings(),
    ),
    "a2b1c1, no goal": lambda: (
        example("a2b1c1")[0],
        None,
        read_plan(DATA / "a2b1c1.plan"),
        MotionSettings(),
    ),
    "large (100 kits)": lambda: (
        *example("large"),
        read_plan(DATA / "large.plan"),
        MotionSettings(),
    ),
    "generated for 1000 kits, 10 kits": lambda: (
        *generated(),
        read_plan(DATA / "generated1000_10kits.plan"),
        MotionSettings(),
    ),
    "generated for 1000 kits, 10 kits, as planned": lambda: (
        *generated(),
        read_plan(DATA / "generated1000_10kits.plan"),
        AS_PLANNED,
    ),
}

#: recorded from the interpreter before its spatial index (see the module's docstring)
EXPECTED: dict[str, dict[str, str]] = {
    "nist commands1, as planned": {
        "text": "95ffc2523075bed408bf6c1bc77629b7586bd5c81d6bebfdd88f9344c360006d",
        "xml": "7f2c4ca6a6c973a45e70e6316f2a9ccd4f187cbfc932c69dc118b2e7886d2f3e",
        "warnings": "d3e5047e9d77981ff45584fb644121005fb9a6c8cb90c3a582fbfd3015ec6da1",
        "state": "e3e6bfbeb5947010007dc7b32e6f9721b243957992dd49a595c6c31dc96297d0",
    },
    "nist commands1": {
        "text": "565e692b4885b69a176da60975cd3b75b69f82bc3a9adea5db08220eeb873291",
        "xml": "314f236aac41c00b7b58b15ec49a2d87f1b228cb8c75fa7f48a0cb5329ef0085",
        "warnings": "f5ec98857864ca4c1939e5b0cc07da0407cadd7a85fafa4f45aaa941a8eb6926",
        "state": "bde1d5453c162ac79a7bfb475dc730ff40bb0d96238721943995dd2e95c7d0ee",
    },
    "a2b1c1": {
        "text": "565e692b4885b69a176da60975cd3b75b69f82bc3a9adea5db08220eeb873291",
        "xml": "314f236aac41c00b7b58b15ec49a2d87f1b228cb8c75fa7f48a0cb5329ef0085",
        "warnings": "f5ec98857864ca4c1939e5b0cc07da0407cadd7a85fafa4f45aaa941a8eb6926",
        "state": "bde1d5453c162ac79a7bfb475dc730ff40bb0d96238721943995dd2e95c7d0ee",
    },
    "three_designs": {
        "text": "733aeddc295baaefe12636e8dc53470b510019c7146b9ccd74bab07af506865c",
        "xml": "74926eb9f19c408f119a03a5d92a5dfd20dc5a6c22134295e200050dc739b7fc",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "58296678e19b7425e99379b00f7e52362365fa231d65b51bc108b4488d4c3841",
    },
    "a2b1c1, no goal": {
        "text": "6156b1b60c00b31d6304db119dc5ec92d51e58d6f762bc2342292c02bffcbe1e",
        "xml": "c48826be0d60e7eafe5126d567adbf07ec94bf864cf95388dd83b8a5d991d004",
        "warnings": "c0567b2ec6ec3470938c0b912db3b005d1fc3358e8c2f13e9d09a1b077ab40cd",
        "state": "a816e57331a10172dd49acf70092e6df0d4218f46f718074acbb0afb2c4bf9a5",
    },
    "large (100 kits)": {
        "text": "54d402b165fa009180441bd0391c92a595a0522bd7fb4fddd950f8f2ce6bc51b",
        "xml": "4be7bdf421df18e7f6711baaa9bdd530e122acdde9ae55068dcc4d9cb16b3e28",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "eb76ee177145eeb76b0072dcf1b4c6fc661fae84c72e65562c99e2536893b1a0",
    },
    "generated for 1000 kits, 10 kits": {
        "text": "9b7747e916d752bf0740c7bc44dac31c23cf4985d796ff2f46b71496b5977766",
        "xml": "d570d74e2cb450cddf6977b1acdc20a52109b74cc2d5d3440243d706945b7c6d",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "63531ba34f2828c758b44802c4ebff367018e75029ffe79285e0406e1dcb789b",
    },
    "generated for 1000 kits, 10 kits, as planned": {
        "text": "88dd436911ba21940643a0c3a109673a652d70e27629f43873012f69492b154d",
        "xml": "b3832d3d5acefaff179daa1d9ac43b0dc0464374278afa3536d0d16c621edddb",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "63531ba34f2828c758b44802c4ebff367018e75029ffe79285e0406e1dcb789b",
    },
}


@pytest.mark.parametrize("name", list(CASES))
def test_the_program_is_byte_for_byte_the_recorded_one(name: str) -> None:
    assert digests(*CASES[name]()) == EXPECTED[name]


def test_the_database_store_gives_the_recorded_programs(tmp_path: Path) -> None:
    from kitpipe.db import PoseDatabase

    ws, goal, plan, settings = CASES["three_designs"]()
    with PoseDatabase(f"sqlite:///{tmp_path / 'poses.db'}") as db:
        db.load(ws)
        got = digests(ws, goal, plan, settings, DatabaseStore(db))
    want = dict(EXPECTED["three_designs"])
    del want["state"]
    assert got == want


if __name__ == "__main__":  # print the digests of every case (to record them)
    import json

    print(json.dumps({name: digests(*case()) for name, case in CASES.items()}, indent=4))
