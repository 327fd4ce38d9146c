"""The closed loop with faults: each kind injected on NIST's a2b1c1 and on multi-kit
workstations (turned and moved), sensed, the pose database told, the plan made again from it,
and the final state checked; what no action can mend reported unrecoverable with its reason.

After every action of a closed-loop run the pose database equals the simulated world: with no
departure by definition, after one because the loop writes what it sensed and senses again
(an outcome ``unrecoverable`` with "cannot say what was sensed" if not); the tests check the
end state too. A replan's problem is the problem generated from the same state written as a
file and read back."""

from __future__ import annotations

from pathlib import Path

import pytest

from kitpipe.db import PoseDatabase
from kitpipe.examples.vary import Variation, vary_workstation
from kitpipe.interpreter.db_store import DatabaseStore
from kitpipe.ontology import load_workstation, write_workstation
from kitpipe.ontology.goal import order_goal
from kitpipe.ontology.workstation import Workstation
from kitpipe.pipeline.closed_loop import LoopResult, run_closed_loop, sense
from kitpipe.pipeline.faults import BEFALLS, FAULT_KINDS, Fault, FaultModel
from kitpipe.pipeline.solve import check_planner, kitting_problem_for
from tests.pipeline.test_test_method_1 import base
from tests.workstations import init1

A2B1C1 = {"kit_design_a2b1c1": 1}


def loop(ws: Workstation, order: dict[str, int], faults: FaultModel, tmp: Path) -> LoopResult:
    url = f"sqlite:///{tmp / 'poses.db'}"
    with PoseDatabase(url) as db:
        result = run_closed_loop(ws, order, db, faults=faults)
        # what the loop read last, again only in part, is what a whole read gives
        with PoseDatabase(url) as whole:
            assert db.workstation().root == whole.workstation().root
        # the database says what the world shows, object for object, at the end too
        names = [o.name for o in db.workstation().objects]
        left = DatabaseStore(db).transact(
            lambda view: sense(result.world, view, names, result.actions, "end")
        )
    assert left == [], [d.describe() for d in left]
    return result


def actions_of(ws: Workstation, order: dict[str, int], kind: str, tmp: Path) -> list[int]:
    """The indices of the actions carried out (no fault) that ``kind`` can befall."""
    clean = loop(ws, order, FaultModel(), tmp)
    assert clean.outcome == "ok" and not clean.replans
    return [i for i, a in enumerate(clean.executed, 1) if a.split()[0] in BEFALLS[kind]]


def recovered(result: LoopResult, fault: Fault) -> None:
    assert result.outcome == "ok", result.reason
    assert result.faults == [fault] and result.detected == [fault]
    assert len(result.replans) == 1 and result.replans[0].plan_length > 0
    assert result.evaluation.goal_met
    assert all(" of " in k and k.split(": ")[1].split(" of ")[0] == k.split(" of ")[1].split()[0]
               for k in result.kits), result.kits  # fmt: skip


@pytest.mark.parametrize("kind", ["grasp-miss", "misplace-part", "tool-change-fail"])
def test_a2b1c1_recovers_from_each_such_fault_on_every_action_it_can_befall(
    kind: str, tmp_path: Path
) -> None:
    ws = base("a2b1c1")
    for index in actions_of(ws, A2B1C1, kind, tmp_path):
        fault = Fault(kind, index)
        result = loop(ws, A2B1C1, FaultModel(named=(fault,)), tmp_path)
        recovered(result, fault)
        assert result.actions > result.planned  # the recovery's actions


def test_a2b1c1_has_no_spare_part_a_missing_one_is_unrecoverable(tmp_path: Path) -> None:
    ws = base("a2b1c1")
    for index in actions_of(ws, A2B1C1, "missing-part", tmp_path):
        fault = Fault("missing-part", index)
        result = loop(ws, A2B1C1, FaultModel(named=(fault,)), tmp_path)
        part = result.executed[index - 1].split()[2]
        sku = ws.object(part).sku
        assert result.outcome == "unrecoverable"
        assert f"{sku} short by 1" in result.reason
        assert result.detected == [fault]
        assert result.actions == index  # it stopped there
        assert result.kits and "of 4 parts" in result.kits[0]
        assert not result.evaluation.goal_met


#: what a dropped part can land on and be taken from again
LANDINGS = (("WorkTable", "table"), ("Kit", "kit"), ("PartsTrayWithParts", "parts tray"))


