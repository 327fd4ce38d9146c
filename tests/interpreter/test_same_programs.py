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
0.0001: one release 0.1 mm lower in NIST's commands1 and a2b1c1, and a shorter way after it).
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
        "text": "86ad752e51c30138f32fdc36a5cbe3de5f1ac2424f09ca22994c1d6efd933354",
        "xml": "0bfeae6a6fa4737435aa4aa416ecf0dcd0678f76758c7e2db05c9ca089b9702d",
        "warnings": "d3e5047e9d77981ff45584fb644121005fb9a6c8cb90c3a582fbfd3015ec6da1",
        "state": "e3e6bfbeb5947010007dc7b32e6f9721b243957992dd49a595c6c31dc96297d0",
    },
    "nist commands1": {
        "text": "55ae5752e6b1b727abc349f2c32f5d4a4b8ecade25acbade18270732ed15d93c",
        "xml": "57d2d764cc56d6155510474595fdd08a3851c783af268a0508131e8c62792751",
        "warnings": "f5ec98857864ca4c1939e5b0cc07da0407cadd7a85fafa4f45aaa941a8eb6926",
        "state": "bde1d5453c162ac79a7bfb475dc730ff40bb0d96238721943995dd2e95c7d0ee",
    },
    "a2b1c1": {
        "text": "55ae5752e6b1b727abc349f2c32f5d4a4b8ecade25acbade18270732ed15d93c",
        "xml": "57d2d764cc56d6155510474595fdd08a3851c783af268a0508131e8c62792751",
        "warnings": "f5ec98857864ca4c1939e5b0cc07da0407cadd7a85fafa4f45aaa941a8eb6926",
        "state": "bde1d5453c162ac79a7bfb475dc730ff40bb0d96238721943995dd2e95c7d0ee",
    },
    "three_designs": {
        "text": "6f804798b284f2fe95bae0e66dfa2d5f851a90699b1846ab5885e04761cf2480",
        "xml": "0b00d9265650be75b6933f9d2643e27847f7179122e768d1f6c15478e84a288e",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "58296678e19b7425e99379b00f7e52362365fa231d65b51bc108b4488d4c3841",
    },
    "a2b1c1, no goal": {
        "text": "09b971b32715c7a11f67da5f892aca49d75437afb9d15e9508c034424819c39e",
        "xml": "2af1c6b0255770ba75fe81add7624bad31156efc5bdd301582999ff69e616935",
        "warnings": "c0567b2ec6ec3470938c0b912db3b005d1fc3358e8c2f13e9d09a1b077ab40cd",
        "state": "a816e57331a10172dd49acf70092e6df0d4218f46f718074acbb0afb2c4bf9a5",
    },
    "large (100 kits)": {
        "text": "91e4107940176d4146b1fa9ac807f8b0960bbd3dfda5643a4b056f5b8dc189a6",
        "xml": "e30a966b3062af7af596cb806d4c065090f9139dac69fe6f85284b9ecdc276e5",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "eb76ee177145eeb76b0072dcf1b4c6fc661fae84c72e65562c99e2536893b1a0",
    },
    "generated for 1000 kits, 10 kits": {
        "text": "ef4cf617ad40294d97a6e7b2cd0d049aaff520a8ef0192532f6840a9b6fe87b1",
        "xml": "e4cfcb5a8775bd79e56abb0301aa1131bb3ce2019fe11990542ec52de74327a1",
        "warnings": "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855",
        "state": "63531ba34f2828c758b44802c4ebff367018e75029ffe79285e0406e1dcb789b",
    },
    "generated for 1000 kits, 10 kits, as planned": {
        "text": "c3b4e8a775bcbb7e40c7c13293d979c0be0fca772958484153fad4879197398f",
        "xml": "af12a47dcbf8ba4c3235d90295f8d08ae4eef5def298878f74e83f55641d2431",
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