def test_a_dropped_part_is_taken_again_where_it_lies_or_reported_lost(tmp_path: Path) -> None:
    """A part that falls onto the kit, onto a work table or into a parts tray (its supply
    again if it was emptied) is taken again from there; one on the floor is lost (no action
    takes it): with no spare part of its SKU the run stops."""
    ws = base("a2b1c1")
    seen: set[str] = set()
    for index in actions_of(ws, A2B1C1, "drop-part", tmp_path):
        for at in (0.3, 0.7, 0.85):
            fault = Fault("drop-part", index, "", at)
            result = loop(ws, A2B1C1, FaultModel(named=(fault,)), tmp_path)
            part = result.executed[index - 1].split()[2]
            landed = next((d for d in result.departures if d.name == part), None)
            if landed is None:  # it fell where it was to be put down (within the tolerance)
                assert result.outcome == "ok" and not result.replans
                seen.add("in place")
                continue
            where = landed.sensed.split()[2]  # "relative to REF at (...)"
            if where == ws.name:
                assert result.outcome == "unrecoverable"
                assert f"{ws.object(part).sku} short by 1" in result.reason
                seen.add("floor")
            else:
                recovered(result, fault)
                sensed = result.states[1][0]  # (the kit is made by then)
                seen.add(next(k for c, k in LANDINGS if sensed.is_a(where, c)))
    assert {"floor", "kit", "parts tray"} <= seen, seen


def spare_parts(seed: int) -> tuple[Workstation, dict[str, int]]:
    """Two kits of a2b1c1, a spare part of every SKU; stations turned."""
    ws = init1({"a": 5, "b": 3, "c": 3}, kit_trays=2)
    return vary_workstation(ws, Variation(seed=seed)).workstation, {"kit_design_a2b1c1": 2}


MULTI = [("three_designs", kind, seed) for kind in FAULT_KINDS for seed in range(2)] + [
    ("spare_parts", kind, seed) for kind in FAULT_KINDS for seed in range(3)
]


@pytest.mark.parametrize(("name", "kind", "seed"), MULTI, ids=[f"{n}-{k}-{s}" for n, k, s in MULTI])
def test_multi_kit_workstations_recover_from_every_kind(
    name: str, kind: str, seed: int, tmp_path: Path
) -> None:
    if name == "three_designs":
        ws = vary_workstation(base(name), Variation(seed=seed)).workstation
        order = {"kit_design_a2b1": 1, "kit_design_peg2gear2": 1}
    else:
        ws, order = spare_parts(seed)
    result = loop(ws, order, FaultModel((kind,), 1, seed), tmp_path)
    assert len(result.faults) == 1 and result.faults[0].kind == kind
    if result.detected:
        recovered(result, result.faults[0])
    else:  # (a drop where the part was to be put: nothing to mend)
        assert kind == "drop-part" and result.outcome == "ok"
    assert len(result.kits) == sum(order.values())


def test_a_fault_named_on_an_action_it_cannot_befall_is_not_injected(tmp_path: Path) -> None:
    ws = base("a2b1c1")
    attach = actions_of(ws, A2B1C1, "tool-change-fail", tmp_path)[0]
    fault = Fault("missing-part", attach)
    result = loop(ws, A2B1C1, FaultModel(named=(fault,)), tmp_path)
    assert result.skipped == [fault] and result.faults == []
    assert result.outcome == "ok" and not result.replans


def test_several_faults_in_one_run(tmp_path: Path) -> None:
    ws, order = spare_parts(0)
    kinds = ("grasp-miss", "misplace-part", "tool-change-fail")
    result = loop(ws, order, FaultModel(kinds, 3, 11), tmp_path)
    assert len(result.faults) == 3 and len(result.detected) == 3
    assert result.outcome == "ok" and len(result.replans) == 3
    assert [f.action for f in result.faults] == sorted({f.action for f in result.faults})


def test_replanning_from_the_database_is_planning_from_the_state_written_as_a_file(
    tmp_path: Path,
) -> None:
    ws, order = spare_parts(1)
    kinds = ("grasp-miss", "drop-part", "misplace-part", "missing-part")
    result = loop(ws, order, FaultModel(kinds, 4, 5), tmp_path)
    assert len(result.states) >= 3, result.reason
    spec = check_planner("kitting")
    for n, ((state, goal), pddl) in enumerate(zip(result.states, result.problems, strict=True)):
        if n == 0:
            continue
        path = tmp_path / f"state-{n}.xml"
        write_workstation(state, path)
        read = load_workstation(path)
        again = order_goal(read, order, made=result.states[n - 1][1].kits)
        assert again.kits == goal.kits
        problem = kitting_problem_for(spec, read, again).pddl
        assert problem.problem_text == pddl.problem_text
        assert problem.domain_text == pddl.domain_text


def test_the_same_seed_gives_the_same_run(tmp_path: Path) -> None:
    ws, order = spare_parts(2)
    model = dict(kinds=FAULT_KINDS, count=2, seed=3)
    one = loop(ws, order, FaultModel(**model), tmp_path)  # type: ignore[arg-type]
    two = loop(ws, order, FaultModel(**model), tmp_path)  # type: ignore[arg-type]
    assert one.faults == two.faults and one.executed == two.executed
    assert one.commands == two.commands and one.outcome == two.outcome
